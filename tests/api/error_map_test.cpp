// SPDX-License-Identifier: Apache-2.0
// The engine's error codes at the C boundary (capi/error.hpp): every util::Errc maps onto the
// gk_result a C caller saw for it before the engine had its own codes (each onto the GK_ERROR_ of
// the same name), and capi::guard() hands the util::Error's message to gk_last_error_message()
// unchanged, behind the function's name.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <array>
#include <cctype>
#include <cstddef>
#include <ostream>
#include <set>
#include <string>
#include <string_view>
#include <utility>

#include "capi/error.hpp"
#include "util/error.hpp"

namespace gk::util {

inline void PrintTo(Errc code, std::ostream *os) { *os << errc_name(code); }

}  // namespace gk::util

namespace {

using gk::capi::to_gk_result;
using gk::util::Errc;

// What each engine code meant as a gk_result when util::Error carried gk_result itself (every
// `util::raise(GK_ERROR_X, ...)` became `util::raise(util::Errc::x, ...)`).
constexpr std::array<std::pair<Errc, gk_result>, 12> kExpected = {{
    {Errc::unknown, GK_ERROR_UNKNOWN},
    {Errc::invalid_argument, GK_ERROR_INVALID_ARGUMENT},
    {Errc::not_found, GK_ERROR_NOT_FOUND},
    {Errc::io, GK_ERROR_IO},
    {Errc::timeout, GK_ERROR_TIMEOUT},
    {Errc::bad_state, GK_ERROR_BAD_STATE},
    {Errc::protocol, GK_ERROR_PROTOCOL},
    {Errc::corrupt_data, GK_ERROR_CORRUPT_DATA},
    {Errc::disconnected, GK_ERROR_DISCONNECTED},
    {Errc::permission_denied, GK_ERROR_PERMISSION_DENIED},
    {Errc::version_mismatch, GK_ERROR_VERSION_MISMATCH},
    {Errc::calibration_failed, GK_ERROR_CALIBRATION_FAILED},
}};

// The enumerators there are: errc_name() names every one (its switch has no default, so the
// compiler holds it to the enum) and nothing past the last.
std::size_t enumerator_count() {
  std::size_t n = 0;
  while (gk::util::errc_name(static_cast<Errc>(n)) != "(not an Errc)") ++n;
  return n;
}

std::string upper(std::string_view s) {
  std::string out(s);
  for (char &c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

TEST(ErrorMap, TheTableListsEveryErrcOnce) {
  EXPECT_EQ(enumerator_count(), kExpected.size());
  std::set<Errc> seen;
  for (const auto &[code, result] : kExpected) {
    EXPECT_TRUE(seen.insert(code).second) << gk::util::errc_name(code) << " listed twice";
  }
  for (std::size_t i = 0; i < enumerator_count(); ++i) {
    EXPECT_EQ(seen.count(static_cast<Errc>(i)), 1u) << gk::util::errc_name(static_cast<Errc>(i));
  }
}

TEST(ErrorMap, EveryErrcMapsOntoItsGkResult) {
  std::set<gk_result> results;
  for (const auto &[code, result] : kExpected) {
    EXPECT_EQ(to_gk_result(code), result) << gk::util::errc_name(code);
    // The same name: Errc::bad_state is GK_ERROR_BAD_STATE.
    EXPECT_EQ(std::string(gk_result_string(to_gk_result(code))),
              "GK_ERROR_" + upper(gk::util::errc_name(code)));
    EXPECT_LT(to_gk_result(code), GK_OK);
    results.insert(to_gk_result(code));
  }
  EXPECT_EQ(results.size(), kExpected.size()) << "two engine codes share a gk_result";
  static_assert(to_gk_result(Errc::bad_state) == GK_ERROR_BAD_STATE);
}

TEST(ErrorMap, AValueOutsideTheEnumIsUnknown) {
  // Only a corrupted value can be one; it must not become GK_OK.
  EXPECT_EQ(to_gk_result(static_cast<Errc>(200)), GK_ERROR_UNKNOWN);
}

TEST(ErrorMap, GuardReturnsTheCodeAndKeepsTheMessage) {
  // Braces and a percent sign: the message is text, never a format string again.
  const std::string message = "sim://?rate=0: rate {} must be in [1, 1000] Hz (100% sure)";
  for (const auto &[code, result] : kExpected) {
    const Errc thrown = code;  // a lambda captures no structured binding in clang 14
    const gk_result got = gk::capi::guard(
        "gk_test_entry", [&]() -> gk_result { throw gk::util::Error(thrown, message); });
    EXPECT_EQ(got, result) << gk::util::errc_name(code);
    EXPECT_EQ(std::string(gk_last_error_message()), "gk_test_entry: " + message);
  }
}

TEST(ErrorMap, RaiseFormatsOnceAndGuardPassesItThrough) {
  const gk_result got = gk::capi::guard("gk_device_open", [&]() -> gk_result {
    gk::util::raise(Errc::not_found, "replay://{}: no such file", "/tmp/{x}.gkrec");
  });
  EXPECT_EQ(got, GK_ERROR_NOT_FOUND);
  EXPECT_EQ(std::string(gk_last_error_message()),
            "gk_device_open: replay:///tmp/{x}.gkrec: no such file");
}

}  // namespace
