// SPDX-License-Identifier: Apache-2.0
// Shared pieces of the glovekit subcommands: error handling, signals, statistics output.
#pragma once

#include <glovekit/glovekit.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdint>
#include <numbers>
#include <stdexcept>
#include <string>

#include "common/side_name.hpp"

namespace gk::cli {

/// Degrees per radian, for what the tool prints (its inputs and the API are in radians).
inline constexpr double kRadToDeg = 180.0 / std::numbers::pi;

/// Throws @p command's refusal of its input (exit 2, docs/cli.md): "COMMAND: WHAT".
[[noreturn]] void bad_input(const std::string &command, const std::string &what);

/// The check of an option that takes a count or a seed: a whole decimal number, digits only (no
/// sign, no exponent, no spaces), at most 2^64 - 1 and at least @p min. CLI11 alone would read
/// "-5" as 2^64 - 5 and a number too large for 64 bits as 2^64 - 1, so `--frames -5` would
/// stream for ever instead of being refused.
CLI::Validator whole_number(std::uint64_t min);

/// Exit codes of the tool (documented in docs/cli.md).
enum Exit : int {
  kExitOk = 0,
  kExitFailure = 1,  ///< the operation failed (message on stderr)
  kExitUsage = 2,    ///< bad command line
  kExitInterrupted = 130,
};

/// A failed C API call, carrying its message.
struct ApiError : std::runtime_error {
  ApiError(gk_result result, const std::string &what) : std::runtime_error(what), code(result) {}
  gk_result code;
};

/// Throws ApiError with gk_last_error_message() unless @p r is GK_OK.
void check(gk_result r, const char *what);

/// The exit code a subcommand chose (default kExitOk).
extern int g_exit_code;

/// Set by SIGINT/SIGTERM; long-running commands poll it and end cleanly.
extern std::atomic<bool> g_interrupted;
void install_signal_handlers();

/// RAII: gk_init on construction, gk_shutdown on destruction.
struct Library {
  explicit Library(gk_log_level level);
  ~Library();
};

/// Owns an open device.
struct DeviceHandle {
  gk_device *device = nullptr;
  explicit DeviceHandle(const std::string &uri);
  ~DeviceHandle();
  DeviceHandle(const DeviceHandle &) = delete;
  DeviceHandle &operator=(const DeviceHandle &) = delete;
};

/// The sides a device has, in display order (left, right).
int sides_of(const gk_device *device, gk_side out[2]);

/// "left" or "right" (the CSV formats' names).
using csv::side_name;

/// The final statistics of every side as JSON text (frames, crc_errors, gaps, bytes, rate_hz,
/// disconnects, and per side details).
std::string stats_json(const gk_device *device);

/// Where a glove's active calibration came from, in words ("factory calibration in the glove's
/// flash", ...).
const char *calibration_source_text(gk_calibration_source source);
/// One line per side: which sensor calibration is active, how many units it covers, when made.
void print_calibration_sources(const gk_device *device, std::FILE *out);
/// Prints one line of statistics per side.
void print_stats(const gk_device *device, std::FILE *out);

// Subcommand registration: each adds itself to the app.
void register_list(CLI::App &app);
void register_stream(CLI::App &app);
void register_record(CLI::App &app);
void register_replay(CLI::App &app);
void register_sim(CLI::App &app);
void register_fuse(CLI::App &app);
void register_solve(CLI::App &app);
void register_export(CLI::App &app);
void register_rom(CLI::App &app);
void register_calibrate(CLI::App &app);
void register_factory_calibrate(CLI::App &app);
void register_firmware(CLI::App &app);

/// The global log level chosen with -v / --quiet.
gk_log_level log_level();

/// Whether -q / --quiet was given: errors only, no progress.
bool quiet();

/// Whether to draw a progress indicator on stderr: only on a terminal (a bar redrawn with \r
/// would fill a file or a pipe with every step) and never with -q.
bool show_progress();

/// Opens @p path as an input of @p command ("export", "fuse", ...) through the one reader and
/// throws its refusal, in the tool's exit codes (docs/cli.md "Exit codes"): a path that does
/// not exist or cannot be read exits 1 (the operation failed); a FIFO, device, directory or socket
/// exits 2 (not an input any command reads). Never blocks on a FIFO.
void require_input_file(const std::string &command, const std::string &path);

/// The first line of @p command's input file @p path (at most 4096 bytes of it: longer is no
/// header of ours), without its newline; "" for an empty file. Refuses as require_input_file().
std::string input_first_line(const std::string &command, const std::string &path);

}  // namespace gk::cli
