// SPDX-License-Identifier: Apache-2.0
#include "device/uri.hpp"

#include <fmt/format.h>

#include <charconv>

namespace gk::device {
namespace {

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool percent_decode(std::string_view in, std::string &out, std::string &error) {
  out.clear();
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in[i] != '%') {
      out.push_back(in[i]);
      continue;
    }
    if (i + 2 >= in.size()) {
      error = fmt::format("incomplete percent escape at position {}", i);
      return false;
    }
    const int hi = hex_value(in[i + 1]);
    const int lo = hex_value(in[i + 2]);
    if (hi < 0 || lo < 0) {
      error = fmt::format("bad percent escape '{}' at position {}", in.substr(i, 3), i);
      return false;
    }
    out.push_back(static_cast<char>(hi * 16 + lo));
    i += 2;
  }
  return true;
}

}  // namespace

std::optional<std::string> Uri::get(const std::string &key) const {
  for (const auto &[k, v] : query) {
    if (k == key) return v;
  }
  return std::nullopt;
}

std::optional<Uri> parse_uri(const std::string &text, std::string &error) {
  const auto sep = text.find("://");
  if (sep == std::string::npos || sep == 0) {
    error = fmt::format("'{}' is not a device URI (expected scheme://..., e.g. sim://)", text);
    return std::nullopt;
  }
  Uri uri;
  uri.scheme = text.substr(0, sep);
  for (char c : uri.scheme) {
    if (!(c >= 'a' && c <= 'z')) {
      error = fmt::format("URI scheme '{}' must be lowercase letters", uri.scheme);
      return std::nullopt;
    }
  }
  const std::string rest = text.substr(sep + 3);
  const auto q = rest.find('?');
  std::string err;
  if (!percent_decode(std::string_view(rest).substr(0, q), uri.path, err)) {
    error = fmt::format("URI '{}': {}", text, err);
    return std::nullopt;
  }
  if (q != std::string::npos) {
    std::string_view query = std::string_view(rest).substr(q + 1);
    while (!query.empty()) {
      const auto amp = query.find('&');
      const std::string_view item = query.substr(0, amp);
      query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
      if (item.empty()) continue;
      const auto eq = item.find('=');
      if (eq == std::string_view::npos || eq == 0) {
        error = fmt::format("URI '{}': query item '{}' is not key=value", text, item);
        return std::nullopt;
      }
      std::string key, value;
      if (!percent_decode(item.substr(0, eq), key, err) ||
          !percent_decode(item.substr(eq + 1), value, err)) {
        error = fmt::format("URI '{}': {}", text, err);
        return std::nullopt;
      }
      if (uri.get(key)) {
        error = fmt::format("URI '{}': key '{}' given twice", text, key);
        return std::nullopt;
      }
      uri.query.emplace_back(std::move(key), std::move(value));
    }
  }
  return uri;
}

bool check_keys(const Uri &uri, const std::vector<std::string> &allowed, std::string &error) {
  for (const auto &kv : uri.query) {
    bool ok = false;
    for (const auto &a : allowed) ok = ok || a == kv.first;
    if (!ok) {
      std::string list;
      for (const auto &a : allowed) list += (list.empty() ? "" : ", ") + a;
      error = fmt::format("{}:// does not take the parameter '{}' (it takes: {})", uri.scheme,
                          kv.first, list.empty() ? "none" : list);
      return false;
    }
  }
  return true;
}

bool get_int(const Uri &uri, const std::string &key, long long lo, long long hi, long long fallback,
             long long &out, std::string &error) {
  const auto v = uri.get(key);
  if (!v) {
    out = fallback;
    return true;
  }
  long long value = 0;
  const auto [end, ec] = std::from_chars(v->data(), v->data() + v->size(), value);
  if (ec != std::errc() || end != v->data() + v->size() || v->empty()) {
    error = fmt::format("{}=: '{}' is not an integer", key, *v);
    return false;
  }
  if (value < lo || value > hi) {
    error = fmt::format("{}={} is out of range ({}..{})", key, value, lo, hi);
    return false;
  }
  out = value;
  return true;
}

bool get_bool(const Uri &uri, const std::string &key, bool fallback, bool &out,
              std::string &error) {
  const auto v = uri.get(key);
  if (!v) {
    out = fallback;
    return true;
  }
  if (*v == "1" || *v == "true") {
    out = true;
  } else if (*v == "0" || *v == "false") {
    out = false;
  } else {
    error = fmt::format("{}=: '{}' is not 0, 1, true or false", key, *v);
    return false;
  }
  return true;
}

}  // namespace gk::device
