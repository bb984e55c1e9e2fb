// SPDX-License-Identifier: Apache-2.0
#include "device/discover.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <list>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "transport/serial_stream.hpp"
#include "util/clock.hpp"
#include "util/error.hpp"
#include "util/log.hpp"

#if defined(_WIN32)
#ifndef NOMINMAX
#define NOMINMAX  // std::min/std::max, not the macros
#endif
#include <windows.h>
#else
#include <glob.h>
#include <limits.h>
#include <stdlib.h>
#endif

namespace gk::device {
namespace {

#if defined(_WIN32)
constexpr char kPortListSeparator = ';';
#else
constexpr char kPortListSeparator = ':';
#endif

// Tokens of the probe's commands: fixed, since a probe is the only host on its port.
constexpr std::uint16_t kProbeInfoToken = 0xD15C;
constexpr std::uint16_t kProbeStopToken = 0xD15D;
// How long the probe waits for the ACK of the CMD_STOP it sends to a streaming glove.
constexpr std::int64_t kStopWaitNs = 150'000'000;
// What discover_serial_gloves() allows beyond the probes' own timeouts for open() and start-up.
constexpr std::chrono::milliseconds kDiscoverySlack{500};

// Two names of one port (a /dev/serial/by-id link and its node) give one key.
std::string device_key(const std::string &path);

#if !defined(_WIN32)
// Paths matching a glob pattern, sorted (glob's order); none when nothing matches.
std::vector<std::string> glob_paths(const char *pattern) {
  std::vector<std::string> out;
  glob_t g{};
  if (::glob(pattern, 0, nullptr, &g) == 0) {
    for (std::size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
  }
  ::globfree(&g);
  return out;
}

// The device a path names after following links, for dropping a second name of one port.
std::string canonical_path(const std::string &path) {
  char resolved[PATH_MAX];
  if (::realpath(path.c_str(), resolved) == nullptr) return path;
  return resolved;
}

std::string device_key(const std::string &path) { return canonical_path(path); }
#else
std::string device_key(const std::string &path) { return path; }
#endif

bool is_bluetooth_rfcomm(const std::string &path) {
  return path.find("rfcomm") != std::string::npos;
}

// Percent-encodes what would end or change the path part of a URI (uri.cpp decodes it back).
std::string uri_path(const std::string &path) {
  std::string out;
  for (const char c : path) {
    const auto u = static_cast<unsigned char>(c);
    const bool plain = (u >= 'a' && u <= 'z') || (u >= 'A' && u <= 'Z') || (u >= '0' && u <= '9') ||
                       std::strchr("/-_.~:\\", c) != nullptr;
    if (plain) {
      out += c;
    } else {
      out += fmt::format("%{:02X}", u);
    }
  }
  return out;
}

// Why probe threads are kept on a registry rather than detached or cancelled: the probe's open()
// already uses O_NONBLOCK (serial_posix.cpp), so a tty waiting for carrier returns at once; what
// can still hold a thread in open() is a driver that sleeps there regardless (rfcomm paging an
// absent Bluetooth glove on kernels that connect inside open(), a USB adapter being reset, a
// path on a hung network file system), and nothing portable gets a thread out of that:
// pthread_cancel() unwinding through C++ frames is not defined, and a signal to interrupt the
// call needs a handler, which belongs to the application, not to a library. So the thread
// cannot be bounded by force; what it does and how many there are can be:
// - one probe per port at most: a port whose probe from an earlier discovery is still inside
//   open() is not probed again, so repeated gk_enumerate_devices() on a hung port do not pile
//   up threads;
// - an abandoned probe is quiet: when its open() returns it closes the port without sending a
//   byte or logging a line (no user log callback after the call that started it returned);
// - every probe thread that finished is joined before discover_serial_gloves() returns, and the
//   abandoned ones by the next discovery or by gk_shutdown() (wait_for_probes(), bounded);
// - the registry is never destroyed (leaked on purpose), and a probe's own state is shared with
//   its thread, so a thread still inside open() at exit() finds nothing freed under it.
struct Probe {
  std::string path;
  std::string key;  // device_key(path)
  std::atomic<bool> abandoned{false};
  bool done = false;                  // under Registry::mutex
  std::optional<ProbedGlove> result;  // under Registry::mutex, once done
  std::thread thread;                 // joined by whoever takes it off the registry
};

struct Registry {
  std::mutex mutex;
  std::condition_variable done_cv;
  std::list<std::shared_ptr<Probe>> probes;  // started and not joined yet
};

Registry &registry() {
  static Registry *const r = new Registry();  // never destroyed: see above
  return *r;
}

// Takes the finished probes off the registry, for joining outside the lock. Caller holds the
// registry's mutex.
std::vector<std::shared_ptr<Probe>> take_finished_locked(Registry &r) {
  std::vector<std::shared_ptr<Probe>> finished;
  for (auto it = r.probes.begin(); it != r.probes.end();) {
    if ((*it)->done) {
      finished.push_back(std::move(*it));
      it = r.probes.erase(it);
    } else {
      ++it;
    }
  }
  return finished;
}

void join_all(const std::vector<std::shared_ptr<Probe>> &probes) {
  // done was set as the thread's last step under the mutex: each join returns at once.
  for (const auto &p : probes) {
    if (p->thread.joinable()) p->thread.join();
  }
}

bool send_command(transport::ByteStream &stream, gk_proto_packet_type type, std::uint16_t token) {
  gk_proto_packet packet{};
  packet.type = type;
  packet.body.cmd.token = token;
  std::uint8_t frame[GK_PROTO_MAX_FRAME_BYTES];
  std::size_t len = 0;
  if (gk_proto_encode(frame, sizeof frame, &len, &packet) != GK_PROTO_OK) return false;
  return stream.write({frame, len}).status == transport::IoStatus::Ok;
}

}  // namespace

std::vector<std::string> split_port_list(std::string_view text, char separator) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find(separator, start);
    if (end == std::string_view::npos) end = text.size();
    std::string item(text.substr(start, end - start));
    if (!item.empty() && std::find(out.begin(), out.end(), item) == out.end()) {
      out.push_back(std::move(item));
    }
    start = end + 1;
  }
  return out;
}

SerialProbeOptions probe_options_from_environment() {
  SerialProbeOptions options;
  if (const char *ports = std::getenv("GLOVEKIT_SERIAL_PORTS")) {
    options.extra_ports = split_port_list(ports, kPortListSeparator);
  }
  if (const char *ms = std::getenv("GLOVEKIT_SERIAL_PROBE_MS")) {
    char *end = nullptr;
    const long value = std::strtol(ms, &end, 10);
    if (end == ms || *end != '\0' || value < 10 || value > 10'000) {
      util::log_warning(
          "GLOVEKIT_SERIAL_PROBE_MS='{}' is not a number of milliseconds in 10..10000; probing "
          "serial ports with the default {} ms",
          ms, options.timeout.count());
    } else {
      options.timeout = std::chrono::milliseconds(value);
    }
  }
  return options;
}

// The one place that knows each platform's serial port names.
std::vector<std::string> serial_port_candidates() {
  std::vector<std::string> found;
#if defined(_WIN32)
  // QueryDosDevice(NULL) lists every DOS device name; the serial ports are COM1..COM255 (USB
  // CDC, FTDI and Bluetooth SPP ports alike). The buffer grows until the list fits.
  std::vector<char> names(64 * 1024);
  for (;;) {
    const DWORD n = ::QueryDosDeviceA(nullptr, names.data(), static_cast<DWORD>(names.size()));
    if (n != 0) break;
    if (::GetLastError() != ERROR_INSUFFICIENT_BUFFER || names.size() >= (16u << 20)) {
      util::log_debug("discovery: QueryDosDevice failed ({}); no COM ports listed",
                      ::GetLastError());
      return found;
    }
    names.resize(names.size() * 2);
  }
  for (const char *p = names.data(); *p != '\0'; p += std::strlen(p) + 1) {
    const std::string name(p);
    if (name.size() > 3 && name.compare(0, 3, "COM") == 0 &&
        std::all_of(name.begin() + 3, name.end(), [](char c) { return c >= '0' && c <= '9'; })) {
      found.push_back(name);
    }
  }
  std::sort(found.begin(), found.end(), [](const std::string &a, const std::string &b) {
    return a.size() != b.size() ? a.size() < b.size() : a < b;  // COM2 before COM10
  });
#else
#if defined(__APPLE__)
  const char *const patterns[] = {"/dev/cu.*"};
#else
  const char *const patterns[] = {"/dev/serial/by-id/*", "/dev/rfcomm*", "/dev/ttyUSB*",
                                  "/dev/ttyACM*"};
#endif
  std::set<std::string> devices;  // device_key()s already listed
  for (const char *pattern : patterns) {
    for (std::string &path : glob_paths(pattern)) {
      // The Mac's own SPP server port never has a glove behind it.
      if (path.find("Bluetooth-Incoming-Port") != std::string::npos) continue;
      if (devices.insert(device_key(path)).second) found.push_back(std::move(path));
    }
  }
#endif
  return found;
}

std::optional<ProbedGlove> probe_serial_port(const std::string &path, std::uint32_t baud,
                                             std::chrono::milliseconds timeout,
                                             const PortOpener &open,
                                             const std::atomic<bool> *abandoned) {
  const auto given_up = [abandoned] { return abandoned != nullptr && abandoned->load(); };
  transport::SerialOptions serial_options;
  serial_options.baud = baud;
  serial_options.write_timeout = timeout;
  std::unique_ptr<transport::ByteStream> stream;
  try {
    stream =
        open ? open(path, serial_options) : transport::SerialStream::open(path, serial_options);
  } catch (const util::Error &e) {
    // Missing, busy, refused, not a tty: none of these is a glove we could open now.
    if (!given_up()) util::log_debug("discovery: skipping {}: {}", path, e.what());
    return std::nullopt;
  }
  // The discovery that started this probe returned while open() was inside the driver: the port
  // is released at once (it holds an flock) and nothing is sent to what is behind it.
  if (given_up() || !stream) return std::nullopt;
  if (!send_command(*stream, GK_PROTO_PKT_CMD_GET_INFO, kProbeInfoToken)) {
    util::log_debug("discovery: {} at {} baud: cannot send GET_INFO: {}", path, baud,
                    stream->error_message());
    return std::nullopt;
  }
  gk_proto_decoder decoder;
  gk_proto_decoder_init(&decoder);
  gk_proto_packet packet;
  std::uint8_t buffer[2048];
  std::optional<ProbedGlove> found;
  bool streaming = false;  // the hello said so, or sample frames came
  bool stop_sent = false;
  bool stop_acked = false;
  std::int64_t deadline = util::now_ns() + std::chrono::nanoseconds(timeout).count();
  // Reads until the hello (and, for a streaming glove, the ACK of our STOP) or the deadline.
  while (!found || (stop_sent && !stop_acked)) {
    if (given_up()) return std::nullopt;
    const std::int64_t left = deadline - util::now_ns();
    if (left <= 0) break;
    const transport::IoResult r = stream->read(buffer, std::chrono::nanoseconds(left));
    if (r.status == transport::IoStatus::Timeout) break;
    if (r.status != transport::IoStatus::Ok) {
      util::log_debug("discovery: {} at {} baud: {}", path, baud, stream->error_message());
      break;
    }
    const std::uint8_t *p = buffer;
    std::size_t n = r.bytes;
    while (gk_proto_decoder_next(&decoder, &p, &n, &packet)) {
      switch (packet.type) {
        case GK_PROTO_PKT_DEVICE_INFO:
          if (!found) {
            found = ProbedGlove{path, baud, packet.body.device_info, std::nullopt};
            streaming = streaming || (packet.body.device_info.flags & GK_PROTO_INFO_STREAMING) != 0;
          }
          break;
        case GK_PROTO_PKT_RAW_SAMPLES:
        case GK_PROTO_PKT_COMPACT_SAMPLES:
          streaming = true;
          break;
        case GK_PROTO_PKT_ACK:
          stop_acked = stop_acked || packet.body.ack.token == kProbeStopToken;
          break;
        case GK_PROTO_PKT_UNKNOWN:
          // A valid frame of another major version: a glove, but not one this SDK can drive.
          if (!found && packet.body.unknown.version != GK_PROTO_VERSION_MAJOR) {
            found = ProbedGlove{path, baud, gk_proto_device_info{}, packet.body.unknown.version};
          }
          break;
        default:
          break;
      }
    }
    if (found && streaming && !stop_sent && !found->foreign_major) {
      // We hold the port exclusively, so nobody reads this stream: leave the glove quiet, as
      // Device::open expects to find it. No sample frame follows the ACK (docs/protocol.md).
      if (!send_command(*stream, GK_PROTO_PKT_CMD_STOP, kProbeStopToken)) {
        util::log_debug("discovery: {}: cannot send STOP: {}", path, stream->error_message());
        break;
      }
      stop_sent = true;
      deadline = std::max(deadline, util::now_ns() + kStopWaitNs);
    }
  }
  if (stop_sent && !stop_acked) {
    util::log_debug("discovery: {}: the glove did not acknowledge STOP", path);
  }
  if (!found) {
    util::log_debug("discovery: {} at {} baud: no GloveKit hello within {} ms", path, baud,
                    timeout.count());
  }
  return found;
}

std::vector<ProbedGlove> discover_serial_gloves(const SerialProbeOptions &options) {
  // The extra ports first, then the platform's; one probe per device however it is named.
  std::vector<std::string> names = options.extra_ports;
  if (options.platform_ports) {
    for (std::string &p : serial_port_candidates()) names.push_back(std::move(p));
  }
  std::vector<std::string> ports;
  std::set<std::string> devices;
  for (std::string &p : names) {
    if (devices.insert(device_key(p)).second) ports.push_back(std::move(p));
  }
  if (ports.empty() || options.bauds.empty()) return {};

  Registry &r = registry();
  std::vector<std::shared_ptr<Probe>> mine;  // one per port probed now, in candidate order
  std::vector<std::string> skipped;          // ports an earlier probe is still opening
  std::size_t max_attempts = 0;
  {
    std::unique_lock lock(r.mutex);
    std::vector<std::shared_ptr<Probe>> finished = take_finished_locked(r);
    for (std::string &path : ports) {
      const std::string key = device_key(path);
      const bool busy = std::any_of(r.probes.begin(), r.probes.end(),
                                    [&](const auto &p) { return p->key == key; });
      if (busy) {
        skipped.push_back(std::move(path));
        continue;
      }
      std::vector<std::uint32_t> bauds = options.bauds;
      if (is_bluetooth_rfcomm(path)) bauds.resize(1);
      max_attempts = std::max(max_attempts, bauds.size());
      auto probe = std::make_shared<Probe>();
      probe->path = std::move(path);
      probe->key = key;
      // The thread holds its own reference to its probe, and the registry it reports to is
      // never destroyed: nothing it touches can go away under it.
      probe->thread = std::thread(
          [probe, bauds = std::move(bauds), timeout = options.timeout, open = options.open] {
            std::optional<ProbedGlove> glove;
            try {
              for (const std::uint32_t baud : bauds) {
                glove = probe_serial_port(probe->path, baud, timeout, open, &probe->abandoned);
                if (glove || probe->abandoned.load()) break;
              }
            } catch (const std::exception &e) {
              if (!probe->abandoned.load()) {
                util::log_debug("discovery: {}: {}", probe->path, e.what());
              }
            }
            Registry &reg = registry();
            std::lock_guard done_lock(reg.mutex);
            probe->result = std::move(glove);
            probe->done = true;
            reg.done_cv.notify_all();
          });
      r.probes.push_back(probe);
      mine.push_back(std::move(probe));
    }
    lock.unlock();
    join_all(finished);
  }
  // Logged outside the lock: a log callback may do anything, discovery included.
  for (const std::string &path : skipped) {
    util::log_debug(
        "discovery: {}: the probe of an earlier discovery is still opening it; not probed again",
        path);
  }

  const auto deadline = std::chrono::steady_clock::now() +
                        options.timeout * static_cast<long>(max_attempts) + kDiscoverySlack;
  std::vector<ProbedGlove> gloves;
  std::vector<std::shared_ptr<Probe>> finished;
  std::size_t stuck = 0;
  {
    std::unique_lock lock(r.mutex);
    const auto all_done = [&] {
      return std::all_of(mine.begin(), mine.end(), [](const auto &p) { return p->done; });
    };
    r.done_cv.wait_until(lock, deadline, all_done);
    for (const auto &p : mine) {
      if (!p->done) {
        p->abandoned.store(true);  // stays on the registry
        ++stuck;
        continue;
      }
      if (p->result) gloves.push_back(std::move(*p->result));
      r.probes.remove(p);
      finished.push_back(p);
    }
  }
  join_all(finished);
  if (stuck > 0) {
    util::log_debug(
        "discovery: {} of {} serial ports did not finish in time and are not listed (their "
        "probes end by themselves when open() returns)",
        stuck, mine.size());
  }
  return gloves;
}

std::size_t wait_for_probes(std::chrono::milliseconds bound) {
  Registry &r = registry();
  std::unique_lock lock(r.mutex);
  // An abandoned probe must not be waited on forever, nor may the wait end before a probe that
  // is about to finish has: up to the bound, then whatever is left stays on the registry.
  r.done_cv.wait_for(lock, bound, [&] {
    return std::all_of(r.probes.begin(), r.probes.end(), [](const auto &p) { return p->done; });
  });
  std::vector<std::shared_ptr<Probe>> finished = take_finished_locked(r);
  std::string stuck;
  for (const auto &p : r.probes) stuck += (stuck.empty() ? "" : ", ") + p->path;
  const std::size_t left = r.probes.size();
  lock.unlock();
  join_all(finished);
  if (left > 0) {
    util::log_warning(
        "discovery: {} probe thread(s) still inside open() after {} ms ({}); they close their "
        "port and end by themselves when the driver lets them",
        left, bound.count(), stuck);
  }
  return left;
}

std::size_t probes_outstanding() {
  Registry &r = registry();
  std::lock_guard lock(r.mutex);
  return r.probes.size();
}

FoundDevice to_device_info(const ProbedGlove &glove) {
  FoundDevice out;
  out.uri = fmt::format("serial://{}?baud={}", uri_path(glove.path), glove.baud);
  if (glove.foreign_major) {
    out.name = fmt::format("GloveKit glove, protocol v{} (this SDK speaks v{})",
                           *glove.foreign_major, GK_PROTO_VERSION_MAJOR);
  } else {
    const gk_proto_device_info &i = glove.info;
    out.name = fmt::format("GloveKit glove ({}), firmware {}.{}.{}",
                           i.side == GK_PROTO_SIDE_LEFT ? "left" : "right", i.firmware_major,
                           i.firmware_minor, i.firmware_patch);
  }
  out.serial.assign(glove.info.serial, strnlen(glove.info.serial, sizeof glove.info.serial));
  return out;
}

}  // namespace gk::device
