// SPDX-License-Identifier: Apache-2.0
// glovekit fuse --input FILE.csv --output OUT.csv [--no-mag]: the engine's orientation filter over
// a recorded IMU, causally, one output row per input row (the filter: docs/fusion.md; the input:
// docs/formats.md "IMU CSV (BROAD layout)").
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <iterator>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "cli/cli.hpp"
#include "common/imu_csv.hpp"
#include "util/files.hpp"

namespace gk::cli {
namespace {

/// The columns fuse reads (common/imu_csv.hpp), for the messages that refuse other CSVs.
constexpr const char *kFuseColumns =
    "t_s, gyr_x_rad_s, gyr_y_rad_s, gyr_z_rad_s, acc_x_m_s2, acc_y_m_s2, acc_z_m_s2 and "
    "optionally mag_x_uT, mag_y_uT, mag_z_uT: one IMU, one row per sample (docs/formats.md \"IMU "
    "CSV (BROAD layout)\")";

/// Refuses a CSV of several IMUs before it is read: its rows would all be fed into one filter
/// (the 36 units of `sim --imu-csv` gave 72 000 meaningless quaternions). Such a file names its
/// IMUs in a `side` or `unit` column; the reader ignores unknown columns, so fuse looks itself.
void refuse_multi_unit(const std::string &path) {
  files::InputFile in;
  if (auto e = in.open(path)) return;  // the reader says why
  char buffer[4096];
  if (std::fgets(buffer, sizeof buffer, in.stream()) == nullptr) return;
  std::string_view header(buffer);
  while (!header.empty() && (header.back() == '\n' || header.back() == '\r')) {
    header.remove_suffix(1);
  }
  std::string named;
  bool poses = false;
  for (std::size_t start = 0; start <= header.size();) {
    const std::size_t comma = std::min(header.find(',', start), header.size());
    const std::string_view column = header.substr(start, comma - start);
    if (column == "side" || column == "unit")
      named += named.empty() ? column : " and " + std::string(column);
    poses = poses || column == "joint";
    start = comma + 1;
  }
  if (named.empty()) return;
  if (poses) {
    // A pose CSV (sim --truth, solve): solve would refuse it too, so do not send the user there.
    throw ApiError(GK_ERROR_INVALID_ARGUMENT,
                   fmt::format("fuse: {}: a pose CSV (t_s,side,joint,...: joint poses, not sensor "
                               "samples); fuse reads the columns {}",
                               path, kFuseColumns));
  }
  throw ApiError(GK_ERROR_INVALID_ARGUMENT,
                 fmt::format("fuse: {}: a CSV of several IMUs (its {} column{} name them, as "
                             "`glovekit sim --imu-csv` writes); fuse reads the columns {}. Solve "
                             "a glove's CSV with `glovekit solve {} --out POSES.csv`",
                             path, named, named.find(" and ") != std::string::npos ? "s" : "",
                             kFuseColumns, path));
}

}  // namespace

void register_fuse(CLI::App &app) {
  struct Options {
    std::string input, output;
    bool no_mag = false;
    double mag_delay_ms = 12.0;
  };
  auto o = std::make_shared<Options>();
  auto *cmd = app.add_subcommand(
      "fuse",
      "Orientation of one IMU from a CSV recording (columns: docs/formats.md \"IMU CSV (BROAD "
      "layout)\"; the filter: docs/fusion.md)");
  cmd->add_option("--input", o->input, "CSV with t_s, gyr_*_rad_s, acc_*_m_s2[, mag_*_uT]")
      ->required();
  cmd->add_option("--output", o->output, "CSV to write: t_s,qw,qx,qy,qz (q_enu_from_imu)")
      ->required();
  cmd->add_flag("--no-mag", o->no_mag, "6D: ignore the magnetometer (heading drifts)");
  cmd->add_option("--mag-delay-ms", o->mag_delay_ms,
                  "Magnetometer lag behind the gyro, ms (12: measured on the BROAD IMU, "
                  "docs/fusion.md; 0 for sensors sampled together)")
      ->default_val(12.0)
      ->check(CLI::Range(0.0, 500.0));
  cmd->callback([o] {
    Library library(log_level());
    require_input_file("fuse", o->input);  // missing: exit 1, not a regular file: 2
    refuse_multi_unit(o->input);
    imu_csv::ImuRecording rec;
    try {
      rec = imu_csv::read_imu_csv(o->input);
    } catch (const imu_csv::ImuCsvError &e) {
      throw ApiError(GK_ERROR_INVALID_ARGUMENT, e.what());
    }
    if (rec.rows.empty()) throw ApiError(GK_ERROR_INVALID_ARGUMENT, o->input + ": no samples");
    // One IMU's samples come one after another; rows that share or go back in time are another
    // IMU's (or a broken file), and a zero or negative dt would corrupt the filter silently.
    for (std::size_t i = 1; i < rec.rows.size(); ++i) {
      if (!(rec.rows[i].t_s > rec.rows[i - 1].t_s)) {
        throw ApiError(
            GK_ERROR_INVALID_ARGUMENT,
            fmt::format("fuse: {}: sample {} (t_s {:.6f}) is not after sample {} "
                        "(t_s {:.6f}): several IMUs, or rows out of order? fuse reads "
                        "the columns {}",
                        o->input, i + 1, rec.rows[i].t_s, i, rec.rows[i - 1].t_s, kFuseColumns));
      }
    }
    const bool use_mag = rec.has_mag && !o->no_mag;
    if (!o->no_mag && !rec.has_mag) {
      fmt::print(stderr, "glovekit: {} has no mag_*_uT columns: fusing in 6D\n", o->input);
    }
    gk_orientation_filter *filter = nullptr;
    gk_filter_options options = GK_FILTER_OPTIONS_INIT;
    options.use_magnetometer = use_mag ? 1 : 0;
    options.mag_delay_s = static_cast<float>(o->mag_delay_ms * 1e-3);
    check(gk_orientation_filter_create(&filter, &options), "gk_orientation_filter_create");
    std::unique_ptr<gk_orientation_filter, gk_result (*)(gk_orientation_filter *)> owner(
        filter, &gk_orientation_filter_destroy);
    // The one writer (util/files.hpp): "OUTPUT.tmp-<random>", renamed onto OUTPUT at the end.
    files::OutputFile out;
    if (auto e = out.open(o->output, files::FileMode::Shared)) {
      throw std::runtime_error("cannot create " + o->output + ": " + e->reason);
    }
    std::string text = "t_s,qw,qx,qy,qz\n";
    const auto &rows = rec.rows;
    uint64_t skipped = 0;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const auto &r = rows[i];
      const double dt = imu_csv::step_s(rows, i);
      double q[4];
      uint32_t flags = 0;
      check(
          gk_orientation_filter_update(filter, q, &flags, r.gyro_rad_s.data(), r.accel_m_s2.data(),
                                       use_mag ? r.mag_uT.data() : nullptr, dt),
          "gk_orientation_filter_update");
      if (flags & GK_FILTER_FLAG_BAD_INPUT) ++skipped;
      fmt::format_to(std::back_inserter(text), "{:.6f},{:.9f},{:.9f},{:.9f},{:.9f}\n", r.t_s, q[0],
                     q[1], q[2], q[3]);
      if (text.size() >= (1u << 16)) {
        if (auto e = out.write(text)) throw std::runtime_error("cannot write " + e->message);
        text.clear();
      }
    }
    std::optional<files::FileError> e = out.write(text);
    if (!e) e = out.commit();
    if (e) throw std::runtime_error("cannot write " + e->message);
    fmt::print("fused {} samples ({}) into {}{}\n", rows.size(), use_mag ? "9D" : "6D", o->output,
               skipped ? fmt::format(", {} samples with bad input skipped", skipped) : "");
  });
}

}  // namespace gk::cli
