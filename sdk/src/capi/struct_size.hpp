// SPDX-License-Identifier: Apache-2.0
// The struct-size rule of docs/api-stability.md (rule 5) in one place: every sized public struct's
// first released size, and the checks and copies every entry point uses on a caller's struct.
//
// A caller built against an older header passes a smaller struct_size. The library reads only the
// first min(struct_size, sizeof) bytes of an input struct (the rest take their defaults) and
// writes only that many bytes of an output struct (the engine fills a full local, the prefix is
// copied); a struct_size below the struct's first released size is GK_ERROR_INVALID_ARGUMENT. The
// caller's struct_size is never written.
#pragma once

#include <glovekit/glovekit.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "capi/error.hpp"

namespace gk::capi {

/// A sized struct's name (for messages), its first release and the sizes of that release,
/// computed from today's header from the struct's last first-release member, so that they hold
/// on every ABI (gk_firmware_update_options holds pointers); the static_asserts below pin the LP64
/// figures to the ABI baselines of sdk/abi/ at those versions (git log sdk/abi/libglovekit.abi).
struct StructSize {
  const char *name;
  /// The floor of struct_size: the end of the first release's last member, so that every member
  /// of that release is covered. Below first_size only by that release's tail padding (the 4
  /// bytes of gk_hand_pose that its 0.9.0 member dof_beyond_limit took).
  std::uint32_t end_of_first;
  /// sizeof(T) in the first release: the struct_size its callers pass.
  std::uint32_t first_size;
  const char *first_version;
};

/// End of member @p member of T.
#define GK_CAPI_END_OF(T, member) \
  static_cast<std::uint32_t>(offsetof(T, member) + sizeof(T::member))
/// The end of @p member rounded up to alignof(T): the sizeof T had when @p member was its last
/// member (valid while no later member raised alignof(T): docs/api-stability.md).
#define GK_CAPI_SIZE_THROUGH(T, member) \
  static_cast<std::uint32_t>((GK_CAPI_END_OF(T, member) + alignof(T) - 1) / alignof(T) * alignof(T))

/// The first release of each sized public struct; a struct without an entry does not compile
/// with check_size(), so a new sized struct gets one (docs/api-stability.md, "Adding a member").
/// Members appended later (gk_calibration_status::reason in 0.8.0, gk_hand_pose::dof_beyond_limit
/// in 0.9.0) define later sizes; only the first release is a floor.
template <typename T>
inline constexpr StructSize kStructSize = StructSize{nullptr, 0, 0, nullptr};

#define GK_CAPI_STRUCT_SIZE(T, last_member, version)                                \
  template <>                                                                       \
  inline constexpr StructSize kStructSize<T> = {#T, GK_CAPI_END_OF(T, last_member), \
                                                GK_CAPI_SIZE_THROUGH(T, last_member), version};

GK_CAPI_STRUCT_SIZE(gk_init_options, log_level, "0.1.0")
GK_CAPI_STRUCT_SIZE(gk_frame, units, "0.2.0")
GK_CAPI_STRUCT_SIZE(gk_device_info, serial, "0.2.0")
GK_CAPI_STRUCT_SIZE(gk_glove_info, accel_range_m_s2, "0.2.0")
GK_CAPI_STRUCT_SIZE(gk_stats, unit_flags, "0.2.0")
GK_CAPI_STRUCT_SIZE(gk_sim_truth, joint_angles_rad, "0.2.0")
GK_CAPI_STRUCT_SIZE(gk_filter_options, mag_delay_s, "0.2.0")
GK_CAPI_STRUCT_SIZE(gk_body_measurements, shoulder_width_m, "0.3.0")
GK_CAPI_STRUCT_SIZE(gk_hand_pose, joints, "0.3.0")
GK_CAPI_STRUCT_SIZE(gk_calibration_status, units, "0.3.0")
GK_CAPI_STRUCT_SIZE(gk_calibration_report, units, "0.3.0")
GK_CAPI_STRUCT_SIZE(gk_calibration_info, message, "0.4.0")
GK_CAPI_STRUCT_SIZE(gk_calibration_unit_detail, reason, "0.4.0")
GK_CAPI_STRUCT_SIZE(gk_firmware_info, failure, "0.6.0")
GK_CAPI_STRUCT_SIZE(gk_firmware_update_options, progress_payload, "0.6.0")
GK_CAPI_STRUCT_SIZE(gk_firmware_report, image_firmware_version, "0.6.0")
GK_CAPI_STRUCT_SIZE(gk_hand_geometry, joint_radius_m, "0.9.0")
GK_CAPI_STRUCT_SIZE(gk_hand_velocity, joints, "0.12.0")
GK_CAPI_STRUCT_SIZE(gk_gesture_params, thumb_splay_full_rad, "0.12.0")
GK_CAPI_STRUCT_SIZE(gk_hand_gestures, aim, "0.12.0")

#undef GK_CAPI_STRUCT_SIZE
#undef GK_CAPI_SIZE_THROUGH
#undef GK_CAPI_END_OF

#if UINTPTR_MAX == 0xFFFFFFFFFFFFFFFFu
// The sizes of the ABI baselines (abidw's size-in-bits / 8) of the version each struct appeared in.
static_assert(kStructSize<gk_init_options>.first_size == 8);
static_assert(kStructSize<gk_frame>.first_size == 1056);
static_assert(kStructSize<gk_device_info>.first_size == 612);
static_assert(kStructSize<gk_glove_info>.first_size == 68);
static_assert(kStructSize<gk_stats>.first_size == 152);
static_assert(kStructSize<gk_sim_truth>.first_size == 2728);
static_assert(kStructSize<gk_filter_options>.first_size == 12);
static_assert(kStructSize<gk_body_measurements>.first_size == 24);
static_assert(kStructSize<gk_hand_pose>.first_size == 1168);
static_assert(kStructSize<gk_calibration_status>.first_size == 184);
static_assert(kStructSize<gk_calibration_report>.first_size == 4280);
static_assert(kStructSize<gk_calibration_info>.first_size == 1592);
static_assert(kStructSize<gk_calibration_unit_detail>.first_size == 176);
static_assert(kStructSize<gk_firmware_info>.first_size == 72);
static_assert(kStructSize<gk_firmware_update_options>.first_size == 56);
static_assert(kStructSize<gk_firmware_report>.first_size == 28);
static_assert(kStructSize<gk_hand_geometry>.first_size == 276);
#endif

/// INVALID_ARGUMENT naming the struct and both sizes unless @p size covers every member of T's
/// first release (kStructSize<T>.end_of_first). @p name is the parameter ("out_pose"), @p function
/// the entry point.
template <typename T>
gk_result check_size(const char *function, const char *name, std::uint32_t size) {
  constexpr StructSize s = kStructSize<T>;
  static_assert(s.name != nullptr, "a sized public struct needs its kStructSize entry");
  if (size < s.end_of_first) {
    return failf(GK_ERROR_INVALID_ARGUMENT,
                 "{}: {}->struct_size is {}, smaller than {} of version {} ({} bytes; {} in this "
                 "library): set it with the struct's _INIT macro or to sizeof",
                 function, name, size, s.name, s.first_version, s.first_size, sizeof(T));
  }
  return GK_OK;
}

/// check_size() of a caller's struct @p ptr, which must not be NULL.
template <typename T>
gk_result check_sized(const char *function, const char *name, const T *ptr) {
  if (ptr == nullptr) return failf(GK_ERROR_INVALID_ARGUMENT, "{}: {} is NULL", function, name);
  return check_size<T>(function, name, ptr->struct_size);
}

/// The caller's input struct @p in as a full T: its first min(struct_size, sizeof) bytes over
/// @p defaults (the documented values of the members it does not have). Check it first.
template <typename T>
T read_in(const T *in, const T &defaults) {
  static_assert(std::is_trivially_copyable_v<T>);
  T full = defaults;
  std::memcpy(&full, in, std::min<std::size_t>(in->struct_size, sizeof(T)));
  full.struct_size = static_cast<std::uint32_t>(sizeof(T));
  return full;
}

/// A full T for the engine to fill: zero, struct_size = sizeof(T).
template <typename T>
T full_out() {
  static_assert(std::is_trivially_copyable_v<T>);
  T full{};
  full.struct_size = static_cast<std::uint32_t>(sizeof(T));
  return full;
}

/// Writes the first min(out->struct_size, sizeof) bytes of @p full to @p out, except struct_size,
/// which stays as the caller set it; no byte past the caller's struct_size is written.
template <typename T>
void copy_out(T *out, const T &full) {
  static_assert(std::is_trivially_copyable_v<T> && offsetof(T, struct_size) == 0);
  constexpr std::size_t kSkip = sizeof(std::uint32_t);
  const std::size_t n = std::min<std::size_t>(out->struct_size, sizeof(T));
  if (n > kSkip) {
    std::memcpy(reinterpret_cast<unsigned char *>(out) + kSkip,
                reinterpret_cast<const unsigned char *>(&full) + kSkip, n - kSkip);
  }
}

/// Element @p i of a caller's array of T whose stride is the caller's sizeof, the struct_size of
/// its first element (an older program's elements are smaller than today's T). Check it first.
template <typename T>
T *at_stride(T *array, std::size_t i) {
  return reinterpret_cast<T *>(reinterpret_cast<unsigned char *>(array) + i * array->struct_size);
}

/// The check of a caller's array of @p capacity sized structs: each element's struct_size at
/// least the first released size, a multiple of T's alignment and equal to the first's (the
/// stride, at_stride()).
template <typename T>
gk_result check_array(const char *function, const char *name, T *array, std::uint32_t capacity) {
  if (capacity == 0) return GK_OK;
  if (array == nullptr) return failf(GK_ERROR_INVALID_ARGUMENT, "{}: {} is NULL", function, name);
  if (gk_result r = check_size<T>(function, name, array->struct_size); r != GK_OK) return r;
  if (array->struct_size % alignof(T) != 0) {  // a sizeof is a multiple of the alignment
    return failf(GK_ERROR_INVALID_ARGUMENT,
                 "{}: {}[0].struct_size {} is not a multiple of {} (set it to sizeof)", function,
                 name, array->struct_size, alignof(T));
  }
  for (std::uint32_t i = 1; i < capacity; ++i) {
    const std::uint32_t size = at_stride(array, i)->struct_size;
    if (size != array->struct_size) {
      return failf(GK_ERROR_INVALID_ARGUMENT,
                   "{}: {}[{}].struct_size is {}, {}[0]'s is {} (set every element's to sizeof)",
                   function, name, i, size, name, array->struct_size);
    }
  }
  return GK_OK;
}

/// Lets @p fill (a callable taking T&, returning void, bool or gk_result) write a full local T
/// and copies its prefix to @p out (copy_out) when it succeeded (void, true or GK_OK); returns
/// what @p fill returned. A failed fill leaves the caller's struct untouched.
template <typename T, typename Fill>
auto fill_out(T *out, Fill &&fill) {
  T full = full_out<T>();
  using R = decltype(fill(full));
  if constexpr (std::is_void_v<R>) {
    fill(full);
    copy_out(out, full);
  } else {
    R r = fill(full);
    bool ok = false;
    if constexpr (std::is_same_v<R, bool>) {
      ok = r;
    } else {
      ok = r == GK_OK;
    }
    if (ok) copy_out(out, full);
    return r;
  }
}

}  // namespace gk::capi
