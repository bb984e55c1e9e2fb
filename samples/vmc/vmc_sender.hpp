// SPDX-License-Identifier: Apache-2.0
// VMC over OSC: GloveKit's hands and arms as Virtual Motion Capture protocol bones (docs/vmc.md).
//
// A tool on the public C API: it takes the public gk_hand_pose of a side and sends its arm, hand
// and finger bones (Unity HumanBodyBones names, Unity axes, rotations local to the parent bone,
// identity in the avatar's T-pose) as OSC bundles over UDP, with liblo, to one or more receivers
// (VSeeFace, Warudo, VNyan, EVMC4U, VMC4B, ...). `glovekit stream --vmc` and `glovekitd --vmc`
// link it (target gk_vmc).
#pragma once
#include <glovekit/glovekit.h>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace gk::vmc {

/// The port VMC receivers ("Marionettes") listen on unless told otherwise.
inline constexpr uint16_t kDefaultPort = 39539;

/// One receiver: a host name or address and a UDP port.
struct Target {
  std::string host;  ///< Name, IPv4 or IPv6 address (without brackets).
  uint16_t port = 0;
  /// "HOST:PORT" ("[::1]:39539" for an IPv6 address).
  std::string text() const;
};

/// Parses "HOST:PORT" or "[IPV6]:PORT" (port 1..65535, decimal). On failure returns nullopt and
/// sets @p error (if not null) to a sentence naming the text and what is wrong. It does not
/// resolve the host: Sender::create() does.
std::optional<Target> parse_target(std::string_view text, std::string *error);

/// Bones sent per side: upper arm, lower arm, hand, then 3 per finger (thumb .. little).
inline constexpr int kBonesPerSide = 18;

/// One VMC bone of one pose, ready for /VMC/Ext/Bone/Pos.
struct Bone {
  const char *name = "";     ///< HumanBodyBones name, e.g. "LeftIndexProximal".
  gk_joint joint;            ///< The GloveKit joint whose frame the bone follows.
  float position_m[3] = {};  ///< Local position: offset from the parent bone, Unity axes, m.
  float rotation_xyzw[4] = {0, 0, 0, 1};  ///< Local rotation, Unity axes, (x, y, z, w).
  bool valid = false;  ///< The joint and its parent were valid in the pose (else not sent).
};

/// The HumanBodyBones name of bone @p index (0..kBonesPerSide-1) of @p side; "" if out of range.
const char *bone_name(gk_side side, int index);

/// The VMC bones of @p pose, in the order of bone_name() (docs/vmc.md: bone map, T-pose, axes).
/// @p pose.side must be GK_SIDE_LEFT or GK_SIDE_RIGHT (Sender::send() ignores other values).
std::array<Bone, kBonesPerSide> bones_from_pose(const gk_hand_pose &pose);

/// What was sent to one target.
struct TargetStats {
  std::string target;          ///< Target::text().
  uint64_t bundles_sent = 0;   ///< OSC bundles the socket accepted.
  uint64_t messages_sent = 0;  ///< OSC messages in those bundles.
  uint64_t send_failures = 0;  ///< Bundles the socket refused (counted, never fatal).
  std::string last_error;      ///< The last failure's reason, "" if none.
};

/// Options of a Sender.
struct SenderOptions {
  /// Also send /VMC/Ext/Root/Pos "root" at the origin with identity rotation. Off by default:
  /// a hands-and-arms source must not move an avatar whose body another source tracks.
  bool send_root = false;
};

/// Sends poses to every target. Thread safety: send() from any thread (both sides' pose callbacks
/// at once); stats() from any thread.
class Sender {
 public:
  /// Makes a sender for @p targets ("HOST:PORT" each, at least one). Every target is parsed and
  /// resolved (IPv4: liblo as packaged has no IPv6) now; nullptr and @p error naming the first
  /// bad one otherwise.
  static std::unique_ptr<Sender> create(const std::vector<std::string> &targets, std::string *error,
                                        SenderOptions options = {});
  ~Sender();
  Sender(const Sender &) = delete;
  Sender &operator=(const Sender &) = delete;

  /// Sends the pose's bones (with /VMC/Ext/T and /VMC/Ext/OK) to every target as OSC bundles of
  /// at most kMaxBundleBytes each. A failed send is counted in that target's stats, never thrown.
  void send(const gk_hand_pose &pose);

  /// Per target, in the order given to create().
  std::vector<TargetStats> stats() const;

  /// Poses given to send().
  uint64_t poses() const;

  /// The value sent in /VMC/Ext/T for a pose of time @p t_ns: seconds since the sender was made.
  float time_s(int64_t t_ns) const;

  /// The largest bundle sent. One UDP datagram that crosses any link unfragmented: 1280 bytes is
  /// the smallest MTU IPv6 allows a link, tunnels and VPNs included (QUIC picks 1200 for the same
  /// reason); a lost fragment would lose the whole datagram.
  static constexpr size_t kMaxBundleBytes = 1200;

 private:
  struct Impl;
  explicit Sender(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// A gk_pose_callback that sends each pose through the Sender given as @p payload.
void pose_callback(gk_device *device, const gk_hand_pose *pose, void *payload);

}  // namespace gk::vmc
