// SPDX-License-Identifier: Apache-2.0
// A real glovekitd for the client tests: started on a private socket and configuration directory,
// stopped (SIGTERM) and started again on the same socket; never the user's own service.
#pragma once

#include <glovekit/glovekit.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char **environ;

namespace gk::test {

class ServiceProcess {
 public:
  /// A directory of its own under the system's temporary directory (socket paths are short).
  ServiceProcess() {
    char pattern[] = "/tmp/gksvc-XXXXXX";
    dir_ = ::mkdtemp(pattern);
    std::filesystem::create_directories(dir_ + "/config");
    std::filesystem::create_directories(dir_ + "/run/glovekit");
    std::filesystem::permissions(dir_ + "/run/glovekit", std::filesystem::perms::owner_all);
  }
  ~ServiceProcess() {
    stop();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  ServiceProcess(const ServiceProcess &) = delete;
  ServiceProcess &operator=(const ServiceProcess &) = delete;

  const std::string &dir() const { return dir_; }
  /// The default socket of XDG_RUNTIME_DIR=runtime_dir() (docs/transports.md, "service://").
  std::string socket_path() const { return runtime_dir() + "/glovekit/service.sock"; }
  std::string runtime_dir() const { return dir_ + "/run"; }
  std::string uri() const { return "service://?socket=" + socket_path(); }
  std::string config_dir() const { return dir_ + "/config"; }
  /// The TCP port of the first --listen (after start() with listen = true).
  unsigned tcp_port() const { return tcp_port_; }

  /// Starts glovekitd on @p device and waits until it listens; false (with why) if it did not.
  bool start(const std::string &device = "sim://", bool listen = false, std::string *why = nullptr,
             const std::vector<std::string> &extra = {}) {
    const std::string ready = dir_ + "/ready";
    std::filesystem::remove(ready);
    std::vector<std::string> args = {GK_TEST_GLOVEKITD, "--foreground", "--device",     device,
                                     "--socket",        socket_path(),  "--ready-file", ready,
                                     "--log-level",     "warning"};
    args.insert(args.end(), extra.begin(), extra.end());
    if (listen) {
      args.insert(args.end(), {"--listen", "127.0.0.1:0", "--token-file", dir_ + "/token"});
    }
    std::vector<char *> argv;
    for (auto &a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_text = {"GLOVEKIT_CONFIG_DIR=" + config_dir()};
    for (char **e = environ; *e != nullptr; ++e) {
      if (std::string(*e).rfind("GLOVEKIT_CONFIG_DIR=", 0) != 0) env_text.emplace_back(*e);
    }
    std::vector<char *> envp;
    for (auto &e : env_text) envp.push_back(e.data());
    envp.push_back(nullptr);
    if (::posix_spawn(&pid_, GK_TEST_GLOVEKITD, nullptr, nullptr, argv.data(), envp.data()) != 0) {
      if (why) *why = "posix_spawn failed";
      pid_ = -1;
      return false;
    }
    for (int i = 0; i < 3000; ++i) {  // up to 30 s (a sanitizer build on a loaded machine is slow)
      std::ifstream in(ready);
      std::string word;
      if (in >> word) {
        if (word == "ready") {
          in >> tcp_port_;
          return true;
        }
      }
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        if (why) *why = "glovekitd exited";
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (why) *why = "glovekitd did not get ready within 30 s";
    return false;
  }

  /// SIGTERM and wait for it to exit; its exit status (-1 if it was not running).
  int stop() {
    if (pid_ <= 0) return -1;
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

 private:
  std::string dir_;
  pid_t pid_ = -1;
  unsigned tcp_port_ = 0;
};

}  // namespace gk::test
