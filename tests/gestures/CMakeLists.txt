# SPDX-License-Identifier: Apache-2.0
# The gesture stage (label gestures): sdk/src/gestures on model poses and the simulator's pinch
# motion; the C API's gesture tracker; the pinch detection evaluation (pinch_eval.cpp).
gk_test(gk_gestures_tests SOURCES gestures_test.cpp LIBS gk_gestures gk_sim LABELS unit gestures)
# Issue 23's pinch target on the engine (default sensor errors): prints recall, precision, onset
# latency and false pinches; see pinch_eval.cpp. The full 13 min run is an eval (not in ctest):
#   gk_eval_pinch --duration 780 --check
add_executable(gk_eval_pinch pinch_eval.cpp)
target_link_libraries(gk_eval_pinch PRIVATE glovekit gk_sim gk_warnings)
gk_test(gk_gestures_api_tests SOURCES gesture_api_test.cpp LIBS glovekit LABELS api gestures)
# 120 s of the default motion (about 5 s here): the engine's pinch begins against those of the
# same tracker on the simulator's true poses, one to one, onsets within +-30 ms.
add_test(NAME gestures.pinch_vs_truth COMMAND gk_eval_pinch --duration 120 --check-geometric)
set_tests_properties(gestures.pinch_vs_truth PROPERTIES LABELS "gestures;eval" TIMEOUT 120
  ENVIRONMENT "GLOVEKIT_CONFIG_DIR=${CMAKE_BINARY_DIR}/test-config")
# Separate program: it replaces the global operator new to count allocations.
gk_test(gk_gestures_alloc_tests SOURCES gestures_alloc_test.cpp
  LIBS gk_gestures gk_test_alloc_counter LABELS unit gestures)
