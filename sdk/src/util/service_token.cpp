// SPDX-License-Identifier: Apache-2.0
// The service token file (service_token.hpp). Reading opens the file once and checks the opened
// descriptor (no check-then-open race): a regular file, not a symlink, owned by this user, no
// access for group or others. Creating goes through files::write_file (0600, never replacing).
#include "util/service_token.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string_view>
#include <system_error>

#include "util/files.hpp"

#if defined(_WIN32)
#include <io.h>
#else
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#endif
#if defined(__linux__)
#include <sys/random.h>
#endif

namespace gk::util {
namespace {

std::optional<std::string> process_env(const char *name) {
  const char *v = std::getenv(name);
  if (v == nullptr || *v == '\0') return std::nullopt;
  return std::string(v);
}

std::optional<std::string> lookup(TokenEnvLookup env, const char *name) {
  std::optional<std::string> v = env != nullptr ? env(name) : process_env(name);
  if (v && v->empty()) return std::nullopt;  // an empty variable counts as unset
  return v;
}

std::string describe(const std::filesystem::path &path, std::string_view reason) {
  std::string s = path.string();
  s += ": ";
  s += reason;
  return s;
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// 32 bytes from the system's cryptographic random source.
bool random_token(ServiceToken &out) {
#if defined(__linux__)
  std::size_t got = 0;
  while (got < out.size()) {
    const ssize_t n = getrandom(out.data() + got, out.size() - got, 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    got += static_cast<std::size_t>(n);
  }
  return true;
#elif defined(__APPLE__)
  arc4random_buf(out.data(), out.size());
  return true;
#else
  std::random_device source;  // RtlGenRandom (rand_s) on Windows
  for (auto &b : out) b = static_cast<std::uint8_t>(source() & 0xFFu);
  return true;
#endif
}

// The token file's content: 64 hex digits and a newline, nothing larger is read.
constexpr std::size_t kMaxFileBytes = 2 * kServiceTokenBytes + 2;

ServiceTokenResult read_checked(const std::filesystem::path &path, bool *missing) {
  ServiceTokenResult result;
  *missing = false;
#if defined(_WIN32)
  // The user's profile directory is private on Windows; the POSIX mode bits do not exist.
  files::ReadResult read = files::read_file(path, kMaxFileBytes, "service token");
  if (!read.contents) {
    *missing = read.error->kind == files::FileErrorKind::NotFound;
    result.error = read.error->message;
    return result;
  }
  std::string text = std::move(*read.contents);
#else
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) {
    const int e = errno;
    *missing = e == ENOENT;
    if (e == ELOOP) {
      result.error = describe(path, "is a symbolic link; the token must be a regular file");
    } else {
      result.error = describe(path, std::generic_category().message(e));
    }
    return result;
  }
  struct stat st {};
  std::string text;
  if (::fstat(fd, &st) != 0) {
    result.error = describe(path, std::generic_category().message(errno));
  } else if (!S_ISREG(st.st_mode)) {
    result.error = describe(path, "is not a regular file");
  } else if (st.st_uid != ::geteuid()) {
    result.error = describe(path, "belongs to another user; the token must be the user's own");
  } else if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    result.error = describe(path, std::string("is accessible to group or others (mode ") + mode +
                                      "); make it private: chmod 600 " + path.string());
  } else if (st.st_size > static_cast<off_t>(kMaxFileBytes)) {
    result.error = describe(path, "is too large for a token (64 hex digits and a newline)");
  } else {
    char buf[kMaxFileBytes + 1];
    std::size_t got = 0;
    while (got < sizeof buf) {
      const ssize_t n = ::read(fd, buf + got, sizeof buf - got);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        result.error = describe(path, std::generic_category().message(errno));
        break;
      }
      if (n == 0) break;
      got += static_cast<std::size_t>(n);
    }
    text.assign(buf, got);
    std::memset(buf, 0, sizeof buf);
  }
  ::close(fd);
  if (!result.error.empty()) return result;
#endif
  result.token = parse_service_token(text);
  std::fill(text.begin(), text.end(), '\0');
  if (!result.token) {
    result.error = describe(path, "is not a service token (64 hex digits and a newline)");
  }
  return result;
}

}  // namespace

ServiceTokenPath default_service_token_path(TokenEnvLookup env) {
  ServiceTokenPath result;
  if (auto dir = lookup(env, "GLOVEKIT_CONFIG_DIR")) {
    result.path = std::filesystem::path(*dir) / kServiceTokenFileName;
    return result;
  }
#if defined(_WIN32)
  if (auto appdata = lookup(env, "APPDATA")) {
    result.path = std::filesystem::path(*appdata) / "GloveKit" / kServiceTokenFileName;
    return result;
  }
  result.error = "no configuration directory: neither GLOVEKIT_CONFIG_DIR nor APPDATA is set";
#elif defined(__APPLE__)
  if (auto home = lookup(env, "HOME")) {
    result.path = std::filesystem::path(*home) / "Library" / "Application Support" / "GloveKit" /
                  kServiceTokenFileName;
    return result;
  }
  result.error = "no configuration directory: neither GLOVEKIT_CONFIG_DIR nor HOME is set";
#else
  if (auto xdg = lookup(env, "XDG_CONFIG_HOME")) {
    const std::filesystem::path p(*xdg);
    if (p.is_absolute()) {
      result.path = p / "glovekit" / kServiceTokenFileName;
      return result;
    }
  }
  if (auto home = lookup(env, "HOME")) {
    result.path = std::filesystem::path(*home) / ".config" / "glovekit" / kServiceTokenFileName;
    return result;
  }
  result.error =
      "no configuration directory: none of GLOVEKIT_CONFIG_DIR, XDG_CONFIG_HOME (absolute) and "
      "HOME is set";
#endif
  return result;
}

ServiceTokenResult read_service_token(const std::filesystem::path &path) {
  bool missing = false;
  ServiceTokenResult result = read_checked(path, &missing);
  if (missing) {
    result.error = describe(path, "no service token (glovekitd creates it when it first starts)");
  }
  return result;
}

ServiceTokenResult load_or_create_service_token(const std::filesystem::path &path) {
  bool missing = false;
  ServiceTokenResult result = read_checked(path, &missing);
  if (!missing) return result;
  result = ServiceTokenResult{};
  const std::filesystem::path dir = path.parent_path();
  if (!dir.empty()) {
    std::error_code ec;
    const bool made = std::filesystem::create_directories(dir, ec);
    if (ec) {
      result.error = describe(dir, "cannot create the directory: " + ec.message());
      return result;
    }
    if (made) {
      std::filesystem::permissions(dir, std::filesystem::perms::owner_all,
                                   std::filesystem::perm_options::replace, ec);
    }
  }
  ServiceToken token{};
  if (!random_token(token)) {
    result.error = describe(path, "the system's random source failed; no token was written");
    return result;
  }
  std::string text = service_token_hex(token) + "\n";
  auto error = files::write_file(path, text, files::FileMode::Private, files::Replace::Never);
  std::fill(text.begin(), text.end(), '\0');
  if (error) {
    if (error->kind == files::FileErrorKind::Exists) {
      return read_checked(path, &missing);  // another service made it meanwhile: use that one
    }
    result.error = error->message;
    return result;
  }
  result.token = token;
  result.created = true;
  return result;
}

std::string service_token_hex(const ServiceToken &token) {
  static const char digits[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * token.size());
  for (std::uint8_t b : token) {
    out.push_back(digits[b >> 4]);
    out.push_back(digits[b & 0x0F]);
  }
  return out;
}

std::optional<ServiceToken> parse_service_token(std::string_view text) {
  if (text.size() >= 2 && text.substr(text.size() - 2) == "\r\n") {
    text.remove_suffix(2);
  } else if (!text.empty() && text.back() == '\n') {
    text.remove_suffix(1);
  }
  if (text.size() != 2 * kServiceTokenBytes) return std::nullopt;
  ServiceToken token{};
  for (std::size_t i = 0; i < token.size(); ++i) {
    const int hi = hex_value(text[2 * i]);
    const int lo = hex_value(text[2 * i + 1]);
    if (hi < 0 || lo < 0) return std::nullopt;
    token[i] = static_cast<std::uint8_t>((hi << 4) | lo);
  }
  return token;
}

}  // namespace gk::util
