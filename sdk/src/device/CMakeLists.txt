# SPDX-License-Identifier: Apache-2.0
gk_stage(device
  SOURCES device.cpp link.cpp link_frames.cpp frame_pipeline.cpp unit_filters.cpp calibration_keeper.cpp calibration_runs.cpp recorder.cpp pose_tracker.cpp pose_history.cpp sensor_calibrator.cpp streams.cpp sim_streams.cpp uri.cpp enumerate.cpp feed.cpp
          stored_calibration.cpp link_commands.cpp device_copy.cpp recorded_calibration.cpp
          replay_calibration.cpp
          discover.cpp
  DEPENDS util protocol transport calibration fusion skeleton store sim)
