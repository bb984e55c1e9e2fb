// SPDX-License-Identifier: Apache-2.0
// Parsing auto:// URIs (service/auto_uri.hpp).
#include "service/auto_uri.hpp"

#include <fmt/format.h>

#include <cstdlib>

#include "service/service_uri.hpp"
#include "util/error.hpp"

namespace gk::service {
namespace {

constexpr std::string_view kAutoScheme = "auto://";

int auto_hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string percent_decode(std::string_view text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const int hi = text[i] == '%' && i + 2 < text.size() ? auto_hex_value(text[i + 1]) : -1;
    const int lo = hi >= 0 ? auto_hex_value(text[i + 2]) : -1;
    if (text[i] == '%' && (hi < 0 || lo < 0)) {
      util::raise(util::Errc::invalid_argument, "auto URI: bad percent escape in the socket");
    }
    if (text[i] != '%') {
      out += text[i];
      continue;
    }
    out += static_cast<char>(hi * 16 + lo);
    i += 2;
  }
  return out;
}

/// Escapes what service_uri's parser would read as syntax ('&', '?', '%', '=', '#', spaces ...).
std::string percent_encode(std::string_view text) {
  std::string out;
  for (const char c : text) {
    const bool plain = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                       c == '/' || c == '.' || c == '_' || c == '-' || c == '~';
    if (plain) {
      out += c;
    } else {
      out += fmt::format("%{:02X}", static_cast<unsigned>(static_cast<unsigned char>(c)));
    }
  }
  return out;
}

}  // namespace

std::string AutoUri::service_uri() const {
  return "service://?socket=" + percent_encode(socket_path);
}

bool is_auto_uri(std::string_view uri) { return uri.substr(0, kAutoScheme.size()) == kAutoScheme; }

AutoUri parse_auto_uri(std::string_view uri) {
  if (!is_auto_uri(uri)) {
    util::raise(util::Errc::invalid_argument, "'{}' is not an auto:// URI", uri);
  }
  std::string_view rest = uri.substr(kAutoScheme.size());
  if (!rest.empty() && rest.front() != '?') {
    util::raise(util::Errc::invalid_argument,
                "auto URI: '{}' after auto:// is not a query (auto://?socket=PATH&seed=2 ...)",
                rest);
  }
  std::string_view query = rest.empty() ? rest : rest.substr(1);
  AutoUri out;
  std::string sim_query;
  bool socket_given = false;
  while (!query.empty()) {
    const auto amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    if (pair.empty()) continue;
    if (pair.substr(0, 7) == "socket=") {
      out.socket_path = percent_decode(pair.substr(7));
      out.socket_origin = "?socket=";
      socket_given = true;
      if (out.socket_path.empty()) {
        util::raise(util::Errc::invalid_argument, "auto URI: ?socket= is empty");
      }
      continue;
    }
    // Everything else is the simulator's; sim:// checks it when (and if) the simulator opens.
    sim_query += sim_query.empty() ? "?" : "&";
    sim_query += pair;
  }
  if (!socket_given) {
    const char *env = std::getenv("GLOVEKIT_SERVICE_SOCKET");
    if (env != nullptr && env[0] != '\0') {
      out.socket_path = env;
      out.socket_origin = "GLOVEKIT_SERVICE_SOCKET";
    } else {
      out.socket_path = default_socket_path();
      out.socket_origin = "the default socket";  // empty where there is none (Windows)
    }
  }
  out.sim_uri = "sim://" + sim_query;
  return out;
}

}  // namespace gk::service
