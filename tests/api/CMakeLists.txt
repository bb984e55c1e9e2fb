# SPDX-License-Identifier: Apache-2.0
# Tests of the C API, linked against the shared library exactly as a user links it. The support
# headers build fixtures with the real protocol encoder and recording writer.
gk_test(gk_api_tests
  SOURCES library_test.cpp device_test.cpp filter_test.cpp pose_test.cpp feed_test.cpp
          untrusted_input_test.cpp geometry_test.cpp
  LIBS glovekit gk_transport gk_sim Threads::Threads
  LABELS "unit;api;tsan"
  LONG PoseApi.AFactoryFreshGloveFindsBothPosesAtItsGyroOffsets)

# The struct-size rule (docs/api-stability.md, rule 5): every sized struct at its first released
# size, input and output, against the layouts as released.
gk_test(gk_api_struct_size_tests
  SOURCES struct_size_test.cpp
  LIBS glovekit Threads::Threads
  LABELS "unit;api")

# The engine's error codes at the C boundary (capi/error.hpp): every util::Errc onto its gk_result,
# the message through capi::guard() unchanged. Its own program on the static stages: guard() and
# capi::fail() are not exported from libglovekit.
gk_test(gk_api_error_map_tests
  SOURCES error_map_test.cpp ${PROJECT_SOURCE_DIR}/sdk/src/capi/library.cpp
  LIBS gk_device
  LABELS "unit;api")

# Its own program: it replaces the global operator new to count allocations.
gk_test(gk_api_alloc_tests
  SOURCES alloc_test.cpp
  LIBS glovekit gk_test_alloc_counter
  LABELS "unit;api"
  LONG Allocations.NoneAfterStartWhileStreaming)

gk_bench_sources(bm_latency.cpp LIBS glovekit)

# The guided calibration end to end, the steps held at the script's times on the gloves' clocks
# (about 2 s optimised): eval, not unit, because unoptimised (-O0 ASan) the 76 s script takes
# longer than the test's 60 s bound per step.
gk_test(gk_api_guided_tests
  SOURCES guided_calibration_test.cpp
  LIBS glovekit Threads::Threads
  LABELS "eval")

# Calibration storage through the C API: save, load, reset, bad files, replay's calibration key.
# Linked with gk_store too, to write calibration files with the store's own encoder.
gk_test(gk_api_storage_tests
  SOURCES storage_test.cpp
  LIBS glovekit gk_store gk_transport Threads::Threads
  LABELS "unit;api")

# gk_device_recenter end to end (default sensor errors): a stored calibration at one heading, the
# user at another, the re-centre's heading error printed. Real time for the re-centre's second.
gk_test(gk_api_recentre_tests
  SOURCES recentre_test.cpp
  LIBS glovekit Threads::Threads
  LABELS "unit;api")

# The angle conventions through the C API: names, typical ranges, refusals, and anatomical poses
# end to end on the simulator (default sensor errors) against its truth, converted by the
# skeleton's to_convention() (linked for that alone).
gk_test(gk_api_angles_tests
  SOURCES angle_convention_test.cpp
  LIBS glovekit gk_skeleton Threads::Threads
  LABELS "unit;api")

# gk_device_get_pose_at() on the simulated glove: refusals, a frame's time, between frames,
# predicted, and beyond the history on either side.
gk_test(gk_api_pose_at_tests
  SOURCES pose_at_test.cpp
  LIBS glovekit Threads::Threads
  LABELS "unit;api;tsan")
