// SPDX-License-Identifier: Apache-2.0
// auto:// URIs: the local service when one answers, else the simulator (docs/transports.md,
// "auto://"). Parsing only; capi/device.cpp makes the choice (it opens the service to test it).
#pragma once

#include <string>
#include <string_view>

namespace gk::service {

/// A parsed auto:// URI: auto://[?socket=PATH&SIM_KEY=VALUE...].
struct AutoUri {
  std::string socket_path;    ///< Where to look for the local service; "" = nowhere (Windows).
  std::string socket_origin;  ///< Where socket_path came from: "?socket=", the env, the default.
  std::string sim_uri;        ///< sim:// with every other key of the query, in its order.
  /// service://?socket=PATH for socket_path (percent-encoded), what a service open uses.
  std::string service_uri() const;
};

/// True when @p uri starts with "auto://".
bool is_auto_uri(std::string_view uri);

/// Parses @p uri. The socket: `?socket=PATH`, else $GLOVEKIT_SERVICE_SOCKET, else the local
/// service's default (default_socket_path()). Throws util::Error (INVALID_ARGUMENT) for anything
/// after "auto://" that is not a query, or a bad ?socket=.
AutoUri parse_auto_uri(std::string_view uri);

}  // namespace gk::service
