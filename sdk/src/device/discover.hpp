// SPDX-License-Identifier: Apache-2.0
// Discovery of gloves on serial ports: every candidate port is opened, asked for its DEVICE_INFO
// (docs/protocol.md, CMD_GET_INFO, frozen in every protocol version) and listed when it answers.
// Used by gk_enumerate_devices (device/enumerate.cpp); docs/transports.md "Discovery".
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "device/engine_types.hpp"
#include "glovekit/glovekit.h"
#include "protocol/gk_protocol.h"
#include "transport/byte_stream.hpp"
#include "transport/serial_stream.hpp"

namespace gk::device {

/// How a probe opens a port; throws util::Error when it cannot. transport::SerialStream::open
/// unless a test puts something else in (a port whose open() blocks).
using PortOpener = std::function<std::unique_ptr<transport::ByteStream>(
    const std::string &path, const transport::SerialOptions &options)>;

/// How long gk_shutdown() waits for probe threads still inside a port's open() (see
/// wait_for_probes()).
inline constexpr std::chrono::milliseconds kShutdownProbeWait{2000};

/// How serial ports are probed.
struct SerialProbeOptions {
  /// How long one attempt (one port at one rate) waits for the DEVICE_INFO after sending
  /// CMD_GET_INFO. The protocol promises a reply within 50 ms; Bluetooth SPP adds tens of ms.
  /// Default 300 ms; GLOVEKIT_SERIAL_PROBE_MS overrides it (10..10000).
  std::chrono::milliseconds timeout{300};
  /// Rates tried in order until one gets a hello: the default SPP rate, then the fastest
  /// module's. A Bluetooth rfcomm port is tried once: its rate is the module's, not the host's.
  std::vector<std::uint32_t> bauds{115200, 921600};
  /// Extra ports probed first (GLOVEKIT_SERIAL_PORTS); they are probed even when they do not
  /// look like serial ports by name.
  std::vector<std::string> extra_ports;
  /// Whether the platform's usual serial ports are probed as well (serial_port_candidates()).
  bool platform_ports = true;
  /// Opens each port; empty: transport::SerialStream::open.
  PortOpener open;
};

/// The probe options of the environment: GLOVEKIT_SERIAL_PORTS (paths separated by ':' on POSIX,
/// ';' on Windows) and GLOVEKIT_SERIAL_PROBE_MS. A malformed GLOVEKIT_SERIAL_PROBE_MS is logged
/// as a warning and the default kept: discovery never fails for it.
SerialProbeOptions probe_options_from_environment();

/// Splits a GLOVEKIT_SERIAL_PORTS value at @p separator, dropping empty entries and repeats.
std::vector<std::string> split_port_list(std::string_view text, char separator);

/// The port paths worth probing on this platform, without repeats: on Linux /dev/serial/by-id/*
/// (stable names, listed first so that they win), /dev/rfcomm*, /dev/ttyUSB*, /dev/ttyACM*; on
/// macOS /dev/cu.* (not the Mac's own Bluetooth-Incoming-Port); on Windows the COM ports that
/// QueryDosDevice lists. Two names of one device (a by-id link and its ttyUSB node) are listed
/// once, under the first name.
std::vector<std::string> serial_port_candidates();

/// What a port answered.
struct ProbedGlove {
  std::string path;
  std::uint32_t baud = 0;
  gk_proto_device_info info{};
  /// Set when the port answered with a valid frame of another protocol major version: the info
  /// is then empty and this is the version the glove speaks.
  std::optional<std::uint8_t> foreign_major;
};

/// Opens @p path at @p baud, sends CMD_GET_INFO and waits up to @p timeout for a DEVICE_INFO
/// (the reply or the boot hello). Sends CMD_STOP before closing if the glove was streaming, so
/// that probing never leaves it streaming. nullopt for no answer; a missing, busy or
/// permission-denied port is nullopt too (logged at debug level), never an exception. @p open:
/// as SerialProbeOptions::open. Once @p abandoned is set (its discovery gave up on it) the probe
/// says nothing more, to the port or the log: when its open() returns it closes the port at once
/// and returns nullopt.
std::optional<ProbedGlove> probe_serial_port(const std::string &path, std::uint32_t baud,
                                             std::chrono::milliseconds timeout,
                                             const PortOpener &open = {},
                                             const std::atomic<bool> *abandoned = nullptr);

/// Probes every port of @p options in parallel (one thread per port, its rates in turn) and
/// returns the gloves found, in candidate order. Returns within about
/// bauds × timeout + 500 ms even when a port's open() hangs: that probe is abandoned (not
/// listed, and quiet from then on), kept on a process-wide registry until its open() returns,
/// and its port is not probed again by a later call while it is still inside (one probe thread
/// per port at most, however often discovery runs). Every other probe thread has ended when
/// this returns.
std::vector<ProbedGlove> discover_serial_gloves(const SerialProbeOptions &options);

/// Waits up to @p bound for the abandoned probe threads to end and joins those that did;
/// returns how many are still inside an open() (logged as a warning, naming their ports). The
/// last gk_shutdown() calls it with kShutdownProbeWait, so that in every case but a port whose
/// driver holds open() longer than that, no GloveKit thread is left once it returns.
std::size_t wait_for_probes(std::chrono::milliseconds bound);

/// Probe threads not joined yet (abandoned ones inside an open()); for tests and logs.
std::size_t probes_outstanding();

/// The enumeration entry of a probed glove: uri serial://PATH?baud=N, a name such as
/// "GloveKit glove (right), firmware 1.2.3", the serial number from its hello.
FoundDevice to_device_info(const ProbedGlove &glove);

}  // namespace gk::device
