// SPDX-License-Identifier: Apache-2.0
// glovekit: stream, record, replay and simulate GloveKit gloves from the command line.
#include <fmt/format.h>

#include "cli/cli.hpp"

namespace gk::cli {
namespace {
int g_verbosity = 0;
bool g_quiet = false;
}  // namespace

gk_log_level log_level() {
  if (g_quiet) return GK_LOG_LEVEL_ERROR;
  if (g_verbosity >= 2) return GK_LOG_LEVEL_DEBUG;
  if (g_verbosity == 1) return GK_LOG_LEVEL_INFO;
  return GK_LOG_LEVEL_WARNING;
}

bool quiet() { return g_quiet; }

}  // namespace gk::cli

int main(int argc, char **argv) {
  CLI::App app{
      "glovekit: GloveKit motion-capture gloves from the command line.\n"
      "Device URIs: sim:// (simulated glove), replay://FILE.gkrec, service:// (glovekitd), "
      "auto:// (the local service if one runs, else sim://)"};
  app.set_version_flag("--version", std::string("glovekit ") + gk_version_string());
  app.add_flag("-v,--verbose", gk::cli::g_verbosity, "More log output (-vv for debug)");
  app.add_flag("-q,--quiet", gk::cli::g_quiet, "Only errors");
  app.require_subcommand(1);
  gk::cli::register_list(app);
  gk::cli::register_stream(app);
  gk::cli::register_record(app);
  gk::cli::register_replay(app);
  gk::cli::register_sim(app);
  gk::cli::register_fuse(app);
  gk::cli::register_solve(app);
  gk::cli::register_export(app);
  gk::cli::register_rom(app);
  gk::cli::register_calibrate(app);
  gk::cli::register_factory_calibrate(app);
#if GK_HAS_FIRMWARE_UPDATE  // not in the mingw build (glovekit/firmware.h)
  gk::cli::register_firmware(app);
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return app.exit(e) == 0 ? gk::cli::kExitOk : gk::cli::kExitUsage;
  } catch (const gk::cli::ApiError &e) {
    fmt::print(stderr, "glovekit: {}\n", e.what());
    return e.code == GK_ERROR_INVALID_ARGUMENT ? gk::cli::kExitUsage : gk::cli::kExitFailure;
  } catch (const std::exception &e) {
    fmt::print(stderr, "glovekit: {}\n", e.what());
    return gk::cli::kExitFailure;
  }
  return gk::cli::g_interrupted.load() ? gk::cli::kExitInterrupted : gk::cli::g_exit_code;
}
