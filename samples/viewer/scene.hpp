// SPDX-License-Identifier: Apache-2.0
// The viewer's scene without OpenGL: small vector math, the orbit camera, and the list of shapes
// (capsules, spheres, palm polygons, polylines) built from the solved poses of the C API. The
// renderer draws exactly this list and the screenshot's sidecar JSON describes it, so a test can
// project the same shapes with the same camera and check the picture.
//
// Frames: everything is in the body frame of gk_hand_pose (origin midway between the shoulder
// joint centres, +X to the user's right, +Y up, -Z forward at pose calibration, metres).
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <cstddef>
#include <initializer_list>
#include <vector>

namespace gk::viewer {

struct Vec3 {
  float x = 0.0f, y = 0.0f, z = 0.0f;
};

Vec3 operator+(Vec3 a, Vec3 b);
Vec3 operator-(Vec3 a, Vec3 b);
Vec3 operator*(Vec3 a, float s);
float dot(Vec3 a, Vec3 b);
Vec3 cross(Vec3 a, Vec3 b);
float length(Vec3 a);
Vec3 normalize(Vec3 a);

/// Column-major 4x4 matrix, as OpenGL takes it: m[column * 4 + row].
struct Mat4 {
  std::array<float, 16> m{};
  static Mat4 identity();
};
Mat4 operator*(const Mat4 &a, const Mat4 &b);
/// The view matrix of an eye at @p eye looking at @p target, @p up roughly up (gluLookAt).
Mat4 look_at(Vec3 eye, Vec3 target, Vec3 up);
/// The OpenGL perspective projection (gluPerspective): clip space z in [-w, w].
Mat4 perspective(float fov_y_rad, float aspect, float near_m, float far_m);

/// Rotates @p v by the unit quaternion @p q_wxyz (w, x, y, z), as q v q^-1.
Vec3 rotate(const float q_wxyz[4], Vec3 v);

/// Orbit camera about a target: yaw about body +Y (0: the eye behind the user, on +Z; 180 deg: in
/// front), pitch above the horizontal, distance from the target.
struct OrbitCamera {
  Vec3 target{0.0f, -0.18f, -0.3f};
  float yaw_deg = 160.0f;
  float pitch_deg = 38.0f;
  float distance_m = 1.3f;
  float fov_y_deg = 40.0f;
  float near_m = 0.05f;
  float far_m = 20.0f;

  Vec3 eye() const;
  Mat4 view() const;
  Mat4 projection(float aspect) const;
  /// Turns by a mouse drag (pixels): 0.3 deg per pixel, pitch kept within +-89 deg.
  void orbit(float dx_px, float dy_px);
  /// Moves the target in the view plane by a drag of (dx, dy) pixels of a viewport @p height_px
  /// tall.
  void pan(float dx_px, float dy_px, float height_px);
  /// Scroll: each step brings the eye 10 % closer (negative: farther), 0.2..15 m.
  void zoom(float steps);
};

/// A rectangle of the window in pixels, origin at the top left (ImGui's and the PNG's convention).
struct Rect {
  int x = 0, y = 0, width = 0, height = 0;
};

/// Where a body-frame point lands in the window: pixel coordinates (origin top left, x right, y
/// down; pixel (i, j) covers [i, i+1) x [j, j+1)) and its distance in front of the eye. Points
/// behind the eye have depth_m <= 0 and no meaningful pixel.
struct Projected {
  float x_px = 0.0f, y_px = 0.0f;
  float depth_m = 0.0f;
};
Projected project(const Mat4 &view, const Mat4 &projection, const Rect &viewport, Vec3 p_body_m);

/// What a shape is painted with: one colour per side, the body, the traces.
enum class Material { kLeft, kRight, kBody };

/// The colour of @p m, 0..1 (left blue, right orange): the renderer paints with it and the
/// panels' colour key shows it, so the key cannot disagree with the picture.
std::array<float, 3> material_rgb(Material m);

/// Whether @p camera draws the user's left arm to the right of the right arm: body +X (the
/// user's right) points to the left of the screen, as when the eye is in front of the user
/// (the default view). Within @p hysteresis (0..1, the share of body +X along the screen's
/// horizontal) of a side view it keeps @p previous, so the panels do not flip back and forth.
bool left_drawn_on_right(const OrbitCamera &camera, bool previous, float hysteresis = 0.15f);

/// A tapered capsule: a cone frustum from a (radius ra) to b (radius rb) with a sphere at each end
/// is drawn as the frustum plus the two spheres of the joints.
struct Capsule {
  Vec3 a, b;
  float radius_a_m = 0.0f, radius_b_m = 0.0f;
  Material material = Material::kBody;
};

struct Sphere {
  Vec3 centre;
  float radius_m = 0.0f;
  Material material = Material::kBody;
};

/// A flat convex polygon (the palm), drawn two-sided.
struct Polygon {
  std::array<Vec3, 8> points{};
  std::size_t count = 0;
  Material material = Material::kBody;
};

/// A line through points (a fingertip trace) or a short axis.
struct Line {
  Vec3 a, b;
  std::array<float, 3> rgb{};
};

/// Per side, the last kTracePoints positions of each fingertip, oldest first.
constexpr std::size_t kTracePoints = 240;
constexpr std::size_t kTips = 5;
struct Traces {
  std::array<std::array<Vec3, kTracePoints>, kTips> points{};
  std::size_t count = 0;  ///< points held per tip (the same for every tip)
};

/// Which parts to draw.
struct SceneOptions {
  bool body = true;    ///< torso, shoulders and head, for orientation
  bool axes = false;   ///< every joint's frame: X red, Y green, Z blue, 2 cm
  bool traces = true;  ///< fingertip traces
  bool grid = true;    ///< a floor grid 1.45 m below the shoulders, 0.25 m squares
};

/// The shapes of one rendered frame. Capacities are fixed at construction so that building a
/// frame allocates nothing.
struct Scene {
  std::vector<Capsule> capsules;
  std::vector<Sphere> spheres;
  std::vector<Polygon> polygons;
  std::vector<Line> lines;        ///< axes and grid
  std::vector<Line> trace_lines;  ///< fingertip traces
  Scene();
  void clear();
};

/// The fingertip joints, in the order of Traces::points.
extern const std::array<gk_joint, kTips> kTipJoints;

/// Builds the shapes of @p poses (nullptr for a side without a pose) and @p traces.
void build_scene(Scene &scene, const gk_hand_pose *const poses[2], const Traces *const traces[2],
                 const SceneOptions &options);

}  // namespace gk::viewer
