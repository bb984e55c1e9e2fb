// SPDX-License-Identifier: Apache-2.0
#include "util/log.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace {

std::vector<std::string> g_seen;
void sink(gk::util::LogLevel, const char *message, void *) { g_seen.emplace_back(message); }

TEST(Log, FormatsOnlyAboveThreshold) {
  g_seen.clear();
  gk::util::set_log_sink(&sink, gk::util::LogLevel::Info, nullptr);
  gk::util::log_debug("hidden {}", 1);
  gk::util::log_info("shown {} {}", 2, "x");
  gk::util::log_error("also {}", 3.5);
  gk::util::set_log_sink(nullptr, gk::util::LogLevel::Warning, nullptr);
  ASSERT_EQ(g_seen.size(), 2u);
  EXPECT_EQ(g_seen[0], "shown 2 x");
  EXPECT_EQ(g_seen[1], "also 3.5");
}

}  // namespace
