// SPDX-License-Identifier: Apache-2.0
// The body-frame -> Unreal-frame conversion of the plugin (GloveKitFrame.h), on its own: this
// program links neither Unreal nor libglovekit, which shows that the header depends on neither.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>

#include "GloveKitFrame.h"

namespace {

using gk::unreal::Quat;
using gk::unreal::Transform;
using gk::unreal::Vec3;

constexpr double kTol = 1e-12;
constexpr double kPi = 3.14159265358979323846;

void expect_vec(const Vec3 &a, const Vec3 &b, double tol = kTol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

/// Same rotation: q and -q are one rotation.
void expect_same_rotation(const Quat &a, const Quat &b, double tol = 1e-12) {
  const double dot = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
  EXPECT_NEAR(std::abs(dot), 1.0, tol)
      << "(" << a.w << "," << a.x << "," << a.y << "," << a.z << ") vs (" << b.w << "," << b.x
      << "," << b.y << "," << b.z << ")";
}

void expect_transform(const Transform &a, const Transform &b, double tol = 1e-9) {
  expect_same_rotation(a.rotation, b.rotation, tol);
  expect_vec(a.translation, b.translation, tol);
}

using Mat3 = std::array<std::array<double, 3>, 3>;

Mat3 matrix_of(const Quat &q) {
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  return Mat3{{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
               {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
               {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

Mat3 multiply(const Mat3 &a, const Mat3 &b) {
  Mat3 c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) c[i][j] += a[i][k] * b[k][j];
  return c;
}

Mat3 transpose(const Mat3 &a) {
  Mat3 t{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) t[i][j] = a[j][i];
  return t;
}

double determinant(const Mat3 &m) {
  return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
         m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
         m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

/// The axis map, built column by column from to_unreal_direction() itself.
Mat3 axis_map() {
  Mat3 m{};
  const std::array<Vec3, 3> e = {Vec3{1, 0, 0}, Vec3{0, 1, 0}, Vec3{0, 0, 1}};
  for (int j = 0; j < 3; ++j) {
    const Vec3 c = gk::unreal::to_unreal_direction(e[static_cast<size_t>(j)]);
    m[0][j] = c.x;
    m[1][j] = c.y;
    m[2][j] = c.z;
  }
  return m;
}

Vec3 cross(const Vec3 &a, const Vec3 &b) {
  return Vec3{a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

Quat axis_angle(Vec3 axis, double angle_rad) {
  const double n = std::sqrt(axis.x * axis.x + axis.y * axis.y + axis.z * axis.z);
  const double s = std::sin(angle_rad / 2) / n;
  return Quat{std::cos(angle_rad / 2), axis.x * s, axis.y * s, axis.z * s};
}

/// Seeded, so every run checks the same rotations.
struct Samples {
  std::mt19937 rng{20261214};
  std::uniform_real_distribution<double> unit{-1.0, 1.0};
  Vec3 vec(double scale = 1.0) {
    return Vec3{scale * unit(rng), scale * unit(rng), scale * unit(rng)};
  }
  Quat rotation() {
    return axis_angle(vec(), 3.0 * unit(rng));  // angles up to +-3 rad
  }
  Transform transform() { return Transform{rotation(), vec(0.5)}; }
};

TEST(UnrealFrame, BodyAxesBecomeUnrealAxes) {
  using gk::unreal::to_unreal_direction;
  expect_vec(to_unreal_direction(Vec3{1, 0, 0}), Vec3{0, 1, 0});   // user's right -> +Y (right)
  expect_vec(to_unreal_direction(Vec3{0, 1, 0}), Vec3{0, 0, 1});   // up -> +Z (up)
  expect_vec(to_unreal_direction(Vec3{0, 0, -1}), Vec3{1, 0, 0});  // forward -> +X (forward)
}

TEST(UnrealFrame, PositionsBecomeCentimetres) {
  // 10 cm right, 20 cm up, 30 cm forward of the body origin.
  expect_vec(gk::unreal::to_unreal_position_cm(Vec3{0.1, 0.2, -0.3}), Vec3{30, 10, 20}, 1e-12);
  expect_vec(gk::unreal::to_body_position_m(Vec3{30, 10, 20}), Vec3{0.1, 0.2, -0.3}, 1e-15);
}

TEST(UnrealFrame, TheAxisMapIsAReflection) {
  // Right-handed to left-handed: det = -1, and the cross product of mapped vectors is minus the
  // mapped cross product.
  EXPECT_NEAR(determinant(axis_map()), -1.0, kTol);
  Samples s;
  for (int i = 0; i < 20; ++i) {
    const Vec3 a = s.vec(), b = s.vec();
    const Vec3 mapped_cross = gk::unreal::to_unreal_direction(cross(a, b));
    const Vec3 cross_mapped =
        cross(gk::unreal::to_unreal_direction(a), gk::unreal::to_unreal_direction(b));
    expect_vec(cross_mapped, Vec3{-mapped_cross.x, -mapped_cross.y, -mapped_cross.z});
  }
}

TEST(UnrealFrame, RotationsAreConjugatedByTheAxisMap) {
  // R_unreal = M R_body M^T, element by element, and still a proper rotation.
  const Mat3 m = axis_map();
  Samples s;
  for (int i = 0; i < 50; ++i) {
    const Quat q = s.rotation();
    const Mat3 expected = multiply(multiply(m, matrix_of(q)), transpose(m));
    const Mat3 got = matrix_of(gk::unreal::to_unreal_rotation(q));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[r][c], expected[r][c], 1e-12);
    EXPECT_NEAR(determinant(got), 1.0, 1e-12);
  }
}

TEST(UnrealFrame, ARotatedVectorMapsToTheMappedRotationOfTheMappedVector) {
  Samples s;
  for (int i = 0; i < 50; ++i) {
    const Quat q = s.rotation();
    const Vec3 v = s.vec();
    expect_vec(
        gk::unreal::to_unreal_direction(gk::unreal::rotate(q, v)),
        gk::unreal::rotate(gk::unreal::to_unreal_rotation(q), gk::unreal::to_unreal_direction(v)));
  }
}

TEST(UnrealFrame, AYawToTheLeftStaysAYawToTheLeft) {
  // +90 deg about body +Y (right-handed: counter-clockwise seen from above) turns forward into
  // left. In Unreal it is the quaternion (w, x, y, z) = (cos 45, 0, 0, -sin 45), a rotation about
  // -Z: Unreal's yaw is positive to the right, so this is yaw -90, and it turns +X (forward)
  // into -Y (left).
  const Quat yaw_left_body = axis_angle(Vec3{0, 1, 0}, kPi / 2);
  expect_vec(gk::unreal::rotate(yaw_left_body, Vec3{0, 0, -1}), Vec3{-1, 0, 0});
  const Quat q = gk::unreal::to_unreal_rotation(yaw_left_body);
  EXPECT_NEAR(q.w, std::sqrt(0.5), kTol);
  EXPECT_NEAR(q.x, 0.0, kTol);
  EXPECT_NEAR(q.y, 0.0, kTol);
  EXPECT_NEAR(q.z, -std::sqrt(0.5), kTol);
  expect_vec(gk::unreal::rotate(q, Vec3{1, 0, 0}), Vec3{0, -1, 0});
}

TEST(UnrealFrame, TheForwardPoseIsTheIdentityInBothFrames) {
  // docs/frames.md: in the forward pose every joint frame equals the body frame.
  expect_same_rotation(gk::unreal::to_unreal_rotation(Quat{}), Quat{});
}

TEST(UnrealFrame, TheRightHandInTheNPoseMapsToKnownValues) {
  // docs/frames.md, N-pose, right side: joint +Z = body +Y, +Y = body +X, +X = body +Z. That
  // rotation has the columns (body Z, body X, body Y): -120 deg about (1, 1, 1), i.e.
  // q_body_from_joint = (0.5, -0.5, -0.5, -0.5).
  const Quat q_body = {0.5, -0.5, -0.5, -0.5};
  expect_vec(gk::unreal::rotate(q_body, Vec3{0, 0, 1}), Vec3{0, 1, 0});
  expect_vec(gk::unreal::rotate(q_body, Vec3{0, 1, 0}), Vec3{1, 0, 0});
  expect_vec(gk::unreal::rotate(q_body, Vec3{1, 0, 0}), Vec3{0, 0, 1});
  // In Unreal: (0.5, -0.5, 0.5, 0.5); the bone's +X (towards the fingertips) points down and its
  // +Z (the back of the hand) to the right, away from the thigh, as the arm hangs.
  const Quat q = gk::unreal::to_unreal_rotation(q_body);
  EXPECT_NEAR(q.w, 0.5, kTol);
  EXPECT_NEAR(q.x, -0.5, kTol);
  EXPECT_NEAR(q.y, 0.5, kTol);
  EXPECT_NEAR(q.z, 0.5, kTol);
  expect_vec(gk::unreal::rotate(q, Vec3{1, 0, 0}), Vec3{0, 0, -1});
  expect_vec(gk::unreal::rotate(q, Vec3{0, 0, 1}), Vec3{0, 1, 0});
  // A right wrist 0.2 m right of the midline and 0.55 m below the shoulders, 0.05 m forward.
  const Transform t =
      gk::unreal::to_unreal_transform_cm(Transform{q_body, Vec3{0.2, -0.55, -0.05}});
  expect_vec(t.translation, Vec3{5, 20, -55}, 1e-12);
  expect_same_rotation(t.rotation, q);
}

TEST(UnrealFrame, CompositionIsPreserved) {
  // to_unreal(parent * child) = to_unreal(parent) * to_unreal(child), and so for relative().
  Samples s;
  for (int i = 0; i < 50; ++i) {
    const Transform body_from_parent = s.transform();
    const Transform parent_from_child = s.transform();
    const Transform body_from_child = gk::unreal::compose(body_from_parent, parent_from_child);
    const Transform u_parent = gk::unreal::to_unreal_transform_cm(body_from_parent);
    const Transform u_child = gk::unreal::to_unreal_transform_cm(body_from_child);
    expect_transform(
        gk::unreal::to_unreal_transform_cm(body_from_child),
        gk::unreal::compose(u_parent, gk::unreal::to_unreal_transform_cm(parent_from_child)));
    expect_transform(gk::unreal::relative(u_parent, u_child),
                     gk::unreal::to_unreal_transform_cm(parent_from_child));
    expect_vec(
        gk::unreal::rotate(gk::unreal::multiply(u_parent.rotation, u_child.rotation),
                           Vec3{1, 2, 3}),
        gk::unreal::rotate(u_parent.rotation, gk::unreal::rotate(u_child.rotation, Vec3{1, 2, 3})));
  }
}

TEST(UnrealFrame, RoundTripsReturnTheInput) {
  Samples s;
  for (int i = 0; i < 50; ++i) {
    const Vec3 p = s.vec(2.0);
    expect_vec(gk::unreal::to_body_position_m(gk::unreal::to_unreal_position_cm(p)), p, 1e-14);
    expect_vec(gk::unreal::to_unreal_position_cm(gk::unreal::to_body_position_m(p)), p, 1e-14);
    const Quat q = s.rotation();
    const Quat back = gk::unreal::to_body_rotation(gk::unreal::to_unreal_rotation(q));
    EXPECT_EQ(back.w, q.w);
    EXPECT_EQ(back.x, q.x);
    EXPECT_EQ(back.y, q.y);
    EXPECT_EQ(back.z, q.z);
    const Transform t = s.transform();
    expect_transform(gk::unreal::to_body_transform_m(gk::unreal::to_unreal_transform_cm(t)), t,
                     1e-14);
    expect_transform(gk::unreal::compose(t, gk::unreal::inverse(t)), Transform{}, 1e-14);
  }
}

TEST(UnrealFrame, LengthsScaleByAHundredAndAnglesStay) {
  Samples s;
  for (int i = 0; i < 20; ++i) {
    const Vec3 a = s.vec(), b = s.vec();
    const Vec3 ua = gk::unreal::to_unreal_position_cm(a), ub = gk::unreal::to_unreal_position_cm(b);
    const double d_m = std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                                 (a.z - b.z) * (a.z - b.z));
    const double d_cm = std::sqrt((ua.x - ub.x) * (ua.x - ub.x) + (ua.y - ub.y) * (ua.y - ub.y) +
                                  (ua.z - ub.z) * (ua.z - ub.z));
    EXPECT_NEAR(d_cm, 100.0 * d_m, 1e-12);
    const Quat q = s.rotation();
    EXPECT_NEAR(gk::unreal::to_unreal_rotation(q).w, q.w, 0.0);  // same angle of rotation
  }
}

TEST(UnrealFrame, InvalidQuaternionsBecomeTheIdentity) {
  expect_same_rotation(gk::unreal::normalized(Quat{0, 0, 0, 0}), Quat{});
  expect_same_rotation(gk::unreal::normalized(Quat{NAN, 0, 0, 0}), Quat{});
  expect_same_rotation(gk::unreal::normalized(Quat{2, 0, 0, 0}), Quat{});
  const Quat n = gk::unreal::normalized(Quat{0, 3, 0, 4});
  EXPECT_NEAR(n.x, 0.6, kTol);
  EXPECT_NEAR(n.z, 0.8, kTol);
}

}  // namespace
