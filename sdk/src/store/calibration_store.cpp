// SPDX-License-Identifier: Apache-2.0
#include "store/calibration_store.hpp"

#include <fmt/format.h>
#include <utility>

#include "store/atomic_file.hpp"

namespace gk::store {

CalibrationStore::CalibrationStore(std::filesystem::path directory)
    : directory_(std::move(directory)) {}

CalibrationStore::OpenResult CalibrationStore::from_environment(EnvLookup env) {
  OpenResult result;
  ConfigDirResult dir = config_directory(env);
  if (dir.directory) {
    result.store.emplace(std::move(*dir.directory));
  } else {
    result.error = std::move(dir.error);
  }
  return result;
}

std::filesystem::path CalibrationStore::path_for(std::string_view serial,
                                                 skeleton::Side side) const {
  return directory_ / calibration_file_name(serial, side);
}

LoadResult CalibrationStore::load_path(const std::filesystem::path &path, std::string_view serial,
                                       skeleton::Side side) const {
  LoadResult result;
  ReadFileResult file = read_file(path, kMaxCalibrationFileBytes);
  if (!file.contents) {
    result.error = std::move(file.error);
    return result;
  }
  DecodeResult decoded = decode_calibration_json(*file.contents, path.string(),
                                                 DeviceIdentity{std::string(serial), side});
  result.record = std::move(decoded.record);
  result.error = std::move(decoded.error);
  result.warnings = std::move(decoded.warnings);
  return result;
}

LoadResult CalibrationStore::load(std::string_view serial, skeleton::Side side) const {
  return load_path(path_for(serial, side), serial, side);
}

LoadResult CalibrationStore::load_backup(std::string_view serial, skeleton::Side side) const {
  return load_path(backup_path(path_for(serial, side)), serial, side);
}

std::optional<StoreError> CalibrationStore::save(const CalibrationRecord &record) const {
  const std::filesystem::path path = path_for(record.serial, record.side);
  if (auto p = validate(record)) {
    return StoreError{
        StoreErrorCode::Invalid,
        fmt::format("refusing to save {}: {}: {}", path.string(), p->json_path, p->problem)};
  }
  return write_file_atomically(path, encode_calibration_json(record));
}

std::optional<StoreError> CalibrationStore::reset(std::string_view serial,
                                                  skeleton::Side side) const {
  return move_to_backup(path_for(serial, side));
}

}  // namespace gk::store
