// SPDX-License-Identifier: Apache-2.0
#include "cli/cli.hpp"

#include <fmt/format.h>

#include <charconv>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>

#include "util/files.hpp"

#if !defined(_WIN32)
#include <unistd.h>
#else
#include <io.h>
#endif

#if defined(_WIN32)
#include <windows.h>
#endif

namespace gk::cli {

std::atomic<bool> g_interrupted{false};
int g_exit_code = kExitOk;

void check(gk_result r, const char *what) {
  if (r == GK_OK) return;
  throw ApiError(r, fmt::format("{}: {} ({})", what, gk_last_error_message(), gk_result_string(r)));
}

#if defined(_WIN32)
namespace {
// Ctrl-C, Ctrl-Break and closing the console window: the console's own events (Windows has no
// SIGTERM); TRUE keeps the process running so that the command ends cleanly.
BOOL WINAPI on_console_event(DWORD event) {
  if (event == CTRL_C_EVENT || event == CTRL_BREAK_EVENT || event == CTRL_CLOSE_EVENT) {
    g_interrupted.store(true);
    return TRUE;
  }
  return FALSE;
}
}  // namespace

void install_signal_handlers() { ::SetConsoleCtrlHandler(&on_console_event, TRUE); }
#else
namespace {
void on_signal(int) { g_interrupted.store(true); }
}  // namespace

void install_signal_handlers() {
  struct sigaction action {};
  action.sa_handler = &on_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}
#endif

Library::Library(gk_log_level level) {
  gk_init_options options = GK_INIT_OPTIONS_INIT;
  options.log_level = level;
  check(gk_init(&options), "gk_init");
}

Library::~Library() { gk_shutdown(); }

DeviceHandle::DeviceHandle(const std::string &uri) {
  check(gk_device_open(&device, uri.c_str()), "cannot open device");
  // auto:// (the default) picks the local service when one runs: say so, since the gloves are
  // then shared with every other client of it (docs/service.md).
  char opened[GK_URI_CAPACITY] = {};
  uint32_t length = 0;
  if (gk_device_get_uri(device, opened, sizeof opened, &length) == GK_OK &&
      std::strncmp(opened, "service://", 10) == 0 && !quiet()) {
    std::fprintf(stderr, "glovekit: using the GloveKit service at %s\n", opened);
  }
}

DeviceHandle::~DeviceHandle() { gk_device_close(device); }

bool show_progress() {
#if defined(_WIN32)
  const bool tty = _isatty(_fileno(stderr)) != 0;
#else
  const bool tty = isatty(STDERR_FILENO) != 0;
#endif
  return tty && !quiet();
}

void bad_input(const std::string &command, const std::string &what) {
  throw ApiError(GK_ERROR_INVALID_ARGUMENT, command + ": " + what);
}

CLI::Validator whole_number(std::uint64_t min) {
  return CLI::Validator(
      [min](std::string &text) -> std::string {
        std::uint64_t value = 0;
        const char *end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, value);
        if (text.empty() || text[0] < '0' || text[0] > '9' || ptr != end ||
            ec == std::errc::invalid_argument)
          return fmt::format("'{}' is not a whole number (digits 0-9 only)", text);
        if (ec == std::errc::result_out_of_range)
          return fmt::format("{} is too large (at most 18446744073709551615)", text);
        if (value < min) return fmt::format("must be at least {}, got {}", min, value);
        return {};
      },
      fmt::format("UINT>={}", min));
}

void require_input_file(const std::string &command, const std::string &path) {
  files::InputFile in;
  const std::optional<files::FileError> e = in.open(path);
  if (!e) return;
  switch (e->kind) {
    case files::FileErrorKind::NotFound:
      throw ApiError(GK_ERROR_NOT_FOUND, command + ": " + path + ": no such file");
    case files::FileErrorKind::NotRegular:
    case files::FileErrorKind::TooLarge:
      throw ApiError(GK_ERROR_INVALID_ARGUMENT, command + ": " + e->message);
    default:  // permission denied, I/O error: the file is there but cannot be read
      throw ApiError(GK_ERROR_IO, command + ": " + e->message);
  }
}

std::string input_first_line(const std::string &command, const std::string &path) {
  require_input_file(command, path);
  files::InputFile in;
  if (auto e = in.open(path)) throw ApiError(GK_ERROR_IO, command + ": " + e->message);
  char buffer[4096];
  if (std::fgets(buffer, sizeof buffer, in.stream()) == nullptr) return {};
  std::string line(buffer);
  if (!line.empty() && line.back() == '\n') line.pop_back();
  return line;
}

int sides_of(const gk_device *device, gk_side out[2]) {
  int n = 0;
  for (gk_side s : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    if (gk_device_has_side(device, s)) out[n++] = s;
  }
  return n;
}

std::string stats_json(const gk_device *device) {
  nlohmann::json j;
  std::uint64_t frames = 0, crc = 0, gaps = 0, bytes = 0, disconnects = 0, lost = 0, framing = 0,
                skipped = 0;
  double rate = 0;
  gk_side sides[2];
  const int n = sides_of(device, sides);
  for (int i = 0; i < n; ++i) {
    gk_stats s{};
    s.struct_size = sizeof s;
    check(gk_device_get_stats(device, sides[i], &s), "gk_device_get_stats");
    frames += s.frames;
    crc += s.crc_errors;
    gaps += s.gaps;
    bytes += s.bytes;
    disconnects += s.disconnects;
    lost += s.frames_lost;
    framing += s.framing_errors;
    skipped += s.bytes_skipped;
    rate += s.rate_hz;
    j["sides"][side_name(sides[i])] = {{"frames", s.frames},
                                       {"crc_errors", s.crc_errors},
                                       {"framing_errors", s.framing_errors},
                                       {"bytes_skipped", s.bytes_skipped},
                                       {"gaps", s.gaps},
                                       {"frames_lost", s.frames_lost},
                                       {"bytes", s.bytes},
                                       {"rate_hz", s.rate_hz},
                                       {"disconnects", s.disconnects}};
  }
  j["frames"] = frames;
  j["crc_errors"] = crc;
  j["framing_errors"] = framing;
  j["bytes_skipped"] = skipped;
  j["gaps"] = gaps;
  j["frames_lost"] = lost;
  j["bytes"] = bytes;
  j["rate_hz"] = n > 0 ? rate / n : 0.0;  // per side
  j["disconnects"] = disconnects;
  return j.dump(2) + "\n";
}

const char *calibration_source_text(gk_calibration_source source) {
  switch (source) {
    case GK_CALIBRATION_SOURCE_FACTORY:
      return "none (nominal scales)";
    case GK_CALIBRATION_SOURCE_HOST_FILE:
      return "host file";
    case GK_CALIBRATION_SOURCE_DEVICE:
      return "the glove's flash (a user's calibration)";
    case GK_CALIBRATION_SOURCE_SESSION:
      return "this session (not stored)";
    case GK_CALIBRATION_SOURCE_DEVICE_FACTORY:
      return "factory calibration in the glove's flash";
    default:
      return "unknown";
  }
}

void print_calibration_sources(const gk_device *device, std::FILE *out) {
  gk_side sides[2];
  const int n = sides_of(device, sides);
  for (int i = 0; i < n; ++i) {
    gk_calibration_info info{};
    info.struct_size = sizeof info;
    if (gk_calibration_get_info(device, sides[i], &info) != GK_OK) continue;
    unsigned units = 0;
    for (std::uint32_t m = info.calibrated_units; m != 0; m &= m - 1) ++units;
    fmt::print(out, "{} glove: sensor calibration: {}, {} of {} units{}{}\n", side_name(sides[i]),
               calibration_source_text(info.source), units, GK_UNITS_PER_SIDE,
               info.created_utc[0] != '\0' ? ", made " : "", info.created_utc);
  }
}

void print_stats(const gk_device *device, std::FILE *out) {
  gk_side sides[2];
  const int n = sides_of(device, sides);
  for (int i = 0; i < n; ++i) {
    gk_stats s{};
    s.struct_size = sizeof s;
    if (gk_device_get_stats(device, sides[i], &s) != GK_OK) continue;
    fmt::print(out,
               "{:>5}: {} frames, {:.1f} Hz, {} bytes, {} CRC errors, {} framing errors, "
               "{} gaps ({} frames lost), {} bytes skipped, {} disconnects\n",
               side_name(sides[i]), s.frames, s.rate_hz, s.bytes, s.crc_errors, s.framing_errors,
               s.gaps, s.frames_lost, s.bytes_skipped, s.disconnects);
  }
}

}  // namespace gk::cli
