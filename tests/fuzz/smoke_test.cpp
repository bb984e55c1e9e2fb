// SPDX-License-Identifier: Apache-2.0
// Runs the fuzz entries of tests/fuzz/ (fuzz_entries.hpp) in every build, without clang: over
// each target's committed corpus, its regressions/ folder when it has one (inputs of fixed
// findings, replayed for good), and a few hundred mutations of the corpus (flipped, set,
// deleted, inserted and duplicated bytes, truncations). A failure prints the broken invariant
// (see the entry's file), the file and the iteration.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "fuzz/fuzz_entries.hpp"

namespace gk::fuzz {
namespace {

using Bytes = std::vector<std::uint8_t>;
using Entry = int (*)(const std::uint8_t *, std::size_t);

std::vector<std::filesystem::path> files_of(const std::filesystem::path &dir) {
  std::vector<std::filesystem::path> out;
  if (!std::filesystem::is_directory(dir)) return out;
  for (const auto &e : std::filesystem::directory_iterator(dir)) {
    if (e.is_regular_file()) out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

Bytes read(const std::filesystem::path &p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void mutate(std::mt19937_64 &rng, Bytes &b) {
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int e = 0; e < edits; ++e) {
    const std::size_t at = b.empty() ? 0 : rng() % b.size();
    switch (rng() % 6) {
      case 0:
        if (!b.empty()) b[at] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
        break;
      case 1:
        if (!b.empty()) b[at] = static_cast<std::uint8_t>(rng());
        break;
      case 2:
        if (!b.empty()) {
          b.erase(b.begin() + static_cast<long>(at),
                  b.begin() + static_cast<long>(std::min(b.size(), at + 1 + rng() % 32)));
        }
        break;
      case 3: {
        Bytes ins(1 + rng() % 16);
        for (auto &x : ins) x = static_cast<std::uint8_t>(rng());
        b.insert(b.begin() + static_cast<long>(at), ins.begin(), ins.end());
        break;
      }
      case 4:
        b.resize(at);
        break;
      default:
        if (b.size() > 1) {
          const std::size_t n = std::min(b.size() - at, 1 + rng() % 256);
          const Bytes copy(b.begin() + static_cast<long>(at),
                           b.begin() + static_cast<long>(at + n));
          b.insert(b.begin() + static_cast<long>(rng() % b.size()), copy.begin(), copy.end());
        }
        break;
    }
  }
}

// ctest runs with the source tree as working directory (gk_test).
void run_target(const std::string &name, Entry entry, int mutations) {
  const std::filesystem::path dir = "tests/fuzz/" + name;
  ASSERT_TRUE(std::filesystem::is_directory(dir / "corpus")) << "run from the source tree";
  const auto corpus = files_of(dir / "corpus");
  ASSERT_GE(corpus.size(), 3u) << name << ": a corpus of a few seeds";
  std::vector<Bytes> seeds;
  for (const auto &p : corpus) {
    seeds.push_back(read(p));
    ASSERT_EQ(entry(seeds.back().data(), seeds.back().size()), 0) << p;
  }
  for (const auto &p : files_of(dir / "regressions")) {
    const Bytes b = read(p);
    ASSERT_EQ(entry(b.data(), b.size()), 0) << p;
  }
  std::mt19937_64 rng(std::hash<std::string>{}(name));
  for (int i = 0; i < mutations; ++i) {
    const std::size_t from = static_cast<std::size_t>(i) % seeds.size();
    Bytes b = seeds[from];
    mutate(rng, b);
    if (entry(b.data(), b.size()) != 0) {
      // Kept for the libFuzzer target: gk_fuzz_NAME FILE replays it (docs/fuzzing.md).
      const std::filesystem::path kept = std::filesystem::temp_directory_path() /
                                         ("gk-fuzz-smoke-" + name + "-" + std::to_string(i));
      std::ofstream(kept, std::ios::binary)
          .write(reinterpret_cast<const char *>(b.data()), static_cast<std::streamsize>(b.size()));
      ADD_FAILURE() << name << ": invariant " << entry(b.data(), b.size()) << " broken by mutation "
                    << i << " of " << corpus[from] << "; the input is in " << kept;
      return;
    }
  }
}

TEST(FuzzSmoke, Gkrec) { run_target("gkrec", gkrec, 300); }
TEST(FuzzSmoke, Gkfw) { run_target("gkfw", gkfw, 400); }
TEST(FuzzSmoke, CalibBlob) { run_target("calib_blob", calib_blob, 600); }
TEST(FuzzSmoke, Hid) { run_target("hid", hid, 400); }
TEST(FuzzSmoke, Uri) { run_target("uri", uri, 1000); }
TEST(FuzzSmoke, Csv) { run_target("csv", csv, 400); }
TEST(FuzzSmoke, Service) { run_target("service", service, 600); }
TEST(FuzzSmoke, ServiceRing) { run_target("service_ring", service_ring, 300); }

}  // namespace
}  // namespace gk::fuzz
