// SPDX-License-Identifier: Apache-2.0
#include "store/store_error.hpp"

namespace gk::store {

std::string_view store_error_code_name(StoreErrorCode code) {
  switch (code) {
    case StoreErrorCode::NotFound:
      return "NotFound";
    case StoreErrorCode::Corrupt:
      return "Corrupt";
    case StoreErrorCode::VersionMismatch:
      return "VersionMismatch";
    case StoreErrorCode::OtherDevice:
      return "OtherDevice";
    case StoreErrorCode::Invalid:
      return "Invalid";
    case StoreErrorCode::Io:
      return "Io";
  }
  return "Unknown";
}

util::Errc to_errc(StoreErrorCode code) {
  switch (code) {
    case StoreErrorCode::NotFound:
      return util::Errc::not_found;
    case StoreErrorCode::Corrupt:
    case StoreErrorCode::OtherDevice:
      return util::Errc::corrupt_data;
    case StoreErrorCode::VersionMismatch:
      return util::Errc::version_mismatch;
    case StoreErrorCode::Invalid:
      return util::Errc::invalid_argument;
    case StoreErrorCode::Io:
      return util::Errc::io;
  }
  return util::Errc::unknown;
}

}  // namespace gk::store
