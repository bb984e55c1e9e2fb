// SPDX-License-Identifier: Apache-2.0
// Runs the libFuzzer entry (fuzz_decoder.c) in every build, over a few thousand random and
// mutated inputs and over the committed seed corpus, so the invariants are exercised without
// clang. A failure prints the invariant number (see fuzz_decoder.c).
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "protocol/fuzz_entry.h"
#include "protocol/gk_protocol.h"
#include "protocol/proto_test_util.hpp"

namespace {

using gk::protocol_test::append;
using gk::protocol_test::encode;
using gk::protocol_test::kAllTypes;
using gk::protocol_test::PacketGen;
using Bytes = std::vector<std::uint8_t>;

Bytes valid_stream(PacketGen &gen, int frames) {
  Bytes wire;
  for (int i = 0; i < frames; ++i) {
    append(wire,
           encode(gen.random(kAllTypes[gen.uniform<std::size_t>(0, std::size(kAllTypes) - 1)])));
  }
  return wire;
}

void mutate(PacketGen &gen, Bytes &b) {
  const int edits = gen.uniform<int>(1, 8);
  for (int e = 0; e < edits; ++e) {
    switch (gen.uniform<int>(0, 5)) {
      case 0:  // flip a bit
        if (!b.empty())
          b[gen.uniform<std::size_t>(0, b.size() - 1)] ^=
              static_cast<std::uint8_t>(1u << gen.uniform<int>(0, 7));
        break;
      case 1:  // set a byte, often to the delimiter
        if (!b.empty())
          b[gen.uniform<std::size_t>(0, b.size() - 1)] = gen.uniform<int>(0, 1) ? 0 : gen.u8();
        break;
      case 2:  // delete a range
        if (!b.empty()) {
          const std::size_t at = gen.uniform<std::size_t>(0, b.size() - 1);
          const std::size_t n = std::min(b.size() - at, gen.uniform<std::size_t>(1, 40));
          b.erase(b.begin() + static_cast<std::ptrdiff_t>(at),
                  b.begin() + static_cast<std::ptrdiff_t>(at + n));
        }
        break;
      case 3: {  // insert random bytes
        const std::size_t at = b.empty() ? 0 : gen.uniform<std::size_t>(0, b.size());
        Bytes ins(gen.uniform<std::size_t>(1, 40));
        for (auto &x : ins) x = gen.u8();
        b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), ins.begin(), ins.end());
        break;
      }
      case 4:  // truncate
        b.resize(b.empty() ? 0 : gen.uniform<std::size_t>(0, b.size()));
        break;
      default: {  // duplicate a range (repeated sequence numbers, repeated frames)
        if (b.size() > 2) {
          const std::size_t at = gen.uniform<std::size_t>(0, b.size() - 2);
          const std::size_t n = std::min(b.size() - at, gen.uniform<std::size_t>(1, 400));
          Bytes copy(b.begin() + static_cast<std::ptrdiff_t>(at),
                     b.begin() + static_cast<std::ptrdiff_t>(at + n));
          append(b, copy);
        }
        break;
      }
    }
  }
}

TEST(ProtocolFuzzSmoke, RandomBytes) {
  PacketGen gen(404);
  for (int iter = 0; iter < 1500; ++iter) {
    Bytes b(gen.uniform<std::size_t>(0, 2000));
    const int zero_share = gen.uniform<int>(0, 3);
    for (auto &x : b) x = gen.uniform<int>(0, 15) < zero_share ? 0 : gen.u8();
    ASSERT_EQ(gk_proto_fuzz_one(b.data(), b.size()), 0) << "iter " << iter;
  }
}

TEST(ProtocolFuzzSmoke, ValidStreams) {
  PacketGen gen(405);
  for (int iter = 0; iter < 300; ++iter) {
    Bytes b = valid_stream(gen, gen.uniform<int>(1, 12));
    ASSERT_EQ(gk_proto_fuzz_one(b.data(), b.size()), 0) << "iter " << iter;
  }
}

TEST(ProtocolFuzzSmoke, MutatedValidStreams) {
  PacketGen gen(406);
  for (int iter = 0; iter < 3000; ++iter) {
    Bytes b = valid_stream(gen, gen.uniform<int>(1, 6));
    mutate(gen, b);
    ASSERT_EQ(gk_proto_fuzz_one(b.data(), b.size()), 0) << "iter " << iter;
  }
}

TEST(ProtocolFuzzSmoke, SeedCorpus) {
  // ctest runs with the source tree as working directory (gk_test).
  const std::filesystem::path dir = "tests/protocol/fuzz_corpus";
  ASSERT_TRUE(std::filesystem::is_directory(dir)) << "run from the source tree";
  int files = 0;
  for (const auto &entry : std::filesystem::directory_iterator(dir)) {
    std::ifstream in(entry.path(), std::ios::binary);
    Bytes b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_EQ(gk_proto_fuzz_one(b.data(), b.size()), 0) << entry.path();
    ++files;
  }
  EXPECT_GE(files, 10);
}

}  // namespace
