// SPDX-License-Identifier: Apache-2.0
// The hand geometry through the C API (docs/body-model.md): defaults for given measurements, set
// and get per side, body measurements rescaling it, and every refusal naming its field with
// nothing changed.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <string>

namespace {

std::string last_error() { return gk_last_error_message(); }

gk_hand_geometry new_geometry() {
  gk_hand_geometry g{};
  g.struct_size = sizeof g;
  return g;
}

bool same(const gk_hand_geometry &a, const gk_hand_geometry &b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

/// Every length of @p a within @p tol_m of @p b's.
void expect_near(const gk_hand_geometry &a, const gk_hand_geometry &b, float tol_m) {
  const auto *pa = reinterpret_cast<const float *>(reinterpret_cast<const char *>(&a) + 4);
  const auto *pb = reinterpret_cast<const float *>(reinterpret_cast<const char *>(&b) + 4);
  for (std::size_t i = 0; i < (sizeof a - 4) / sizeof(float); ++i) EXPECT_NEAR(pa[i], pb[i], tol_m);
}

class GeometryApi : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(gk_init(nullptr), GK_OK);
    ASSERT_EQ(gk_device_open(&device_, "sim://?realtime=0&side=both"), GK_OK) << last_error();
  }
  void TearDown() override {
    EXPECT_EQ(gk_device_close(device_), GK_OK);
    ASSERT_EQ(gk_shutdown(), GK_OK);
  }
  gk_hand_geometry get(gk_side side) {
    gk_hand_geometry g = new_geometry();
    EXPECT_EQ(gk_device_get_hand_geometry(device_, side, &g), GK_OK) << last_error();
    return g;
  }
  gk_device *device_ = nullptr;
};

TEST_F(GeometryApi, TheDeviceStartsWithTheDefaultsOfTheDefaultMeasurements) {
  const gk_body_measurements m = GK_BODY_MEASUREMENTS_INIT;
  gk_hand_geometry defaults = new_geometry();
  ASSERT_EQ(gk_hand_geometry_from_measurements(&m, &defaults), GK_OK) << last_error();
  // The engine starts from the double-precision defaults (0.185 m), GK_BODY_MEASUREMENTS_INIT
  // holds their float values: equal to float precision.
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) expect_near(get(side), defaults, 1e-8f);
  // docs/body-model.md: middle proximal phalanx 0.277 HL, index MCP 0.30 HW radial (-X).
  EXPECT_FLOAT_EQ(defaults.finger_phalanx_length_m[1][0], static_cast<float>(0.277 * 0.185f));
  EXPECT_FLOAT_EQ(defaults.finger_mcp_m[0][0], static_cast<float>(-0.30 * 0.085f));
  EXPECT_LT(defaults.thumb_cmc_m[0], 0.0f);  // the thumb is on the -X side of the right hand
  EXPECT_GT(defaults.joint_radius_m[GK_JOINT_PALM], 0.0f);
}

TEST_F(GeometryApi, SetIsPerSideAndBodyMeasurementsRescaleBothSides) {
  gk_hand_geometry g = get(GK_SIDE_RIGHT);
  const gk_hand_geometry left_before = get(GK_SIDE_LEFT);
  g.finger_phalanx_length_m[0][2] = 0.0251f;  // index distal
  g.finger_mcp_m[3][2] = -0.070f;             // little knuckle
  g.thumb_length_m[0] = 0.050f;
  ASSERT_EQ(gk_device_set_hand_geometry(device_, GK_SIDE_RIGHT, &g), GK_OK) << last_error();
  EXPECT_TRUE(same(get(GK_SIDE_RIGHT), g));
  EXPECT_TRUE(same(get(GK_SIDE_LEFT), left_before));
  // The arm keeps the measurements: they are unchanged by a geometry.
  gk_body_measurements got{};
  got.struct_size = sizeof got;
  ASSERT_EQ(gk_device_get_body_measurements(device_, &got), GK_OK);
  EXPECT_FLOAT_EQ(got.forearm_length_m, 0.265f);

  gk_body_measurements m = GK_BODY_MEASUREMENTS_INIT;
  m.hand_length_m = 0.20f;
  ASSERT_EQ(gk_device_set_body_measurements(device_, &m), GK_OK) << last_error();
  gk_hand_geometry scaled = new_geometry();
  ASSERT_EQ(gk_hand_geometry_from_measurements(&m, &scaled), GK_OK);
  EXPECT_TRUE(same(get(GK_SIDE_RIGHT), scaled));
  EXPECT_TRUE(same(get(GK_SIDE_LEFT), scaled));
}

TEST_F(GeometryApi, BadInputIsRefusedNamingTheFieldAndNothingChanges) {
  const gk_hand_geometry good = get(GK_SIDE_LEFT);
  struct Case {
    const char *field;
    void (*edit)(gk_hand_geometry &);
  };
  const Case cases[] = {
      {"fingers.index.proximal_m",
       [](gk_hand_geometry &g) { g.finger_phalanx_length_m[0][0] = 0; }},
      {"fingers.middle.intermediate_m",
       [](gk_hand_geometry &g) { g.finger_phalanx_length_m[1][1] = NAN; }},
      {"fingers.ring.distal_m", [](gk_hand_geometry &g) { g.finger_phalanx_length_m[2][2] = -1; }},
      // 2.4 cm typed as 2.4 (centimetres for metres)
      {"fingers.little.proximal_m",
       [](gk_hand_geometry &g) { g.finger_phalanx_length_m[3][0] = 2.4f; }},
      {"fingers.index.mcp_m[2]", [](gk_hand_geometry &g) { g.finger_mcp_m[0][2] = 0.03f; }},
      {"fingers.ring.mcp_m[0]", [](gk_hand_geometry &g) { g.finger_mcp_m[2][0] = INFINITY; }},
      {"fingers.middle.metacarpal_base_m[2]",
       [](gk_hand_geometry &g) { g.finger_metacarpal_base_m[1][2] = -0.15f; }},
      {"thumb.cmc_m[0]", [](gk_hand_geometry &g) { g.thumb_cmc_m[0] = -1.0f; }},
      {"thumb.proximal_m", [](gk_hand_geometry &g) { g.thumb_length_m[1] = 0.0f; }},
      {"joint_radius_m.thumb_tip", [](gk_hand_geometry &g) { g.joint_radius_m[5] = NAN; }},
  };
  for (const Case &c : cases) {
    gk_hand_geometry bad = good;
    c.edit(bad);
    EXPECT_EQ(gk_device_set_hand_geometry(device_, GK_SIDE_LEFT, &bad), GK_ERROR_INVALID_ARGUMENT)
        << c.field;
    EXPECT_NE(last_error().find(c.field), std::string::npos) << c.field << ": " << last_error();
    EXPECT_NE(last_error().find("gk_device_set_hand_geometry"), std::string::npos);
    EXPECT_TRUE(same(get(GK_SIDE_LEFT), good)) << c.field << ": the refused call changed nothing";
  }
  EXPECT_EQ(gk_device_set_hand_geometry(device_, GK_SIDE_LEFT, nullptr), GK_ERROR_INVALID_ARGUMENT);
  gk_hand_geometry small = good;
  small.struct_size = 8;
  EXPECT_EQ(gk_device_set_hand_geometry(device_, GK_SIDE_LEFT, &small), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("struct_size"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_set_hand_geometry(device_, static_cast<gk_side>(7), &good),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_set_hand_geometry(nullptr, GK_SIDE_LEFT, &good), GK_ERROR_INVALID_ARGUMENT);
  gk_hand_geometry out{};
  EXPECT_EQ(gk_device_get_hand_geometry(device_, GK_SIDE_LEFT, &out), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_get_hand_geometry(device_, GK_SIDE_LEFT, nullptr), GK_ERROR_INVALID_ARGUMENT);

  gk_body_measurements m = GK_BODY_MEASUREMENTS_INIT;
  m.hand_width_m = 0.0f;
  gk_hand_geometry d = new_geometry();
  EXPECT_EQ(gk_hand_geometry_from_measurements(&m, &d), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("hand_width_m"), std::string::npos) << last_error();
  EXPECT_EQ(gk_hand_geometry_from_measurements(nullptr, &d), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(same(get(GK_SIDE_LEFT), good));
}

}  // namespace
