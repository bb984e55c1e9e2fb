// SPDX-License-Identifier: Apache-2.0
// The service's per-user secret token file (docs/service-protocol.md "Token"). The service
// creates it if absent; remote (TCP) clients read it and send its 32 bytes in HELLO, which the
// service compares with gk_svc_token_equal() (constant time, sdk/src/protocol/gk_service_proto.h).
//
// The file holds the token as 64 lowercase hex digits and a newline, mode 0600, in the GloveKit
// configuration directory (the same one as the calibration files, store/paths.hpp; a test keeps
// the two resolutions equal): "service.token". A file that is not a regular file (a FIFO, a
// symlink to a device...), or whose mode lets the group or others read or write it, or whose
// content is not exactly that, is refused with a message that names the path and the fix, never
// the file's bytes. Part of gk_files (linked by libglovekit's stages and by the tools), so that
// the service, which uses only the public C API, and the SDK's client read it the same way.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace gk::util {

inline constexpr std::size_t kServiceTokenBytes = 32;
inline constexpr const char *kServiceTokenFileName = "service.token";

using ServiceToken = std::array<std::uint8_t, kServiceTokenBytes>;

/// Reads one environment variable; nullopt when unset (tests pass their own).
using TokenEnvLookup = std::optional<std::string> (*)(const char *name);

struct ServiceTokenPath {
  std::optional<std::filesystem::path> path;  ///< set on success
  std::string error;                          ///< why there is none (no variable set)
};

/// <config dir>/service.token, the config dir resolved as store::config_directory() does:
/// GLOVEKIT_CONFIG_DIR, else $XDG_CONFIG_HOME/glovekit (absolute only), else
/// $HOME/.config/glovekit (%APPDATA%\GloveKit on Windows, ~/Library/Application
/// Support/GloveKit on macOS). Nothing is created.
ServiceTokenPath default_service_token_path(TokenEnvLookup env = nullptr);

struct ServiceTokenResult {
  std::optional<ServiceToken> token;  ///< set on success
  bool created = false;               ///< the file did not exist and was written now
  std::string error;                  ///< "<path>: <reason>"; never bytes of the file
};

/// Client side: reads the token file; a missing file is an error ("start glovekitd once").
ServiceTokenResult read_service_token(const std::filesystem::path &path);

/// Service side: reads the token file, or, if there is none, creates its directory (0700) and the
/// file (0600, never replacing one that appears meanwhile) with 32 bytes from the system's
/// random source.
ServiceTokenResult load_or_create_service_token(const std::filesystem::path &path);

/// The 64 lowercase hex digits of @p token (for the file; never for a log).
std::string service_token_hex(const ServiceToken &token);

/// Parses exactly 64 hex digits (either case) with an optional trailing "\n" or "\r\n".
std::optional<ServiceToken> parse_service_token(std::string_view text);

}  // namespace gk::util
