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

gk_result to_gk_result(StoreErrorCode code) {
  switch (code) {
    case StoreErrorCode::NotFound:
      return GK_ERROR_NOT_FOUND;
    case StoreErrorCode::Corrupt:
    case StoreErrorCode::OtherDevice:
      return GK_ERROR_CORRUPT_DATA;
    case StoreErrorCode::VersionMismatch:
      return GK_ERROR_VERSION_MISMATCH;
    case StoreErrorCode::Invalid:
      return GK_ERROR_INVALID_ARGUMENT;
    case StoreErrorCode::Io:
      return GK_ERROR_IO;
  }
  return GK_ERROR_UNKNOWN;
}

}  // namespace gk::store
