// SPDX-License-Identifier: Apache-2.0
// Calibration runs of every kind (calibration_runs.hpp); moved from device.cpp as they were.
#include "device/calibration_runs.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>

#include "device/device_copy.hpp"
#include "device/link_detail.hpp"
#include "store/calibration_store.hpp"
#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::device {
using namespace detail;  // device/link_detail.hpp

const Link *CalibrationRuns::link(gk_side side) const {
  for (const auto &l : links_) {
    if (l->side() == side) return l.get();
  }
  return nullptr;
}

void CalibrationRuns::start(CalibrationKind kind, const CalibrationOptions &options) {
  std::lock_guard lock(mutex_);
  if (sensor_run_ != CalibrationKind::none || poses_.calibration_running()) {
    util::raise(util::Errc::bad_state, "a calibration is already running (finish or cancel it)");
  }
  // The messages name the C API's flags and kinds: that is what the caller passed.
  if (options.factory && kind != CalibrationKind::sensors) {
    util::raise(util::Errc::invalid_argument,
                "GK_CALIBRATION_FLAG_FACTORY applies to GK_CALIBRATION_SENSORS only");
  }
  if (kind == CalibrationKind::pose) {
    poses_.calibration_start(options.auto_finish);
    return;
  }
  if (options.auto_finish) {
    util::raise(util::Errc::invalid_argument,
                "GK_CALIBRATION_FLAG_AUTO_FINISH applies to GK_CALIBRATION_POSE only");
  }
  if (kind != CalibrationKind::sensors && kind != CalibrationKind::gyro_bias) {
    util::raise(util::Errc::invalid_argument, "calibration kind {} is not one to run",
                static_cast<std::uint32_t>(kind));
  }
  const bool factory = options.factory;
  if (factory) {
    for (const auto &link : links_) {
      if (link->answers_commands()) continue;
      util::raise(util::Errc::bad_state,
                  "{}: a factory calibration is written into the glove's flash, and this glove "
                  "takes no commands (a recording)",
                  link->describe());
    }
  }
  if ((!links_.empty() && links_.front()->is_feed())) {
    util::raise(util::Errc::bad_state,
                "a feed:// device takes calibrated samples: sensor calibration is for gloves");
  }
  for (const auto &link : links_) {
    if (!link->compact()) continue;
    util::raise(util::Errc::bad_state,
                "{}: the {} glove streams compact frames (mode=compact: orientations fused on the "
                "glove), which carry no raw samples; {} calibration needs them: open the glove "
                "without mode=compact (docs/transports.md, \"Compact mode\")",
                link->describe(), side_name(link->side()),
                kind == CalibrationKind::sensors ? "sensor" : "gyro-bias");
  }
  factory_run_ = factory;
  for (auto &link : links_) {
    link->calibrator().start(kind, link->info().sample_rate_hz);
    link->set_sensor_cue(kind == CalibrationKind::sensors ? GK_PROTO_CUE_SENSOR_SWEEP
                                                          : GK_PROTO_CUE_KEEP_STILL);
  }
  sensor_run_ = kind;
  util::log_info("{} calibration started", factory                            ? "factory sensor"
                                           : kind == CalibrationKind::sensors ? "sensor"
                                                                              : "gyro bias");
}

CalibrationStatus CalibrationRuns::status(gk_side side) const {
  if (poses_.calibration_running()) return poses_.calibration_status(side);
  CalibrationStatus out;
  out.side = side;
  const Link *l = link(side);
  if (l != nullptr) l->calibrator().status(out);
  return out;
}

UnitCalibrationDetail CalibrationRuns::unit_detail(gk_side side, std::size_t segment) const {
  UnitCalibrationDetail out;
  out.side = side;
  out.segment = segment;
  const Link *l = link(side);
  if (l == nullptr) return out;
  l->calibrator().unit_detail(segment, out);
  if (poses_.calibration_running()) {
    // The holds are whole-side events: the unit's live figures are its side's.
    const CalibrationStatus st = poses_.calibration_status(side);
    out.kind = CalibrationKind::pose;
    out.fraction = st.units[segment].fraction;
    out.done = st.units[segment].done;
    out.samples = static_cast<std::uint32_t>(st.frames);
  }
  return out;
}

bool CalibrationRuns::finish(CalibrationReport &report) {
  if (poses_.calibration_running()) return poses_.calibration_finish(report);
  std::lock_guard lock(mutex_);
  if (sensor_run_ == CalibrationKind::none)
    util::raise(util::Errc::bad_state, "no calibration is running");
  report = CalibrationReport{};
  report.kind = sensor_run_;
  struct Outcome {
    std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> next{};
    std::array<bool, GK_UNITS_PER_SIDE> accepted{};
  };
  std::vector<Outcome> outcomes(links_.size());
  std::string message;
  bool ok = true;
  for (std::size_t i = 0; i < links_.size(); ++i) {
    Link &l = *links_[i];
    const auto s = static_cast<std::size_t>(l.side());
    report.side_present[s] = true;
    std::string why;
    if (!l.finish_calibration(outcomes[i].next, outcomes[i].accepted, report.units[s], why)) {
      ok = false;
      if (!message.empty()) message += '\n';
      message += fmt::format("{} side: {}", l.side() == GK_SIDE_LEFT ? "left" : "right", why);
    }
  }
  report.message = message;
  if (ok) {
    const std::string now_utc = store::utc_iso8601(std::chrono::system_clock::now());
    for (std::size_t i = 0; i < links_.size(); ++i) {
      links_[i]->apply_calibration(outcomes[i].next, outcomes[i].accepted,
                                   sensor_run_ == CalibrationKind::sensors);
      links_[i]->calibrator().cancel();
      links_[i]->set_sensor_cue(GK_PROTO_CUE_NONE);
      CalibrationKeeper::StoredSide &st = keeper_.side(links_[i]->side());
      st.source = CalibrationSource::session;
      st.created_utc = now_utc;
      st.unsaved = true;
      if (sensor_run_ == CalibrationKind::sensors) {
        // The fits' quality figures, kept with the calibration in the stored file.
        for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
          if (!outcomes[i].accepted[u]) continue;
          UnitCalibrationDetail d;
          links_[i]->calibrator().unit_detail(u, d);
          // Rounded to float as before (the C API's precision), so that a stored file's
          // figures are what the C API showed of the unit.
          store::UnitQuality q;
          q.accel_residual_rms_fraction = static_cast<float>(d.accel_residual);
          q.mag_residual_rms_fraction = static_cast<float>(d.mag_residual);
          q.accel_coverage_fraction = std::clamp(
              static_cast<double>(static_cast<float>(d.result_accel_coverage)), 0.0, 1.0);
          q.mag_coverage_fraction =
              std::clamp(static_cast<double>(static_cast<float>(d.result_mag_coverage)), 0.0, 1.0);
          q.accepted = true;
          st.quality[u] = q;
        }
      }
    }
    report.ok = true;
    sensor_run_ = CalibrationKind::none;
    keeper_.publish_sources();
    util::log_info("calibration applied");
    if (factory_run_) {
      // The production line's step: the result goes into each glove's flash only, marked as
      // the glove's factory calibration (docs/sensor-calibration.md "Factory calibration").
      factory_run_ = false;
      std::string errors;
      for (auto &link : links_) {
        CalibrationKeeper::StoredSide &st = keeper_.side(link->side());
        std::string why;
        if (write_device_copy(*link, keeper_.factory_record(*link), why)) {
          st.source = CalibrationSource::device_factory;
          st.created_utc = now_utc;
          st.unsaved = false;
          st.device_copy = true;
          util::log_info("{}: {} glove factory calibration written into its flash",
                         link->describe(), side_name(link->side()));
        } else {
          append_line(errors, why);
        }
      }
      sensor_report_ = report;
      have_sensor_report_ = true;
      sensor_report_seq_ = next_report_sequence();
      if (!errors.empty()) {
        util::raise(util::Errc::io,
                    "the factory calibration is applied for this session only, a glove did not "
                    "store it: {}",
                    errors);
      }
      return true;
    }
  } else {
    for (auto &link : links_) link->calibrator().restart();
    util::log_warning("calibration refused:\n{}", message);
  }
  sensor_report_ = report;
  have_sensor_report_ = true;
  sensor_report_seq_ = next_report_sequence();
  return ok;
}

void CalibrationRuns::cancel() {
  if (poses_.calibration_running()) {
    poses_.calibration_cancel();
    return;
  }
  std::lock_guard lock(mutex_);
  if (sensor_run_ == CalibrationKind::none)
    util::raise(util::Errc::bad_state, "no calibration is running");
  for (auto &link : links_) {
    link->calibrator().cancel();
    link->set_sensor_cue(GK_PROTO_CUE_NONE);
  }
  sensor_run_ = CalibrationKind::none;
  factory_run_ = false;
}

bool CalibrationRuns::report(CalibrationReport &out) const {
  CalibrationReport pose;
  std::uint64_t pose_seq = 0;
  const bool have_pose = poses_.last_report(pose, &pose_seq);
  std::lock_guard lock(mutex_);
  if (have_sensor_report_ && (!have_pose || sensor_report_seq_ > pose_seq)) {
    out = sensor_report_;
    return true;
  }
  if (!have_pose) return false;
  out = pose;
  return true;
}

void CalibrationRuns::require_no_run_locked(const char *what) const {
  if (sensor_run_ != CalibrationKind::none || poses_.calibration_running()) {
    util::raise(util::Errc::bad_state,
                "cannot {} the calibration while a calibration run is going (finish or cancel it)",
                what);
  }
}

}  // namespace gk::device
