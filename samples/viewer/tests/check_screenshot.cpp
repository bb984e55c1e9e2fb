// SPDX-License-Identifier: Apache-2.0
// gk_viewer_check PNG SIDECAR: checks that a gk_viewer screenshot shows the pose its sidecar
// describes.
//
// The projection is computed here, from the camera's parameters (target, yaw, pitch, distance,
// field of view) and the 3D view's rectangle, with the eye's basis vectors rather than the
// viewer's matrices; the viewer's own pixel of every joint must agree. Then:
// - the pose is a body: each side's upper arm and forearm have the default body measurements'
//   lengths (GK_BODY_MEASUREMENTS_INIT: 0.300 m, 0.265 m), the shoulders are 0.36 m apart;
// - not blank: part of the 3D view is not background, with pixels of both sides' colours;
// - every joint of both poses that is in the view lands on a pixel that is not background;
// - every pixel of a grid over the view that is far from every drawn shape is background.
// Exit status 0 when all hold; 1 with a message naming the first failures otherwise.
#include <png.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace {

using nlohmann::json;

struct V3 {
  double x, y, z;
};
V3 sub(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 cross(V3 a, V3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
V3 unit(V3 a) {
  const double n = std::sqrt(dot(a, a));
  return {a.x / n, a.y / n, a.z / n};
}
V3 v3(const json &j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}

/// --shift-pose: added to every pose and shape position (not the camera), metres.
V3 g_shift{0, 0, 0};
V3 shifted(const json &j) {
  const V3 p = v3(j);
  return {p.x + g_shift.x, p.y + g_shift.y, p.z + g_shift.z};
}

struct Pixel {
  double x, y, depth;
};

/// The pinhole camera of the sidecar, built from its parameters.
struct Camera {
  V3 eye{}, s{}, u{}, f{};
  double focal_px = 0;  ///< pixels per unit of x/z (the same on both axes: square pixels)
  double vx = 0, vy = 0, vw = 0, vh = 0;

  Camera(const json &cam, const json &vp) {
    constexpr double kDeg = 3.14159265358979323846 / 180.0;
    const V3 target = v3(cam.at("target_m"));
    const double yaw = cam.at("yaw_deg").get<double>() * kDeg;
    const double pitch = cam.at("pitch_deg").get<double>() * kDeg;
    const double d = cam.at("distance_m").get<double>();
    // The documented orbit: yaw about +Y from +Z, pitch above the horizontal.
    eye = {target.x + d * std::cos(pitch) * std::sin(yaw), target.y + d * std::sin(pitch),
           target.z + d * std::cos(pitch) * std::cos(yaw)};
    f = unit(sub(target, eye));
    s = unit(cross(f, {0, 1, 0}));
    u = cross(s, f);
    vx = vp.at("x").get<double>();
    vy = vp.at("y").get<double>();
    vw = vp.at("width").get<double>();
    vh = vp.at("height").get<double>();
    focal_px = 0.5 * vh / std::tan(0.5 * cam.at("fov_y_deg").get<double>() * kDeg);
  }
  Pixel project(V3 p) const {
    const V3 d = sub(p, eye);
    const double z = dot(d, f);
    return {vx + 0.5 * vw + focal_px * dot(d, s) / z, vy + 0.5 * vh - focal_px * dot(d, u) / z, z};
  }
  bool in_view(const Pixel &p, double margin) const {
    return p.depth > 0 && p.x >= vx + margin && p.x < vx + vw - margin && p.y >= vy + margin &&
           p.y < vy + vh - margin;
  }
};

double segment_distance(double px, double py, const Pixel &a, const Pixel &b) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double len2 = dx * dx + dy * dy;
  double t = len2 > 0 ? ((px - a.x) * dx + (py - a.y) * dy) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(px - (a.x + t * dx), py - (a.y + t * dy));
}

bool in_triangle(double px, double py, const Pixel &a, const Pixel &b, const Pixel &c) {
  auto side = [&](const Pixel &p, const Pixel &q) {
    return (q.x - p.x) * (py - p.y) - (q.y - p.y) * (px - p.x);
  };
  const double d1 = side(a, b), d2 = side(b, c), d3 = side(c, a);
  const bool neg = d1 < 0 || d2 < 0 || d3<0, pos = d1> 0 || d2 > 0 || d3 > 0;
  return !(neg && pos);
}

struct Image {
  int width = 0, height = 0;
  std::vector<unsigned char> rgb;
  std::array<int, 3> at(int x, int y) const {
    const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                           static_cast<std::size_t>(x)) *
                          3;
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

bool read_png(const char *path, Image &img, std::string &why) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_file(&image, path) == 0) {
    why = image.message;
    return false;
  }
  image.format = PNG_FORMAT_RGB;
  img.width = static_cast<int>(image.width);
  img.height = static_cast<int>(image.height);
  img.rgb.resize(PNG_IMAGE_SIZE(image));
  if (png_image_finish_read(&image, nullptr, img.rgb.data(), 0, nullptr) == 0) {
    why = image.message;
    png_image_free(&image);
    return false;
  }
  return true;
}

int g_failures = 0;
void fail(const std::string &what) {
  if (++g_failures <= 20) std::printf("FAIL: %s\n", what.c_str());
}

}  // namespace

int main(int argc, char **argv) {
  // --shift-pose X,Y,Z moves the sidecar's pose and shapes before the checks: the test shows with
  // it that a picture which does not show the pose where the sidecar says is refused.
  // --same-pose OTHER.json: the poses must also equal those of another sidecar within 1 mm (a
  // replayed recording shows what the live stream showed).
  std::string same_pose;
  std::vector<char *> args = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--shift-pose" && i + 1 < argc &&
        std::sscanf(argv[i + 1], "%lf,%lf,%lf", &g_shift.x, &g_shift.y, &g_shift.z) == 3) {
      ++i;
    } else if (a == "--same-pose" && i + 1 < argc) {
      same_pose = argv[++i];
    } else {
      args.push_back(argv[i]);
    }
  }
  if (args.size() != 3) {
    std::fprintf(stderr,
                 "usage: gk_viewer_check SCREENSHOT.png SIDECAR.json [--shift-pose X,Y,Z] "
                 "[--same-pose OTHER.json]\n");
    return 2;
  }
  argv = args.data();
  Image img;
  std::string why;
  if (!read_png(argv[1], img, why)) {
    std::printf("FAIL: cannot read %s: %s\n", argv[1], why.c_str());
    return 1;
  }
  json side;
  try {
    std::ifstream in(argv[2]);
    side = json::parse(in);
  } catch (const std::exception &e) {
    std::printf("FAIL: cannot read %s: %s\n", argv[2], e.what());
    return 1;
  }
  if (img.width != side.at("image").at("width").get<int>() ||
      img.height != side.at("image").at("height").get<int>()) {
    std::printf("FAIL: the PNG is %dx%d, the sidecar says otherwise\n", img.width, img.height);
    return 1;
  }
  const Camera cam(side.at("camera"), side.at("viewport"));
  const std::array<int, 3> bg = side.at("background_rgb").get<std::array<int, 3>>();
  auto is_background = [&](int x, int y) {
    const auto c = img.at(x, y);
    for (int k = 0; k < 3; ++k) {
      if (std::abs(c[k] - bg[k]) > 6) return false;
    }
    return true;
  };
  {
    const V3 eye = v3(side.at("camera").at("eye_m"));
    if (std::sqrt(dot(sub(eye, cam.eye), sub(eye, cam.eye))) > 1e-4) fail("camera eye differs");
  }

  // The poses: both sides, a body's proportions, the viewer's pixels equal to ours.
  const json &poses = side.at("poses");
  if (poses.size() != 2)
    fail("expected the poses of both sides, got " + std::to_string(poses.size()));
  std::vector<Pixel> joint_pixels;
  double max_pixel_diff = 0;
  for (const json &pose : poses) {
    const std::string name = pose.at("side").get<std::string>();
    const json &joints = pose.at("joints");
    auto pos = [&](const char *joint) {
      for (const json &j : joints) {
        if (j.at("name") == joint) return shifted(j.at("position_m"));
      }
      fail(name + ": no joint " + joint);
      return V3{0, 0, 0};
    };
    auto dist = [](V3 a, V3 b) { return std::sqrt(dot(sub(a, b), sub(a, b))); };
    const double upper = dist(pos("shoulder"), pos("elbow"));
    const double fore = dist(pos("elbow"), pos("wrist"));
    if (std::abs(upper - 0.300) > 0.01) fail(name + ": upper arm " + std::to_string(upper) + " m");
    if (std::abs(fore - 0.265) > 0.01) fail(name + ": forearm " + std::to_string(fore) + " m");
    const double shoulder_x = pos("shoulder").x;
    if (std::abs(std::abs(shoulder_x) - 0.18) > 0.01 || (name == "left") != (shoulder_x < 0)) {
      fail(name + ": shoulder at x = " + std::to_string(shoulder_x) + " m");
    }
    for (const json &j : joints) {
      const Pixel p = cam.project(shifted(j.at("position_m")));
      const double d = std::hypot(p.x - j.at("pixel").at(0).get<double>(),
                                  p.y - j.at("pixel").at(1).get<double>());
      max_pixel_diff = std::max(max_pixel_diff, d);
      if (j.at("name") != "palm") joint_pixels.push_back(p);
    }
  }
  if (!same_pose.empty()) {
    json other;
    try {
      std::ifstream in(same_pose);
      other = json::parse(in);
    } catch (const std::exception &e) {
      std::printf("FAIL: cannot read %s: %s\n", same_pose.c_str(), e.what());
      return 1;
    }
    double worst = 0;
    const json &theirs = other.at("poses");
    if (theirs.size() != poses.size()) fail("the other sidecar has another number of poses");
    for (std::size_t p = 0; p < std::min(theirs.size(), poses.size()); ++p) {
      for (std::size_t k = 0; k < poses[p].at("joints").size(); ++k) {
        const V3 a = v3(poses[p].at("joints")[k].at("position_m"));
        const V3 b = v3(theirs[p].at("joints")[k].at("position_m"));
        worst = std::max(worst, std::sqrt(dot(sub(a, b), sub(a, b))));
      }
    }
    std::printf("poses equal those of %s within %.6f m\n", same_pose.c_str(), worst);
    if (worst > 1e-3)
      fail("the poses differ from the other sidecar's by " + std::to_string(worst) + " m");
  }
  if (max_pixel_diff > 0.5 + std::sqrt(dot(g_shift, g_shift)) * 1e4) {
    fail("the viewer's joint pixels differ from this projection by " +
         std::to_string(max_pixel_diff) + " px");
  }

  // Not blank, and both sides' colours are in the picture.
  const int x0 = static_cast<int>(cam.vx), y0 = static_cast<int>(cam.vy);
  const int x1 = x0 + static_cast<int>(cam.vw), y1 = y0 + static_cast<int>(cam.vh);
  long drawn = 0, bluish = 0, orange = 0;
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      if (is_background(x, y)) continue;
      ++drawn;
      const auto c = img.at(x, y);
      bluish += c[2] > c[0] + 60;
      orange += c[0] > c[2] + 60;
    }
  }
  const long view_pixels = static_cast<long>(cam.vw * cam.vh);
  std::printf(
      "3D view %dx%d at (%d, %d): %ld pixels drawn (%.1f %%), %ld left-coloured, %ld "
      "right-coloured\n",
      x1 - x0, y1 - y0, x0, y0, drawn,
      100.0 * static_cast<double>(drawn) / static_cast<double>(view_pixels), bluish, orange);
  if (drawn < view_pixels / 100) fail("the 3D view is (nearly) blank");
  if (bluish < 200) fail("too few pixels of the left side's colour");
  if (orange < 200) fail("too few pixels of the right side's colour");

  // Every joint in view covers its own pixel.
  int joints_checked = 0;
  for (const Pixel &p : joint_pixels) {
    if (!cam.in_view(p, 2.0)) continue;
    ++joints_checked;
    const int x = static_cast<int>(std::floor(p.x)), y = static_cast<int>(std::floor(p.y));
    if (is_background(x, y)) {
      fail("a joint projects to (" + std::to_string(x) + ", " + std::to_string(y) +
           ") but the pixel there is background");
    }
  }
  std::printf("%d joints in view, each on a drawn pixel unless reported\n", joints_checked);
  if (joints_checked < 40) fail("fewer than 40 of the 54 joints are in view");

  // Far from every shape: background. A shape's reach is its projected radius plus a margin for
  // antialiasing and the ellipse a sphere off the axis projects to.
  struct Disc {
    Pixel a, b;
    double reach;
  };
  std::vector<Disc> reach;
  auto radius_px = [&](double r_m, const Pixel &p) { return r_m * cam.focal_px / p.depth; };
  auto margin = [](double r_px) { return 4.0 + 0.25 * r_px; };
  const json &shapes = side.at("shapes");
  for (const json &c : shapes.at("capsules")) {
    const Pixel a = cam.project(shifted(c.at("a_m"))), b = cam.project(shifted(c.at("b_m")));
    const double r = std::max(radius_px(c.at("radius_a_m").get<double>(), a),
                              radius_px(c.at("radius_b_m").get<double>(), b));
    reach.push_back({a, b, r + margin(r)});
  }
  for (const json &s : shapes.at("spheres")) {
    const Pixel c = cam.project(shifted(s.at("centre_m")));
    const double r = radius_px(s.at("radius_m").get<double>(), c);
    reach.push_back({c, c, r + margin(r)});
  }
  for (const json &l : shapes.at("lines")) {
    reach.push_back({cam.project(shifted(l.at(0))), cam.project(shifted(l.at(1))), 3.0});
  }
  std::vector<std::vector<Pixel>> polygons;
  for (const json &poly : shapes.at("polygons")) {
    std::vector<Pixel> pts;
    for (const json &p : poly.at("points_m")) pts.push_back(cam.project(shifted(p)));
    for (std::size_t i = 0; i < pts.size(); ++i) {
      reach.push_back({pts[i], pts[(i + 1) % pts.size()], 4.0});
    }
    polygons.push_back(pts);
  }
  long far_checked = 0;
  for (int y = y0 + 2; y < y1 - 2; y += 6) {
    for (int x = x0 + 2; x < x1 - 2; x += 6) {
      const double px = x + 0.5, py = y + 0.5;
      bool near = false;
      for (const Disc &d : reach) {
        if (segment_distance(px, py, d.a, d.b) <= d.reach) {
          near = true;
          break;
        }
      }
      for (const auto &pts : polygons) {
        Pixel centre{0, 0, 1};
        for (const Pixel &p : pts) {
          centre.x += p.x / static_cast<double>(pts.size());
          centre.y += p.y / static_cast<double>(pts.size());
        }
        for (std::size_t i = 0; i < pts.size() && !near; ++i) {
          near = in_triangle(px, py, centre, pts[i], pts[(i + 1) % pts.size()]);
        }
      }
      if (near) continue;
      ++far_checked;
      if (!is_background(x, y)) {
        const auto c = img.at(x, y);
        fail("pixel (" + std::to_string(x) + ", " + std::to_string(y) +
             ") is far from every shape but not background: " + std::to_string(c[0]) + "," +
             std::to_string(c[1]) + "," + std::to_string(c[2]));
      }
    }
  }
  std::printf("%ld pixels far from every shape checked for background\n", far_checked);
  if (far_checked < 1000) fail("too few pixels far from the shapes to check the background");

  if (g_failures > 0) {
    std::printf("%d check(s) failed\n", g_failures);
    return 1;
  }
  std::printf("ok: the screenshot shows the pose of the sidecar\n");
  return 0;
}
