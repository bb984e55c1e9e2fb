// SPDX-License-Identifier: Apache-2.0
// Runs the fuzz entry (fuzz_calibration_json.cpp) in every build over mutations of valid files:
// flipped, deleted, inserted and duplicated bytes, truncations, changed digits, runs of brackets
// (deep nesting, issue 18 item 1: a mutation the byte-level ones hardly ever reach), and a marker
// that no message may repeat (issue 18 item 8). A failure prints the broken invariant (see
// fuzz_entry.hpp) and the iteration.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "store/calibration_json.hpp"
#include "store/fuzz_entry.hpp"
#include "store/test_records.hpp"
#include "support/run_on_stack.hpp"

namespace gk::store {
namespace {

int run(const std::string &s) {
  return test::fuzz_calibration_json(reinterpret_cast<const std::uint8_t *>(s.data()), s.size());
}

TEST(StoreFuzzSmoke, ValidFilesPass) {
  for (std::uint64_t seed = 0; seed < 6; ++seed) {
    ASSERT_EQ(run(encode_calibration_json(test::make_record(seed))), 0) << "seed " << seed;
    if (seed % 2 == 0) {  // with a pose: also with its body measurements and hand geometry
      ASSERT_EQ(run(encode_calibration_json(test::with_body(test::make_record(seed), seed))), 0)
          << "seed " << seed;
    }
  }
}

// Runs @p fn on a thread with a 256 KiB stack: recursion on the input's depth shows there long
// before it does on the main thread's 8 MiB.
void on_small_stack(const std::function<void()> &fn) { gk::test::run_on_stack(256 * 1024, fn); }

// Runs of '[' or '{"k":' (with or without their closers) put into valid files at random places,
// each file also whole, as the file: the 140 KB {"schema": [[[...]]]} crashed the decoder.
TEST(StoreFuzzSmoke, NestedInputsKeepTheInvariants) {
  std::mt19937_64 rng(18);
  std::vector<std::string> inputs = {
      "{\"schema\": " + std::string(70'000, '[') + std::string(70'000, ']') + "}",
      std::string(500'000, '['), std::string(100'000, '{')};
  for (int iter = 0; iter < 200; ++iter) {
    std::string s =
        encode_calibration_json(test::make_record(static_cast<std::uint64_t>(iter % 8)));
    const std::size_t levels = 1 + rng() % (iter % 2 == 0 ? 64 : 20'000);
    const bool objects = rng() % 2 == 0;
    std::string open, close;
    for (std::size_t i = 0; i < levels; ++i) {
      open += objects ? "{\"k\":" : "[";
      close += objects ? '}' : ']';
    }
    const std::size_t at = rng() % s.size();
    s.insert(at, rng() % 3 == 0 ? open : open + "0" + close);
    inputs.push_back(std::move(s));
  }
  on_small_stack([&] {
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      ASSERT_EQ(run(inputs[i]), 0) << "input " << i;
    }
  });
}

// The libFuzzer corpus (tests/store/fuzz_corpus): every seed keeps the invariants, and a seed
// whose name ends in "_accepted.json" or "_refused.json" is decoded that way.
TEST(StoreFuzzSmoke, CorpusSeedsKeepTheInvariants) {
  int seeds = 0;
  for (const auto &entry : std::filesystem::directory_iterator(GK_STORE_FUZZ_CORPUS)) {
    const std::string name = entry.path().filename().string();
    const std::string text = test::read_bytes(entry.path());
    ++seeds;
    on_small_stack([&] { ASSERT_EQ(run(text), 0) << name; });
    const auto ends_with = [&](std::string_view tail) {
      return name.size() >= tail.size() &&
             name.compare(name.size() - tail.size(), tail.size(), tail) == 0;
    };
    const DecodeResult d = decode_calibration_json(text, name);
    if (ends_with("_accepted.json")) {
      EXPECT_TRUE(d.ok()) << name << ": " << d.error->message;
    }
    if (ends_with("_refused.json")) {
      EXPECT_FALSE(d.ok()) << name;
    }
  }
  EXPECT_GE(seeds, 8);
}

TEST(StoreFuzzSmoke, MutatedFilesKeepTheInvariants) {
  std::mt19937_64 rng(6);
  int accepted = 0;
  constexpr int kIterations = 2000;
  for (int iter = 0; iter < kIterations; ++iter) {
    const auto seed = static_cast<std::uint64_t>(iter % 8);
    // Seeds 0 and 4 carry the body blocks too, so that mutations reach them.
    std::string s = encode_calibration_json(
        seed % 4 == 0 ? test::with_body(test::make_record(seed), seed) : test::make_record(seed));
    const int mutations = 1 + static_cast<int>(rng() % 3);
    for (int m = 0; m < mutations && !s.empty(); ++m) {
      const std::size_t at = rng() % s.size();
      switch (rng() % 6) {
        case 0:
          s[at] = static_cast<char>(rng());
          break;
        case 1:
          s.erase(at, 1 + rng() % 16);
          break;
        case 2:
          s.insert(at, std::string(1 + rng() % 4, static_cast<char>(rng())));
          break;
        case 3:
          s.resize(at);
          break;
        case 4:
          s.insert(at, s.substr(rng() % s.size(), 1 + rng() % 64));
          break;
        default: {
          const std::size_t digit = s.find_first_of("0123456789", at);
          if (digit != std::string::npos) s[digit] = static_cast<char>('0' + rng() % 10);
          break;
        }
      }
    }
    // Every other file also gets a marker, anywhere: a refusal must not repeat it.
    constexpr std::string_view kMarker = "Zq9SeCrEtMaRkEr";
    if (iter % 2 == 1) s.insert(rng() % (s.size() + 1), kMarker);
    ASSERT_EQ(run(s), 0) << "iteration " << iter;
    const DecodeResult d = decode_calibration_json(s, "x");
    accepted += d.ok();
    if (!d.ok()) {
      ASSERT_EQ(d.error->message.find(kMarker), std::string::npos)
          << "iteration " << iter << ": " << d.error->message;
    }
  }
  // Changed digits often leave a valid file; most other mutations are refused.
  EXPECT_GT(accepted, 0);
  EXPECT_LT(accepted, kIterations);
  std::printf("[ fuzz smoke ] %d of %d mutated files accepted (and round-tripped)\n", accepted,
              kIterations);
}

}  // namespace
}  // namespace gk::store
