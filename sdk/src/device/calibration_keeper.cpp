// SPDX-License-Identifier: Apache-2.0
// The stored calibrations of a device's gloves: load, save, reset, the glove's own copy
// (calibration_keeper.hpp). Moved from device.cpp as it was.
#include "device/calibration_keeper.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <string_view>

#include "device/device_copy.hpp"
#include "device/link_detail.hpp"
#include "device/stored_calibration.hpp"
#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::device {
using namespace detail;  // device/link_detail.hpp

namespace {

/// A store in @p directory, or the default one (GLOVEKIT_CONFIG_DIR, else the platform's).
store::CalibrationStore open_store(const std::optional<std::string> &directory) {
  if (directory) {
    if (directory->empty()) util::raise(util::Errc::invalid_argument, "directory is empty");
    return store::CalibrationStore(*directory);
  }
  store::CalibrationStore::OpenResult opened = store::CalibrationStore::from_environment();
  if (!opened.store) util::raise(util::Errc::io, "{}", opened.error->message);
  return std::move(*opened.store);
}

}  // namespace

void CalibrationKeeper::open(const store::CalibrationStore::OpenResult &opened, bool load) {
  // Each glove's stored calibration (docs/calibration.md "Where the calibration is kept"). A
  // missing file means factory; an unusable one is left as it is, the glove opens uncalibrated,
  // and the calibration info says why.
  for (auto &link : links_) {
    StoredSide &st = stored_[static_cast<std::size_t>(link->side())];
    if (!opened.store) {
      st.message = opened.error->message;
      util::log_warning("{}: no stored calibration: {}", link->describe(), st.message);
      continue;
    }
    st.path = opened.store->path_for(link->info().serial, to_skeleton_side(link->side()));
    if (!load) continue;
    if (auto error = load_side(*opened.store, *link);
        error && error->code != store::StoreErrorCode::NotFound) {
      util::log_warning("{}: stored calibration not used, the glove opens uncalibrated: {}",
                        link->describe(), error->message);
    }
  }
  publish_sources();
}

void CalibrationKeeper::info(const Link &link, CalibrationInfo &out) const {
  const gk_side side = link.side();
  const Link *l = &link;
  sync_pose_runs();
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> active{};
  std::array<bool, GK_UNITS_PER_SIDE> calibrated{};
  l->active_calibration(active, calibrated);
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    if (calibrated[u]) out.calibrated_units |= 1u << u;
  }
  out.has_pose = poses_.calibrated(side);
  const StoredSide &st = stored_[static_cast<std::size_t>(side)];
  out.source = st.source;
  out.pose_source = out.has_pose ? st.pose_source : CalibrationSource::factory;
  out.unsaved = st.unsaved;
  out.created_utc = std::max(st.created_utc, st.pose_created_utc);
  out.path = st.path.string();
  out.device_copy = st.device_copy;
  out.message = st.message;
}

void CalibrationKeeper::save(const std::optional<std::string> &directory) {
  sync_pose_runs();
  const store::CalibrationStore store = open_store(directory);
  std::string errors;
  std::optional<util::Errc> code;
  bool saved_any = false;
  for (auto &l : links_) {
    StoredSide &st = stored_[static_cast<std::size_t>(l->side())];
    const store::CalibrationRecord record = record_of(*l);
    const bool has_units = std::any_of(record.units.begin(), record.units.end(),
                                       [](const auto &u) { return u.has_value(); });
    if (!has_units && !record.pose) {
      util::log_info("{}: the {} glove has no calibration to save", l->describe(),
                     side_name(l->side()));
      continue;
    }
    if (auto error = store.save(record)) {
      append_line(errors, error->message);
      if (!code) code = store::to_errc(error->code);
      continue;
    }
    // The glove's own copy, after the host file: a glove that cannot take it (a recording, no
    // flash, a refusal) still has the host file, and the message says why.
    saved_any = true;
    std::string device_why;
    const bool on_glove = l->answers_commands() && write_device_copy(*l, record, device_why);
    if (on_glove) {
      st.device_copy = true;
    } else if (l->answers_commands()) {
      util::log_warning("{}: the {} glove's own copy was not written: {}", l->describe(),
                        side_name(l->side()), device_why);
    }
    st.path = store.path_for(record.serial, record.side);
    if (has_units) st.source = CalibrationSource::host_file;
    if (record.pose) st.pose_source = CalibrationSource::host_file;
    st.unsaved = false;
    st.message.clear();
    if (!on_glove && l->answers_commands()) {
      st.message = fmt::format("the glove's own copy was not written: {}", device_why);
    }
    util::log_info("{}: {} glove calibration saved to {}{}", l->describe(), side_name(l->side()),
                   st.path.string(), on_glove ? " and to the glove" : "");
  }
  publish_sources();
  if (code) util::raise(*code, "{}", errors);
  if (!saved_any) {
    util::raise(
        util::Errc::bad_state,
        "no glove has a calibration to save: run a calibration first (docs/calibration.md)");
  }
}

void CalibrationKeeper::load(const std::optional<std::string> &directory) {
  sync_pose_runs();
  const store::CalibrationStore store = open_store(directory);
  std::string errors;
  std::optional<util::Errc> worst;  // an unusable copy outranks a missing one
  for (auto &l : links_) {
    auto error = load_side(store, *l);
    if (!error) continue;
    const util::Errc code = store::to_errc(error->code);
    if (error->code == store::StoreErrorCode::NotFound) {
      append_line(errors, fmt::format("{} (the {} glove keeps what it had)", error->message,
                                      side_name(l->side())));
      if (!worst) worst = code;
    } else {
      append_line(errors, fmt::format("{} (the file is left as it was; the {} glove keeps what it "
                                      "had)",
                                      error->message, side_name(l->side())));
      if (!worst || *worst == util::Errc::not_found) worst = code;
    }
  }
  if (worst) util::raise(*worst, "{}", errors);
}

void CalibrationKeeper::reset(const std::optional<std::string> &directory) {
  sync_pose_runs();
  const store::CalibrationStore store = open_store(directory);
  std::string errors;
  std::optional<util::Errc> code;
  for (auto &l : links_) {
    reset_side(*l);
    // The glove's own copy goes too, or it would come back at the next open.
    if (const DeviceCopyResult cleared = clear_device_copy(*l);
        !cleared.ok() && cleared.status != DeviceCopyStatus::NotAsked) {
      append_line(errors, cleared.message);
      if (!code) code = util::Errc::io;
    }
    const std::string serial = l->info().serial;
    if (serial.empty()) continue;
    stored_[static_cast<std::size_t>(l->side())].path =
        store.path_for(serial, to_skeleton_side(l->side()));
    if (auto error = store.reset(serial, to_skeleton_side(l->side()));
        error && error->code != store::StoreErrorCode::NotFound) {
      append_line(errors, error->message);
      if (!code) code = store::to_errc(error->code);
    }
  }
  util::log_info("calibration reset to factory");
  if (code) util::raise(*code, "{}", errors);
}

void CalibrationKeeper::sync_pose_runs() const {
  std::chrono::system_clock::time_point when;
  const std::uint64_t runs = poses_.applied_runs(&when);
  if (runs == seen_pose_runs_) return;
  seen_pose_runs_ = runs;
  for (const auto &link : links_) {
    StoredSide &st = stored_[static_cast<std::size_t>(link->side())];
    st.pose_source = CalibrationSource::session;
    st.pose_created_utc = store::utc_iso8601(when);
    st.unsaved = true;
  }
  publish_sources();
}

std::optional<store::StoreError> CalibrationKeeper::load_side(const store::CalibrationStore &store,
                                                              Link &link) {
  const gk_side side = link.side();
  StoredSide &st = stored_[static_cast<std::size_t>(side)];
  const std::string serial = link.info().serial;
  st.path = store.path_for(serial, to_skeleton_side(side));
  if (serial.empty()) {
    return store::StoreError{
        store::StoreErrorCode::NotFound,
        fmt::format(
            "{}: the {} glove reports no serial number, so no stored calibration is its own",
            link.describe(), side_name(side))};
  }
  store::LoadResult host = store.load(serial, to_skeleton_side(side));
  std::optional<StoredCopy> host_copy;
  if (host.record) host_copy = StoredCopy{std::move(*host.record), CalibrationSource::host_file};
  // The glove's own copy (its flash, issue 6 item 3), read over the link; choose_newer() picks
  // the newer of the two, so a glove calibrated on another PC brings its calibration along.
  DeviceCopyResult read = read_device_copy(link, DeviceCopyParams{});
  std::string device_why = std::move(read.message);
  // A copy that is there but cannot be used (refused, no reply, damaged, another glove's), as
  // opposed to none (no storage, none stored, a recording): logged, not only kept in the message.
  const bool device_failed =
      read.status == DeviceCopyStatus::Refused || read.status == DeviceCopyStatus::Timeout ||
      read.status == DeviceCopyStatus::LinkError || read.status == DeviceCopyStatus::InvalidBlob;
  std::optional<StoredCopy> device_copy;
  if (read.record) {
    const CalibrationSource source =
        read.record->factory ? CalibrationSource::device_factory : CalibrationSource::device;
    device_copy = StoredCopy{std::move(*read.record), source};
  }
  st.device_copy = device_copy.has_value();
  std::optional<StoredCopy> chosen = choose_newer(std::move(host_copy), std::move(device_copy));
  std::string refused;  // the copies' problems, also when the other copy is used instead
  if (host.error && host.error->code != store::StoreErrorCode::NotFound) {
    refused = host.error->message;
  }
  // Damage the file survived (a block of lengths read as absent): said whichever copy is used.
  for (const std::string &w : host.warnings) {
    util::log_warning("{}", w);
    append_line(refused, w);
  }
  if (!device_why.empty()) {
    // docs/sensor-calibration.md: "the log and gk_calibration_info::message say why". With no
    // file on this computer nothing else would say why the glove opens uncalibrated.
    if (device_failed) util::log_warning("{}", device_why);
    append_line(refused, device_why);
  }
  {
    // Protocol 1.2: the firmware's own check of the copy it fuses with in compact mode.
    const gk_proto_device_info info = link.info();
    if (gk_proto_device_info_has_unit_state(&info) && info.calib_problem.status != 0) {
      append_line(refused,
                  fmt::format("{}: {}", link.describe(), firmware_calibration_refusal(info)));
    }
  }
  if (!chosen) {
    st.message = refused;
    if (host.error) return host.error;
    return store::StoreError{store::StoreErrorCode::NotFound,
                             fmt::format("{}: no calibration file", st.path.string())};
  }
  const store::CalibrationRecord &record = chosen->record;
  const std::string where =
      chosen->source == CalibrationSource::host_file ? st.path.string()
      : chosen->source == CalibrationSource::device_factory
          ? fmt::format("{} (the glove's factory calibration)", link.describe())
          : fmt::format("{} (the glove's own copy)", link.describe());
  if (auto why = mismatch_with_glove(record, link.ranges())) {
    store::StoreError error{store::StoreErrorCode::OtherDevice, fmt::format("{}: {}", where, *why)};
    append_line(refused, error.message);
    st.message = refused;
    return error;
  }
  // The pose first: it is the part that can still be refused (skeleton::validate), and then
  // nothing of the record is applied.
  if (record.pose) {
    try {
      poses_.set_calibration(side, record.pose->calibration);
    } catch (const util::Error &e) {
      store::StoreError error{store::StoreErrorCode::Corrupt,
                              fmt::format("{}: {}", where, e.what())};
      append_line(refused, error.message);
      st.message = refused;
      return error;
    }
    restore_body(side, record.pose->measurements, record.pose->geometry, where, refused);
  } else {
    poses_.clear_calibration(side);
  }
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> next{};
  std::array<bool, GK_UNITS_PER_SIDE> calibrated{};
  bool any_unit = false;
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    // A record carries the ASA it was fitted with; a unit without one gets the device's.
    next[u] = record.units[u] ? record.units[u]->calibration : link.nominal_calibration(u);
    calibrated[u] = record.units[u].has_value();
    st.quality[u] = record.units[u] ? record.units[u]->quality : store::UnitQuality{};
    any_unit = any_unit || calibrated[u];
  }
  link.replace_calibration(next, calibrated);
  st.source = any_unit ? chosen->source : CalibrationSource::factory;
  st.created_utc = any_unit ? record.created_utc : std::string();
  st.pose_source = record.pose ? chosen->source : CalibrationSource::factory;
  st.pose_created_utc = record.pose ? record.pose->created_utc : std::string();
  st.unsaved = false;
  st.message = refused;
  publish_sources();
  util::log_info("{}: {} glove calibration from {} ({} units{}, made {})", link.describe(),
                 side_name(side), where, std::count(calibrated.begin(), calibrated.end(), true),
                 record.pose ? ", pose" : "", record.created_utc);
  return std::nullopt;
}

void CalibrationKeeper::restore_body(gk_side side,
                                     const std::optional<skeleton::BodyMeasurements> &measurements,
                                     const std::optional<skeleton::HandGeometry> &geometry,
                                     const std::string &where, std::string &refused) {
  // A file of schema 1.0 has neither block: the lengths in use stay (the defaults, unless the
  // application set its own). A block without the other: the measurements bring their default
  // hand; a hand alone keeps the measurements in use for the arm.
  if (!measurements && !geometry) return;
  const skeleton::BodyMeasurements m = measurements ? *measurements : poses_.measurements();
  const skeleton::HandGeometry g =
      geometry ? *geometry : skeleton::HandGeometry::from_measurements(m);
  try {
    poses_.restore_body(side, m, g);
  } catch (const util::Error &e) {
    // The reader validated both blocks; this guards a file of a newer library's wider ranges.
    const std::string why = fmt::format(
        "{}: the stored lengths are not used ({}); the lengths in use stay", where, e.what());
    util::log_warning("{}", why);
    append_line(refused, why);
  }
}

store::CalibrationRecord CalibrationKeeper::record_of(const Link &link) const {
  const gk_side side = link.side();
  const StoredSide &st = stored_[static_cast<std::size_t>(side)];
  store::CalibrationRecord record;
  record.serial = link.info().serial;
  record.side = to_skeleton_side(side);
  record.library_version = store::library_version_string();
  record.firmware_version = firmware_version_string(link.info());
  record.hardware_id = link.info().hardware_id;
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> active{};
  std::array<bool, GK_UNITS_PER_SIDE> calibrated{};
  link.active_calibration(active, calibrated);
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    if (!calibrated[u]) continue;
    store::UnitRecord unit{active[u], st.quality[u]};
    // A calibrated unit was accepted by its run; its bias is the one in use (a later gyro-bias
    // run refreshes it).
    unit.quality.accepted = true;
    unit.quality.reason.clear();
    unit.quality.gyro_bias_norm_rad_s = active[u].gyro.bias.norm();
    record.units[u] = std::move(unit);
  }
  if (std::optional<skeleton::SideCalibration> pose = poses_.calibration(side)) {
    // With the lengths the pose is solved with (docs/body-model.md "Saved with the
    // calibration").
    record.pose = store::PoseRecord{st.pose_created_utc, *pose, poses_.measurements(),
                                    poses_.hand_geometry(side)};
  }
  // When the calibration was made: the newer of its parts (the fixed-width form orders as time).
  record.created_utc = std::max(st.created_utc, st.pose_created_utc);
  if (record.pose && record.pose->created_utc.empty())
    record.pose->created_utc = record.created_utc;
  if (record.created_utc.empty()) {
    record.created_utc = store::utc_iso8601(std::chrono::system_clock::now());
  }
  return record;
}

void CalibrationKeeper::reset_side(Link &link) {
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> nominal{};
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) nominal[u] = link.nominal_calibration(u);
  link.replace_calibration(nominal, std::array<bool, GK_UNITS_PER_SIDE>{});
  poses_.clear_calibration(link.side());
  StoredSide &st = stored_[static_cast<std::size_t>(link.side())];
  const std::filesystem::path path = st.path;
  st = StoredSide{};
  st.path = path;
  publish_sources();
}

store::CalibrationRecord CalibrationKeeper::factory_record(const Link &link) const {
  // The glove's sensor calibration as record_of() stores it, without the pose (a mounting
  // belongs to a wearer, not to the glove) and dated by the factory run alone.
  store::CalibrationRecord record = record_of(link);
  record.pose.reset();
  record.created_utc = stored_[static_cast<std::size_t>(link.side())].created_utc;
  record.factory = true;
  return record;
}

void CalibrationKeeper::publish_sources() const {
  for (std::size_t s = 0; s < 2; ++s) {
    sensor_source_[s].store(static_cast<std::uint8_t>(stored_[s].source));
    pose_source_[s].store(static_cast<std::uint8_t>(stored_[s].pose_source));
  }
  published_pose_runs_.store(seen_pose_runs_);
}

void CalibrationKeeper::stamp(RecordedCalibration &rc, gk_side side) const {
  const auto s = static_cast<std::size_t>(side);
  rc.sensor_source = static_cast<CalibrationSource>(sensor_source_[s].load());
  rc.pose_source = static_cast<CalibrationSource>(pose_source_[s].load());
  // A pose calibration run finished since the device last said where its calibration came from.
  if ((rc.changed & RecordedCalibration::kPose) &&
      poses_.applied_runs() != published_pose_runs_.load()) {
    rc.pose_source = CalibrationSource::session;
  }
  if (!rc.pose) rc.pose_source = CalibrationSource::factory;
}

}  // namespace gk::device
