// SPDX-License-Identifier: Apache-2.0
// Records and scratch directories shared by the store tests and gk_store_save_child.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "store/calibration_record.hpp"

namespace gk::store::test {

inline constexpr const char *kTestSerial = "GK-TEST/0001";

/// A valid record that differs from any other seed's in (nearly) every double: corrections near
/// identity with full 53-bit mantissas, biases, quality figures, a pose calibration for even
/// seeds, two units left out (which ones depends on the seed). Deterministic.
CalibrationRecord make_record(std::uint64_t seed, const std::string &serial = kTestSerial,
                              skeleton::Side side = skeleton::Side::Left);

/// @p r with body measurements and a hand geometry in its pose (schema 1.1; @p r must have a
/// pose), every length a full-mantissa double that depends on @p seed.
CalibrationRecord with_body(CalibrationRecord r, std::uint64_t seed);

/// A fresh, empty directory under the system's temporary directory; removed by the destructor.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  ScratchDir(const ScratchDir &) = delete;
  ScratchDir &operator=(const ScratchDir &) = delete;
  const std::filesystem::path &path() const { return path_; }

 private:
  std::filesystem::path path_;
};

/// The whole content of a file ("" when it cannot be read).
inline std::string read_bytes(const std::filesystem::path &p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The names in a directory, to show that a call created or removed nothing.
inline std::set<std::string> listing(const std::filesystem::path &dir) {
  std::set<std::string> names;
  for (const auto &e : std::filesystem::directory_iterator(dir)) {
    names.insert(e.path().filename().string());
  }
  return names;
}

}  // namespace gk::store::test
