// SPDX-License-Identifier: Apache-2.0
#include <string>
#include <string_view>

#include "store/calibration_json.hpp"
#include "store/fuzz_entry.hpp"

namespace gk::store::test {

int fuzz_calibration_json(const std::uint8_t *data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char *>(data), size);
  constexpr std::string_view kName = "fuzz.json";
  DecodeResult d;
  try {
    d = decode_calibration_json(text, kName);
  } catch (...) {
    return 1;
  }
  if (!d.ok()) {
    if (!d.error) return 2;
    const std::string &m = d.error->message;
    if (m.rfind(std::string(kName) + ": ", 0) != 0) return 2;
    if (m.size() > kName.size() + 2 + kMaxMessageBytes) return 2;
    for (char ch : m) {
      if (ch < 0x20 || ch > 0x7E) return 2;  // also every byte >= 0x80 (char may be signed)
    }
    const StoreErrorCode c = d.error->code;
    if (c != StoreErrorCode::Corrupt && c != StoreErrorCode::VersionMismatch &&
        c != StoreErrorCode::OtherDevice) {
      return 2;
    }
    return 0;
  }
  const CalibrationRecord &r = *d.record;
  for (const std::string &w : d.warnings) {
    if (w.rfind(std::string(kName) + ": ", 0) != 0) return 5;
    if (w.size() > kName.size() + 2 + kMaxMessageBytes) return 5;
    for (char ch : w) {
      if (ch < 0x20 || ch > 0x7E) return 5;
    }
  }
  if (validate(r)) return 3;
  const std::string encoded = encode_calibration_json(r);
  const DecodeResult again = decode_calibration_json(encoded, kName);
  if (!again.ok() || !bit_identical(r, *again.record)) return 3;
  if (!again.warnings.empty()) return 5;  // what was damaged is not written back
  if (encode_calibration_json(*again.record) != encoded) return 3;
  if (!decode_calibration_json(text, kName, DeviceIdentity{r.serial, r.side}).ok()) return 4;
  const DecodeResult other =
      decode_calibration_json(text, kName, DeviceIdentity{r.serial + "x", r.side});
  if (other.ok() || other.error->code != StoreErrorCode::OtherDevice) return 4;
  return 0;
}

}  // namespace gk::store::test

#ifdef GK_FUZZ_MAIN
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size);
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size) {
  if (gk::store::test::fuzz_calibration_json(data, size) != 0) __builtin_trap();
  return 0;
}
#endif
