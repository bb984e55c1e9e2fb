// SPDX-License-Identifier: Apache-2.0
// glTF 2.0 binary writer (docs/formats.md "glTF"); the layout is described in gltf.hpp.
#include "common/gltf.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <utility>

#include "common/quat.hpp"
#include "common/rig.hpp"
#include "common/side_name.hpp"

namespace gk::gltf {
namespace {

using nlohmann::json;
using pose_csv::SidePose;
using rig::Vec3;
using samples::mul;
using samples::Quat;

// glTF enums (spec 3.6.2 accessors, 3.6.1 buffer view targets).
constexpr int kFloat = 5126;
constexpr int kUnsignedByte = 5121;
constexpr int kUnsignedShort = 5123;
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;

std::string node_name(gk_side side, int joint) {
  return std::string(csv::side_name(side)) + "_" + gk_joint_name(static_cast<gk_joint>(joint));
}

/// The binary chunk and the JSON arrays that describe it.
class Buffer {
 public:
  /// Appends @p count elements of @p type (floats) and returns the accessor index; min/max are
  /// written when @p bounds (required for POSITION and animation inputs).
  int add_floats(json &doc, const std::vector<float> &values, const char *type, int components,
                 bool bounds, int target = 0) {
    const int view = add_view(doc, values.data(), values.size() * sizeof(float), target);
    json accessor = {{"bufferView", view},
                     {"componentType", kFloat},
                     {"count", values.size() / static_cast<std::size_t>(components)},
                     {"type", type}};
    if (bounds) {
      std::vector<double> lo(static_cast<std::size_t>(components), HUGE_VAL);
      std::vector<double> hi(static_cast<std::size_t>(components), -HUGE_VAL);
      for (std::size_t i = 0; i < values.size(); ++i) {
        const auto c = i % static_cast<std::size_t>(components);
        lo[c] = std::min(lo[c], static_cast<double>(values[i]));
        hi[c] = std::max(hi[c], static_cast<double>(values[i]));
      }
      accessor["min"] = lo;
      accessor["max"] = hi;
    }
    doc["accessors"].push_back(accessor);
    return static_cast<int>(doc["accessors"].size()) - 1;
  }
  template <typename T>
  int add_ints(json &doc, const std::vector<T> &values, int component_type, const char *type,
               int components, int target) {
    const int view = add_view(doc, values.data(), values.size() * sizeof(T), target);
    doc["accessors"].push_back({{"bufferView", view},
                                {"componentType", component_type},
                                {"count", values.size() / static_cast<std::size_t>(components)},
                                {"type", type}});
    return static_cast<int>(doc["accessors"].size()) - 1;
  }
  std::string &bytes() { return bin_; }

 private:
  int add_view(json &doc, const void *data, std::size_t size, int target) {
    bin_.resize((bin_.size() + 3) & ~std::size_t{3}, '\0');  // 4-byte alignment of every view
    // GLB stores lengths in 32 bits; refused before the bytes are copied.
    if (bin_.size() + size > std::numeric_limits<std::uint32_t>::max() - (std::size_t{1} << 24)) {
      throw std::invalid_argument(
          "the animation does not fit a GLB file (4 GiB); export fewer "
          "frames or a lower --rate");
    }
    json view = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", size}};
    if (target != 0) view["target"] = target;
    bin_.append(static_cast<const char *>(data), size);
    doc["bufferViews"].push_back(view);
    return static_cast<int>(doc["bufferViews"].size()) - 1;
  }
  std::string bin_;
};

void put_u32(std::string &out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) out += static_cast<char>((v >> (8 * k)) & 0xFFu);
}

/// Two unit vectors perpendicular to @p d and to each other.
std::array<Vec3, 2> perpendiculars(const Vec3 &d) {
  const double n = rig::norm(d);
  const Vec3 u{d[0] / n, d[1] / n, d[2] / n};
  // The body axis least aligned with the bone.
  Vec3 a{1, 0, 0};
  if (std::fabs(u[0]) > std::fabs(u[1]) || std::fabs(u[0]) > std::fabs(u[2])) {
    a = std::fabs(u[1]) < std::fabs(u[2]) ? Vec3{0, 1, 0} : Vec3{0, 0, 1};
  }
  auto cross = [](const Vec3 &x, const Vec3 &y) {
    return Vec3{x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]};
  };
  Vec3 p = cross(u, a);
  const double pn = rig::norm(p);
  p = {p[0] / pn, p[1] / pn, p[2] / pn};
  return {p, cross(u, p)};
}

// glTF coordinates of a body-frame point: the half turn about +Y of the body node.
Vec3 gltf_from_body(const Vec3 &v) { return {-v[0], v[1], -v[2]}; }

}  // namespace

Report write(const Sink &out, const std::vector<std::vector<SidePose>> &arms,
             const Options &options) {
  if (arms.empty() || arms.front().empty()) throw std::invalid_argument("no poses to write");
  if (!(options.rate_hz > 0) || !std::isfinite(options.rate_hz)) {
    throw std::invalid_argument("the glTF frame rate must be positive");
  }
  Report report;
  report.frames = arms.front().size();
  std::vector<rig::Arm> rigs;
  for (const auto &frames : arms) {
    if (frames.size() != report.frames) {
      throw std::invalid_argument("every side needs the same number of glTF frames");
    }
    rigs.push_back(rig::fit(frames, "glTF"));
    report.held_rotations += rigs.back().held_rotations;
  }
  const std::size_t count = report.frames;

  json doc;
  doc["asset"] = {{"version", "2.0"}, {"generator", options.generator}};
  doc["asset"]["extras"] = {{"t0_s", options.t0_s}, {"rate_hz", options.rate_hz},
                            {"frames", count},      {"frame_time", "k / rate_hz"},
                            {"units", "metres"},    {"body_from_gltf", "(-x, y, -z)"}};
  doc["accessors"] = json::array();
  doc["bufferViews"] = json::array();
  Buffer buffer;

  // Nodes: 0 body, then per arm its joints in depth-first order, then the mesh node.
  json nodes = json::array();
  nodes.push_back(
      {{"name", "body"}, {"rotation", {0.0, 1.0, 0.0, 0.0}}, {"children", json::array()}});
  std::vector<std::array<int, GK_JOINT_COUNT>> node_of(rigs.size());
  for (std::size_t a = 0; a < rigs.size(); ++a) {
    for (int j : rigs[a].order) {
      node_of[a][static_cast<std::size_t>(j)] = static_cast<int>(nodes.size());
      nodes.push_back({{"name", node_name(rigs[a].side, j)}});
    }
  }
  std::vector<int> skin_joints{0};
  std::vector<float> inverse_bind;
  // The body node's bind matrix: the half turn about +Y, its own inverse.
  const std::array<float, 16> half_turn{-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1};
  inverse_bind.insert(inverse_bind.end(), half_turn.begin(), half_turn.end());
  std::vector<std::array<Vec3, GK_JOINT_COUNT>> rest_body_m(rigs.size());
  for (std::size_t a = 0; a < rigs.size(); ++a) {
    const rig::Arm &r = rigs[a];
    for (int j : r.order) {
      const auto jj = static_cast<std::size_t>(j);
      const int n = node_of[a][jj];
      const Vec3 &o = r.offset_m[jj];
      nodes[static_cast<std::size_t>(n)]["translation"] = {
          static_cast<float>(o[0]), static_cast<float>(o[1]), static_cast<float>(o[2])};
      const int parent = r.parent[jj];
      if (parent < 0) {
        nodes[0]["children"].push_back(n);
        rest_body_m[a][jj] = o;
      } else {
        nodes[static_cast<std::size_t>(node_of[a][static_cast<std::size_t>(parent)])]["children"]
            .push_back(n);
        // Rest rotations are the identity: offsets add up in the body frame.
        rest_body_m[a][jj] = rig::add(rest_body_m[a][static_cast<std::size_t>(parent)], o);
      }
      skin_joints.push_back(n);
      // inverse(R_half_turn * T(p)) = T(-p) * R_half_turn: rotation part the half turn,
      // translation -p (column-major).
      const Vec3 &p = rest_body_m[a][jj];
      std::array<float, 16> m = half_turn;
      m[12] = static_cast<float>(-p[0]);
      m[13] = static_cast<float>(-p[1]);
      m[14] = static_cast<float>(-p[2]);
      inverse_bind.insert(inverse_bind.end(), m.begin(), m.end());
    }
  }
  report.joints = static_cast<int>(skin_joints.size());

  // The mesh: per arm one primitive of octahedral bone shapes, bound to the parent joint.
  json primitives = json::array();
  json materials = json::array();
  for (std::size_t a = 0; a < rigs.size(); ++a) {
    const rig::Arm &r = rigs[a];
    std::vector<float> positions;
    std::vector<std::uint8_t> joints;
    std::vector<float> weights;
    std::vector<std::uint16_t> indices;
    for (int j : r.order) {
      const auto jj = static_cast<std::size_t>(j);
      const int parent = r.parent[jj];
      if (parent < 0) continue;
      const Vec3 &head = rest_body_m[a][static_cast<std::size_t>(parent)];
      const Vec3 &tail = rest_body_m[a][jj];
      const Vec3 d = rig::sub(tail, head);
      const double length = rig::norm(d);
      if (!(length > 1e-6)) continue;  // a bone of no length draws nothing
      const auto [p, q] = perpendiculars(d);
      const double w = 0.1 * length;
      std::array<Vec3, 6> v{};
      v[0] = head;
      for (int k = 0; k < 4; ++k) {
        const double c = k == 0 ? 1 : k == 2 ? -1 : 0, s = k == 1 ? 1 : k == 3 ? -1 : 0;
        for (std::size_t i = 0; i < 3; ++i) {
          v[static_cast<std::size_t>(k + 1)][i] = head[i] + 0.2 * d[i] + w * (c * p[i] + s * q[i]);
        }
      }
      v[5] = tail;
      const auto base = static_cast<std::uint16_t>(positions.size() / 3);
      for (const Vec3 &x : v) {
        const Vec3 g = gltf_from_body(x);
        for (double c : g) positions.push_back(static_cast<float>(c));
        // Index into skin.joints: the parent's node.
        const int node = node_of[a][static_cast<std::size_t>(parent)];
        const auto index =
            std::find(skin_joints.begin(), skin_joints.end(), node) - skin_joints.begin();
        joints.insert(joints.end(), {static_cast<std::uint8_t>(index), 0, 0, 0});
        weights.insert(weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
      }
      // Eight faces, counter-clockwise seen from outside (the half turn keeps handedness).
      for (std::uint16_t k = 0; k < 4; ++k) {
        const auto r0 = static_cast<std::uint16_t>(base + 1 + k);
        const auto r1 = static_cast<std::uint16_t>(base + 1 + (k + 1) % 4);
        indices.insert(indices.end(), {base, r1, r0});
        indices.insert(indices.end(), {r0, r1, static_cast<std::uint16_t>(base + 5)});
      }
    }
    if (positions.empty()) continue;
    json prim;
    prim["attributes"]["POSITION"] =
        buffer.add_floats(doc, positions, "VEC3", 3, true, kArrayBuffer);
    prim["attributes"]["JOINTS_0"] =
        buffer.add_ints(doc, joints, kUnsignedByte, "VEC4", 4, kArrayBuffer);
    prim["attributes"]["WEIGHTS_0"] =
        buffer.add_floats(doc, weights, "VEC4", 4, false, kArrayBuffer);
    prim["indices"] =
        buffer.add_ints(doc, indices, kUnsignedShort, "SCALAR", 1, kElementArrayBuffer);
    prim["material"] = materials.size();
    primitives.push_back(prim);
    // One colour per side, so that left and right are told apart at a glance (docs/formats.md).
    const bool left = r.side == GK_SIDE_LEFT;
    materials.push_back(
        {{"name", csv::side_name(r.side)},
         {"pbrMetallicRoughness",
          {{"baseColorFactor", left ? json{0.2, 0.45, 0.9, 1.0} : json{0.95, 0.5, 0.15, 1.0}},
           {"metallicFactor", 0.0},
           {"roughnessFactor", 0.8}}}});
  }
  const int skin_ibm = buffer.add_floats(doc, inverse_bind, "MAT4", 16, false);

  // The animation, and forward kinematics from the floats written.
  std::vector<float> times(count);
  for (std::size_t k = 0; k < count; ++k) {
    times[k] = static_cast<float>(static_cast<double>(k) / options.rate_hz);
  }
  const int time_accessor = buffer.add_floats(doc, times, "SCALAR", 1, true);
  json samplers = json::array();
  json channels = json::array();
  auto add_channel = [&](int node, const char *path, int output) {
    samplers.push_back({{"input", time_accessor}, {"output", output}, {"interpolation", "LINEAR"}});
    channels.push_back(
        {{"sampler", samplers.size() - 1}, {"target", {{"node", node}, {"path", path}}}});
  };
  for (std::size_t a = 0; a < rigs.size(); ++a) {
    const rig::Arm &r = rigs[a];
    std::vector<std::array<Quat, GK_JOINT_COUNT>> q_written(count);
    std::array<double, GK_JOINT_COUNT> deviation_m{};
    for (int j : r.order) {
      const auto jj = static_cast<std::size_t>(j);
      std::vector<float> rotation;
      rotation.reserve(4 * count);
      Quat previous{};
      for (std::size_t i = 0; i < count; ++i) {
        Quat q = r.local[i][jj];
        // Each key on the previous one's hemisphere: LINEAR interpolates the short way.
        if (i > 0 &&
            q.w * previous.w + q.x * previous.x + q.y * previous.y + q.z * previous.z < 0) {
          q = {-q.w, -q.x, -q.y, -q.z};
        }
        previous = q;
        const std::array<float, 4> f{static_cast<float>(q.x), static_cast<float>(q.y),
                                     static_cast<float>(q.z), static_cast<float>(q.w)};
        rotation.insert(rotation.end(), f.begin(), f.end());
        q_written[i][jj] = {f[3], f[0], f[1], f[2]};
        deviation_m[jj] =
            std::max(deviation_m[jj], rig::norm(rig::sub(r.frame_offset_m[i][jj], r.offset_m[jj])));
      }
      add_channel(node_of[a][jj], "rotation", buffer.add_floats(doc, rotation, "VEC4", 4, false));
    }
    // Forward kinematics from the floats a reader gets, with the joints in @p animated taking
    // their per-frame offsets: the largest distance from the input and where.
    const auto as_float = [](const Vec3 &v) {
      return Vec3{static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])};
    };
    const auto fk_error = [&](const std::array<bool, GK_JOINT_COUNT> &animated) {
      std::pair<double, int> worst{-1.0, 0};
      for (std::size_t i = 0; i < count; ++i) {
        std::array<Quat, GK_JOINT_COUNT> q_body_from_joint{};
        std::array<Vec3, GK_JOINT_COUNT> p_body_m{};
        for (int j : r.order) {
          const auto jj = static_cast<std::size_t>(j);
          const int parent = r.parent[jj];
          Quat q = q_written[i][jj];  // normalised, as a reader does
          const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
          q = {q.w / n, q.x / n, q.y / n, q.z / n};
          const Vec3 t = as_float(animated[jj] ? r.frame_offset_m[i][jj] : r.offset_m[jj]);
          if (parent < 0) {
            q_body_from_joint[jj] = q;
            p_body_m[jj] = t;
          } else {
            const auto pp = static_cast<std::size_t>(parent);
            q_body_from_joint[jj] = mul(q_body_from_joint[pp], q);
            p_body_m[jj] = rig::add(p_body_m[pp], rig::rotate(q_body_from_joint[pp], t));
          }
          const auto &c = arms[a][i].joints[jj];
          if (!c.present) continue;
          const double e = rig::norm(rig::sub(p_body_m[jj], c.p_body_m));
          if (e > worst.first) worst = {e, j};
        }
      }
      return worst;
    };
    // A rigid skeleton unless it misses the input by more than kRigidTolerance_m; then the
    // joints whose offsets vary by more than an eighth of it (a chain has at most 8 links, so
    // the rigid rest adds up to no more than the tolerance) get translation channels.
    std::array<bool, GK_JOINT_COUNT> animated{};
    std::pair<double, int> worst = fk_error(animated);
    if (worst.first > kRigidTolerance_m) {
      for (std::size_t jj = 0; jj < animated.size(); ++jj) {
        animated[jj] = deviation_m[jj] > kRigidTolerance_m / 8;
      }
      worst = fk_error(animated);
    }
    for (int j : r.order) {
      const auto jj = static_cast<std::size_t>(j);
      if (!animated[jj]) continue;
      std::vector<float> translation;
      translation.reserve(3 * count);
      for (std::size_t i = 0; i < count; ++i) {
        const Vec3 f = as_float(r.frame_offset_m[i][jj]);
        translation.insert(translation.end(), {static_cast<float>(f[0]), static_cast<float>(f[1]),
                                               static_cast<float>(f[2])});
      }
      add_channel(node_of[a][jj], "translation",
                  buffer.add_floats(doc, translation, "VEC3", 3, false));
      ++report.translation_channels;
    }
    if (worst.first >= 0 &&
        (report.max_fk_error_joint.empty() || worst.first > report.max_fk_error_m)) {
      report.max_fk_error_m = worst.first;
      report.max_fk_error_joint = node_name(r.side, worst.second);
    }
  }
  const int mesh_node = static_cast<int>(nodes.size());
  nodes.push_back({{"name", "glovekit_arms"}, {"mesh", 0}, {"skin", 0}});
  doc["nodes"] = nodes;
  doc["meshes"] = json::array({{{"name", "glovekit_arms"}, {"primitives", primitives}}});
  doc["materials"] = materials;
  doc["skins"] = json::array({{{"name", "glovekit"},
                               {"inverseBindMatrices", skin_ibm},
                               {"skeleton", 0},
                               {"joints", skin_joints}}});
  doc["animations"] =
      json::array({{{"name", "glovekit"}, {"samplers", samplers}, {"channels", channels}}});
  doc["scenes"] = json::array({{{"name", "glovekit"}, {"nodes", {0, mesh_node}}}});
  doc["scene"] = 0;
  std::string &bin = buffer.bytes();
  bin.resize((bin.size() + 3) & ~std::size_t{3}, '\0');
  doc["buffers"] = json::array({{{"byteLength", bin.size()}}});

  // GLB (spec 4.4): header, JSON chunk padded with spaces, BIN chunk padded with zeros.
  std::string text = doc.dump();
  text.resize((text.size() + 3) & ~std::size_t{3}, ' ');
  const std::size_t total = 12 + 8 + text.size() + 8 + bin.size();
  if (total > std::numeric_limits<std::uint32_t>::max()) {
    throw std::invalid_argument("the animation does not fit a GLB file (4 GiB)");
  }
  std::string head;
  put_u32(head, 0x46546C67u);  // "glTF"
  put_u32(head, 2);
  put_u32(head, static_cast<std::uint32_t>(total));
  put_u32(head, static_cast<std::uint32_t>(text.size()));
  put_u32(head, 0x4E4F534Au);  // "JSON"
  out(head);
  out(text);
  head.clear();
  put_u32(head, static_cast<std::uint32_t>(bin.size()));
  put_u32(head, 0x004E4942u);  // "BIN\0"
  out(head);
  out(bin);
  report.bytes = total;
  return report;
}

}  // namespace gk::gltf
