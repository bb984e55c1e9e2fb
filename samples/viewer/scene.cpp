// SPDX-License-Identifier: Apache-2.0
#include "viewer/scene.hpp"

#include <algorithm>
#include <cmath>

namespace gk::viewer {

namespace {
constexpr float kDegToRad = 0.017453292519943295f;
}

Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 operator*(Vec3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
float length(Vec3 a) { return std::sqrt(dot(a, a)); }
Vec3 normalize(Vec3 a) {
  const float n = length(a);
  return n > 0.0f ? a * (1.0f / n) : Vec3{0.0f, 0.0f, 0.0f};
}

Mat4 Mat4::identity() {
  Mat4 r;
  r.m[0] = r.m[5] = r.m[10] = r.m[15] = 1.0f;
  return r;
}

Mat4 operator*(const Mat4 &a, const Mat4 &b) {
  Mat4 r;
  for (int c = 0; c < 4; ++c) {
    for (int row = 0; row < 4; ++row) {
      float s = 0.0f;
      for (int k = 0; k < 4; ++k) s += a.m[k * 4 + row] * b.m[c * 4 + k];
      r.m[c * 4 + row] = s;
    }
  }
  return r;
}

Mat4 look_at(Vec3 eye, Vec3 target, Vec3 up) {
  const Vec3 f = normalize(target - eye);
  const Vec3 s = normalize(cross(f, up));
  const Vec3 u = cross(s, f);
  Mat4 r = Mat4::identity();
  r.m[0] = s.x;
  r.m[4] = s.y;
  r.m[8] = s.z;
  r.m[1] = u.x;
  r.m[5] = u.y;
  r.m[9] = u.z;
  r.m[2] = -f.x;
  r.m[6] = -f.y;
  r.m[10] = -f.z;
  r.m[12] = -dot(s, eye);
  r.m[13] = -dot(u, eye);
  r.m[14] = dot(f, eye);
  return r;
}

Mat4 perspective(float fov_y_rad, float aspect, float near_m, float far_m) {
  const float f = 1.0f / std::tan(0.5f * fov_y_rad);
  Mat4 r;
  r.m[0] = f / aspect;
  r.m[5] = f;
  r.m[10] = (far_m + near_m) / (near_m - far_m);
  r.m[11] = -1.0f;
  r.m[14] = 2.0f * far_m * near_m / (near_m - far_m);
  return r;
}

Vec3 rotate(const float q[4], Vec3 v) {
  // v' = v + 2 w (u x v) + 2 u x (u x v), u the vector part: the expanded q v q^-1.
  const Vec3 u{q[1], q[2], q[3]};
  const Vec3 t = cross(u, v) * 2.0f;
  return v + t * q[0] + cross(u, t);
}

Vec3 OrbitCamera::eye() const {
  const float yaw = yaw_deg * kDegToRad;
  const float pitch = pitch_deg * kDegToRad;
  const Vec3 dir{std::cos(pitch) * std::sin(yaw), std::sin(pitch), std::cos(pitch) * std::cos(yaw)};
  return target + dir * distance_m;
}

std::array<float, 3> material_rgb(Material m) {
  switch (m) {
    case Material::kLeft:
      return {0.22f, 0.48f, 0.95f};
    case Material::kRight:
      return {0.95f, 0.48f, 0.12f};
    case Material::kBody:
      return {0.52f, 0.54f, 0.58f};
  }
  return {0.5f, 0.5f, 0.5f};
}

bool left_drawn_on_right(const OrbitCamera &camera, bool previous, float hysteresis) {
  // Row 0 of the view matrix is the screen's right in body coordinates: its x component is how
  // much of body +X (towards the user's right arm) points to the right of the screen.
  const float right_arm_rightwards = camera.view().m[0];
  if (right_arm_rightwards < -hysteresis) return true;
  if (right_arm_rightwards > hysteresis) return false;
  return previous;
}

Mat4 OrbitCamera::view() const { return look_at(eye(), target, {0.0f, 1.0f, 0.0f}); }

Mat4 OrbitCamera::projection(float aspect) const {
  return perspective(fov_y_deg * kDegToRad, aspect, near_m, far_m);
}

void OrbitCamera::orbit(float dx_px, float dy_px) {
  yaw_deg = std::fmod(yaw_deg - 0.3f * dx_px, 360.0f);
  pitch_deg = std::clamp(pitch_deg + 0.3f * dy_px, -89.0f, 89.0f);
}

void OrbitCamera::pan(float dx_px, float dy_px, float height_px) {
  // One pixel is this many metres at the target's distance.
  const float m_per_px =
      2.0f * distance_m * std::tan(0.5f * fov_y_deg * kDegToRad) / std::max(height_px, 1.0f);
  const Vec3 f = normalize(target - eye());
  const Vec3 s = normalize(cross(f, {0.0f, 1.0f, 0.0f}));
  const Vec3 u = cross(s, f);
  target = target - s * (dx_px * m_per_px) + u * (dy_px * m_per_px);
}

void OrbitCamera::zoom(float steps) {
  distance_m = std::clamp(distance_m * std::pow(0.9f, steps), 0.2f, 15.0f);
}

Projected project(const Mat4 &view, const Mat4 &projection, const Rect &viewport, Vec3 p) {
  const Mat4 vp = projection * view;
  const float *m = vp.m.data();
  const float cx = m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12];
  const float cy = m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13];
  const float cw = m[3] * p.x + m[7] * p.y + m[11] * p.z + m[15];
  Projected r;
  r.depth_m = cw;  // the perspective w is the distance along the view axis
  if (cw <= 0.0f) return r;
  const float ndc_x = cx / cw;
  const float ndc_y = cy / cw;
  r.x_px =
      static_cast<float>(viewport.x) + (0.5f * ndc_x + 0.5f) * static_cast<float>(viewport.width);
  r.y_px =
      static_cast<float>(viewport.y) + (0.5f - 0.5f * ndc_y) * static_cast<float>(viewport.height);
  return r;
}

const std::array<gk_joint, kTips> kTipJoints = {GK_JOINT_THUMB_TIP, GK_JOINT_INDEX_TIP,
                                                GK_JOINT_MIDDLE_TIP, GK_JOINT_RING_TIP,
                                                GK_JOINT_LITTLE_TIP};

Scene::Scene() {
  capsules.reserve(2 * GK_JOINT_COUNT + 8);
  spheres.reserve(2 * GK_JOINT_COUNT + 8);
  polygons.reserve(2);
  lines.reserve(2 * GK_JOINT_COUNT * 3 + 64);
  trace_lines.reserve(2 * kTips * kTracePoints);
}

void Scene::clear() {
  capsules.clear();
  spheres.clear();
  polygons.clear();
  lines.clear();
  trace_lines.clear();
}

namespace {

Vec3 position(const gk_hand_pose &pose, gk_joint j) {
  const float *p = pose.joints[j].position_m;
  return {p[0], p[1], p[2]};
}

void add_side(Scene &scene, const gk_hand_pose &pose, const SceneOptions &options) {
  const Material material = pose.side == GK_SIDE_LEFT ? Material::kLeft : Material::kRight;
  // One frustum per bone of the chain that gk_joint_parent() describes, except the short one from
  // the wrist to the palm centre: the palm polygon covers it.
  for (int j = 0; j < GK_JOINT_COUNT; ++j) {
    const auto joint = static_cast<gk_joint>(j);
    const int32_t parent = gk_joint_parent(joint);
    if (parent < 0 || joint == GK_JOINT_PALM) continue;
    const auto pj = static_cast<gk_joint>(parent);
    scene.capsules.push_back({position(pose, pj), position(pose, joint), pose.joints[pj].radius_m,
                              pose.joints[joint].radius_m, material});
  }
  for (int j = 0; j < GK_JOINT_COUNT; ++j) {
    if (j == GK_JOINT_PALM) continue;
    scene.spheres.push_back(
        {position(pose, static_cast<gk_joint>(j)), pose.joints[j].radius_m, material});
  }
  // The palm: the metacarpal bases and the knuckles, in order around it.
  Polygon palm;
  palm.material = material;
  for (gk_joint j : {GK_JOINT_INDEX_METACARPAL, GK_JOINT_INDEX_PROXIMAL, GK_JOINT_MIDDLE_PROXIMAL,
                     GK_JOINT_RING_PROXIMAL, GK_JOINT_LITTLE_PROXIMAL, GK_JOINT_LITTLE_METACARPAL,
                     GK_JOINT_WRIST}) {
    palm.points[palm.count++] = position(pose, j);
  }
  scene.polygons.push_back(palm);
  if (options.axes) {
    for (int j = 0; j < GK_JOINT_COUNT; ++j) {
      const gk_joint_pose &jp = pose.joints[j];
      const float len_m = j >= GK_JOINT_SHOULDER || j == GK_JOINT_WRIST ? 0.06f : 0.02f;
      const Vec3 o = position(pose, static_cast<gk_joint>(j));
      scene.lines.push_back({o, o + rotate(jp.orientation, {len_m, 0, 0}), {0.9f, 0.1f, 0.1f}});
      scene.lines.push_back({o, o + rotate(jp.orientation, {0, len_m, 0}), {0.1f, 0.7f, 0.1f}});
      scene.lines.push_back({o, o + rotate(jp.orientation, {0, 0, len_m}), {0.1f, 0.2f, 0.9f}});
    }
  }
}

void add_traces(Scene &scene, const Traces &traces, gk_side side) {
  // Older points fade towards the background colour, so the direction of motion shows.
  const std::array<float, 3> base = side == GK_SIDE_LEFT ? std::array<float, 3>{0.1f, 0.3f, 0.8f}
                                                         : std::array<float, 3>{0.8f, 0.3f, 0.05f};
  const std::array<float, 3> faded = {0.8f, 0.82f, 0.86f};
  for (std::size_t t = 0; t < kTips; ++t) {
    for (std::size_t i = 1; i < traces.count; ++i) {
      const float age = 1.0f - static_cast<float>(i) / static_cast<float>(traces.count);
      std::array<float, 3> rgb{};
      for (int c = 0; c < 3; ++c) rgb[c] = base[c] + (faded[c] - base[c]) * age;
      scene.trace_lines.push_back({traces.points[t][i - 1], traces.points[t][i], rgb});
    }
  }
}

}  // namespace

void build_scene(Scene &scene, const gk_hand_pose *const poses[2], const Traces *const traces[2],
                 const SceneOptions &options) {
  scene.clear();
  if (options.body) {
    // A plain mannequin for orientation: the shoulder line between the two shoulder joint centres
    // (the poses' own when there are poses), a torso, a neck and a head.
    Vec3 shoulder[2] = {{-0.18f, 0.0f, 0.0f}, {0.18f, 0.0f, 0.0f}};
    for (int s = 0; s < 2; ++s) {
      if (poses[s] != nullptr) shoulder[s] = position(*poses[s], GK_JOINT_SHOULDER);
    }
    const Vec3 chest{0.0f, -0.1f, 0.03f}, hips{0.0f, -0.55f, 0.03f};
    const Vec3 neck_low{0.0f, 0.0f, 0.02f}, neck_high{0.0f, 0.13f, 0.02f};
    scene.capsules.push_back({shoulder[0], shoulder[1], 0.045f, 0.045f, Material::kBody});
    scene.capsules.push_back({chest, hips, 0.13f, 0.12f, Material::kBody});
    scene.capsules.push_back({neck_low, neck_high, 0.045f, 0.045f, Material::kBody});
    scene.spheres.push_back({shoulder[0], 0.045f, Material::kBody});
    scene.spheres.push_back({shoulder[1], 0.045f, Material::kBody});
    scene.spheres.push_back({chest, 0.13f, Material::kBody});
    scene.spheres.push_back({hips, 0.12f, Material::kBody});
    scene.spheres.push_back({{0.0f, 0.24f, 0.02f}, 0.1f, Material::kBody});
  }
  for (int s = 0; s < 2; ++s) {
    if (poses[s] != nullptr) add_side(scene, *poses[s], options);
    if (options.traces && traces[s] != nullptr) {
      add_traces(scene, *traces[s], static_cast<gk_side>(s));
    }
  }
  if (options.grid) {
    constexpr float kFloorY = -1.45f, kHalf = 2.0f, kStep = 0.25f;
    for (int i = 0; i <= 16; ++i) {
      const float c = -kHalf + kStep * static_cast<float>(i);
      const std::array<float, 3> rgb = {0.7f, 0.72f, 0.76f};
      scene.lines.push_back({{c, kFloorY, -kHalf}, {c, kFloorY, kHalf}, rgb});
      scene.lines.push_back({{-kHalf, kFloorY, c}, {kHalf, kFloorY, c}, rgb});
    }
  }
}

}  // namespace gk::viewer
