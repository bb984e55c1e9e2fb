// SPDX-License-Identifier: Apache-2.0
// Fuzz entry of the device URI parser (sdk/src/device/uri.cpp) and of the hid:// selector
// (parse_hid_selector, sdk/src/transport/hid_stream.cpp): what gk_device_open() and the CLI read
// from a user, a script or a config file.
// Invariants:
//  1. a refusal has a message;
//  2. an accepted URI has a scheme of lowercase letters that the text starts with, followed by
//     "://", and query keys that are non-empty and unique;
//  3. round trip: the URI written back with every reserved byte percent-encoded parses to the
//     same scheme, path and query;
//  4. get_int() gives a value inside its range or refuses with a message; get_bool() accepts
//     exactly 0, 1, true, false; check_keys() accepts the URI's own keys and refuses a query
//     under an empty list;
//  5. an accepted hid:// selector has IDs that are not 0 and a serial without control
//     characters; hid_uri() of it parses back (parse_uri, then parse_hid_selector) to the same.
#include <string>
#include <vector>

#include "device/uri.hpp"
#include "fuzz/fuzz_entries.hpp"
#include "transport/hid_stream.hpp"

namespace gk::fuzz {
namespace {

std::string percent_encoded(const std::string &s) {
  static const char *hex = "0123456789ABCDEF";
  std::string out;
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
        c == '_' || c == '.' || c == '~' || c == '/' || c == ':') {
      out += c;
    } else {
      out += '%';
      out += hex[u >> 4];
      out += hex[u & 15];
    }
  }
  return out;
}

bool same(const device::Uri &a, const device::Uri &b) {
  return a.scheme == b.scheme && a.path == b.path && a.query == b.query;
}

int check_selector(const std::string &path) {
  std::string error;
  const auto selector = transport::parse_hid_selector(path, error);
  if (!selector) return error.empty() ? 5 : 0;
  if (selector->vendor_id == 0 || selector->product_id == 0) return 5;
  if (selector->serial) {
    if (selector->serial->empty()) return 5;
    for (const char c : *selector->serial) {
      if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) return 5;
    }
  }
  const std::string text =
      transport::hid_uri(selector->vendor_id, selector->product_id, selector->serial.value_or(""));
  const auto uri = device::parse_uri(text, error);
  if (!uri || uri->scheme != "hid" || !uri->query.empty()) return 5;
  const auto again = transport::parse_hid_selector(uri->path, error);
  if (!again || again->vendor_id != selector->vendor_id ||
      again->product_id != selector->product_id || again->serial != selector->serial) {
    return 5;
  }
  return 0;
}

}  // namespace

int uri(const std::uint8_t *data, std::size_t size) {
  const std::string text(reinterpret_cast<const char *>(data), size);
  std::string error;
  const auto parsed = device::parse_uri(text, error);
  if (!parsed) return error.empty() ? 1 : 0;
  const device::Uri &u = *parsed;
  if (u.scheme.empty() || text.rfind(u.scheme + "://", 0) != 0) return 2;
  for (const char c : u.scheme) {
    if (c < 'a' || c > 'z') return 2;
  }
  std::vector<std::string> keys;
  for (const auto &[k, v] : u.query) {
    if (k.empty()) return 2;
    for (const std::string &seen : keys) {
      if (seen == k) return 2;
    }
    keys.push_back(k);
  }

  std::string written = u.scheme + "://" + percent_encoded(u.path);
  for (std::size_t i = 0; i < u.query.size(); ++i) {
    written += (i == 0 ? "?" : "&") + percent_encoded(u.query[i].first) + "=" +
               percent_encoded(u.query[i].second);
  }
  const auto again = device::parse_uri(written, error);
  if (!again || !same(u, *again)) return 3;

  // The range of get_int from the input's first bytes, so that both ends get exercised.
  const long long lo = size > 0 ? static_cast<signed char>(data[0]) : 0;
  const long long hi = lo + (size > 1 ? data[1] : 0);
  for (const auto &[k, v] : u.query) {
    long long n = 0;
    error.clear();
    if (device::get_int(u, k, lo, hi, 0, n, error)) {
      if (n < lo || n > hi) return 4;
    } else if (error.empty()) {
      return 4;
    }
    bool b = false;
    error.clear();
    const bool is_bool = v == "0" || v == "1" || v == "true" || v == "false";
    if (device::get_bool(u, k, false, b, error) != is_bool) return 4;
    if (is_bool && b != (v == "1" || v == "true")) return 4;
  }
  if (!device::check_keys(u, keys, error)) return 4;
  if (device::check_keys(u, {}, error) != u.query.empty()) return 4;
  return check_selector(u.path);
}

}  // namespace gk::fuzz

GK_FUZZ_DEFINE_MAIN(gk::fuzz::uri)
