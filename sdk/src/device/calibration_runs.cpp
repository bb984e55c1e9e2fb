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

void CalibrationRuns::start(gk_calibration_kind kind, std::uint32_t flags) {
  std::lock_guard lock(mutex_);
  if (sensor_run_ != GK_CALIBRATION_NONE || poses_.calibration_running()) {
    util::raise(util::Errc::bad_state, "a calibration is already running (finish or cancel it)");
  }
  if ((flags & GK_CALIBRATION_FLAG_FACTORY) != 0 && kind != GK_CALIBRATION_SENSORS) {
    util::raise(util::Errc::invalid_argument,
                "GK_CALIBRATION_FLAG_FACTORY applies to GK_CALIBRATION_SENSORS only");
  }
  if (kind == GK_CALIBRATION_POSE) {
    poses_.calibration_start((flags & GK_CALIBRATION_FLAG_AUTO_FINISH) != 0);
    return;
  }
  if ((flags & GK_CALIBRATION_FLAG_AUTO_FINISH) != 0) {
    util::raise(util::Errc::invalid_argument,
                "GK_CALIBRATION_FLAG_AUTO_FINISH applies to GK_CALIBRATION_POSE only");
  }
  const bool factory = (flags & GK_CALIBRATION_FLAG_FACTORY) != 0;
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
                kind == GK_CALIBRATION_SENSORS ? "sensor" : "gyro-bias");
  }
  factory_run_ = factory;
  for (auto &link : links_) {
    link->calibrator().start(kind, link->info().sample_rate_hz);
    link->set_sensor_cue(kind == GK_CALIBRATION_SENSORS ? GK_PROTO_CUE_SENSOR_SWEEP
                                                        : GK_PROTO_CUE_KEEP_STILL);
  }
  sensor_run_ = kind;
  util::log_info("{} calibration started", factory                          ? "factory sensor"
                                           : kind == GK_CALIBRATION_SENSORS ? "sensor"
                                                                            : "gyro bias");
}

void CalibrationRuns::status(gk_side side, gk_calibration_status &out) const {
  const std::uint32_t size = out.struct_size;
  out = gk_calibration_status{};
  out.struct_size = size;
  out.side = side;
  if (poses_.calibration_running()) {
    poses_.calibration_status(side, out);
    return;
  }
  const Link *l = link(side);
  if (l != nullptr) l->calibrator().status(out);
}

void CalibrationRuns::unit_detail(gk_side side, std::size_t segment,
                                  gk_calibration_unit_detail &out) const {
  const std::uint32_t size = out.struct_size;
  out = gk_calibration_unit_detail{};
  out.struct_size = size;
  out.side = side;
  out.segment = static_cast<gk_segment>(segment);
  const Link *l = link(side);
  if (l == nullptr) return;
  l->calibrator().unit_detail(segment, out);
  if (poses_.calibration_running()) {
    // The holds are whole-side events: the unit's live figures are its side's.
    gk_calibration_status st{};
    st.struct_size = sizeof st;
    poses_.calibration_status(side, st);
    out.kind = GK_CALIBRATION_POSE;
    out.progress = st.units[segment].progress;
    out.done = st.units[segment].done;
    out.samples = static_cast<std::uint32_t>(st.frames);
  }
}

bool CalibrationRuns::finish(gk_calibration_report &report) {
  if (poses_.calibration_running()) return poses_.calibration_finish(report);
  std::lock_guard lock(mutex_);
  if (sensor_run_ == GK_CALIBRATION_NONE)
    util::raise(util::Errc::bad_state, "no calibration is running");
  const std::uint32_t size = report.struct_size;
  report = gk_calibration_report{};
  report.struct_size = size;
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
    report.side_present[s] = 1;
    std::string why;
    if (!l.finish_calibration(outcomes[i].next, outcomes[i].accepted, report.units[s], why)) {
      ok = false;
      if (!message.empty()) message += '\n';
      message += fmt::format("{} side: {}", l.side() == GK_SIDE_LEFT ? "left" : "right", why);
    }
  }
  const std::size_t n = std::min(message.size(), sizeof report.message - 1);
  std::copy_n(message.data(), n, report.message);
  report.message[n] = '\0';
  if (ok) {
    const std::string now_utc = store::utc_iso8601(std::chrono::system_clock::now());
    for (std::size_t i = 0; i < links_.size(); ++i) {
      links_[i]->apply_calibration(outcomes[i].next, outcomes[i].accepted,
                                   sensor_run_ == GK_CALIBRATION_SENSORS);
      links_[i]->calibrator().cancel();
      links_[i]->set_sensor_cue(GK_PROTO_CUE_NONE);
      CalibrationKeeper::StoredSide &st = keeper_.side(links_[i]->side());
      st.source = GK_CALIBRATION_SOURCE_SESSION;
      st.created_utc = now_utc;
      st.unsaved = true;
      if (sensor_run_ == GK_CALIBRATION_SENSORS) {
        // The fits' quality figures, kept with the calibration in the stored file.
        for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
          if (!outcomes[i].accepted[u]) continue;
          gk_calibration_unit_detail d{};
          d.struct_size = sizeof d;
          links_[i]->calibrator().unit_detail(u, d);
          store::UnitQuality q;
          q.accel_residual_rms_fraction = static_cast<double>(d.accel_residual);
          q.mag_residual_rms_fraction = static_cast<double>(d.mag_residual);
          q.accel_coverage_fraction =
              std::clamp(static_cast<double>(d.result_accel_coverage), 0.0, 1.0);
          q.mag_coverage_fraction =
              std::clamp(static_cast<double>(d.result_mag_coverage), 0.0, 1.0);
          q.accepted = true;
          st.quality[u] = q;
        }
      }
    }
    report.ok = 1;
    sensor_run_ = GK_CALIBRATION_NONE;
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
          st.source = GK_CALIBRATION_SOURCE_DEVICE_FACTORY;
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
  if (sensor_run_ == GK_CALIBRATION_NONE)
    util::raise(util::Errc::bad_state, "no calibration is running");
  for (auto &link : links_) {
    link->calibrator().cancel();
    link->set_sensor_cue(GK_PROTO_CUE_NONE);
  }
  sensor_run_ = GK_CALIBRATION_NONE;
  factory_run_ = false;
}

bool CalibrationRuns::report(gk_calibration_report &out) const {
  gk_calibration_report pose{};
  pose.struct_size = out.struct_size;
  std::uint64_t pose_seq = 0;
  const bool have_pose = poses_.last_report(pose, &pose_seq);
  std::lock_guard lock(mutex_);
  if (have_sensor_report_ && (!have_pose || sensor_report_seq_ > pose_seq)) {
    const std::uint32_t size = out.struct_size;
    out = sensor_report_;
    out.struct_size = size;
    return true;
  }
  if (!have_pose) return false;
  out = pose;
  return true;
}

void CalibrationRuns::require_no_run_locked(const char *what) const {
  if (sensor_run_ != GK_CALIBRATION_NONE || poses_.calibration_running()) {
    util::raise(util::Errc::bad_state,
                "cannot {} the calibration while a calibration run is going (finish or cancel it)",
                what);
  }
}

}  // namespace gk::device
