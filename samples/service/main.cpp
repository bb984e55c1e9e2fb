// SPDX-License-Identifier: Apache-2.0
// glovekitd: the GloveKit service. Owns the gloves once and serves every app (docs/service.md).
#include <fcntl.h>
#include <signal.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstring>
#include <string>

#include "service/log.hpp"
#include "service/server.hpp"

namespace {

using gk::service::LogLevel;

// Forwards the library's own log (reconnects, refused calibration files...) into ours.
void library_log(gk_log_level level, const char *message, void *) {
  LogLevel ours = level >= GK_LOG_LEVEL_ERROR     ? LogLevel::error
                  : level >= GK_LOG_LEVEL_WARNING ? LogLevel::warning
                  : level >= GK_LOG_LEVEL_INFO    ? LogLevel::info
                                                  : LogLevel::debug;
  gk::service::logf(ours, "library: {}", message);
}

// Without --foreground: the parent waits for the child to be listening (so that a client started
// right after `glovekitd` finds the socket), then exits 0, or 1 with the child's reason.
int daemonize(int *ready_fd) {
  int fds[2];
  if (::pipe(fds) != 0) return -1;
  pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid > 0) {
    ::close(fds[1]);
    char buffer[1024];
    std::string reply;
    ssize_t n;
    while ((n = ::read(fds[0], buffer, sizeof buffer)) > 0)
      reply.append(buffer, static_cast<size_t>(n));
    if (reply == "ok") ::_exit(0);
    if (reply.empty()) reply = "the service exited during start-up";
    fmt::print(stderr, "glovekitd: {}\n", reply);
    ::_exit(1);
  }
  ::close(fds[0]);
  ::setsid();
  // The daemon logs to syslog and tells its start through the pipe: it must not hold the
  // caller's terminal or pipes open, or `out=$(glovekitd)` and a parent reading its output
  // until EOF would wait for the daemon to exit.
  int null_fd = ::open("/dev/null", O_RDWR | O_CLOEXEC);
  if (null_fd < 0) return -1;
  for (int fd = 0; fd <= 2; ++fd) {
    if (::dup2(null_fd, fd) < 0) return -1;
  }
  if (null_fd > 2) ::close(null_fd);
  *ready_fd = fds[1];
  return 0;
}

}  // namespace

int main(int argc, char **argv) {
  gk::service::Options options;
  std::string log_level_text = "info";
  bool foreground = false;
  CLI::App app{
      "glovekitd: the GloveKit service. Owns the gloves and serves every app on this computer\n"
      "(Unix socket) and, with --listen, on the network (TCP, token required). docs/service.md"};
  app.set_version_flag("--version", std::string("glovekitd ") + gk_version_string());
  app.add_option("--device", options.device_uri, "Device URI to open (sim://, serial://...)")
      ->capture_default_str();
  app.add_option("--socket", options.socket_path,
                 "Unix socket path (default $XDG_RUNTIME_DIR/glovekit/service.sock, else "
                 "/tmp/glovekit-$UID/service.sock)");
  app.add_option("--listen", options.listen,
                 "Also serve TCP on HOST:PORT (repeatable); clients need the token")
      ->type_name("HOST:PORT");
  app.add_flag("--allow-remote", options.allow_remote,
               "Let --listen bind a non-loopback address (the token is still required)");
  app.add_option("--token-file", options.token_file,
                 "The TCP token file (created 0600 if absent; default: docs/service.md)");
  app.add_option("--vmc", options.vmc_targets, "Send poses as VMC/OSC to HOST:PORT (repeatable)")
      ->type_name("HOST:PORT");
  app.add_option("--max-clients", options.max_clients, "Most clients served at once")
      ->check(CLI::Range(1u, 1024u))
      ->capture_default_str();
  app.add_option("--connect-rate", options.connect_rate_per_s,
                 "Connections accepted per second, sustained (more are refused: busy)")
      ->check(CLI::Range(1.0, 100000.0))
      ->capture_default_str();
  app.add_option("--queue-kib", options.queue_kib,
                 "Per-client queue, KiB (a client that falls further behind loses frames and "
                 "poses and is told with a GAP)")
      ->check(CLI::Range(64u, 65536u))
      ->capture_default_str();
  app.add_option("--ring-kib", options.ring_kib,
                 "Shared-memory ring for local clients, KiB, a power of two (0: none; every "
                 "frame and pose then goes over each client's socket)")
      ->check(CLI::IsMember(
          {0u, 64u, 128u, 256u, 512u, 1024u, 2048u, 4096u, 8192u, 16384u, 32768u, 65536u}))
      ->capture_default_str();
  app.add_flag("--ring-always-wake", options.ring_always_wake,
               "Wake a ring reader after every record even when none announced a wait (as "
               "before protocol 1.3; for measurements)");
  app.add_option("--log-level", log_level_text, "error, warning, info or debug")
      ->check(CLI::IsMember({"error", "warning", "warn", "info", "debug"}))
      ->capture_default_str();
  app.add_flag("--foreground", foreground,
               "Stay in the foreground and log to stderr (systemd, tests); else daemonise and "
               "log to syslog");
  app.add_option("--ready-file", options.ready_file,
                 "Write 'ready' and the TCP ports to this file once listening");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  LogLevel level = LogLevel::info;
  gk::service::parse_log_level(log_level_text, &level);

  int ready_fd = -1;
  if (!foreground && daemonize(&ready_fd) != 0) {
    fmt::print(stderr, "glovekitd: cannot daemonise: {}\n", std::strerror(errno));
    return 1;
  }
  gk::service::log_configure(level, !foreground);

  // SIGTERM/SIGINT arrive through a signalfd in the loop; blocked before any thread exists so
  // that none of the library's threads takes them. SIGPIPE: sends use MSG_NOSIGNAL, but a
  // broken pipe must never kill the service.
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGTERM);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);
  ::signal(SIGPIPE, SIG_IGN);
  int signal_fd = ::signalfd(-1, &mask, SFD_CLOEXEC | SFD_NONBLOCK);

  // The library's informational lines (each link opened, started, stopped) only at debug: the
  // service logs what matters of them itself.
  gk_log_level lib_level = level == LogLevel::debug   ? GK_LOG_LEVEL_DEBUG
                           : level == LogLevel::error ? GK_LOG_LEVEL_ERROR
                                                      : GK_LOG_LEVEL_WARNING;
  gk_init_options init = GK_INIT_OPTIONS_INIT;
  init.log_level = lib_level;
  gk_set_log_callback(library_log, lib_level, nullptr);
  if (gk_init(&init) != GK_OK) {
    fmt::print(stderr, "glovekitd: gk_init: {}\n", gk_last_error_message());
    return 1;
  }
  int code = 1;
  {
    gk::service::Server server(options);
    std::string error = server.start(signal_fd);
    if (ready_fd >= 0) {
      std::string reply = error.empty() ? std::string("ok") : error;
      ssize_t n = ::write(ready_fd, reply.data(), reply.size());
      (void)n;  // the parent is gone: nothing to tell
      ::close(ready_fd);
    }
    if (!error.empty()) {
      gk::service::logf(LogLevel::error, "{}", error);
    } else {
      code = server.run();
    }
  }
  gk_shutdown();
  return code;
}
