// SPDX-License-Identifier: Apache-2.0
// The calibration of a replayed recording (docs/recording.md, "Calibration records"): by default
// the recording's own, in force at its first frame and changed at the frames the live run changed
// it at; calibration_file= overrides a glove's; calibration=none (nominal) and calibration=store
// (this computer's files, loaded by Device::from_streams) ignore it; pose_calibration=none drops
// every pose calibration (the poses are then found again, `glovekit solve --recalibrate`).
#include <fmt/format.h>

#include <algorithm>

#include "device/device.hpp"
#include "device/recorded_calibration.hpp"
#include "device/uri.hpp"
#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::device {
namespace {

const char *side_word(gk_side side) { return side == GK_SIDE_LEFT ? "left" : "right"; }

void append(std::string &text, const std::string &line) {
  if (!text.empty()) text += '\n';
  text += line;
}

}  // namespace

bool is_replay_uri(const std::string &uri) { return uri.rfind("replay://", 0) == 0; }

void Device::use_replay_calibration(const std::string &text) {
  std::string error;
  const std::optional<Uri> uri = parse_uri(text, error);
  if (!uri) util::raise(util::Errc::invalid_argument, "{}", error);
  const std::string mode = uri->get("calibration").value_or("recorded");
  const std::string pose_mode = uri->get("pose_calibration").value_or("recorded");
  if (pose_mode != "recorded" && pose_mode != "none") {
    util::raise(util::Errc::invalid_argument,
                "replay://: pose_calibration={} is not recorded or none", pose_mode);
  }
  const bool keep_pose = pose_mode == "recorded";

  // Per link: what is in force at its first frame (nullopt: as opened) and its later changes.
  const std::size_t n = links_.size();
  std::vector<std::optional<RecordedCalibration>> initial(n);
  std::vector<std::vector<RecordedCalibration>> later(n);
  std::vector<std::string> warnings(n);
  std::vector<std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE>> nominal(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u)
      nominal[i][u] = links_[i]->nominal_calibration(u);
  }
  auto nominal_of = [&](std::size_t i) {
    RecordedCalibration rc;
    rc.units = nominal[i];
    return rc;
  };

  if (mode == "recorded") {
    transport::GkrecReader reader;
    transport::GkrecError open_error;
    // ReplayStream::open_all read this file a moment ago; a file changed meanwhile is refused.
    if (!reader.open(uri->path, open_error)) {
      util::raise(util::Errc::corrupt_data, "{}", open_error.message);
    }
    std::vector<bool> damaged(n, false);
    std::size_t taken = 0;
    transport::GkrecReader::Record record;
    while (reader.next(record)) {
      if (record.kind != transport::GkrecKind::Calibration || record.link >= n) continue;
      const std::size_t i = record.link;
      if (damaged[i]) continue;
      Link &link = *links_[i];
      const std::string where = fmt::format(
          "replay://{}: link {} ({} glove '{}'): calibration record {} (byte offset {})", uri->path,
          i, side_word(link.side()), link.info().serial, record.index, record.offset);
      std::string why;
      std::optional<RecordedCalibration> rc;
      if (record.damaged) {
        why = "its CRC-32C does not match: the record is damaged";
      } else if (++taken > kMaxRecordedCalibrations) {
        if (taken == kMaxRecordedCalibrations + 1) {
          util::log_warning(
              "replay://{}: more than {} calibration records; the later ones are "
              "not applied",
              uri->path, kMaxRecordedCalibrations);
        }
        continue;
      } else {
        rc = decode_recorded_calibration(record.data, recorded_glove(link), why);
      }
      if (!rc) {
        // Never silently: the link replays on its glove's nominal calibration from its first
        // frame, and what was recorded after the damage is not used either (it changed what the
        // damaged record held).
        const std::string message = fmt::format(
            "{}: {}; the {} glove replays on its nominal calibration (no sensor or "
            "pose calibration) from its first frame",
            where, why, side_word(link.side()));
        util::log_warning("{}", message);
        append(warnings[i], message);
        damaged[i] = true;
        initial[i] = nominal_of(i);
        later[i].clear();
        continue;
      }
      if (rc->frames_before > 0 && !initial[i]) {
        util::log_warning(
            "{}: the recording began while the glove streamed (after {} frames): the orientation "
            "filters' state at its start is not in the file, so the first poses of this replay "
            "differ from the live run's until the filters settle (docs/recording.md)",
            where, rc->frames_before);
      }
      if (!initial[i] || rc->first_frame <= 1) {
        // In force at the first frame: a later record for the same frame adds to it.
        if (!initial[i]) initial[i] = nominal_of(i);
        RecordedCalibration &in = *initial[i];
        if (rc->changed & RecordedCalibration::kSensor) {
          in.units = rc->units;
          in.calibrated = rc->calibrated;
          in.sensor_source = rc->sensor_source;
        }
        if (rc->changed & RecordedCalibration::kPose) {
          in.pose = rc->pose;
          in.pose_source = rc->pose_source;
        }
        continue;
      }
      later[i].push_back(std::move(*rc));
    }
  } else if (mode != "none" && mode != "store") {
    util::raise(util::Errc::invalid_argument,
                "replay://: calibration={} is not recorded, store or none", mode);
  }

  // calibration_file=: a calibration JSON as the store writes it, for the glove it names.
  for (const char *key : {"calibration_file", "calibration_file2"}) {
    const std::optional<std::string> path = uri->get(key);
    if (!path) continue;
    std::string why;
    std::optional<RecordedCalibration> from_file;
    std::size_t match = n;
    std::string gloves;
    for (std::size_t i = 0; i < n && match == n; ++i) {
      const Link &link = *links_[i];
      append(gloves, fmt::format("'{}' ({} side)", link.info().serial, side_word(link.side())));
      std::string link_why;
      from_file = calibration_from_file(*path, recorded_glove(link), nominal[i], link_why);
      if (from_file) {
        match = i;
      } else if (why.empty() || link_why.find("another") == std::string::npos) {
        why = link_why;
      }
    }
    if (match == n) {
      util::raise(util::Errc::invalid_argument,
                  "replay://: {}={}: not used: {} (the recording's gloves: {})", key, *path, why,
                  gloves);
    }
    initial[match] = std::move(*from_file);
    later[match].clear();
    warnings[match].clear();
    util::log_info("{}: calibration from {} instead of the recording's", links_[match]->describe(),
                   *path);
  }

  std::lock_guard lock(runs_.mutex());
  for (std::size_t i = 0; i < n; ++i) {
    Link &link = *links_[i];
    CalibrationKeeper::StoredSide &st = keeper_.side(link.side());
    if (!keep_pose) {
      if (initial[i]) initial[i]->pose.reset();
      for (RecordedCalibration &rc : later[i]) {
        rc.changed &= static_cast<std::uint8_t>(~RecordedCalibration::kPose);
        rc.pose.reset();
      }
      std::erase_if(later[i], [](const RecordedCalibration &rc) { return rc.changed == 0; });
      poses_.clear_calibration(link.side());
      st.pose_source = CalibrationSource::factory;
    }
    if (initial[i]) {
      const RecordedCalibration &in = *initial[i];
      link.replace_calibration(in.units, in.calibrated);
      if (in.pose) {
        poses_.set_calibration(link.side(), *in.pose);
        // A calibration file's lengths come with its pose (docs/body-model.md).
        keeper_.restore_body(link.side(), in.measurements, in.geometry,
                             fmt::format("the {} glove's calibration file", side_word(link.side())),
                             warnings[i]);
      } else {
        poses_.clear_calibration(link.side());
      }
      st.source = in.sensor_source;
      st.pose_source = in.pose ? in.pose_source : CalibrationSource::factory;
      st.unsaved = false;
    }
    if (!warnings[i].empty()) st.message = warnings[i];
    link.set_recorded_calibrations(std::move(later[i]));
  }
  keeper_.publish_sources();
}

}  // namespace gk::device
