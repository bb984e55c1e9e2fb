// SPDX-License-Identifier: Apache-2.0
// service:// URIs: which glovekitd to reach and how (docs/transports.md, "service://").
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace gk::service {

/// A parsed service:// URI.
///   service://[?socket=PATH&name=NAME&timeout_ms=N&keepalive_ms=N&ring=0|1]   the local service,
///   Unix socket service://HOST:PORT[/GLOVE][?token_file=PATH&name=..&timeout_ms=N&keepalive_ms=N]
///   over TCP
/// GLOVE picks one glove of the service: `left`, `right` or a serial number.
struct ServiceUri {
  std::string socket_path;  ///< Unix socket (local); empty for TCP.
  std::string host;         ///< TCP host; empty for the local service.
  std::uint16_t port = 0;   ///< TCP port.
  std::string glove;        ///< "" (every glove), "left", "right" or a serial number.
  std::string token_file;   ///< TCP: the token file; "" = the per-user default.
  std::string client_name;  ///< Name the service logs for this client (default: the program).
  std::int64_t timeout_ns = 2'000'000'000;  ///< Connect and request timeout.
  /// keepalive_ms: a connection that brings nothing (no frame, no PONG) for this long is taken
  /// for dead and reconnected; after a third of it in silence the client sends a PING, which a
  /// live service answers at once. 0: never (the kernel's own end of the connection only).
  std::int64_t keepalive_ns = 3'000'000'000;
  /// ring (local only, 0 or 1, default 1): ask the service for its shared-memory ring
  /// (docs/service-protocol.md "The ring"); 0: every frame and pose over the socket.
  bool ring = true;

  bool tcp() const { return !host.empty(); }
  /// "the local service at PATH" / "the service at HOST:PORT": for messages.
  std::string describe() const;
};

/// True when @p uri starts with "service://".
bool is_service_uri(std::string_view uri);

/// Parses @p uri; throws util::Error (INVALID_ARGUMENT) naming the part that is wrong.
ServiceUri parse_service_uri(std::string_view uri);

/// The local service's default socket: $XDG_RUNTIME_DIR/glovekit/service.sock, else
/// /tmp/glovekit-$UID/service.sock (docs/service.md).
std::string default_socket_path();

}  // namespace gk::service
