/* SPDX-License-Identifier: Apache-2.0 */
/* Compiled by the header.c99 and header.cxx checks (header.cmake) as C99, C++11 and C++20 with
 * -Wall -Wextra -Wpedantic -Werror -Wconversion: a header's macros are only checked where they
 * are expanded, so this file expands every public macro the way a user would. When a later
 * version adds a macro (an _INIT initialiser, a helper), use it here too. Never linked or run:
 * the consumers in tests/consumer run the library. */
#include <glovekit/glovekit.h>

/* Compile-time facts of the ABI (docs/api-stability.md). The array size is negative, and the
 * compilation fails, when a fact does not hold. */
#define GK_STATIC_CHECK(name, condition) typedef char gk_static_check_##name[(condition) ? 1 : -1]
GK_STATIC_CHECK(result_is_32_bit, sizeof(gk_result) == 4);
GK_STATIC_CHECK(log_level_is_32_bit, sizeof(gk_log_level) == 4);
/* Every sized struct begins with its struct_size (docs/api-stability.md, rule 5). */
GK_STATIC_CHECK(init_options_size_first, offsetof(gk_init_options, struct_size) == 0);
GK_STATIC_CHECK(frame_size_first, offsetof(gk_frame, struct_size) == 0);
GK_STATIC_CHECK(device_info_size_first, offsetof(gk_device_info, struct_size) == 0);
GK_STATIC_CHECK(glove_info_size_first, offsetof(gk_glove_info, struct_size) == 0);
GK_STATIC_CHECK(stats_size_first, offsetof(gk_stats, struct_size) == 0);
GK_STATIC_CHECK(body_measurements_size_first, offsetof(gk_body_measurements, struct_size) == 0);
GK_STATIC_CHECK(hand_geometry_size_first, offsetof(gk_hand_geometry, struct_size) == 0);
GK_STATIC_CHECK(hand_pose_size_first, offsetof(gk_hand_pose, struct_size) == 0);
GK_STATIC_CHECK(calibration_status_size_first, offsetof(gk_calibration_status, struct_size) == 0);
GK_STATIC_CHECK(calibration_report_size_first, offsetof(gk_calibration_report, struct_size) == 0);
GK_STATIC_CHECK(calibration_unit_detail_size_first,
                offsetof(gk_calibration_unit_detail, struct_size) == 0);
GK_STATIC_CHECK(calibration_info_size_first, offsetof(gk_calibration_info, struct_size) == 0);
GK_STATIC_CHECK(sim_truth_size_first, offsetof(gk_sim_truth, struct_size) == 0);
GK_STATIC_CHECK(filter_options_size_first, offsetof(gk_filter_options, struct_size) == 0);
GK_STATIC_CHECK(firmware_info_size_first, offsetof(gk_firmware_info, struct_size) == 0);
GK_STATIC_CHECK(firmware_update_options_size_first,
                offsetof(gk_firmware_update_options, struct_size) == 0);
GK_STATIC_CHECK(firmware_report_size_first, offsetof(gk_firmware_report, struct_size) == 0);
GK_STATIC_CHECK(version_packs, GK_VERSION_MAJOR_OF(GK_VERSION) == GK_VERSION_MAJOR &&
                                   GK_VERSION_MINOR_OF(GK_VERSION) == GK_VERSION_MINOR &&
                                   GK_VERSION_PATCH_OF(GK_VERSION) == GK_VERSION_PATCH);

static void on_log(gk_log_level level, const char *message, void *payload) {
  (void)level;
  (void)message;
  (void)payload;
}

int gk_header_usage(void);
int gk_header_usage(void) {
  gk_init_options options = GK_INIT_OPTIONS_INIT;
  const gk_log_callback callback = on_log;
  uint32_t packed = GK_MAKE_VERSION(GK_VERSION_MAJOR, GK_VERSION_MINOR, GK_VERSION_PATCH);
  int32_t same = (packed == GK_VERSION) ? 1 : 0;
  options.log_level = GK_LOG_LEVEL_INFO;
  (void)callback;
  return (int)(same + (int32_t)options.struct_size);
}

/* Every sized struct's _INIT macro, which sets its struct_size to the caller's sizeof. */
int gk_header_usage_inits(void);
int gk_header_usage_inits(void) {
  const gk_init_options init_options = GK_INIT_OPTIONS_INIT;
  const gk_frame frame = GK_FRAME_INIT;
  const gk_device_info device_info = GK_DEVICE_INFO_INIT;
  const gk_glove_info glove_info = GK_GLOVE_INFO_INIT;
  const gk_stats stats = GK_STATS_INIT;
  const gk_body_measurements body_measurements = GK_BODY_MEASUREMENTS_INIT;
  const gk_hand_geometry hand_geometry = GK_HAND_GEOMETRY_INIT;
  const gk_hand_pose hand_pose = GK_HAND_POSE_INIT;
  const gk_calibration_status calibration_status = GK_CALIBRATION_STATUS_INIT;
  const gk_calibration_report calibration_report = GK_CALIBRATION_REPORT_INIT;
  const gk_calibration_unit_detail calibration_unit_detail = GK_CALIBRATION_UNIT_DETAIL_INIT;
  const gk_calibration_info calibration_info = GK_CALIBRATION_INFO_INIT;
  const gk_sim_truth sim_truth = GK_SIM_TRUTH_INIT;
  const gk_filter_options filter_options = GK_FILTER_OPTIONS_INIT;
  const gk_firmware_info firmware_info = GK_FIRMWARE_INFO_INIT;
  const gk_firmware_update_options firmware_update_options = GK_FIRMWARE_UPDATE_OPTIONS_INIT;
  const gk_firmware_report firmware_report = GK_FIRMWARE_REPORT_INIT;
  return (int)((init_options.struct_size == sizeof init_options) +
               (frame.struct_size == sizeof frame) +
               (device_info.struct_size == sizeof device_info) +
               (glove_info.struct_size == sizeof glove_info) + (stats.struct_size == sizeof stats) +
               (body_measurements.struct_size == sizeof body_measurements) +
               (hand_geometry.struct_size == sizeof hand_geometry) +
               (hand_pose.struct_size == sizeof hand_pose) +
               (calibration_status.struct_size == sizeof calibration_status) +
               (calibration_report.struct_size == sizeof calibration_report) +
               (calibration_unit_detail.struct_size == sizeof calibration_unit_detail) +
               (calibration_info.struct_size == sizeof calibration_info) +
               (sim_truth.struct_size == sizeof sim_truth) +
               (filter_options.struct_size == sizeof filter_options) +
               (firmware_info.struct_size == sizeof firmware_info) +
               (firmware_update_options.struct_size == sizeof firmware_update_options) +
               (firmware_report.struct_size == sizeof firmware_report));
}
