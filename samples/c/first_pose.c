/* SPDX-License-Identifier: Apache-2.0 */
/* first_pose: the first program of the manual (docs/mainpage.md shows this file). Opens the
 * simulated right glove, runs the pose calibration that the simulated wearer performs, then takes
 * one solved pose and prints the index fingertip in the body frame.
 *
 *   gk_sample_first_pose [URI]     (default sim://?side=right; about 10 s: the two held poses)
 */
#include <glovekit/glovekit.h>
#include <stdio.h>

static int fail(const char *what, gk_result r) {
  fprintf(stderr, "%s: %s (%s)\n", what, gk_last_error_message(), gk_result_string(r));
  return 1;
}

int main(int argc, char **argv) {
  const char *uri = argc > 1 ? argv[1] : "sim://?side=right";
  gk_device *device = NULL;
  gk_frame frame = GK_FRAME_INIT;
  gk_calibration_status status = GK_CALIBRATION_STATUS_INIT;
  gk_hand_pose pose = GK_HAND_POSE_INIT;
  const float *tip_m;
  gk_result r;

  r = gk_init(NULL);
  if (r != GK_OK) return fail("gk_init", r);
  r = gk_device_open(&device, uri);
  if (r != GK_OK) return fail("gk_device_open", r);

  /* Poses need a pose calibration (docs/calibration.md): the wearer holds the N-pose, then the
   * forward pose, about 2 s each; the simulator's wearer does so by itself. Started before the
   * stream, the run sees every frame. */
  r = gk_calibration_start(device, GK_CALIBRATION_POSE, 0);
  if (r != GK_OK) return fail("gk_calibration_start", r);
  r = gk_device_start(device);
  if (r != GK_OK) return fail("gk_device_start", r);
  while (!status.done) { /* one status check per new frame: 100 Hz, no busy loop */
    r = gk_device_wait_frame(device, GK_SIDE_RIGHT, frame.index, 1000000000, &frame);
    if (r != GK_OK) return fail("gk_device_wait_frame", r);
    r = gk_calibration_get_status(device, GK_SIDE_RIGHT, &status);
    if (r != GK_OK) return fail("gk_calibration_get_status", r);
  }
  r = gk_calibration_finish(device, NULL);
  if (r != GK_OK) return fail("gk_calibration_finish", r);

  /* From now on every frame is solved: take the next pose and read one joint of it. */
  r = gk_device_wait_pose(device, GK_SIDE_RIGHT, 0, 1000000000, &pose);
  if (r != GK_OK) return fail("gk_device_wait_pose", r);
  tip_m = pose.joints[GK_JOINT_INDEX_TIP].position_m;
  printf(
      "frame %llu: right %s at x %+.3f y %+.3f z %+.3f m (body frame: +X right, +Y up, -Z "
      "forward)\n",
      (unsigned long long)pose.index, gk_joint_name(GK_JOINT_INDEX_TIP), tip_m[0], tip_m[1],
      tip_m[2]);

  gk_device_close(device);
  gk_shutdown();
  return 0;
}
