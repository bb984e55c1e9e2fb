// SPDX-License-Identifier: Apache-2.0
// The calibration files of the gloves on this computer (issue 6 item 2): one JSON file per device
// serial number and side in the configuration directory (paths.hpp), read strictly
// (calibration_json.hpp) and replaced atomically with a backup (atomic_file.hpp).
//
// A load never changes any file. A failed load leaves the device uncalibrated; the error's
// message names the file and the problem, for the log and the C API's last-error text.
//
// Thread safety: the object is immutable; concurrent calls on one or several stores are safe, and
// concurrent saves of the same device (threads or processes) take turns on a directory lock.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "store/calibration_json.hpp"
#include "store/calibration_record.hpp"
#include "store/paths.hpp"
#include "store/store_error.hpp"

namespace gk::store {

struct LoadResult {
  std::optional<CalibrationRecord> record;  ///< set on success
  std::optional<StoreError> error;          ///< NotFound, Corrupt, VersionMismatch, OtherDevice, Io
  std::vector<std::string> warnings;        ///< DecodeResult::warnings
  bool ok() const { return record.has_value(); }
};

class CalibrationStore {
 public:
  /// A store in @p directory (need not exist yet; save() creates it with mode 0700).
  explicit CalibrationStore(std::filesystem::path directory);

  struct OpenResult;
  /// A store in config_directory(env): GLOVEKIT_CONFIG_DIR, else the platform's directory.
  static OpenResult from_environment(EnvLookup env = process_environment);

  const std::filesystem::path &directory() const { return directory_; }

  /// directory() / "calibration-<sanitized serial>-<left|right>.json".
  std::filesystem::path path_for(std::string_view serial, skeleton::Side side) const;

  /// The record of that glove. NotFound when there is no file; Corrupt, VersionMismatch or
  /// OtherDevice (the file's own serial/side differ, e.g. two serials that sanitise alike) when
  /// the file is unusable; Io when it cannot be read. Never modifies a file.
  LoadResult load(std::string_view serial, skeleton::Side side) const;

  /// The previous version ("<file>.bak"), same rules as load(); for "restore previous".
  LoadResult load_backup(std::string_view serial, skeleton::Side side) const;

  /// Validates @p record (Invalid with the JSON path and problem; nothing is written), then
  /// replaces path_for(record.serial, record.side) atomically, the previous file becoming
  /// "<file>.bak". Io on a failed system call, with errno's text and the path.
  std::optional<StoreError> save(const CalibrationRecord &record) const;

  /// Reset to factory: moves the file to "<file>.bak" (replacing an older backup), so the device
  /// opens uncalibrated and nothing is destroyed. NotFound when there is no file.
  std::optional<StoreError> reset(std::string_view serial, skeleton::Side side) const;

 private:
  LoadResult load_path(const std::filesystem::path &path, std::string_view serial,
                       skeleton::Side side) const;

  std::filesystem::path directory_;
};

struct CalibrationStore::OpenResult {
  std::optional<CalibrationStore> store;  ///< set on success
  std::optional<StoreError> error;        ///< Io: no directory could be derived
};

}  // namespace gk::store
