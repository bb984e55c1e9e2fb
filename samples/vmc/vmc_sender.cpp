// SPDX-License-Identifier: Apache-2.0
// VMC over OSC with liblo (docs/vmc.md). The conversion from GloveKit's body frame and OpenXR
// joint frames to Unity's humanoid bones is bones_from_pose(); the rest is OSC framing.
#include "vmc/vmc_sender.hpp"

#include "common/quat.hpp"

#include <lo/lo.h>
#include <netdb.h>
#include <sys/socket.h>

#include <atomic>
#include <charconv>
#include <cmath>
#include <cstring>
#include <mutex>

namespace gk::vmc {
namespace {

// ---- quaternions (w, x, y, z), Hamilton, double ---------------------------------------------

using samples::conj;
using samples::mul;
using samples::Quat;

Quat normalized(const Quat &q) {
  const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  if (!(n > 0) || !std::isfinite(n)) return {};
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}

struct Vec {
  double x = 0, y = 0, z = 0;
};

Vec rotate(const Quat &q, const Vec &v) {
  const Quat p = mul(mul(q, Quat{0, v.x, v.y, v.z}), conj(q));
  return {p.x, p.y, p.z};
}

Quat quat_of(const gk_joint_pose &j) {
  return normalized({j.orientation[0], j.orientation[1], j.orientation[2], j.orientation[3]});
}

Vec position_of(const gk_joint_pose &j) {
  return {j.position_m[0], j.position_m[1], j.position_m[2]};
}

// ---- the bone map (docs/vmc.md "Bones") ------------------------------------------------------

struct BoneDef {
  const char *left;
  const char *right;
  gk_joint joint;   // the GloveKit joint whose frame the bone follows
  int parent_bone;  // index in kBones; -1: the torso (the body frame)
};

constexpr BoneDef kBones[kBonesPerSide] = {
    {"LeftUpperArm", "RightUpperArm", GK_JOINT_SHOULDER, -1},
    {"LeftLowerArm", "RightLowerArm", GK_JOINT_ELBOW, 0},
    {"LeftHand", "RightHand", GK_JOINT_WRIST, 1},
    // Unity's thumb is metacarpal, proximal, distal under the names Proximal, Intermediate, Distal.
    {"LeftThumbProximal", "RightThumbProximal", GK_JOINT_THUMB_METACARPAL, 2},
    {"LeftThumbIntermediate", "RightThumbIntermediate", GK_JOINT_THUMB_PROXIMAL, 3},
    {"LeftThumbDistal", "RightThumbDistal", GK_JOINT_THUMB_DISTAL, 4},
    {"LeftIndexProximal", "RightIndexProximal", GK_JOINT_INDEX_PROXIMAL, 2},
    {"LeftIndexIntermediate", "RightIndexIntermediate", GK_JOINT_INDEX_INTERMEDIATE, 6},
    {"LeftIndexDistal", "RightIndexDistal", GK_JOINT_INDEX_DISTAL, 7},
    {"LeftMiddleProximal", "RightMiddleProximal", GK_JOINT_MIDDLE_PROXIMAL, 2},
    {"LeftMiddleIntermediate", "RightMiddleIntermediate", GK_JOINT_MIDDLE_INTERMEDIATE, 9},
    {"LeftMiddleDistal", "RightMiddleDistal", GK_JOINT_MIDDLE_DISTAL, 10},
    {"LeftRingProximal", "RightRingProximal", GK_JOINT_RING_PROXIMAL, 2},
    {"LeftRingIntermediate", "RightRingIntermediate", GK_JOINT_RING_INTERMEDIATE, 12},
    {"LeftRingDistal", "RightRingDistal", GK_JOINT_RING_DISTAL, 13},
    {"LeftLittleProximal", "RightLittleProximal", GK_JOINT_LITTLE_PROXIMAL, 2},
    {"LeftLittleIntermediate", "RightLittleIntermediate", GK_JOINT_LITTLE_INTERMEDIATE, 15},
    {"LeftLittleDistal", "RightLittleDistal", GK_JOINT_LITTLE_DISTAL, 16},
};

/// q_body_from_tpose: the orientation, in the body frame, of every joint frame of a side in the
/// avatar's T-pose. In GloveKit's forward pose (arms straight forward, palms down) every joint
/// frame equals the body frame (docs/frames.md); the T-pose is that pose with each whole arm swung
/// 90 degrees outwards about the body's vertical axis (+Y), the right arm from -Z to +X.
Quat q_body_from_tpose(gk_side side) {
  const double h = std::sqrt(0.5);
  return side == GK_SIDE_RIGHT ? Quat{h, 0, -h, 0} : Quat{h, 0, h, 0};
}

/// Unity's axes are the body frame's with Z reversed (left-handed, +Z forward): a vector maps by
/// S = diag(1, 1, -1), a rotation R by S R S, i.e. the quaternion (w, x, y, z) to (w, -x, -y, z).
Quat to_unity(const Quat &q) { return {q.w, -q.x, -q.y, q.z}; }
Vec to_unity(const Vec &v) { return {v.x, v.y, -v.z}; }

// ---- OSC -------------------------------------------------------------------------------------

constexpr const char *kBonePath = "/VMC/Ext/Bone/Pos";
constexpr const char *kRootPath = "/VMC/Ext/Root/Pos";
constexpr const char *kOkPath = "/VMC/Ext/OK";
constexpr const char *kTimePath = "/VMC/Ext/T";
constexpr size_t kBundleHeaderBytes = 16;  // "#bundle\0" + the 8-byte time tag
constexpr size_t kElementSizeBytes = 4;    // each element's int32 size

struct Destination {
  Target target;
  lo_address address = nullptr;
  TargetStats stats;
};

}  // namespace

// ---- targets ---------------------------------------------------------------------------------

std::string Target::text() const {
  const bool v6 = host.find(':') != std::string::npos;
  return (v6 ? "[" + host + "]" : host) + ":" + std::to_string(port);
}

std::optional<Target> parse_target(std::string_view text, std::string *error) {
  auto fail = [&](const std::string &why) -> std::optional<Target> {
    if (error != nullptr) *error = "VMC target '" + std::string(text) + "': " + why;
    return std::nullopt;
  };
  std::string_view host;
  std::string_view port;
  if (!text.empty() && text.front() == '[') {
    const size_t close = text.find(']');
    if (close == std::string_view::npos) return fail("no ']' after the IPv6 address");
    host = text.substr(1, close - 1);
    if (close + 1 >= text.size() || text[close + 1] != ':') {
      return fail("expected HOST:PORT, e.g. [::1]:39539");
    }
    port = text.substr(close + 2);
  } else {
    const size_t colon = text.rfind(':');
    if (colon == std::string_view::npos) return fail("expected HOST:PORT, e.g. 127.0.0.1:39539");
    host = text.substr(0, colon);
    port = text.substr(colon + 1);
    if (host.find(':') != std::string_view::npos) {
      return fail("an IPv6 address goes in brackets, e.g. [::1]:39539");
    }
  }
  if (host.empty()) return fail("the host is empty");
  if (port.empty()) return fail("the port is empty");
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (ec != std::errc() || end != port.data() + port.size() || value < 1 || value > 65535) {
    return fail("the port '" + std::string(port) + "' is not a number in 1..65535");
  }
  Target t;
  t.host = std::string(host);
  t.port = static_cast<uint16_t>(value);
  return t;
}

// ---- bones -----------------------------------------------------------------------------------

const char *bone_name(gk_side side, int index) {
  if (index < 0 || index >= kBonesPerSide) return "";
  return side == GK_SIDE_RIGHT ? kBones[index].right : kBones[index].left;
}

std::array<Bone, kBonesPerSide> bones_from_pose(const gk_hand_pose &pose) {
  std::array<Bone, kBonesPerSide> out{};
  const Quat t = q_body_from_tpose(pose.side);
  for (int i = 0; i < kBonesPerSide; ++i) {
    const BoneDef &def = kBones[i];
    const gk_joint_pose &j = pose.joints[def.joint];
    Bone &b = out[static_cast<size_t>(i)];
    b.name = bone_name(pose.side, i);
    b.joint = def.joint;
    // The bone's rotation from its T-pose orientation, in body axes, is q_j t^-1; the local
    // rotation is the parent's inverse times the bone's: t q_parent^-1 q_j t^-1. The torso (the
    // upper arm's parent) is the body frame: local = q_j t^-1.
    const Quat q_j = quat_of(j);
    const Vec p_j = position_of(j);
    Quat local;
    Vec offset;
    bool parent_valid = true;
    if (def.parent_bone >= 0) {
      const gk_joint_pose &p = pose.joints[kBones[def.parent_bone].joint];
      const Quat q_p = quat_of(p);
      const Vec p_p = position_of(p);
      local = mul(mul(t, mul(conj(q_p), q_j)), conj(t));
      // The offset in the parent's frame, placed as the parent lies in the T-pose.
      offset = rotate(t, rotate(conj(q_p), Vec{p_j.x - p_p.x, p_j.y - p_p.y, p_j.z - p_p.z}));
      parent_valid = p.valid != 0;
    } else {
      local = mul(q_j, conj(t));
      offset = p_j;  // from the body origin, midway between the shoulders
    }
    const Quat u = normalized(to_unity(local));
    const Vec o = to_unity(offset);
    b.rotation_xyzw[0] = static_cast<float>(u.x);
    b.rotation_xyzw[1] = static_cast<float>(u.y);
    b.rotation_xyzw[2] = static_cast<float>(u.z);
    b.rotation_xyzw[3] = static_cast<float>(u.w);
    b.position_m[0] = static_cast<float>(o.x);
    b.position_m[1] = static_cast<float>(o.y);
    b.position_m[2] = static_cast<float>(o.z);
    b.valid = j.valid != 0 && parent_valid;
  }
  return out;
}

// ---- the sender ------------------------------------------------------------------------------

struct Sender::Impl {
  std::vector<Destination> destinations;
  SenderOptions options;
  int64_t t0_ns = 0;
  std::atomic<uint64_t> poses{0};
  mutable std::mutex mutex;  // lo_address is not thread-safe; both sides' callbacks send

  ~Impl() {
    for (Destination &d : destinations) {
      if (d.address != nullptr) lo_address_free(d.address);
    }
  }
};

Sender::Sender(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Sender::~Sender() = default;

std::unique_ptr<Sender> Sender::create(const std::vector<std::string> &targets, std::string *error,
                                       SenderOptions options) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  if (targets.empty()) {
    if (error != nullptr) *error = "VMC: no target given (HOST:PORT)";
    return nullptr;
  }
  for (const std::string &text : targets) {
    std::optional<Target> t = parse_target(text, error);
    if (!t) return nullptr;
    // Resolve now, so a misspelt host is refused at the start and not as a failure per frame.
    // IPv4 only: Debian's liblo 0.31 is built without IPv6 (its configure default), and every
    // send to an IPv6 address would fail with "Address family for hostname not supported".
    addrinfo hints{};
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    hints.ai_flags = AI_NUMERICSERV;
    addrinfo *found = nullptr;
    const std::string port = std::to_string(t->port);
    const int rc = getaddrinfo(t->host.c_str(), port.c_str(), &hints, &found);
    if (rc != 0 && t->host.find(':') != std::string::npos) {
      if (error != nullptr) {
        *error = "VMC target '" + text +
                 "': IPv6 is not supported (liblo as packaged sends over IPv4 only); give an "
                 "IPv4 address or a host name with an IPv4 address";
      }
      return nullptr;
    }
    if (rc != 0) {
      if (error != nullptr) {
        *error =
            "VMC target '" + text + "': cannot resolve host '" + t->host + "': " + gai_strerror(rc);
      }
      return nullptr;
    }
    freeaddrinfo(found);
    Destination d;
    d.target = *t;
    d.stats.target = t->text();
    d.address = lo_address_new_with_proto(LO_UDP, t->host.c_str(), port.c_str());
    if (d.address == nullptr) {
      if (error != nullptr) *error = "VMC target '" + text + "': liblo refused the address";
      return nullptr;
    }
    impl->destinations.push_back(std::move(d));
  }
  impl->t0_ns = gk_now_ns();
  return std::unique_ptr<Sender>(new Sender(std::move(impl)));
}

float Sender::time_s(int64_t t_ns) const {
  return static_cast<float>(static_cast<double>(t_ns - impl_->t0_ns) * 1e-9);
}

uint64_t Sender::poses() const { return impl_->poses.load(); }

std::vector<TargetStats> Sender::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<TargetStats> out;
  for (const Destination &d : impl_->destinations) out.push_back(d.stats);
  return out;
}

namespace {

/// The bundles of one pose: each starts with /VMC/Ext/T (so a receiver can tell which pose its
/// bones belong to from any one datagram), the first also carries /VMC/Ext/OK (and Root/Pos).
class BundleSet {
 public:
  ~BundleSet() {
    for (Entry &e : bundles_) lo_bundle_free_recursive(e.bundle);
  }
  void add(lo_message m, const char *path, float t_s) {
    const size_t len = lo_message_length(m, path) + kElementSizeBytes;
    if (bundles_.empty() || bundles_.back().bytes + len > Sender::kMaxBundleBytes) open(t_s);
    lo_bundle_add_message(bundles_.back().bundle, path, m);
    bundles_.back().bytes += len;
    bundles_.back().messages += 1;
  }
  template <typename F>
  void each(F &&f) const {
    for (const Entry &e : bundles_) f(e.bundle, e.messages);
  }

 private:
  struct Entry {
    lo_bundle bundle;
    size_t bytes;
    uint64_t messages;
  };
  void open(float t_s) {
    // Immediate: a future time tag would make liblo receivers hold the bundle until then.
    // LO_TT_IMMEDIATE's value, spelt in C++ (the macro is a C99 compound literal, which clang
    // refuses in C++ under -Wpedantic).
    const lo_timetag immediate{0U, 1U};
    Entry e{lo_bundle_new(immediate), kBundleHeaderBytes, 0};
    bundles_.push_back(e);
    lo_message t = lo_message_new();
    lo_message_add_float(t, t_s);
    const size_t len = lo_message_length(t, kTimePath) + kElementSizeBytes;
    lo_bundle_add_message(e.bundle, kTimePath, t);
    bundles_.back().bytes += len;
    bundles_.back().messages += 1;
  }
  std::vector<Entry> bundles_;
};

}  // namespace

void Sender::send(const gk_hand_pose &pose) {
  if (pose.side != GK_SIDE_LEFT && pose.side != GK_SIDE_RIGHT) return;
  impl_->poses.fetch_add(1);
  const std::array<Bone, kBonesPerSide> bones = bones_from_pose(pose);
  const float t_s = time_s(pose.t_ns);
  BundleSet set;
  {
    // /VMC/Ext/OK loaded=1, calibration state 3 (calibrated: a pose exists only after the pose
    // calibration), calibration mode 0 (normal), tracking status 1 if every unit was measured.
    lo_message ok = lo_message_new();
    lo_message_add_int32(ok, 1);
    lo_message_add_int32(ok, 3);
    lo_message_add_int32(ok, 0);
    lo_message_add_int32(ok, (pose.flags & GK_POSE_FLAG_ALL_VALID) != 0 ? 1 : 0);
    set.add(ok, kOkPath, t_s);
  }
  if (impl_->options.send_root) {
    lo_message root = lo_message_new();
    lo_message_add_string(root, "root");
    for (float v : {0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 1.f}) lo_message_add_float(root, v);
    set.add(root, kRootPath, t_s);
  }
  for (const Bone &b : bones) {
    if (!b.valid) continue;  // the receiver keeps the bone's last rotation
    lo_message m = lo_message_new();
    lo_message_add_string(m, b.name);
    for (float v : b.position_m) lo_message_add_float(m, v);
    for (float v : b.rotation_xyzw) lo_message_add_float(m, v);
    set.add(m, kBonePath, t_s);
  }
  std::lock_guard<std::mutex> lock(impl_->mutex);
  for (Destination &d : impl_->destinations) {
    set.each([&](lo_bundle bundle, uint64_t messages) {
      if (lo_send_bundle(d.address, bundle) < 0) {
        d.stats.send_failures += 1;
        const char *why = lo_address_errstr(d.address);
        d.stats.last_error = why != nullptr ? why : "send failed";
      } else {
        d.stats.bundles_sent += 1;
        d.stats.messages_sent += messages;
      }
    });
  }
}

void pose_callback(gk_device * /*device*/, const gk_hand_pose *pose, void *payload) {
  if (pose == nullptr || payload == nullptr) return;
  static_cast<Sender *>(payload)->send(*pose);
}

}  // namespace gk::vmc
