// SPDX-License-Identifier: Apache-2.0
// Parsing service:// URIs and the local service's default socket path.
#include "service/service_uri.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cstdlib>
#include <vector>

#include "util/error.hpp"

#ifndef _WIN32
#include <unistd.h>
#endif

namespace gk::service {
namespace {

constexpr std::string_view kScheme = "service://";

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string percent_decode(std::string_view text, std::string_view what) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '%') {
      out += text[i];
      continue;
    }
    const int hi = i + 2 < text.size() ? hex_value(text[i + 1]) : -1;
    const int lo = i + 2 < text.size() ? hex_value(text[i + 2]) : -1;
    if (hi < 0 || lo < 0) {
      util::raise(util::Errc::invalid_argument, "service URI: bad percent escape in {}", what);
    }
    out += static_cast<char>(hi * 16 + lo);
    i += 2;
  }
  return out;
}

std::int64_t parse_number(std::string_view text, std::int64_t low, std::int64_t high,
                          std::string_view what) {
  std::int64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc{} || end != text.data() + text.size() || value < low || value > high) {
    util::raise(util::Errc::invalid_argument, "service URI: {} '{}' is not a number {}..{}", what,
                text, low, high);
  }
  return value;
}

}  // namespace

std::string ServiceUri::describe() const {
  if (tcp()) return fmt::format("the GloveKit service at {}:{}", host, port);
  return fmt::format("the local GloveKit service ({})", socket_path);
}

bool is_service_uri(std::string_view uri) { return uri.substr(0, kScheme.size()) == kScheme; }

std::string default_socket_path() {
  const char *runtime = std::getenv("XDG_RUNTIME_DIR");
  if (runtime != nullptr && runtime[0] == '/') {
    return std::string(runtime) + "/glovekit/service.sock";
  }
#ifdef _WIN32
  return {};
#else
  return fmt::format("/tmp/glovekit-{}/service.sock", static_cast<unsigned>(geteuid()));
#endif
}

ServiceUri parse_service_uri(std::string_view uri) {
  if (!is_service_uri(uri)) {
    util::raise(util::Errc::invalid_argument, "'{}' is not a service:// URI", uri);
  }
  std::string_view rest = uri.substr(kScheme.size());
  std::string_view query;
  if (const auto q = rest.find('?'); q != std::string_view::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  ServiceUri out;
  std::string_view authority = rest;
  if (const auto slash = rest.find('/'); slash != std::string_view::npos) {
    authority = rest.substr(0, slash);
    out.glove = percent_decode(rest.substr(slash + 1), "the glove");
    if (out.glove.find('/') != std::string::npos) {
      util::raise(util::Errc::invalid_argument,
                  "service URI: '{}' names more than one glove (service://HOST:PORT/GLOVE)", uri);
    }
  }
  if (!authority.empty()) {
    // HOST:PORT, HOST an IPv4 address, a name, or an IPv6 address in brackets.
    std::string_view host = authority, port;
    if (authority.front() == '[') {
      const auto close = authority.find(']');
      if (close == std::string_view::npos) {
        util::raise(util::Errc::invalid_argument, "service URI: unclosed '[' in '{}'", authority);
      }
      host = authority.substr(1, close - 1);
      if (close + 1 < authority.size() && authority[close + 1] == ':') {
        port = authority.substr(close + 2);
      }
    } else if (const auto colon = authority.rfind(':'); colon != std::string_view::npos) {
      host = authority.substr(0, colon);
      port = authority.substr(colon + 1);
    }
    if (host.empty() || port.empty()) {
      util::raise(util::Errc::invalid_argument,
                  "service URI: '{}' needs HOST:PORT (a remote service has no default port)",
                  authority);
    }
    out.host = std::string(host);
    out.port = static_cast<std::uint16_t>(parse_number(port, 1, 65535, "port"));
  }
  while (!query.empty()) {
    const auto amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    if (pair.empty()) continue;
    const auto eq = pair.find('=');
    const std::string_view key = pair.substr(0, eq);
    const std::string value =
        eq == std::string_view::npos ? std::string{} : percent_decode(pair.substr(eq + 1), key);
    if (key == "socket" && !out.tcp()) {
      out.socket_path = value;
    } else if (key == "token_file" && out.tcp()) {
      out.token_file = value;
    } else if (key == "name") {
      out.client_name = value;
    } else if (key == "timeout_ms") {
      out.timeout_ns = parse_number(value, 1, 600'000, "timeout_ms") * 1'000'000;
    } else if (key == "keepalive_ms") {
      out.keepalive_ns = parse_number(value, 0, 600'000, "keepalive_ms") * 1'000'000;
    } else if (key == "ring" && !out.tcp()) {
      out.ring = parse_number(value, 0, 1, "ring") == 1;
    } else {
      util::raise(util::Errc::invalid_argument, "service URI: unknown key '{}' (allowed: {})", key,
                  out.tcp() ? "token_file, name, timeout_ms, keepalive_ms"
                            : "socket, name, timeout_ms, keepalive_ms, ring");
    }
  }
  if (!out.tcp() && out.socket_path.empty()) {
    out.socket_path = default_socket_path();
    if (out.socket_path.empty()) {
      util::raise(util::Errc::invalid_argument,
                  "service URI: no default socket here; give ?socket=PATH or HOST:PORT");
    }
  }
  if (!out.tcp() && !out.glove.empty() && out.glove != "left" && out.glove != "right") {
    // service:///left: the local service, one glove (the path part after an empty authority).
  }
  return out;
}

}  // namespace gk::service
