# SPDX-License-Identifier: Apache-2.0
# Hand gestures from a solved pose (docs/gestures.md): pinch, grab, curl, splay, aim. Pure
# computation on the skeleton's joints; the C API (capi/gestures.cpp) feeds it gk_hand_pose.
gk_stage(gestures SOURCES gestures.cpp DEPENDS util skeleton LIBS Eigen3::Eigen)
