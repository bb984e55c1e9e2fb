// SPDX-License-Identifier: Apache-2.0
// Where calibration files live (issue 6 item 2): the user's configuration directory, overridable
// by GLOVEKIT_CONFIG_DIR, and one file per glove.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "skeleton/model.hpp"
#include "store/store_error.hpp"

namespace gk::store {

/// Reads one environment variable; nullopt when unset. Tests pass their own.
using EnvLookup = std::optional<std::string> (*)(const char *name);

/// The process environment (std::getenv).
std::optional<std::string> process_environment(const char *name);

struct ConfigDirResult {
  std::optional<std::filesystem::path> directory;  ///< set on success
  std::optional<StoreError> error;                 ///< Io: no variable to derive it from
};

/// The GloveKit configuration directory, resolved in this order (an empty variable counts as
/// unset; a relative path in XDG_CONFIG_HOME is ignored, as the XDG Base Directory specification
/// asks):
/// - GLOVEKIT_CONFIG_DIR, on every platform;
/// - Linux and other Unix: $XDG_CONFIG_HOME/glovekit, else $HOME/.config/glovekit;
/// - Windows: %APPDATA%\GloveKit;
/// - macOS: $HOME/Library/Application Support/GloveKit.
/// The platform is chosen at compile time. Nothing is created here (the first save creates it).
ConfigDirResult config_directory(EnvLookup env = process_environment);

/// The serial number as it appears in a file name: every character outside [A-Za-z0-9_-]
/// becomes '_' (so "GK/01 A" -> "GK_01_A"), which keeps the name one path component on every
/// platform and free of shell metacharacters. Two serials differing only in such characters
/// share a file; the file's own "device.serial" field tells them apart (OtherDevice on load).
std::string sanitize_serial(std::string_view serial);

/// "calibration-<sanitized serial>-<left|right>.json".
std::string calibration_file_name(std::string_view serial, skeleton::Side side);

}  // namespace gk::store
