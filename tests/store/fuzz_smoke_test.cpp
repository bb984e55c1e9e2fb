// Runs the fuzz entry (fuzz_calibration_json.cpp) in every build over mutations of valid files:
// flipped, deleted, inserted and duplicated bytes, truncations, changed digits. A failure prints
// the broken invariant (see fuzz_entry.hpp) and the iteration.
#include <gtest/gtest.h>

#include <random>

#include "store/calibration_json.hpp"
#include "store/fuzz_entry.hpp"
#include "store/test_records.hpp"

namespace gk::store {
namespace {

int run(const std::string &s) {
  return test::fuzz_calibration_json(reinterpret_cast<const std::uint8_t *>(s.data()), s.size());
}

TEST(StoreFuzzSmoke, ValidFilesPass) {
  for (std::uint64_t seed = 0; seed < 6; ++seed) {
    ASSERT_EQ(run(encode_calibration_json(test::make_record(seed))), 0) << "seed " << seed;
  }
}

TEST(StoreFuzzSmoke, MutatedFilesKeepTheInvariants) {
  std::mt19937_64 rng(6);
  int accepted = 0;
  constexpr int kIterations = 2000;
  for (int iter = 0; iter < kIterations; ++iter) {
    std::string s =
        encode_calibration_json(test::make_record(static_cast<std::uint64_t>(iter % 8)));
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
    ASSERT_EQ(run(s), 0) << "iteration " << iter;
    accepted += decode_calibration_json(s, "x").ok();
  }
  // Changed digits often leave a valid file; most other mutations are refused.
  EXPECT_GT(accepted, 0);
  EXPECT_LT(accepted, kIterations);
  std::printf("[ fuzz smoke ] %d of %d mutated files accepted (and round-tripped)\n", accepted,
              kIterations);
}

}  // namespace
}  // namespace gk::store
