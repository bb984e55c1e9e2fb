// SPDX-License-Identifier: Apache-2.0
// Fuzz entry of the calibration-file decoder (STYLE.md practice 6): run by libFuzzer (GK_FUZZ
// builds, target gk_store_fuzz) and by fuzz_smoke_test.cpp in every build.
#pragma once

#include <cstddef>
#include <cstdint>

namespace gk::store::test {

/// Decodes arbitrary bytes as a calibration file and checks what must hold for any input:
///  1. decoding returns (never throws, never crashes);
///  2. a refusal's message starts with the file name, and its code is one a load can give
///     (Corrupt, VersionMismatch, OtherDevice); the rest of the message is printable ASCII of at
///     most kMaxMessageBytes (it describes, never quotes: no dump of a value, no echo of the file);
///  3. an accepted record passes validate(), encodes to text that decodes to a bit-identical
///     record, and encoding is stable (encode(decode(encode(r))) == encode(r));
///  4. decoding against the record's own identity accepts it, against another serial refuses it
///     with OtherDevice;
///  5. an accepted record's warnings (a damaged block of lengths read as absent) follow rule 2's
///     form, and the re-encoded record decodes without any.
/// Returns 0 when all hold, else the number of the broken invariant.
int fuzz_calibration_json(const std::uint8_t *data, std::size_t size);

/// Longest message after the file name: a path of 32 levels of the format's longest names and a
/// problem of a few lines.
inline constexpr std::size_t kMaxMessageBytes = 2048;

}  // namespace gk::store::test
