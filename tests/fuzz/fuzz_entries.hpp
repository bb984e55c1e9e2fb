// SPDX-License-Identifier: Apache-2.0
// The fuzz entries of tests/fuzz/ (docs/fuzzing.md; STYLE.md practice 6). Each is run by its
// libFuzzer target (GK_FUZZ builds: gk_fuzz_<name>, the entry file compiled with GK_FUZZ_MAIN)
// and by smoke_test.cpp in every build, over its committed corpus and mutations of it.
//
// An entry decodes arbitrary bytes and checks what must hold for any input beyond "does not
// crash" (round trips, bounds, error kinds). It returns 0 when everything holds, else the number
// of the first broken invariant (listed in the entry's file); the libFuzzer main aborts on it.
#pragma once

#include <cstddef>
#include <cstdint>

namespace gk::fuzz {

/// .gkrec recordings (sdk/src/transport/gkrec.cpp), read through a file as the device does.
int gkrec(const std::uint8_t *data, std::size_t size);
/// .gkfw images, key files, version strings and DfuSe memory layouts (sdk/src/update).
int gkfw(const std::uint8_t *data, std::size_t size);
/// The calibration blob: the SDK's decoder and the firmware's C reader, differentially.
int calib_blob(const std::uint8_t *data, std::size_t size);
/// HID input reports through HidStream into the frame decoder.
int hid(const std::uint8_t *data, std::size_t size);
/// Device URIs and the hid:// selector.
int uri(const std::uint8_t *data, std::size_t size);
/// The CSV readers of the samples (pose, raw IMU, BROAD IMU).
int csv(const std::uint8_t *data, std::size_t size);
/// The service protocol's streaming decoder and parser (sdk/src/protocol/gk_service_proto*).
int service(const std::uint8_t *data, std::size_t size);
/// The service protocol's shared-memory ring reader (gk_service_proto_ring.h).
int service_ring(const std::uint8_t *data, std::size_t size);

}  // namespace gk::fuzz

/// The libFuzzer entry point of one target: aborts on a broken invariant, so that libFuzzer
/// saves the input as a crash.
#ifdef GK_FUZZ_MAIN
#include <cstdio>
#include <cstdlib>
#define GK_FUZZ_DEFINE_MAIN(entry)                                                      \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size);    \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size) {   \
    const int broken = entry(data, size);                                               \
    if (broken != 0) {                                                                  \
      std::fprintf(stderr, "%s: invariant %d broken (see its file)\n", #entry, broken); \
      std::abort();                                                                     \
    }                                                                                   \
    return 0;                                                                           \
  }
#else
#define GK_FUZZ_DEFINE_MAIN(entry)
#endif
