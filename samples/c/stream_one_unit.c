/* SPDX-License-Identifier: Apache-2.0 */
/* stream_one_unit: opens the simulated glove and prints the right hand's back-of-hand unit.
 *
 *   gk_sample_c [FRAMES]     (default 100)
 */
#include <glovekit/glovekit.h>
#include <stdio.h>
#include <stdlib.h>

static int fail(const char *what, gk_result r) {
  fprintf(stderr, "%s: %s (%s)\n", what, gk_last_error_message(), gk_result_string(r));
  return 1;
}

int main(int argc, char **argv) {
  long frames = argc > 1 ? strtol(argv[1], NULL, 10) : 100;
  gk_device *device = NULL;
  gk_frame frame = GK_FRAME_INIT;
  gk_result r;
  uint64_t last = 0;
  if (frames <= 0) frames = 100;

  r = gk_init(NULL);
  if (r != GK_OK) return fail("gk_init", r);
  r = gk_device_open(&device, "sim://?side=right");
  if (r != GK_OK) return fail("gk_device_open", r);
  r = gk_device_start(device);
  if (r != GK_OK) return fail("gk_device_start", r);

  while (last < (uint64_t)frames) {
    const gk_unit_sample *hand;
    r = gk_device_wait_frame(device, GK_SIDE_RIGHT, last, 1000000000, &frame);
    if (r != GK_OK) return fail("gk_device_wait_frame", r);
    last = frame.index;
    hand = &frame.units[GK_SEGMENT_HAND];
    printf(
        "frame %llu t=%.3f s  %s: accel %.2f %.2f %.2f m/s^2  gyro %.3f %.3f %.3f rad/s  "
        "mag %.1f %.1f %.1f uT\n",
        (unsigned long long)frame.index, (double)frame.device_time_us * 1e-6,
        gk_segment_name(GK_SEGMENT_HAND), hand->accel_m_s2[0], hand->accel_m_s2[1],
        hand->accel_m_s2[2], hand->gyro_rad_s[0], hand->gyro_rad_s[1], hand->gyro_rad_s[2],
        hand->mag_uT[0], hand->mag_uT[1], hand->mag_uT[2]);
  }
  gk_device_close(device);
  gk_shutdown();
  return 0;
}
