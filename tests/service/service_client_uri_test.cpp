// SPDX-License-Identifier: Apache-2.0
// service:// URIs: what each form means, and each malformed one refused with its reason.
#include <gtest/gtest.h>

#include <cstdlib>
#include <optional>
#include <string>

#include "service/service_uri.hpp"
#include "util/error.hpp"

namespace {

using gk::service::parse_service_uri;

using gk::util::Errc;

// The engine code parse_service_uri() raised, or nullopt when it accepted @p uri.
std::optional<Errc> code_of(const std::string &uri, std::string *message = nullptr) {
  try {
    parse_service_uri(uri);
    return std::nullopt;
  } catch (const gk::util::Error &e) {
    if (message) *message = e.what();
    return e.code();
  }
}

TEST(ServiceUri, LocalFormsUseTheDefaultSocketOrTheOneGiven) {
  ::setenv("XDG_RUNTIME_DIR", "/run/user/1234", 1);
  auto u = parse_service_uri("service://");
  EXPECT_FALSE(u.tcp());
  EXPECT_EQ(u.socket_path, "/run/user/1234/glovekit/service.sock");
  EXPECT_EQ(u.glove, "");
  u = parse_service_uri("service:///right?socket=/tmp/a%20b.sock&name=viewer&timeout_ms=250");
  EXPECT_EQ(u.socket_path, "/tmp/a b.sock");
  EXPECT_EQ(u.glove, "right");
  EXPECT_EQ(u.client_name, "viewer");
  EXPECT_EQ(u.timeout_ns, 250'000'000);
  EXPECT_EQ(u.keepalive_ns, 3'000'000'000);  // the default
  EXPECT_EQ(parse_service_uri("service://?keepalive_ms=400").keepalive_ns, 400'000'000);
  EXPECT_EQ(parse_service_uri("service://?keepalive_ms=0").keepalive_ns, 0);  // off
  ::setenv("XDG_RUNTIME_DIR", "relative", 1);  // not absolute: ignored, as the service does
  EXPECT_EQ(parse_service_uri("service://").socket_path.rfind("/tmp/glovekit-", 0), 0u);
}

TEST(ServiceUri, RemoteFormsNeedHostAndPort) {
  auto u = parse_service_uri("service://studio:7420/SIM-L-0001?token_file=/k/t");
  EXPECT_TRUE(u.tcp());
  EXPECT_EQ(u.host, "studio");
  EXPECT_EQ(u.port, 7420);
  EXPECT_EQ(u.glove, "SIM-L-0001");
  EXPECT_EQ(u.token_file, "/k/t");
  u = parse_service_uri("service://[::1]:9");
  EXPECT_EQ(u.host, "::1");
  EXPECT_EQ(u.port, 9);
}

TEST(ServiceUri, MalformedOnesAreRefusedNamingThePart) {
  std::string m;
  EXPECT_EQ(code_of("service://studio", &m), Errc::invalid_argument);
  EXPECT_NE(m.find("HOST:PORT"), std::string::npos) << m;
  EXPECT_EQ(code_of("service://studio:0", &m), Errc::invalid_argument);
  EXPECT_NE(m.find("port"), std::string::npos) << m;
  EXPECT_EQ(code_of("service://studio:70000"), Errc::invalid_argument);
  EXPECT_EQ(code_of("service://studio:12x"), Errc::invalid_argument);
  EXPECT_EQ(code_of("service://[::1:9"), Errc::invalid_argument);
  EXPECT_EQ(code_of("service:///left/right"), Errc::invalid_argument);
  EXPECT_EQ(code_of("service://?socket=%zz", &m), Errc::invalid_argument);
  EXPECT_NE(m.find("percent"), std::string::npos) << m;
  EXPECT_EQ(code_of("service://?socket=%4", &m), Errc::invalid_argument);
  EXPECT_EQ(code_of("service://?token_file=/x", &m), Errc::invalid_argument);  // TCP only
  EXPECT_NE(m.find("token_file"), std::string::npos) << m;
  EXPECT_EQ(code_of("service://h:1?socket=/x"), Errc::invalid_argument);  // local only
  EXPECT_EQ(code_of("service://?timeout_ms=0"), Errc::invalid_argument);
  EXPECT_EQ(code_of("service://?keepalive_ms=-1", &m), Errc::invalid_argument);
  EXPECT_NE(m.find("keepalive_ms"), std::string::npos) << m;
  EXPECT_EQ(code_of("service://?keepalive_ms=600001"), Errc::invalid_argument);
  EXPECT_EQ(code_of("sim://"), Errc::invalid_argument);
}

}  // namespace
