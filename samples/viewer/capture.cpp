// SPDX-License-Identifier: Apache-2.0
#include "viewer/capture.hpp"

#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numeric>

#include "util/files.hpp"
#include "viewer/renderer.hpp"

namespace gk::viewer {

std::string check_writable(const std::string &path) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  std::error_code ec;
  if (path.empty()) return "the path is empty";
  if (fs::is_directory(p, ec)) return "'" + path + "' is a directory";
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  if (!fs::exists(dir, ec)) return "the directory '" + dir.string() + "' does not exist";
  if (!fs::is_directory(dir, ec)) return "'" + dir.string() + "' is not a directory";
  if (::access(dir.c_str(), W_OK) != 0) {
    return "the directory '" + dir.string() + "' is not writable: " + std::strerror(errno);
  }
  if (fs::exists(p, ec) && ::access(p.c_str(), W_OK) != 0) {
    return "'" + path + "' is not writable: " + std::strerror(errno);
  }
  return "";
}

std::string write_png(const std::string &path, const std::vector<uint8_t> &rgb, int width,
                      int height) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  image.width = static_cast<png_uint_32>(width);
  image.height = static_cast<png_uint_32>(height);
  image.format = PNG_FORMAT_RGB;
  // A negative stride: the rows are bottom-up (OpenGL's origin), the PNG's top-down.
  const png_int_32 stride = -3 * width;
  // Encoded in memory (first call: the size), then written by the one writer (util/files.hpp):
  // png_image_write_to_file() would fopen(PATH, "wb") in place.
  png_alloc_size_t size = 0;
  std::vector<uint8_t> png;
  if (png_image_write_to_memory(&image, nullptr, &size, 0, rgb.data(), stride, nullptr) != 0) {
    png.resize(size);
    if (png_image_write_to_memory(&image, png.data(), &size, 0, rgb.data(), stride, nullptr) == 0) {
      png.clear();
    }
  }
  if (png.empty()) {
    std::string why = image.message;
    png_image_free(&image);
    return why.empty() ? "libpng failed" : why;
  }
  png_image_free(&image);
  if (auto e = files::write_file(path,
                                 std::string_view(reinterpret_cast<const char *>(png.data()), size),
                                 files::FileMode::Shared)) {
    return e->reason;
  }
  return "";
}

FrameTimes summarize(std::vector<double> render_ms, const std::vector<double> &interval_ms) {
  FrameTimes t;
  t.frames = render_ms.size();
  if (render_ms.empty()) return t;
  std::sort(render_ms.begin(), render_ms.end());
  t.render_mean_ms =
      std::accumulate(render_ms.begin(), render_ms.end(), 0.0) / static_cast<double>(t.frames);
  t.render_median_ms = render_ms[t.frames / 2];
  t.render_p95_ms = render_ms[std::min(t.frames - 1, (t.frames * 95) / 100)];
  t.render_max_ms = render_ms.back();
  if (!interval_ms.empty()) {
    t.interval_mean_ms = std::accumulate(interval_ms.begin(), interval_ms.end(), 0.0) /
                         static_cast<double>(interval_ms.size());
  }
  return t;
}

namespace {

nlohmann::json vec(Vec3 v) { return nlohmann::json::array({v.x, v.y, v.z}); }

const char *material_name(Material m) {
  switch (m) {
    case Material::kLeft:
      return "left";
    case Material::kRight:
      return "right";
    case Material::kBody:
      return "body";
  }
  return "";
}

}  // namespace

std::string write_sidecar(const std::string &path, const SidecarInput &in) {
  using nlohmann::json;
  const float aspect =
      static_cast<float>(in.viewport.width) / static_cast<float>(std::max(in.viewport.height, 1));
  const Mat4 view = in.camera.view();
  const Mat4 projection = in.camera.projection(aspect);
  json j;
  j["uri"] = in.uri;
  j["image"] = {{"width", in.width}, {"height", in.height}};
  j["viewport"] = {{"x", in.viewport.x},
                   {"y", in.viewport.y},
                   {"width", in.viewport.width},
                   {"height", in.viewport.height}};
  j["background_rgb"] = json::array();
  for (float c : kBackgroundRgb) j["background_rgb"].push_back(static_cast<int>(c * 255.0f + 0.5f));
  const OrbitCamera &c = in.camera;
  j["camera"] = {{"target_m", vec(c.target)}, {"yaw_deg", c.yaw_deg},
                 {"pitch_deg", c.pitch_deg},  {"distance_m", c.distance_m},
                 {"fov_y_deg", c.fov_y_deg},  {"near_m", c.near_m},
                 {"far_m", c.far_m},          {"eye_m", vec(c.eye())}};
  j["follow"] = in.follow;
  // Where each glove's panel is, and where its shoulder is drawn: a test checks each panel is on
  // the side of the window where its arm is.
  j["panels"] = json::object();
  for (gk_side s : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    const Rect &r = in.panels[s];
    j["panels"][s == GK_SIDE_LEFT ? "left" : "right"] = {
        {"x", r.x}, {"y", r.y}, {"width", r.width}, {"height", r.height}};
  }
  j["poses"] = json::array();
  for (const gk_hand_pose *pose : in.poses) {
    if (pose == nullptr) continue;
    json p;
    p["side"] = pose->side == GK_SIDE_LEFT ? "left" : "right";
    p["index"] = pose->index;
    p["device_time_us"] = pose->device_time_us;
    p["flags"] = pose->flags;
    p["joints"] = json::array();
    for (int k = 0; k < GK_JOINT_COUNT; ++k) {
      const gk_joint_pose &jp = pose->joints[k];
      const Vec3 pos{jp.position_m[0], jp.position_m[1], jp.position_m[2]};
      const Projected px = project(view, projection, in.viewport, pos);
      p["joints"].push_back({{"name", gk_joint_name(static_cast<gk_joint>(k))},
                             {"parent", gk_joint_parent(static_cast<gk_joint>(k))},
                             {"position_m", vec(pos)},
                             {"radius_m", jp.radius_m},
                             {"valid", jp.valid},
                             {"pixel", {px.x_px, px.y_px}},
                             {"depth_m", px.depth_m}});
    }
    j["poses"].push_back(p);
  }
  if (in.scene != nullptr) {
    json shapes;
    shapes["capsules"] = json::array();
    for (const Capsule &k : in.scene->capsules) {
      shapes["capsules"].push_back({{"a_m", vec(k.a)},
                                    {"b_m", vec(k.b)},
                                    {"radius_a_m", k.radius_a_m},
                                    {"radius_b_m", k.radius_b_m},
                                    {"material", material_name(k.material)}});
    }
    shapes["spheres"] = json::array();
    for (const Sphere &s : in.scene->spheres) {
      shapes["spheres"].push_back({{"centre_m", vec(s.centre)},
                                   {"radius_m", s.radius_m},
                                   {"material", material_name(s.material)}});
    }
    shapes["polygons"] = json::array();
    for (const Polygon &poly : in.scene->polygons) {
      json pts = json::array();
      for (std::size_t i = 0; i < poly.count; ++i) pts.push_back(vec(poly.points[i]));
      shapes["polygons"].push_back({{"points_m", pts}, {"material", material_name(poly.material)}});
    }
    shapes["lines"] = json::array();
    for (const auto *lines : {&in.scene->lines, &in.scene->trace_lines}) {
      for (const Line &l : *lines) shapes["lines"].push_back({vec(l.a), vec(l.b)});
    }
    j["shapes"] = shapes;
  }
  j["frame_times_ms"] = {{"frames", in.times.frames},
                         {"render_mean", in.times.render_mean_ms},
                         {"render_median", in.times.render_median_ms},
                         {"render_p95", in.times.render_p95_ms},
                         {"render_max", in.times.render_max_ms},
                         {"interval_mean", in.times.interval_mean_ms}};
  if (auto e = files::write_file(path, j.dump(1) + '\n', files::FileMode::Shared)) {
    return e->reason;
  }
  return "";
}

}  // namespace gk::viewer
