// SPDX-License-Identifier: Apache-2.0
// The service's listening endpoints and its one-per-user lock (docs/service.md "Socket").
#pragma once

#include <string>

namespace gk::service {

/// `$XDG_RUNTIME_DIR/glovekit/service.sock`, else `/tmp/glovekit-$UID/service.sock`.
std::string default_socket_path();

/// Creates @p dir with mode 0700 if missing; refuses one that is a symlink, not a directory,
/// owned by another user or open to group or others (another user could swap the socket).
/// Returns "" on success, else the reason.
std::string ensure_private_dir(const std::string &dir);

/// Takes an exclusive, non-blocking flock on @p path (created 0600) and writes our pid into it.
/// Returns the descriptor (held for the life of the process) or -1 with @p error set: another
/// service holds it ("already running, pid N") or the OS refused.
int take_lock(const std::string &path, std::string *error);

/// Binds and listens on the Unix socket @p path, replacing a stale socket file (the caller holds
/// the lock, so no live service owns it). Non-blocking, close-on-exec. -1 with @p error set.
int listen_unix(const std::string &path, std::string *error);

/// Parses "HOST:PORT" ("[::1]:PORT" for IPv6). PORT 0 lets the OS choose.
bool parse_host_port(const std::string &text, std::string *host, unsigned *port);

/// Binds and listens on TCP @p host:@p port (non-blocking); the bound port in @p out_port.
int listen_tcp(const std::string &host, unsigned port, unsigned *out_port, std::string *error);

/// Whether the peer of the connected Unix socket @p fd is the user @p service_uid, as the kernel
/// recorded it at connect() (SO_PEERCRED: not something the peer can claim). The peer's uid goes
/// to @p peer_uid when the kernel tells it; a descriptor whose credentials cannot be read (not a
/// Unix socket, an error) is refused, never taken for uid 0 or for the service's user.
bool peer_is_user(int fd, unsigned service_uid, unsigned *peer_uid);

/// Whether @p host names the loopback interface (127.0.0.0/8, ::1, "localhost").
bool is_loopback_host(const std::string &host);

}  // namespace gk::service
