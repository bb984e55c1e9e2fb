// SPDX-License-Identifier: Apache-2.0
#include "store/paths.hpp"

#include <fmt/format.h>
#include <cstdlib>

namespace gk::store {

namespace {

std::optional<std::string> non_empty(EnvLookup env, const char *name) {
  std::optional<std::string> v = env(name);
  if (v && v->empty()) return std::nullopt;
  return v;
}

}  // namespace

std::optional<std::string> process_environment(const char *name) {
  const char *v = std::getenv(name);  // NOLINT(concurrency-mt-unsafe): read-only use
  if (v == nullptr) return std::nullopt;
  return std::string(v);
}

ConfigDirResult config_directory(EnvLookup env) {
  ConfigDirResult result;
  if (auto dir = non_empty(env, "GLOVEKIT_CONFIG_DIR")) {
    result.directory = std::filesystem::path(*dir);
    return result;
  }
#if defined(_WIN32)
  if (auto appdata = non_empty(env, "APPDATA")) {
    result.directory = std::filesystem::path(*appdata) / "GloveKit";
    return result;
  }
  result.error = StoreError{StoreErrorCode::Io,
                            "no configuration directory: neither GLOVEKIT_CONFIG_DIR nor APPDATA "
                            "is set"};
#elif defined(__APPLE__)
  if (auto home = non_empty(env, "HOME")) {
    result.directory =
        std::filesystem::path(*home) / "Library" / "Application Support" / "GloveKit";
    return result;
  }
  result.error = StoreError{StoreErrorCode::Io,
                            "no configuration directory: neither GLOVEKIT_CONFIG_DIR nor HOME is "
                            "set"};
#else
  if (auto xdg = non_empty(env, "XDG_CONFIG_HOME")) {
    const std::filesystem::path p(*xdg);
    if (p.is_absolute()) {
      result.directory = p / "glovekit";
      return result;
    }
  }
  if (auto home = non_empty(env, "HOME")) {
    result.directory = std::filesystem::path(*home) / ".config" / "glovekit";
    return result;
  }
  result.error = StoreError{StoreErrorCode::Io,
                            "no configuration directory: none of GLOVEKIT_CONFIG_DIR, "
                            "XDG_CONFIG_HOME (absolute) and HOME is set"};
#endif
  return result;
}

std::string sanitize_serial(std::string_view serial) {
  std::string out(serial);
  for (char &ch : out) {
    const bool keep = (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') ||
                      (ch >= '0' && ch <= '9') || ch == '_' || ch == '-';
    if (!keep) ch = '_';
  }
  return out;
}

std::string calibration_file_name(std::string_view serial, skeleton::Side side) {
  return fmt::format("calibration-{}-{}.json", sanitize_serial(serial), skeleton::side_name(side));
}

}  // namespace gk::store
