// SPDX-License-Identifier: Apache-2.0
#include "device/uri.hpp"

#include <gtest/gtest.h>

namespace {

using gk::device::parse_uri;

TEST(Uri, ParsesSchemePathAndQuery) {
  std::string error;
  auto uri = parse_uri("replay:///tmp/a%20b.gkrec?realtime=0&x=1", error);
  ASSERT_TRUE(uri) << error;
  EXPECT_EQ(uri->scheme, "replay");
  EXPECT_EQ(uri->path, "/tmp/a b.gkrec");
  EXPECT_EQ(uri->get("realtime"), "0");
  EXPECT_EQ(uri->get("x"), "1");
  EXPECT_FALSE(uri->get("y"));
  auto sim = parse_uri("sim://", error);
  ASSERT_TRUE(sim);
  EXPECT_EQ(sim->scheme, "sim");
  EXPECT_TRUE(sim->path.empty());
  EXPECT_TRUE(sim->query.empty());
}

TEST(Uri, RejectsMalformedWithAReason) {
  std::string error;
  EXPECT_FALSE(parse_uri("sim", error));
  EXPECT_NE(error.find("not a device URI"), std::string::npos);
  EXPECT_FALSE(parse_uri("SIM://", error));
  EXPECT_NE(error.find("lowercase"), std::string::npos);
  EXPECT_FALSE(parse_uri("sim://?seed", error));
  EXPECT_NE(error.find("key=value"), std::string::npos);
  EXPECT_FALSE(parse_uri("sim://?a=1&a=2", error));
  EXPECT_NE(error.find("twice"), std::string::npos);
  EXPECT_FALSE(parse_uri("replay://%zz", error));
  EXPECT_NE(error.find("percent"), std::string::npos);
  EXPECT_FALSE(parse_uri("replay://abc%4", error));
  EXPECT_NE(error.find("percent"), std::string::npos);
}

TEST(Uri, TypedValuesAreRangeChecked) {
  std::string error;
  auto uri = parse_uri("sim://?rate=5000&seed=abc&realtime=maybe&ok=1", error);
  ASSERT_TRUE(uri);
  long long v = 0;
  EXPECT_FALSE(gk::device::get_int(*uri, "rate", 50, 1000, 100, v, error));
  EXPECT_NE(error.find("out of range"), std::string::npos);
  EXPECT_FALSE(gk::device::get_int(*uri, "seed", 0, 100, 1, v, error));
  EXPECT_NE(error.find("not an integer"), std::string::npos);
  EXPECT_TRUE(gk::device::get_int(*uri, "absent", 0, 100, 42, v, error));
  EXPECT_EQ(v, 42);
  bool b = false;
  EXPECT_FALSE(gk::device::get_bool(*uri, "realtime", true, b, error));
  EXPECT_TRUE(gk::device::get_bool(*uri, "ok", false, b, error));
  EXPECT_TRUE(b);
  EXPECT_FALSE(gk::device::check_keys(*uri, {"rate", "seed"}, error));
  EXPECT_NE(error.find("does not take the parameter 'realtime'"), std::string::npos);
}

}  // namespace
