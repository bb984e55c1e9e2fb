// SPDX-License-Identifier: Apache-2.0
#include "device/streams.hpp"

#include <sys/stat.h>

#include <optional>

#include "device/uri.hpp"
#include "transport/hid_stream.hpp"
#include "transport/replay_stream.hpp"
#include "transport/serial_stream.hpp"
#include "util/clock.hpp"
#include "util/error.hpp"

namespace gk::device {
namespace {

std::vector<std::unique_ptr<transport::ByteStream>> open_replay(const Uri &uri) {
  std::string error;
  bool realtime = true;
  if (!check_keys(
          uri,
          {"realtime", "calibration", "calibration_file", "calibration_file2", "pose_calibration"},
          error) ||
      !get_bool(uri, "realtime", true, realtime, error)) {
    util::raise(util::Errc::invalid_argument, "replay://: {}", error);
  }
  if (uri.path.empty()) {
    util::raise(util::Errc::invalid_argument, "replay:// needs a file path: replay://PATH.gkrec");
  }
  struct stat st {};
  if (::stat(uri.path.c_str(), &st) != 0) {
    util::raise(util::Errc::not_found, "replay://{}: no such file", uri.path);
  }
  const std::int64_t anchor = util::now_ns();
  transport::GkrecError gkrec_error;
  auto replays = transport::ReplayStream::open_all(uri.path, realtime, anchor, gkrec_error);
  if (replays.empty()) util::raise(util::Errc::corrupt_data, "{}", gkrec_error.message);
  std::vector<std::unique_ptr<transport::ByteStream>> streams;
  for (auto &s : replays) streams.push_back(std::move(s));
  return streams;
}

// serial://PATH?baud=N&flow=none|rtscts: one glove controller on one port.
std::vector<std::unique_ptr<transport::ByteStream>> open_serial(const Uri &uri) {
  std::string error;
  long long baud = 0;
  if (!check_keys(uri, {"baud", "flow", "mode"}, error) ||
      !get_int(uri, "baud", 1, 100'000'000, 115200, baud, error)) {
    util::raise(util::Errc::invalid_argument, "serial://: {}", error);
  }
  transport::SerialOptions options;
  options.baud = static_cast<std::uint32_t>(baud);
  if (const auto flow = uri.get("flow")) {
    const auto parsed = transport::parse_flow_control(*flow);
    if (!parsed) {
      util::raise(util::Errc::invalid_argument, "serial://: flow={} is not none or rtscts", *flow);
    }
    options.flow = *parsed;
  }
  std::vector<std::unique_ptr<transport::ByteStream>> streams;
  streams.push_back(transport::SerialStream::open(uri.path, options));
  return streams;
}

// hid://VID:PID[/SERIAL]: every GloveKit interface with that USB ID (one per wrist controller),
// or the one with that serial number; hid:// alone is the GloveKit ID (transport/hid_stream.hpp).
std::vector<std::unique_ptr<transport::ByteStream>> open_hid(const Uri &uri) {
  std::string error;
  if (!check_keys(uri, {"mode"}, error)) util::raise(util::Errc::invalid_argument, "{}", error);
  const auto selector = transport::parse_hid_selector(uri.path, error);
  if (!selector) util::raise(util::Errc::invalid_argument, "{}", error);
  std::vector<std::unique_ptr<transport::ByteStream>> streams;
  for (auto &s : transport::open_hid(*selector)) streams.push_back(std::move(s));
  return streams;
}

}  // namespace

std::vector<std::unique_ptr<transport::ByteStream>> open_sim(const std::string &uri);

bool loads_stored_calibration(const std::string &text) {
  std::string error;
  const auto uri = parse_uri(text, error);
  if (!uri) util::raise(util::Errc::invalid_argument, "{}", error);
  if (uri->scheme != "replay") return true;
  // A recording is solved the same on every computer: it replays with the calibration it
  // recorded; this computer's file of the recorded glove is used only when asked for
  // (docs/recording.md, "Calibration records").
  const std::optional<std::string> value = uri->get("calibration");
  if (!value || *value == "recorded" || *value == "none") return false;
  if (*value == "store") return true;
  util::raise(util::Errc::invalid_argument,
              "replay://: calibration={} is not recorded, store or none", *value);
}

gk_proto_mode requested_mode(const std::string &text) {
  std::string error;
  const auto uri = parse_uri(text, error);
  if (!uri) util::raise(util::Errc::invalid_argument, "{}", error);
  const std::optional<std::string> value = uri->get("mode");
  if (!value || *value == "raw") return GK_PROTO_MODE_RAW;
  if (*value == "compact") return GK_PROTO_MODE_COMPACT;
  util::raise(util::Errc::invalid_argument, "{}://: mode={} is not raw or compact", uri->scheme,
              *value);
}

std::vector<std::unique_ptr<transport::ByteStream>> open_streams(const std::string &text) {
  std::string error;
  const auto uri = parse_uri(text, error);
  if (!uri) util::raise(util::Errc::invalid_argument, "{}", error);
  if (uri->scheme == "replay") return open_replay(*uri);
  if (uri->scheme == "sim") return open_sim(text);
  if (uri->scheme == "serial") return open_serial(*uri);
  if (uri->scheme == "hid") return open_hid(*uri);
  util::raise(util::Errc::invalid_argument,
              "unknown device URI scheme '{}://' in '{}' (this build knows sim://, replay://, "
              "serial://, hid://)",
              uri->scheme, text);
}

}  // namespace gk::device
