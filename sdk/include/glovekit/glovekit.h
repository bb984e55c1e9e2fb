/* SPDX-License-Identifier: Apache-2.0 */
/**
 * @file glovekit.h
 * @brief The GloveKit C API: the header to include for all of libglovekit.
 *
 * GloveKit turns the sensor stream of a motion-capture glove (18 MPU9250 IMUs per side) into
 * calibrated samples, per-unit orientations and arm-hand poses.
 *
 * Conventions that hold for every declaration below (docs/api-stability.md, docs/threading.md):
 * - Functions that can fail return a ::gk_result: ::GK_OK (zero) or a negative error code. Codes
 * are never renumbered. After a failure, gk_last_error_message() describes it on the calling
 * thread.
 * - Output parameters come first, inputs after; callbacks end with a `void *payload`.
 * - Structs passed in or out carry their size in their first member `struct_size` and only grow at
 *   the end; initialise them with their `_INIT` macro. The library reads and writes only the
 *   first `struct_size` bytes (docs/api-stability.md, rule 5), so a program built against an
 *   older header keeps working.
 * - Arrays are returned through the two-call idiom: pass a capacity and receive a count; with
 *   capacity 0 only the count is written. The library never hands out memory it allocated.
 * - Strings are UTF-8 and NUL-terminated. Returned `const char *` point to storage owned by the
 *   library; each function says how long it stays valid.
 * - Every enum is pinned to 32 bits by a `_MAX_ENUM = 0x7FFFFFFF` member.
 * - Units are SI and are spelled in names (`_rad_s`, `_m_s2`, `_uT`, `_ns`, `_m`).
 * - Each function states its thread safety.
 *
 * This header is C99 and compiles warning-free as C and as C++. It includes the other public
 * headers: common.h (the export macro and ::gk_result, which every header shares) and firmware.h;
 * no public header includes glovekit.h, so the includes form no cycle (tests/checks/includes.py).
 */
#ifndef GLOVEKIT_GLOVEKIT_H
#define GLOVEKIT_GLOVEKIT_H

#include <glovekit/common.h> /* GK_API, gk_result, <stdint.h>; shared with firmware.h */
#include <stddef.h>
#include <stdint.h>

/** @defgroup version Version
 *  Version of the API at compile time and of the library at run time. The major version is the
 *  shared library's SONAME and changes only with an ABI break; a minor adds functions and struct
 *  members at the end (docs/api-stability.md). Compare GK_VERSION with gk_version() to find a
 *  program run against an older library than it was built for.
 *  @{ */

/** Major version: incremented on an ABI break; it is the shared library's SONAME. @since 0.1.0 */
#define GK_VERSION_MAJOR 0
/** Minor version: incremented when functions or struct members are appended. @since 0.1.0 */
#define GK_VERSION_MINOR 12
/** Patch version: incremented for fixes that change no declaration. @since 0.1.0 */
#define GK_VERSION_PATCH 3

/** Packs a version into one integer, comparable with `<` and `>`: major in bits 22-31 (0-1023),
 *  minor in bits 12-21 (0-1023), patch in bits 0-11 (0-4095). Components must fit: a larger one
 *  spills into the field above (GK_MAKE_VERSION(0, 1, 4096) equals GK_MAKE_VERSION(0, 2, 0)).
 *  Versions the library packs itself from outside data (gk_glove_info::firmware_version) are
 *  saturated instead, each component at its field's largest value. @since 0.1.0 */
#define GK_MAKE_VERSION(major, minor, patch) \
  ((((uint32_t)(major)) << 22) | (((uint32_t)(minor)) << 12) | ((uint32_t)(patch)))
/** The packed version of this header. Compare with gk_version() to detect a mismatch. @since 0.1.0
 */
#define GK_VERSION GK_MAKE_VERSION(GK_VERSION_MAJOR, GK_VERSION_MINOR, GK_VERSION_PATCH)
/** Major part of a packed version. @since 0.1.0 */
#define GK_VERSION_MAJOR_OF(version) ((uint32_t)(version) >> 22)
/** Minor part of a packed version. @since 0.1.0 */
#define GK_VERSION_MINOR_OF(version) (((uint32_t)(version) >> 12) & 0x3FFu)
/** Patch part of a packed version. @since 0.1.0 */
#define GK_VERSION_PATCH_OF(version) ((uint32_t)(version)&0xFFFu)

/** @} */

#ifdef __cplusplus
extern "C" {
#endif

/** @addtogroup version
 *  @{ */

/**
 * @brief The packed version of the library that is loaded, as GK_MAKE_VERSION() builds it.
 *
 * A program built against header version H runs with library version L when
 * `GK_VERSION_MAJOR_OF(L) == GK_VERSION_MAJOR_OF(H)` and `L >= H`.
 * @return The packed version L of the loaded library.
 * Thread safety: may be called from any thread at any time, before gk_init() too.
 * @since 0.1.0
 */
GK_API uint32_t gk_version(void);

/**
 * @brief The version of the loaded library as text, "MAJOR.MINOR.PATCH".
 * @return A static string, valid for the life of the process.
 * Thread safety: may be called from any thread at any time.
 * @since 0.1.0
 */
GK_API const char *gk_version_string(void);

/** @} */

/** @defgroup errors Results and errors
 *  Every call that can fail returns a ::gk_result: ::GK_OK (zero) or a negative code, never
 *  renumbered. The code is for the program; gk_last_error_message() is for the user: it names the
 *  argument, file, glove or unit and says what to do, on the calling thread, until its next call.
 *  @{ */

/**
 * @brief The name of a result code, e.g. "GK_ERROR_TIMEOUT".
 * @param result Any value; unknown values give "GK_ERROR_UNRECOGNIZED".
 * @return A static string, valid for the life of the process.
 * Thread safety: may be called from any thread at any time.
 * @since 0.1.0
 */
GK_API const char *gk_result_string(gk_result result);

/**
 * @brief A message for humans about the last failed call on the calling thread.
 *
 * Each thread has its own message; a successful call does not clear it. A message is at most
 * 1023 bytes (a longer one is cut): recording it allocates nothing, so a call refused every
 * frame costs no allocation.
 * @return A string owned by the library, valid on this thread until its next GloveKit call;
 *         "" if no call on this thread has failed.
 * Thread safety: may be called from any thread; reads only the calling thread's state.
 * @since 0.1.0
 */
GK_API const char *gk_last_error_message(void);

/** @} */

/** @defgroup logging Logging
 *  The library's own log lines (devices opened and lost, calibrations stored, warnings), filtered
 *  by level: by default warnings and errors to standard error, or to a callback of the program,
 *  called from whichever thread logs. A log line is no error report: each call returns its
 *  ::gk_result.
 *  @{ */

/** @brief Severity of a log message. @since 0.1.0 */
typedef enum gk_log_level {
  GK_LOG_LEVEL_TRACE = 0,            /**< Per-frame detail. */
  GK_LOG_LEVEL_DEBUG = 1,            /**< Diagnostics for developers. */
  GK_LOG_LEVEL_INFO = 2,             /**< Normal events: device opened, calibration stored. */
  GK_LOG_LEVEL_WARNING = 3,          /**< Something is wrong but the library carries on. */
  GK_LOG_LEVEL_ERROR = 4,            /**< An operation failed. */
  GK_LOG_LEVEL_OFF = 5,              /**< As a threshold: deliver nothing. */
  GK_LOG_LEVEL_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_log_level;

/**
 * @brief Receives log messages.
 * @param level Severity of the message.
 * @param message UTF-8 text without a trailing newline; valid only during the call.
 * @param payload The pointer given to gk_set_log_callback().
 *
 * Called from whichever library thread logs, including device stream threads; calls are
 * serialised by the library, so the callback is never entered twice at once. It must not call
 * gk_set_log_callback(); messages that library calls made from inside it would log are dropped.
 * @since 0.1.0
 */
typedef void (*gk_log_callback)(gk_log_level level, const char *message, void *payload);

/**
 * @brief Sets where log messages go and the lowest level delivered.
 *
 * By default, messages of ::GK_LOG_LEVEL_WARNING and above go to standard error.
 * @param callback Receives messages; NULL restores the standard-error default.
 * @param min_level Messages below this level are dropped before they are formatted;
 *        ::GK_LOG_LEVEL_OFF silences the library.
 * @param payload Passed unchanged to every call of @p callback.
 * @return ::GK_OK, or ::GK_ERROR_INVALID_ARGUMENT for a level outside the enum;
 *         ::GK_ERROR_BAD_STATE, changing nothing, when called from the log callback itself
 *         (since 0.12.3; docs/threading.md).
 * Thread safety: may be called from any thread; when it returns, no call to the previous callback
 * is in progress or will start.
 * @since 0.1.0
 */
GK_API gk_result gk_set_log_callback(gk_log_callback callback, gk_log_level min_level,
                                     void *payload);

/** @} */

/** @defgroup library Library lifetime
 *  gk_init() before any device, simulator or gesture tracker, gk_shutdown() after: calls nest, so
 *  a plugin and its host may each initialise the library. The version, result, error and logging
 *  functions work without it.
 *  @{ */

/** @brief Options for gk_init(); initialise with ::GK_INIT_OPTIONS_INIT. @since 0.1.0 */
typedef struct gk_init_options {
  /** Size of this struct in bytes, `sizeof(gk_init_options)`; lets later versions append members.
   */
  uint32_t struct_size;
  /** Lowest log level delivered, as with gk_set_log_callback(); applied by every gk_init() that is
   *  given options, while gk_init(NULL) keeps the current level. Default ::GK_LOG_LEVEL_WARNING. */
  gk_log_level log_level;
} gk_init_options;

/** Default gk_init_options. @since 0.1.0 */
#define GK_INIT_OPTIONS_INIT \
  { (uint32_t)sizeof(gk_init_options), GK_LOG_LEVEL_WARNING }

/**
 * @brief Initialises the library; every other call except the version, result, error and
 *        logging functions needs it.
 *
 * Calls nest: each successful gk_init() must be matched by one gk_shutdown(), and the library is
 * torn down when the count returns to zero.
 * @param options NULL for defaults, or options whose `struct_size` is at least that of version
 *        0.1.0 of the struct; members past `struct_size` take their defaults.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT for a too-small `struct_size` or a bad level.
 * Thread safety: may be called from any thread; serialised with gk_shutdown().
 * @since 0.1.0
 */
GK_API gk_result gk_init(const gk_init_options *options);

/**
 * @brief Undoes one gk_init(); the last one releases everything the library holds.
 * @return ::GK_OK, or ::GK_ERROR_NOT_INITIALIZED when there is no gk_init() left to undo.
 * Thread safety: may be called from any thread; serialised with gk_init(). Handles of the library
 * must not be in use on other threads during the last gk_shutdown().
 * @since 0.1.0
 */
GK_API gk_result gk_shutdown(void);

/**
 * @brief Whether the library is initialised.
 * @return 1 between a gk_init() and its matching last gk_shutdown(), else 0.
 * Thread safety: may be called from any thread at any time.
 * @since 0.1.0
 */
GK_API int32_t gk_is_initialized(void);

/** @} */

/** @defgroup devices Devices and raw frames
 *  Opening a glove by URI, streaming, the latest calibrated sample frame per side, statistics and
 *  recording. Device URIs:
 *  - `sim://[?seed=N&motion=NAME&rate=HZ&side=left|right|both&realtime=0|1]`: the built-in
 *    simulated glove (defaults: seed 1, motion `default`, 100 Hz, both sides, real time);
 *  - `replay://PATH[?realtime=0|1&calibration=none|store]`: a `.gkrec` recording (docs/formats.md),
 *    real time by default; its gloves load this computer's stored calibration only with
 *    `calibration=store` (docs/calibration.md);
 *  - `feed://[?side=left|right|both&rate=HZ]`: no glove and no transport; the program pushes each
 *    side's calibrated samples with gk_device_push_samples() (defaults: both sides, 100 Hz; the
 *    rate is informational, gk_glove_info::rate_hz);
 *  - `auto://[?socket=PATH&SIM_KEYS...]` (since 0.11.0): the local GloveKit service
 *    (`service://`, docs/service.md) when one answers on its socket (`socket=`, else the
 *    environment variable `GLOVEKIT_SERVICE_SOCKET`, else the default socket), otherwise
 *    `sim://` with the other keys (`auto://?seed=2` -> `sim://?seed=2`). The library logs at
 *    ::GK_LOG_LEVEL_INFO which it chose and why; gk_device_get_uri() tells the program.
 *
 *  `mode=compact` on `sim://`, `serial://` and `hid://` asks each glove for compact frames
 *  (docs/protocol.md COMPACT_SAMPLES): the glove fuses its units' orientations itself and sends
 *  only those (half the bytes of a raw frame; the paper's 50 Hz over 115200 baud). Frames then
 *  carry q_world_from_imu with ::GK_UNIT_FLAG_NO_SENSOR_DATA and no samples, poses are solved
 *  from them as usual, and the host's sensor and gyro-bias calibration is unavailable
 *  (gk_calibration_start() answers ::GK_ERROR_BAD_STATE). `mode=raw` is the default.
 *  @{ */

/** Number of IMUs (units) on one side: upper arm, forearm, hand and 15 phalanges. @since 0.2.0 */
#define GK_UNITS_PER_SIDE 18
/** Longest device URI, including the terminating NUL. @since 0.2.0 */
#define GK_URI_CAPACITY 512
/** Longest serial number, including the terminating NUL. @since 0.2.0 */
#define GK_SERIAL_CAPACITY 32

/** @brief Opaque handle of an open device (one or two gloves). @since 0.2.0 */
typedef struct gk_device gk_device;

/** @brief Which glove. @since 0.2.0 */
typedef enum gk_side {
  GK_SIDE_LEFT = 0,             /**< The left glove. */
  GK_SIDE_RIGHT = 1,            /**< The right glove. */
  GK_SIDE_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_side;

/** @brief The segment an IMU sits on; also the unit's index within a side's frame. @since 0.2.0 */
typedef enum gk_segment {
  GK_SEGMENT_UPPER_ARM = 0,            /**< Upper arm. */
  GK_SEGMENT_FOREARM = 1,              /**< Forearm. */
  GK_SEGMENT_HAND = 2,                 /**< Back of the hand (palm segment). */
  GK_SEGMENT_THUMB_METACARPAL = 3,     /**< Thumb metacarpal. */
  GK_SEGMENT_THUMB_PROXIMAL = 4,       /**< Thumb proximal phalanx. */
  GK_SEGMENT_THUMB_DISTAL = 5,         /**< Thumb distal phalanx. */
  GK_SEGMENT_INDEX_PROXIMAL = 6,       /**< Index proximal phalanx. */
  GK_SEGMENT_INDEX_INTERMEDIATE = 7,   /**< Index intermediate phalanx. */
  GK_SEGMENT_INDEX_DISTAL = 8,         /**< Index distal phalanx. */
  GK_SEGMENT_MIDDLE_PROXIMAL = 9,      /**< Middle proximal phalanx. */
  GK_SEGMENT_MIDDLE_INTERMEDIATE = 10, /**< Middle intermediate phalanx. */
  GK_SEGMENT_MIDDLE_DISTAL = 11,       /**< Middle distal phalanx. */
  GK_SEGMENT_RING_PROXIMAL = 12,       /**< Ring proximal phalanx. */
  GK_SEGMENT_RING_INTERMEDIATE = 13,   /**< Ring intermediate phalanx. */
  GK_SEGMENT_RING_DISTAL = 14,         /**< Ring distal phalanx. */
  GK_SEGMENT_LITTLE_PROXIMAL = 15,     /**< Little proximal phalanx. */
  GK_SEGMENT_LITTLE_INTERMEDIATE = 16, /**< Little intermediate phalanx. */
  GK_SEGMENT_LITTLE_DISTAL = 17,       /**< Little distal phalanx. */
  GK_SEGMENT_MAX_ENUM = 0x7FFFFFFF     /**< Pins the enum to 32 bits. */
} gk_segment;

/** @brief Per-unit status bits of a sample (gk_unit_sample::flags). @since 0.2.0 */
typedef enum gk_unit_flag {
  GK_UNIT_FLAG_ACCEL_SATURATED = 1 << 0, /**< An accelerometer axis is at the end of its range. */
  GK_UNIT_FLAG_GYRO_SATURATED = 1 << 1,  /**< A gyroscope axis is at the end of its range. */
  GK_UNIT_FLAG_MAG_SATURATED = 1 << 2,   /**< The magnetometer overflowed. */
  GK_UNIT_FLAG_MISSING = 1 << 3,         /**< The unit did not answer; its values are stale. */
  GK_UNIT_FLAG_STALE = 1 << 4,           /**< The magnetometer value is older than this frame. */
  GK_UNIT_FLAG_UNCALIBRATED = 1 << 5,    /**< No calibration for this unit: nominal scales used. */
  GK_UNIT_FLAG_ORIENTATION_VALID = 1 << 6, /**< gk_unit_sample::q_world_from_imu is initialised. */
  GK_UNIT_FLAG_MAG_DISTURBED = 1 << 7, /**< The field is disturbed: heading from the gyro only. */
  GK_UNIT_FLAG_AT_REST = 1 << 8,       /**< The unit is still: its gyro bias is being measured. */
  /** Compact mode (`mode=compact` on the device URI): the glove sent only its own fused
   *  orientation; accel_m_s2, gyro_rad_s and mag_uT were not sent and are 0. @since 0.6.0 */
  GK_UNIT_FLAG_NO_SENSOR_DATA = 1 << 9,
  GK_UNIT_FLAG_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_unit_flag;

/** @brief One unit's calibrated sample, in the unit's own (accelerometer) axes. Since 0.8.0
 *  gyro_rad_s has the engine's online gyro bias removed (learnt at every hold,
 *  docs/calibration.md "What counts as still"): the rate the orientation filter integrates.
 *  @since 0.2.0 */
typedef struct gk_unit_sample {
  float accel_m_s2[3]; /**< Specific force, m/s^2 (+9.81 on the axis pointing up at rest). */
  float gyro_rad_s[3]; /**< Angular rate, rad/s, right-handed about each axis. */
  float mag_uT[3];     /**< Magnetic field, microtesla, rotated into the accelerometer axes. */
  uint32_t flags;      /**< Bitwise OR of ::gk_unit_flag. */
  /** The unit's orientation from its fusion filter, (w, x, y, z) of q_world_from_imu, world =
   *  East-North-Up; valid when flags has ::GK_UNIT_FLAG_ORIENTATION_VALID. */
  float q_world_from_imu[4];
} gk_unit_sample;

/** @brief One side's sample frame: every unit at one instant. @since 0.2.0 */
typedef struct gk_frame {
  uint32_t struct_size; /**< `sizeof(gk_frame)`, set by the caller. */
  gk_side side;         /**< Which glove. */
  uint64_t index;       /**< Frames received on this side since start; 1 for the first. */
  uint32_t sequence;    /**< The device's sequence number (wraps). */
  uint32_t unit_count;  /**< Units present in this frame (::GK_UNITS_PER_SIDE on a full glove). */
  int64_t
      device_time_us;  /**< The device's sample time, microseconds since device start, unwrapped. */
  int64_t t_ns;        /**< The sample time on the host clock (gk_now_ns()), mapped from the device
                            time; strictly increases from frame to frame of a side, across
                            reconnections and device restarts too (docs/transports.md). */
  int64_t received_ns; /**< When the frame's last byte reached the library, host clock. */
  gk_unit_sample units[GK_UNITS_PER_SIDE]; /**< Indexed by ::gk_segment. */
} gk_frame;

/** An empty ::gk_frame with its struct_size set, to pass to gk_device_get_latest_frame() and
 * gk_device_wait_frame(). @since 0.10.0 */
#define GK_FRAME_INIT                                             \
  {                                                               \
    (uint32_t)sizeof(gk_frame), GK_SIDE_LEFT, 0, 0, 0, 0, 0, 0, { \
      {                                                           \
        {0}, {0}, {0}, 0, { 0 }                                   \
      }                                                           \
    }                                                             \
  }

/** @brief What gk_enumerate_devices() found. @since 0.2.0 */
typedef struct gk_device_info {
  uint32_t struct_size;            /**< `sizeof(gk_device_info)`, set by the caller. */
  char uri[GK_URI_CAPACITY];       /**< URI to pass to gk_device_open(). */
  char name[64];                   /**< Name for humans, e.g. "GloveKit simulated glove". */
  char serial[GK_SERIAL_CAPACITY]; /**< Serial number if known, else "". */
} gk_device_info;

/** An empty ::gk_device_info with its struct_size set (each entry given to gk_enumerate_devices()).
 * @since 0.10.0 */
#define GK_DEVICE_INFO_INIT                           \
  {                                                   \
    (uint32_t)sizeof(gk_device_info), {0}, {0}, { 0 } \
  }

/** @brief Identity and configuration of one connected glove, from its hello packet. @since 0.2.0 */
typedef struct gk_glove_info {
  uint32_t struct_size;            /**< `sizeof(gk_glove_info)`, set by the caller. */
  gk_side side;                    /**< Which glove. */
  char serial[GK_SERIAL_CAPACITY]; /**< Serial number. */
  /** Packed as GK_MAKE_VERSION(). The glove reports its patch in 16 bits, the packed form holds
   *  12: a patch above 4095 reads as 4095 (saturated, so comparisons never invert, but 0.1.4096
   *  and 0.1.4095 read equal). The library's own decisions (the firmware update's downgrade rule)
   *  compare the full version. */
  uint32_t firmware_version;
  uint32_t hardware_id;      /**< Board revision identifier. */
  uint32_t protocol_version; /**< Wire protocol version the glove speaks. */
  uint32_t unit_count;       /**< Units fitted. */
  float rate_hz;             /**< Sample rate. */
  float gyro_range_rad_s;    /**< Gyroscope full scale, rad/s. */
  float accel_range_m_s2;    /**< Accelerometer full scale, m/s^2. */
} gk_glove_info;

/** An empty ::gk_glove_info with its struct_size set. @since 0.10.0 */
#define GK_GLOVE_INFO_INIT \
  { (uint32_t)sizeof(gk_glove_info), GK_SIDE_LEFT, {0}, 0, 0, 0, 0, 0.0f, 0.0f, 0.0f }

/** @brief Streaming statistics of one side. @since 0.2.0 */
typedef struct gk_stats {
  uint32_t struct_size;    /**< `sizeof(gk_stats)`, set by the caller. */
  gk_side side;            /**< Which glove. */
  uint64_t frames;         /**< Sample frames decoded. */
  uint64_t bytes;          /**< Wire bytes received. */
  uint64_t crc_errors;     /**< Frames dropped for a bad CRC. */
  uint64_t framing_errors; /**< Frames dropped for bad framing, size or unknown content (also
                                compact frames refused for their unit count or a quaternion, and
                                sample frames with a device time past 2^60 ns). */
  uint64_t bytes_skipped;  /**< Bytes discarded while resynchronising. */
  uint64_t gaps;           /**< Sequence-number gaps (each may span several lost frames). */
  uint64_t frames_lost;    /**< Frames missing according to the sequence numbers. */
  uint64_t disconnects;    /**< Times the link went away (hung up, or silent for the data timeout:
                                ::GK_LINK_STATE_DISCONNECTED). */
  double rate_hz;          /**< Frame rate over the last second; before the first second,
                                over the frames so far (0 until two reads brought frames). */
  uint32_t
      unit_flags[GK_UNITS_PER_SIDE]; /**< Per unit, OR of ::gk_unit_flag seen in the last second. */
} gk_stats;

/** An empty ::gk_stats with its struct_size set. @since 0.10.0 */
#define GK_STATS_INIT                                                            \
  {                                                                              \
    (uint32_t)sizeof(gk_stats), GK_SIDE_LEFT, 0, 0, 0, 0, 0, 0, 0, 0, 0.0, { 0 } \
  }

/**
 * @brief Receives every sample frame as it is decoded.
 * @param device The device that produced it.
 * @param frame Valid only during the call.
 * @param payload The pointer given to gk_device_set_frame_callback().
 *
 * Called on the side's stream thread; keep it short (it delays that side's next frame). It may call
 * the read-only functions of this device but not gk_device_stop() or gk_device_close().
 * @since 0.2.0
 */
typedef void (*gk_frame_callback)(gk_device *device, const gk_frame *frame, void *payload);

/**
 * @brief The lowercase name of a segment as used in every CSV format: "upper_arm", "forearm",
 *        "hand", "thumb_metacarpal", ..., "little_distal".
 * @param segment Any value; values outside the enum give "".
 * @return A static string, valid for the life of the process.
 * Thread safety: any thread, any time.
 * @since 0.2.0
 */
GK_API const char *gk_segment_name(gk_segment segment);

/**
 * @brief The host's monotonic clock, in nanoseconds: the time base of every `t_ns`.
 * @return Nanoseconds since an arbitrary fixed point (steady across the process's life).
 * Thread safety: any thread, any time.
 * @since 0.2.0
 */
GK_API int64_t gk_now_ns(void);

/**
 * @brief Lists the devices that can be opened (two-call idiom).
 * @param infos Receives up to @p capacity entries, each with `struct_size` set to the same value
 *        (::GK_DEVICE_INFO_INIT): the array's stride, so that an older program's smaller
 *        entries are written where it reads them; may be NULL if @p capacity is 0.
 * @param capacity Number of entries @p infos can hold.
 * @param count Receives the number of devices found, even when it exceeds @p capacity.
 * @return ::GK_OK; ::GK_ERROR_BUFFER_TOO_SMALL if there are more than @p capacity (the first
 *         @p capacity are written); ::GK_ERROR_INVALID_ARGUMENT for a NULL @p count.
 * Thread safety: any thread.
 * @since 0.2.0
 */
GK_API gk_result gk_enumerate_devices(gk_device_info *infos, uint32_t capacity, uint32_t *count);

/**
 * @brief Opens a device by URI and reads each glove's hello; streaming starts with
 * gk_device_start().
 * @param out_device Receives the handle; set to NULL on failure.
 * @param uri A device URI (see @ref devices).
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT for a malformed URI or parameter (the message names
 *         it); ::GK_ERROR_NOT_FOUND for a missing file or port; ::GK_ERROR_CORRUPT_DATA for a bad
 *         recording; ::GK_ERROR_TIMEOUT if a glove does not say hello within 2 s (or, with
 *         `mode=compact`, does not answer the mode command); ::GK_ERROR_VERSION_MISMATCH if a glove
 *         speaks another protocol major version (the message says which and what to update) or
 *         refuses `mode=compact` as unsupported (firmware without the fusion core);
 *         ::GK_ERROR_PROTOCOL if a glove's hello has an empty serial number (a glove is told
 *         from another by it; a recording of one still opens) or two gloves say hello on one
 *         port.
 * Thread safety: any thread.
 * @since 0.2.0
 */
GK_API gk_result gk_device_open(gk_device **out_device, const char *uri);

/**
 * @brief The URI the device was opened with; for `auto://` the one it resolved to
 * (`service://?socket=PATH` or `sim://...`), so that a program can say which it uses.
 * @param device An open device.
 * @param buffer Receives the URI and its terminating NUL; may be NULL if @p capacity is 0.
 * @param capacity Bytes @p buffer holds (::GK_URI_CAPACITY always suffice for URIs the
 *        library builds; a longer URI given to gk_device_open() comes back as given).
 * @param out_length Receives the URI's length without the NUL, also when @p buffer is too small.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT for a NULL @p device or @p out_length, or a NULL
 *         @p buffer with a nonzero @p capacity; ::GK_ERROR_BUFFER_TOO_SMALL if @p capacity is
 *         not more than the length (nothing written: call again with `*out_length + 1`).
 * Thread safety: any thread.
 * @since 0.11.0
 */
GK_API gk_result gk_device_get_uri(const gk_device *device, char *buffer, uint32_t capacity,
                                   uint32_t *out_length);

/**
 * @brief Stops streaming if needed and frees the device. NULL is accepted and ignored.
 * @param device The handle; invalid afterwards.
 * @return ::GK_OK; ::GK_ERROR_BAD_STATE from a callback of this device, which stays open and
 *         streaming (since 0.12.3; docs/threading.md).
 * Thread safety: not concurrently with any other call on the same device.
 * @since 0.2.0
 */
GK_API gk_result gk_device_close(gk_device *device);

/**
 * @brief Starts the stream threads: frames begin to arrive.
 * @param device An open device.
 * @return ::GK_OK; ::GK_ERROR_BAD_STATE if already started.
 * Thread safety: any thread; serialised with gk_device_stop() on the same device.
 * @since 0.2.0
 */
GK_API gk_result gk_device_start(gk_device *device);

/**
 * @brief Stops streaming and joins the stream threads; the latest frames stay readable.
 * @param device An open device.
 * @return ::GK_OK (also when not started); ::GK_ERROR_BAD_STATE from a callback of this device,
 *         which goes on streaming (since 0.12.3).
 * Thread safety: any thread except a callback's; serialised with gk_device_start().
 * @since 0.2.0
 */
GK_API gk_result gk_device_stop(gk_device *device);

/**
 * @brief Whether the device has the given side (1) or not (0).
 * @param device An open device.
 * @param side Which glove.
 * @return 1 or 0; 0 for a NULL device.
 * Thread safety: any thread.
 * @since 0.2.0
 */
GK_API int32_t gk_device_has_side(const gk_device *device, gk_side side);

/**
 * @brief Identity and configuration of one glove.
 * @param device An open device.
 * @param side Which glove.
 * @param out_info Receives the information; its `struct_size` must be set.
 * @return ::GK_OK; ::GK_ERROR_NOT_FOUND if the device has no such side.
 * Thread safety: any thread.
 * @since 0.2.0
 */
GK_API gk_result gk_device_get_glove_info(const gk_device *device, gk_side side,
                                          gk_glove_info *out_info);

/**
 * @brief Copies the latest sample frame of a side.
 * @param device An open device.
 * @param side Which glove.
 * @param out_frame Receives the frame; its `struct_size` must be set.
 * @return ::GK_OK; ::GK_ERROR_TIMEOUT if no frame has arrived yet; ::GK_ERROR_NOT_FOUND if the
 *         device has no such side.
 * Thread safety: any thread, concurrently with streaming.
 * @since 0.2.0
 */
GK_API gk_result gk_device_get_latest_frame(const gk_device *device, gk_side side,
                                            gk_frame *out_frame);

/**
 * @brief Waits for a frame newer than @p after_index and copies it.
 * @param device An open device.
 * @param side Which glove.
 * @param after_index Return a frame whose `index` is greater than this (0: any frame).
 * @param timeout_ns Longest wait, nanoseconds; 0 polls.
 * @param out_frame Receives the frame; its `struct_size` must be set.
 * @return ::GK_OK; ::GK_ERROR_TIMEOUT; ::GK_ERROR_DISCONNECTED, at once, if no newer frame is
 *         there and none is coming now: the stream ended (end of a recording), the device was
 *         stopped, or the link is down (gk_device_get_link_state(); since 0.5.0 the frames
 *         resume after a reconnection, with `index` counting on).
 * Thread safety: any thread, several at once.
 * @since 0.2.0
 */
GK_API gk_result gk_device_wait_frame(const gk_device *device, gk_side side, uint64_t after_index,
                                      int64_t timeout_ns, gk_frame *out_frame);

/**
 * @brief Sets (or with NULL clears) the callback that receives every frame of both sides.
 * @param device An open device.
 * @param callback Called on the stream threads (see ::gk_frame_callback).
 * @param payload Passed to @p callback.
 * @return ::GK_OK; ::GK_ERROR_BAD_STATE, changing nothing, from a callback of this device (since
 *         0.12.3).
 * Thread safety: any thread except a callback's; when it returns, the previous callback is no
 * longer running and will not be called again.
 * @since 0.2.0
 */
GK_API gk_result gk_device_set_frame_callback(gk_device *device, gk_frame_callback callback,
                                              void *payload);

/**
 * @brief Streaming statistics of a side.
 * @param device An open device.
 * @param side Which glove.
 * @param out_stats Receives the figures; its `struct_size` must be set.
 * @return ::GK_OK; ::GK_ERROR_NOT_FOUND if the device has no such side.
 * Thread safety: any thread, concurrently with streaming.
 * @since 0.2.0
 */
GK_API gk_result gk_device_get_stats(const gk_device *device, gk_side side, gk_stats *out_stats);

/**
 * @brief The state of one glove's link (docs/transports.md, "Disconnect and reconnect").
 * @since 0.5.0
 */
typedef enum gk_link_state {
  /** Open and the hello read, not streaming: after gk_device_open(), after gk_device_stop(). */
  GK_LINK_STATE_CONNECTED = 0,
  /** Started: frames arrive. Also after a reconnection. */
  GK_LINK_STATE_STREAMING = 1,
  /** The link went away while streaming (the peer closed, the port was removed, an OS error),
   *  or the glove fell silent: a streaming link paced by a glove (serial://, hid://, sim:// in
   *  real time; never a recording) whose reads bring no frame for the data timeout,
   *  max(50 frame periods at the hello's rate, 2000 ms), not counting time spent in callbacks or
   *  waiting for a command's reply (docs/transports.md, "Data timeout"). While the device is
   *  started the engine tries to reopen the same transport (serial://: the same path and
   *  options; hid://: the same glove by USB ID and serial number) every 20 ms at first, backing
   *  off to every 500 ms. The handle stays valid; the latest frames stay readable. */
  GK_LINK_STATE_DISCONNECTED = 2,
  /** The port is back: the engine reads the glove's hello and sends START; next comes
   *  ::GK_LINK_STATE_STREAMING, or ::GK_LINK_STATE_DISCONNECTED if the hello does not come. */
  GK_LINK_STATE_RECONNECTING = 3,
  /** A finite source is exhausted: a recording's end, `sim://?frames=N`. Not a disconnect: nothing
   *  is reopened. */
  GK_LINK_STATE_ENDED = 4,
  /** Another glove (another serial number or side) said hello on the link: when the port came
   *  back, or in the middle of the stream (gloves swapped on an adapter that stayed plugged in,
   *  a recording spliced from two); or the glove that came back speaks another protocol major
   *  version. Nothing after that hello reaches the link (frames, glove info, side,
   *  calibration); the port is closed and the engine keeps trying for the glove that was opened
   *  (a recording ends there). The message of the link callback names both gloves. The same
   *  glove's hello again (a reboot) is no other glove: it streams on. */
  GK_LINK_STATE_WRONG_GLOVE = 5,
  GK_LINK_STATE_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_link_state;

/**
 * @brief Receives every change of a glove's link state.
 * @param device The device whose link changed.
 * @param side Which glove.
 * @param state The new state.
 * @param message What happened, for humans (e.g. the OS reason of a hang-up, or both gloves'
 *        serial numbers for ::GK_LINK_STATE_WRONG_GLOVE); valid only during the call.
 * @param payload The pointer given to gk_device_set_link_callback().
 *
 * Called on the thread that made the change: the side's stream thread for what the link does
 * (::GK_LINK_STATE_DISCONNECTED, ::GK_LINK_STATE_RECONNECTING, ::GK_LINK_STATE_STREAMING after a
 * reconnection, ::GK_LINK_STATE_WRONG_GLOVE, ::GK_LINK_STATE_ENDED), the thread calling
 * gk_device_start() or gk_device_stop() for what they do. Serialised with the frame and pose
 * callbacks of the device. The same rules as for ::gk_frame_callback: it may call the read-only
 * functions of this device but not gk_device_stop(), gk_device_close() or the `set_*_callback`
 * functions.
 * @since 0.5.0
 */
typedef void (*gk_link_callback)(gk_device *device, gk_side side, gk_link_state state,
                                 const char *message, void *payload);

/**
 * @brief The name of a link state, e.g. "GK_LINK_STATE_STREAMING".
 * @param state Any value; values outside the enum give "GK_LINK_STATE_UNRECOGNIZED".
 * @return A static string, valid for the life of the process.
 * Thread safety: any thread, any time.
 * @since 0.5.0
 */
GK_API const char *gk_link_state_string(gk_link_state state);

/**
 * @brief The current link state of a side.
 *
 * Works in every state, also while the link is down: the handle stays valid, and every read-only
 * call (glove info, latest frame, stats, poses) works as before.
 * @param device An open device.
 * @param side Which glove.
 * @param out_state Receives the state.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT for a NULL argument or a bad side;
 *         ::GK_ERROR_NOT_FOUND if the device has no such side.
 * Thread safety: any thread, concurrently with streaming (an atomic read).
 * @since 0.5.0
 */
GK_API gk_result gk_device_get_link_state(const gk_device *device, gk_side side,
                                          gk_link_state *out_state);

/**
 * @brief Sets (or with NULL clears) the callback that receives the link state changes of both
 *        sides.
 * @param device An open device.
 * @param callback Called as ::gk_link_callback says.
 * @param payload Passed to @p callback.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT for a NULL device; ::GK_ERROR_BAD_STATE, changing
 *         nothing, from a callback of this device (since 0.12.3).
 * Thread safety: any thread except a callback's; when it returns, the previous callback is no
 * longer running and will not be called again.
 * @since 0.5.0
 */
GK_API gk_result gk_device_set_link_callback(gk_device *device, gk_link_callback callback,
                                             void *payload);

/**
 * @brief Starts recording the raw byte stream of every side into a `.gkrec` file.
 * @param device An open device.
 * @param path File to create (replaced if it exists).
 * @return ::GK_OK; ::GK_ERROR_BAD_STATE if already recording; ::GK_ERROR_IO if the file cannot be
 *         created (the message names it and the OS reason).
 * Thread safety: any thread.
 * @since 0.2.0
 */
GK_API gk_result gk_device_record_start(gk_device *device, const char *path);

/**
 * @brief Stops recording and closes the file; everything received so far is in it.
 * @param device An open device.
 * @return ::GK_OK; ::GK_ERROR_BAD_STATE if not recording; ::GK_ERROR_IO if the final write failed.
 * Thread safety: any thread.
 * @since 0.2.0
 */
GK_API gk_result gk_device_record_stop(gk_device *device);

/**
 * @brief Runs one frame of a side's calibrated samples through the engine, as if a glove had sent
 *        it: each unit's orientation filter, the skeleton solver and a running pose calibration.
 *
 * For `feed://` devices (see @ref devices): samples recorded elsewhere or computed by the program
 * (e.g. `glovekit solve` of a raw IMU CSV, docs/formats.md). Everything happens on the calling
 * thread before the call returns: the frame callback and, once the side is pose-calibrated, the
 * pose callback run on it; gk_device_get_latest_frame(), gk_device_wait_frame() and the pose
 * functions see the frame. The result depends only on what is pushed, not on the pace of the calls.
 * The frame's `t_ns` is the host time of the side's first pushed frame plus the device time since
 * it; `index` and `sequence` count the side's frames from 1. A `feed://` glove reports serial
 * "feed", firmware, hardware and protocol 0, ranges 0 (gk_device_get_glove_info()); it has no
 * sensor calibration (the samples are calibrated) and nothing to record.
 *
 * @param device A started `feed://` device.
 * @param side Which glove.
 * @param device_time_us The samples' time, microseconds, >= 0 and at most 2^60 ns in us
 *        (1152921504606846, 36.5 years: its nanoseconds and the host's then add without
 *        overflow), increasing from frame to frame of the side (the filters step on the
 *        differences; pose calibration holds are timed on it).
 * @param units The units indexed by ::gk_segment, in their own axes: `accel_m_s2`, `gyro_rad_s`
 *        and `mag_uT` (finite) and `flags` are read; the flags a caller may set are
 *        ::GK_UNIT_FLAG_ACCEL_SATURATED, ::GK_UNIT_FLAG_GYRO_SATURATED,
 *        ::GK_UNIT_FLAG_MAG_SATURATED (magnetometer not used), ::GK_UNIT_FLAG_STALE (magnetometer
 *        value repeated: not used), ::GK_UNIT_FLAG_UNCALIBRATED (passed on) and
 *        ::GK_UNIT_FLAG_MISSING (the unit's values are ignored); ::GK_UNIT_FLAG_ORIENTATION_VALID,
 *        ::GK_UNIT_FLAG_MAG_DISTURBED and ::GK_UNIT_FLAG_AT_REST are ignored (the engine sets
 *        them), so the units of a ::gk_frame can be pushed again. `q_world_from_imu` is ignored.
 * @param unit_count Entries in @p units, 1..::GK_UNITS_PER_SIDE; segments from @p unit_count on
 *        are missing.
 * @return ::GK_OK; ::GK_ERROR_BAD_STATE if @p device is not a `feed://` device or not started;
 *         ::GK_ERROR_NOT_FOUND if the feed has no such side; ::GK_ERROR_INVALID_ARGUMENT for a bad
 *         side, NULL @p units, a bad @p unit_count, unknown flag bits, a non-finite value or a
 *         @p device_time_us that is negative, too large or not after the previous frame's (the
 * message names the side, the unit and the time). A refused frame is skipped and changes nothing.
 * ::GK_ERROR_BAD_STATE for a push from a callback of this device (since 0.12.3).
 * Thread safety: any thread but this device's callbacks; calls for one side are serialised (the
 * two sides may be pushed from two threads at once).
 * @since 0.4.0
 */
GK_API gk_result gk_device_push_samples(gk_device *device, gk_side side, int64_t device_time_us,
                                        const gk_unit_sample *units, uint32_t unit_count);

/** @} */

/** @defgroup joints Joints
 *  The joints we report: the 26 hand joints of OpenXR `XR_EXT_hand_tracking`, in its order, then
 * the shoulder and the elbow. Joint frames follow OpenXR: +Z points back along the bone that starts
 * at the joint (away from the fingertip), +Y out of the back of the hand, +X completes a
 * right-handed frame, the same rule on both hands (docs/frames.md).
 *  @{ */

/** @brief A reported joint; also the index into gk_joint_pose arrays. @since 0.2.0 */
typedef enum gk_joint {
  GK_JOINT_PALM = 0,                 /**< Palm centre (OpenXR XR_HAND_JOINT_PALM_EXT). */
  GK_JOINT_WRIST = 1,                /**< Wrist. */
  GK_JOINT_THUMB_METACARPAL = 2,     /**< Thumb CMC. */
  GK_JOINT_THUMB_PROXIMAL = 3,       /**< Thumb MCP. */
  GK_JOINT_THUMB_DISTAL = 4,         /**< Thumb IP. */
  GK_JOINT_THUMB_TIP = 5,            /**< Thumb tip. */
  GK_JOINT_INDEX_METACARPAL = 6,     /**< Index metacarpal base. */
  GK_JOINT_INDEX_PROXIMAL = 7,       /**< Index MCP. */
  GK_JOINT_INDEX_INTERMEDIATE = 8,   /**< Index PIP. */
  GK_JOINT_INDEX_DISTAL = 9,         /**< Index DIP. */
  GK_JOINT_INDEX_TIP = 10,           /**< Index tip. */
  GK_JOINT_MIDDLE_METACARPAL = 11,   /**< Middle metacarpal base. */
  GK_JOINT_MIDDLE_PROXIMAL = 12,     /**< Middle MCP. */
  GK_JOINT_MIDDLE_INTERMEDIATE = 13, /**< Middle PIP. */
  GK_JOINT_MIDDLE_DISTAL = 14,       /**< Middle DIP. */
  GK_JOINT_MIDDLE_TIP = 15,          /**< Middle tip. */
  GK_JOINT_RING_METACARPAL = 16,     /**< Ring metacarpal base. */
  GK_JOINT_RING_PROXIMAL = 17,       /**< Ring MCP. */
  GK_JOINT_RING_INTERMEDIATE = 18,   /**< Ring PIP. */
  GK_JOINT_RING_DISTAL = 19,         /**< Ring DIP. */
  GK_JOINT_RING_TIP = 20,            /**< Ring tip. */
  GK_JOINT_LITTLE_METACARPAL = 21,   /**< Little metacarpal base. */
  GK_JOINT_LITTLE_PROXIMAL = 22,     /**< Little MCP. */
  GK_JOINT_LITTLE_INTERMEDIATE = 23, /**< Little PIP. */
  GK_JOINT_LITTLE_DISTAL = 24,       /**< Little DIP. */
  GK_JOINT_LITTLE_TIP = 25,          /**< Little tip. */
  GK_JOINT_SHOULDER = 26,            /**< Shoulder (glenohumeral centre). */
  GK_JOINT_ELBOW = 27,               /**< Elbow. */
  GK_JOINT_MAX_ENUM = 0x7FFFFFFF     /**< Pins the enum to 32 bits. */
} gk_joint;

/** Number of hand joints (OpenXR XR_HAND_JOINT_COUNT_EXT). @since 0.2.0 */
#define GK_HAND_JOINT_COUNT 26
/** Number of reported joints: the hand joints, shoulder and elbow. @since 0.2.0 */
#define GK_JOINT_COUNT 28
/** Number of joint angles (degrees of freedom) of one side. @since 0.2.0 */
#define GK_DOF_COUNT 27

/** @brief The pose of one joint in the body frame. @since 0.2.0 */
typedef struct gk_joint_pose {
  float position_m[3];  /**< Joint centre in the body frame, metres. */
  float orientation[4]; /**< q_body_from_joint as (w, x, y, z), unit norm. */
  float radius_m;       /**< Radius of the bone or fingertip at the joint, metres. */
  uint32_t valid;       /**< 1 if the pose was computed from valid data, else 0. */
} gk_joint_pose;

/**
 * @brief The lowercase name of a joint, as in the pose CSV: "palm", "wrist", "thumb_metacarpal",
 *        ..., "little_tip", "shoulder", "elbow".
 * @param joint Any value; values outside the enum give "".
 * @return A static string, valid for the life of the process.
 * Thread safety: any thread, any time.
 * @since 0.2.0
 */
GK_API const char *gk_joint_name(gk_joint joint);

/**
 * @brief The name of joint angle @p dof (0..::GK_DOF_COUNT-1) in the forward convention, e.g.
 *        "shoulder_elevation", "index_pip_flexion"; gk_dof_name_in() gives either convention's.
 *        Each angle's segments, axis, sign, zero and typical range are in docs/joint-angles.md.
 * @param dof Index of the angle; out-of-range values give "".
 * @return A static string, valid for the life of the process.
 * Thread safety: any thread, any time.
 * @since 0.2.0
 */
GK_API const char *gk_dof_name(uint32_t dof);

/**
 * @brief The joint nearer the body on the chain from the shoulder to @p joint: the elbow for the
 *        wrist, the wrist for the palm and every metacarpal, the previous joint along a finger.
 * @param joint Any value.
 * @return The parent's ::gk_joint value; -1 for ::GK_JOINT_SHOULDER (the root) and for values
 *         outside the enum.
 * Thread safety: any thread, any time.
 * @since 0.3.0
 */
GK_API int32_t gk_joint_parent(gk_joint joint);

/**
 * @brief What the joint angles of a pose are measured from (docs/joint-angles.md). The
 *        ::GK_DOF_COUNT slots are the same in both; only the name, zero, axis and sign of an angle
 *        change.
 * @since 0.9.0
 */
typedef enum gk_angle_convention {
  /** The model's own angles: zero in the forward pose (arms straight forward, palms down), the
   *  names of gk_dof_name(). The default. */
  GK_ANGLE_CONVENTION_FORWARD = 0,
  /** Zero in the anatomical neutral position (arms hanging, palms facing the thighs, elbow and
   *  fingers straight); the shoulder as ISB thorax-humerus angles (Wu et al. 2005) in the Z-X-Y
   *  sequence ("shoulder_flexion", "shoulder_abduction", "shoulder_internal_rotation"), the elbow
   *  and wrist named and signed as Wu et al. 2005 do ("forearm_pronation",
   *  "wrist_ulnar_deviation"), finger abduction positive away from the middle finger. */
  GK_ANGLE_CONVENTION_ANATOMICAL = 1,
  GK_ANGLE_CONVENTION_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_angle_convention;

/**
 * @brief The name of joint angle @p dof in @p convention, e.g. "shoulder_flexion" for dof 0 in
 *        ::GK_ANGLE_CONVENTION_ANATOMICAL (docs/joint-angles.md lists them all).
 * @param convention A ::gk_angle_convention; other values give "".
 * @param dof Index of the angle; out-of-range values give "".
 * @return A static string, valid for the life of the process.
 * Thread safety: any thread, any time.
 * @since 0.9.0
 */
GK_API const char *gk_dof_name_in(gk_angle_convention convention, uint32_t dof);

/**
 * @brief The typical adult active range of motion of joint angle @p dof in @p convention, rad,
 *        from a published table (AAOS; docs/joint-angles.md cites the source of each angle).
 * @param convention A ::gk_angle_convention.
 * @param dof Index of the angle, 0..::GK_DOF_COUNT-1.
 * @param out_lower_rad Receives the lower end (the opposite motion: extension, adduction, ...).
 * @param out_upper_rad Receives the upper end; greater than the lower one.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT naming the problem (an unknown convention, @p dof
 *         out of range, a NULL pointer), nothing written.
 * Thread safety: any thread, any time.
 * @since 0.9.0
 */
GK_API gk_result gk_typical_range(gk_angle_convention convention, uint32_t dof,
                                  float *out_lower_rad, float *out_upper_rad);

/** @} */

/** @defgroup pose Hand poses
 *  The solved pose of each side: every joint in the body frame (origin midway between the
 *  shoulder joint centres, +X to the user's right, +Y up, -Z forward at pose calibration, metres),
 *  the joint angles, and what each rests on. Poses need a pose calibration (gk_calibration_start()
 *  with ::GK_CALIBRATION_POSE, docs/calibration.md); after it the engine solves every frame of
 *  each side on that side's stream thread, right after the frame's fusion.
 *  @{ */

/** @brief The few body measurements the arm-hand model is scaled from, metres. @since 0.3.0 */
typedef struct gk_body_measurements {
  uint32_t struct_size;     /**< `sizeof(gk_body_measurements)`, set by the caller. */
  float hand_length_m;      /**< Wrist crease to the middle fingertip (default 0.185). */
  float hand_width_m;       /**< Breadth across the knuckles (default 0.085). */
  float forearm_length_m;   /**< Elbow joint centre to wrist joint centre (default 0.265). */
  float upper_arm_length_m; /**< Shoulder joint centre to elbow joint centre (default 0.300). */
  float shoulder_width_m;   /**< Between the two shoulder joint centres (default 0.360). */
} gk_body_measurements;

/** An average adult: the defaults the engine starts with. @since 0.3.0 */
#define GK_BODY_MEASUREMENTS_INIT \
  { sizeof(gk_body_measurements), 0.185f, 0.085f, 0.265f, 0.300f, 0.360f }

/** Number of long fingers in gk_hand_geometry's per-finger arrays: index, middle, ring, little,
 *  in that order. @since 0.9.0 */
#define GK_FINGER_COUNT 4

/**
 * @brief Every length of one hand of the model (docs/body-model.md), metres.
 *
 * Points are in the hand (palm) frame of the RIGHT hand, also for the left side (the model
 * mirrors them, x -> -x): origin the wrist joint centre, -Z towards the middle fingertip, +Y out
 * of the back of the hand, +X towards the little finger (the thumb is on the -X side), the hand
 * straight (wrist angles zero). Per-finger arrays are indexed index = 0, middle, ring,
 * little = 3. gk_hand_geometry_from_measurements() gives the defaults for a hand length and
 * width (the ratios of Buchholz et al. 1992); the upper arm, forearm and shoulder width stay in
 * gk_body_measurements. Field names in messages and in the calibration file: see
 * docs/body-model.md ("fingers.index.proximal_m" is `finger_phalanx_length_m[0][0]`).
 * @since 0.9.0
 */
typedef struct gk_hand_geometry {
  uint32_t struct_size; /**< `sizeof(gk_hand_geometry)`, set by the caller. */
  /** Base of each metacarpal (the OpenXR `*_metacarpal` joint), x, y, z. */
  float finger_metacarpal_base_m[GK_FINGER_COUNT][3];
  /** Each MCP joint centre (the knuckle), x, y, z; at least 0.02 m distal of the wrist. */
  float finger_mcp_m[GK_FINGER_COUNT][3];
  /** Each finger's proximal (MCP-PIP), intermediate (PIP-DIP) and distal (DIP-tip) length. */
  float finger_phalanx_length_m[GK_FINGER_COUNT][3];
  float thumb_cmc_m[3];    /**< The thumb's CMC joint centre, x, y, z. */
  float thumb_length_m[3]; /**< Metacarpal (CMC-MCP), proximal (MCP-IP), distal (IP-tip). */
  /** OpenXR joint radius of each hand joint, indexed by ::gk_joint (palm .. little tip). */
  float joint_radius_m[GK_HAND_JOINT_COUNT];
} gk_hand_geometry;

/** A ::gk_hand_geometry of zeros with its struct_size set, to receive one
 * (gk_hand_geometry_from_measurements(), gk_device_get_hand_geometry()); a geometry to set starts
 * from one of those. @since 0.10.0 */
#define GK_HAND_GEOMETRY_INIT                                                \
  {                                                                          \
    (uint32_t)sizeof(gk_hand_geometry), {{0}}, {{0}}, {{0}}, {0}, {0}, { 0 } \
  }

/** @brief Bits of gk_hand_pose::flags. @since 0.3.0 */
typedef enum gk_pose_flag {
  GK_POSE_FLAG_ALL_VALID = 1 << 0, /**< Every unit was measured and every joint is valid. */
  /** A unit's magnetometer was disturbed; the joint constraints carried its heading. */
  GK_POSE_FLAG_MAG_DISTURBED = 1 << 1,
  /** gk_device_get_pose_at(): the pose lies between two solved frames, each joint's orientation
   *  slerped and its position carried along the bones (docs/pose.md). @since 0.12.0 */
  GK_POSE_FLAG_INTERPOLATED = 1 << 2,
  /** gk_device_get_pose_at(): the pose lies after the newest solved frame, extrapolated from the
   *  joints' angular rates, at most ::GK_POSE_PREDICTION_LIMIT_NS ahead (docs/pose.md).
   *  @since 0.12.0 */
  GK_POSE_FLAG_PREDICTED = 1 << 3,
  GK_POSE_FLAG_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_pose_flag;

/**
 * @brief The solved pose of one side for one sensor frame. @since 0.3.0
 *
 * `joint_angles_rad` is in the device's angle convention (gk_device_set_angle_convention(),
 * since 0.9.0; forward unless set, whose names are gk_dof_name()'s); gk_dof_name_in() names the
 * angles of either convention, docs/joint-angles.md defines them.
 */
typedef struct gk_hand_pose {
  uint32_t struct_size;   /**< `sizeof(gk_hand_pose)`, set by the caller. */
  gk_side side;           /**< Which side. */
  uint64_t index;         /**< gk_frame::index of the sensor frame solved (1 for the first). */
  int64_t t_ns;           /**< gk_frame::t_ns of that frame: its sample time, host clock. */
  int64_t device_time_us; /**< gk_frame::device_time_us of that frame (for offline alignment). */
  uint32_t flags;         /**< Bitwise OR of ::gk_pose_flag. */
  /** Bit s set: unit s (a ::gk_segment) was measured in this frame; else its angles are held from
   *  the last frame that measured it (or follow a neighbour: a missing distal unit's DIP follows
   *  its PIP). */
  uint32_t measured_units;
  uint32_t dof_valid;    /**< Bit d set: angle d rests on two measured segments this frame. */
  uint32_t dof_at_limit; /**< Bit d set: angle d was clamped to its joint limit this frame. */
  float joint_angles_rad[GK_DOF_COUNT]; /**< Joint angles, rad, named by gk_dof_name(). */
  gk_joint_pose joints[GK_JOINT_COUNT]; /**< Indexed by ::gk_joint, in the body frame. */
  /** Bit d set: the solved angle d lies outside its joint limit (gk_device_set_joint_limit()) this
   *  frame. In ::GK_LIMIT_MODE_MEASURE the angle is reported as solved; in ::GK_LIMIT_MODE_CLAMP it
   *  was clamped (the same bits as `dof_at_limit`). It takes what was the struct's tail padding:
   *  `sizeof(gk_hand_pose)` is unchanged, so a caller built before 0.9.0 has it written into
   *  bytes it never reads. @since 0.9.0 */
  uint32_t dof_beyond_limit;
} gk_hand_pose;

/** An empty ::gk_hand_pose with its struct_size set. @since 0.10.0 */
#define GK_HAND_POSE_INIT \
  { (uint32_t)sizeof(gk_hand_pose), GK_SIDE_LEFT, 0, 0, 0, 0, 0, 0, 0, {0}, {{{0}, {0}, 0, 0}}, 0 }

/**
 * @brief Receives every solved pose.
 * @param device The device that produced it.
 * @param pose Valid only during the call.
 * @param payload The pointer given to gk_device_set_pose_callback().
 *
 * Called on the side's stream thread after the frame callback; the same rules apply (keep it
 * short; no gk_device_stop() or gk_device_close() from inside).
 * @since 0.3.0
 */
typedef void (*gk_pose_callback)(gk_device *device, const gk_hand_pose *pose, void *payload);

/**
 * @brief Sets the body measurements of the user; the model of both sides is rebuilt from them.
 *
 * The hand geometry of both sides (gk_device_set_hand_geometry()) is replaced by
 * gk_hand_geometry_from_measurements() of the new measurements: set the geometry after the
 * measurements. Saved with the pose calibration and restored with it (since 0.9.0).
 * @param device An open device.
 * @param measurements Every length in metres, within human range (docs/body-model.md).
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT naming the bad field (<= 0, not finite, out of
 *         range), and the old measurements stay.
 * Thread safety: any thread, also while streaming (the next frame uses the new model). A pose
 * calibration stays valid: it does not depend on the lengths.
 * @since 0.3.0
 */
GK_API gk_result gk_device_set_body_measurements(gk_device *device,
                                                 const gk_body_measurements *measurements);

/**
 * @brief Copies the body measurements in use.
 * @param device An open device.
 * @param out_measurements Receives them; its `struct_size` must be set.
 * @return ::GK_OK or ::GK_ERROR_INVALID_ARGUMENT.
 * Thread safety: any thread.
 * @since 0.3.0
 */
GK_API gk_result gk_device_get_body_measurements(const gk_device *device,
                                                 gk_body_measurements *out_measurements);

/**
 * @brief The default hand geometry for @p measurements: the lengths the model uses when only
 *        the body measurements are set (docs/body-model.md gives every formula).
 * @param measurements Hand length and width are used (the other fields are checked too).
 * @param out_geometry Receives the geometry; its `struct_size` must be set.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT naming the bad field of @p measurements.
 * Thread safety: any thread, any time.
 * @since 0.9.0
 */
GK_API gk_result gk_hand_geometry_from_measurements(const gk_body_measurements *measurements,
                                                    gk_hand_geometry *out_geometry);

/**
 * @brief Sets every length of one side's hand; that side's model is rebuilt with it.
 *
 * The body measurements keep setting the arm (upper arm, forearm, shoulder width) and the
 * segment thicknesses; a later gk_device_set_body_measurements() replaces the geometry of both
 * sides by gk_hand_geometry_from_measurements() of the new measurements. The geometry is saved
 * with the pose calibration (gk_calibration_save()) and restored when that calibration is
 * loaded.
 * @param device An open device.
 * @param side Which hand.
 * @param geometry Every field finite and within human range (docs/body-model.md "Checks").
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT with a message naming the bad field (not finite,
 *         <= 0, out of range, a knuckle outside the hand) or a bad side, and nothing changes.
 * Thread safety: any thread, also while streaming (the next frame uses the new model). A pose
 * calibration stays valid: it does not depend on the lengths.
 * @since 0.9.0
 */
GK_API gk_result gk_device_set_hand_geometry(gk_device *device, gk_side side,
                                             const gk_hand_geometry *geometry);

/**
 * @brief Copies the hand geometry in use on one side.
 * @param device An open device.
 * @param side Which hand.
 * @param out_geometry Receives it; its `struct_size` must be set.
 * @return ::GK_OK or ::GK_ERROR_INVALID_ARGUMENT.
 * Thread safety: any thread.
 * @since 0.9.0
 */
GK_API gk_result gk_device_get_hand_geometry(const gk_device *device, gk_side side,
                                             gk_hand_geometry *out_geometry);

/**
 * @brief Copies the latest solved pose of a side.
 * @param device An open device.
 * @param side Which glove.
 * @param out_pose Receives the pose; its `struct_size` must be set.
 * @return ::GK_OK; ::GK_ERROR_BAD_STATE if the side has no pose calibration yet;
 *         ::GK_ERROR_TIMEOUT if it has one but no frame was solved since; ::GK_ERROR_NOT_FOUND if
 *         the device has no such side.
 * Thread safety: any thread, concurrently with streaming.
 * @since 0.3.0
 */
GK_API gk_result gk_device_get_latest_pose(const gk_device *device, gk_side side,
                                           gk_hand_pose *out_pose);

/**
 * @brief Waits for a pose newer than @p after_index and copies it.
 * @param device An open device.
 * @param side Which glove.
 * @param after_index Return a pose whose `index` is greater than this (0: any pose).
 * @param timeout_ns Longest wait, ns; 0 only checks.
 * @param out_pose Receives the pose; its `struct_size` must be set.
 * @return ::GK_OK; ::GK_ERROR_TIMEOUT; ::GK_ERROR_BAD_STATE if the side has no pose calibration;
 *         ::GK_ERROR_DISCONNECTED if the stream ended; ::GK_ERROR_NOT_FOUND for a missing side.
 * Thread safety: any thread; any number of waiters.
 * @since 0.3.0
 */
GK_API gk_result gk_device_wait_pose(const gk_device *device, gk_side side, uint64_t after_index,
                                     int64_t timeout_ns, gk_hand_pose *out_pose);

/** The furthest gk_device_get_pose_at() predicts past the newest solved frame: 50 ms, in ns.
 *  @since 0.12.0 */
#define GK_POSE_PREDICTION_LIMIT_NS 50000000
/** How many solved frames of each side gk_device_get_pose_at() keeps: 128 (1.28 s at 100 Hz).
 *  @since 0.12.0 */
#define GK_POSE_HISTORY_FRAMES 128
/** The longest gap between two solved frames that gk_device_get_pose_at() interpolates across:
 *  100 ms, in ns. Inside a longer gap it predicts from the older frame up to
 *  ::GK_POSE_PREDICTION_LIMIT_NS and refuses beyond. @since 0.12.0 */
#define GK_POSE_INTERPOLATION_GAP_NS 100000000

/** @brief The motion of one joint, in the body frame, as `XrHandJointVelocityEXT` carries it.
 *  @since 0.12.0 */
typedef struct gk_joint_velocity {
  float linear_m_s[3];    /**< Velocity of the joint centre, body frame, m/s. */
  float angular_rad_s[3]; /**< Angular velocity of the joint frame, body frame axes, rad/s. */
  uint32_t valid;         /**< 1 if both velocities were computed from valid data, else 0. */
} gk_joint_velocity;

/**
 * @brief The joint velocities of a pose from gk_device_get_pose_at(), and which solved frames
 *        it came from. @since 0.12.0
 */
typedef struct gk_hand_velocity {
  uint32_t struct_size; /**< `sizeof(gk_hand_velocity)`, set by the caller. */
  gk_side side;         /**< Which side. */
  int64_t t_ns;         /**< The time asked for (gk_now_ns() clock), ns. */
  /** Sample times (gk_hand_pose::t_ns) of the older and the newer solved frame the pose was made
   *  from: equal when the pose is one frame's or predicted from one. */
  int64_t frame_t_ns[2];
  /** How far past the newest frame used the pose was predicted, ns; 0 when not predicted. */
  int64_t prediction_ns;
  gk_joint_velocity joints[GK_JOINT_COUNT]; /**< Indexed by ::gk_joint, in the body frame. */
} gk_hand_velocity;

/** An empty ::gk_hand_velocity with its struct_size set. @since 0.12.0 */
#define GK_HAND_VELOCITY_INIT                                         \
  {                                                                   \
    (uint32_t)sizeof(gk_hand_velocity), GK_SIDE_LEFT, 0, {0, 0}, 0, { \
      { {0}, {0}, 0 }                                                 \
    }                                                                 \
  }

/**
 * @brief The pose of a side at time @p t_ns: a display time, a simulation time, any time on the
 *        gk_now_ns() clock (docs/pose.md).
 *
 * Each side keeps its last ::GK_POSE_HISTORY_FRAMES solved poses. A time equal to a solved
 * frame's `t_ns` gives that frame's pose; a time between two frames gives each joint's orientation
 * slerped between them and its position carried along the bones (::GK_POSE_FLAG_INTERPOLATED); a
 * time after the newest frame, at most ::GK_POSE_PREDICTION_LIMIT_NS, is predicted from each
 * joint's angular rate (the gyroscope of its unit, else the last two frames)
 * (::GK_POSE_FLAG_PREDICTED). The pose's `t_ns` is @p t_ns; `index`, `device_time_us`,
 * `measured_units` and the angle bits are the newer frame's. ::GK_POSE_FLAG_ALL_VALID is set only
 * when every frame used has it; a joint is valid only when it is in every frame used.
 * The history starts afresh when the pose calibration changes (a re-centre, a new calibration).
 * @param device An open device.
 * @param side Which glove.
 * @param t_ns The time of the pose, ns, on the clock of gk_now_ns() and gk_hand_pose::t_ns.
 * @param out_pose Receives the pose; its `struct_size` must be set.
 * @param out_velocity Receives the joint velocities (its `struct_size` set), or NULL.
 * @return ::GK_OK; ::GK_ERROR_BAD_STATE if the side has no pose calibration yet;
 *         ::GK_ERROR_TIMEOUT if no frame was solved yet, or @p t_ns is more than
 *         ::GK_POSE_PREDICTION_LIMIT_NS after the newest solved frame (the stream is late or
 *         stopped: no pose is guessed); ::GK_ERROR_NOT_FOUND if @p t_ns is before the oldest frame
 *         kept, inside a gap of the stream too long to bridge, or the device has no such side;
 *         ::GK_ERROR_INVALID_ARGUMENT for a NULL or too small struct or a bad side. On an error
 *         nothing is written to @p out_pose or @p out_velocity.
 * Thread safety: any thread, concurrently with streaming.
 * @since 0.12.0
 */
GK_API gk_result gk_device_get_pose_at(const gk_device *device, gk_side side, int64_t t_ns,
                                       gk_hand_pose *out_pose, gk_hand_velocity *out_velocity);

/**
 * @brief Installs (or with NULL removes) the pose callback.
 * @param device An open device.
 * @param callback Called for every solved pose of either side, or NULL.
 * @param payload Passed back to @p callback.
 * @return ::GK_OK or ::GK_ERROR_INVALID_ARGUMENT; ::GK_ERROR_BAD_STATE, changing nothing, from a
 *         callback of this device (since 0.12.3).
 * Thread safety: any thread except a callback of this device; returns after a running callback
 * has finished.
 * @since 0.3.0
 */
GK_API gk_result gk_device_set_pose_callback(gk_device *device, gk_pose_callback callback,
                                             void *payload);

/**
 * @brief Re-centre: resets the body frame's heading from one still pose (docs/calibration.md
 *        "Re-centre"), without a full pose calibration.
 *
 * The user stands facing the new forward direction, arms hanging at the sides, palms facing the
 * thighs (the N-pose), and holds still for about 1 s from the call. From the upper arm and forearm
 * units of every side with a pose calibration, the body frame turns about the vertical so that
 * the user faces -Z again; the units' mountings and the body's up stay as they are. Blocks the
 * calling thread until the second has been collected (or @p timeout_ns). The new heading is in
 * force at once; gk_calibration_get_info() then reports the pose calibration as
 * ::GK_CALIBRATION_SOURCE_SESSION and unsaved, and the next gk_calibration_save() stores it.
 * @param device An open, started device whose sides have a pose calibration.
 * @param timeout_ns Longest wait for the window, ns: the second itself and the frames' delivery
 *        (3 s, 3000000000, is a good default).
 * @param out_heading_change_rad Receives how far the forward direction turned from the one in use
 *        before the call, clockwise seen from above (the convention of gk_calibration_report's
 *        `heading_rad`), rad in [-pi, pi]; may be NULL.
 * @return ::GK_OK; ::GK_ERROR_BAD_STATE if no side has a pose calibration yet, the device is not
 *         streaming, or another re-centre is running (a pose calibration run may go on: when it
 *         finishes, its result replaces the whole pose calibration);
 *         ::GK_ERROR_CALIBRATION_FAILED, nothing changed, if the user moved or was not in the
 *         pose (the message names the side, the unit and the figure); ::GK_ERROR_TIMEOUT if the
 *         window did not fill in time; ::GK_ERROR_DISCONNECTED if the stream ended;
 *         ::GK_ERROR_BAD_STATE from a callback of this device (since 0.12.3).
 * Thread safety: any thread except a callback of this device (it waits for frames); one re-centre
 * at a time per device.
 * @since 0.8.0
 */
GK_API gk_result gk_device_recenter(gk_device *device, int64_t timeout_ns,
                                    float *out_heading_change_rad);

/**
 * @brief Chooses the convention of the joint angles the device reports: gk_hand_pose's
 *        `joint_angles_rad` from gk_device_get_latest_pose(), gk_device_wait_pose() and the pose
 *        callback (docs/joint-angles.md). The solve itself is the same in both.
 * @param device An open device.
 * @param convention ::GK_ANGLE_CONVENTION_FORWARD (the default, as before 0.9.0) or
 *        ::GK_ANGLE_CONVENTION_ANATOMICAL.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT for an unknown convention (the old one stays).
 * Thread safety: any thread, also while streaming: the next solved frame uses it.
 * @since 0.9.0
 */
GK_API gk_result gk_device_set_angle_convention(gk_device *device, gk_angle_convention convention);

/**
 * @brief The convention of the joint angles the device reports (gk_device_set_angle_convention()).
 * @param device An open device.
 * @param out_convention Receives it.
 * @return ::GK_OK or ::GK_ERROR_INVALID_ARGUMENT (NULL pointer).
 * Thread safety: any thread.
 * @since 0.9.0
 */
GK_API gk_result gk_device_get_angle_convention(const gk_device *device,
                                                gk_angle_convention *out_convention);

/**
 * @brief What the joint limits do to the solved angles (docs/joint-angles.md "Limits and modes").
 * @since 0.9.0
 */
typedef enum gk_limit_mode {
  /** Animation (the default): every reported angle within its limit; the segments below a
   *  clamped joint turn with it, by at most its excess, and keep their own joint angles. Clamped
   *  angles are flagged in gk_hand_pose::dof_at_limit and gk_hand_pose::dof_beyond_limit. */
  GK_LIMIT_MODE_CLAMP = 0,
  /** Measurement: the angles as solved, never clamped; those outside their limit are flagged in
   *  gk_hand_pose::dof_beyond_limit (a clinic sees the hypermobility). */
  GK_LIMIT_MODE_MEASURE = 1,
  GK_LIMIT_MODE_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_limit_mode;

/**
 * @brief Sets what the joint limits do, for both sides.
 * @param device An open device.
 * @param mode A ::gk_limit_mode.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT for a value outside the enum, nothing changed.
 * Thread safety: any thread, also while streaming (the next frame uses it).
 * @since 0.9.0
 */
GK_API gk_result gk_device_set_limit_mode(gk_device *device, gk_limit_mode mode);

/**
 * @brief Reads the limit mode in use.
 * @param device An open device.
 * @param out_mode Receives it.
 * @return ::GK_OK or ::GK_ERROR_INVALID_ARGUMENT.
 * Thread safety: any thread.
 * @since 0.9.0
 */
GK_API gk_result gk_device_get_limit_mode(const gk_device *device, gk_limit_mode *out_mode);

/**
 * @brief Sets the limit of joint angle @p dof for both sides, in @p convention, rad.
 *
 * The limits are kept in the forward convention (the model's own angles, what the solver clamps):
 * an anatomical limit is converted slot by slot (the angle's sign; a negated slot swaps and
 * negates the ends). The three anatomical shoulder slots are refused: each anatomical shoulder
 * angle depends on all three forward ones, so set shoulder limits in the forward convention.
 * The defaults (docs/joint-angles.md) contain the AAOS adult ranges; the shoulder is unlimited.
 * @param device An open device.
 * @param convention A ::gk_angle_convention.
 * @param dof Index of the angle, 0..::GK_DOF_COUNT-1.
 * @param lower_rad Lower end, rad, finite, within [-pi, pi].
 * @param upper_rad Upper end, rad, finite, within [-pi, pi], greater than @p lower_rad.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT with a message naming the DOF (min > max, NaN,
 *         out of range, an unknown DOF or convention, an anatomical shoulder slot), nothing
 * changed. Thread safety: any thread, also while streaming (the next frame uses it).
 * @since 0.9.0
 */
GK_API gk_result gk_device_set_joint_limit(gk_device *device, gk_angle_convention convention,
                                           uint32_t dof, float lower_rad, float upper_rad);

/**
 * @brief Reads the limit of joint angle @p dof in @p convention, rad.
 * @param device An open device.
 * @param convention A ::gk_angle_convention (anatomical shoulder slots refused, as above).
 * @param dof Index of the angle, 0..::GK_DOF_COUNT-1.
 * @param out_lower_rad Receives the lower end.
 * @param out_upper_rad Receives the upper end.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT naming the problem, nothing written.
 * Thread safety: any thread.
 * @since 0.9.0
 */
GK_API gk_result gk_device_get_joint_limit(const gk_device *device, gk_angle_convention convention,
                                           uint32_t dof, float *out_lower_rad,
                                           float *out_upper_rad);

/**
 * @brief The joint angles of one side from its joint orientations, e.g. the rows of a pose CSV
 *        (docs/formats.md) or gk_hand_pose::joints: each segment's orientation relative to its
 *        parent projected onto the joint's axes (docs/joint-angles.md), then converted to
 *        @p convention. Exact for poses the model made (gk_hand_pose::joints of any device, the
 *        pose CSV of glovekit solve or sim --truth): the solver's angles within float precision.
 *        For orientations no joint of the model can make (another tool's skeleton), the nearest
 *        angles about the joint's axes.
 * @param side Which side's model (its axes mirror the other's).
 * @param convention The convention of @p out_joint_angles_rad.
 * @param joints ::GK_JOINT_COUNT joint poses indexed by ::gk_joint; only `orientation` (a unit
 *        quaternion within 1e-3; renormalised) and `valid` are read.
 * @param out_joint_angles_rad Receives ::GK_DOF_COUNT angles, rad, named by gk_dof_name_in().
 * @param out_dof_valid Receives a bit mask as gk_hand_pose::dof_valid, may be NULL: bit d is set
 *        when both segments of angle d have a `valid` joint (a segment's orientation is read from
 *        its first `valid` joint in ::gk_joint order: the wrist carries the hand if the palm is
 *        not valid, the tip the distal phalanx).
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT naming the problem (an unknown side or
 *         convention, a NULL pointer, a joint whose orientation is not a unit quaternion), nothing
 *         written.
 * Thread safety: any thread, any time; needs no gk_init().
 * @since 0.9.0
 */
GK_API gk_result gk_joint_angles_from_joints(gk_side side, gk_angle_convention convention,
                                             const gk_joint_pose *joints,
                                             float *out_joint_angles_rad, uint32_t *out_dof_valid);

/** @} */

/** @defgroup gestures Gestures
 *  Pinch, grab, finger curl and splay and an aim ray from solved poses (docs/gestures.md): a
 *  gesture tracker is fed ::gk_hand_pose values (from gk_device_get_latest_pose(), the pose
 *  callback, or a file) and reports strengths every pose and pinch and grab events through its
 *  callback. Pure computation on the calling thread; no thread, no allocation per pose.
 *  @{ */

/** Number of digits in gk_hand_gestures' curl and splay arrays: thumb = 0, index, middle, ring,
 *  little = 4. @since 0.12.0 */
#define GK_DIGIT_COUNT 5

/**
 * @brief Thresholds and ranges of a gesture tracker; docs/gestures.md explains each default.
 *        Start from ::GK_GESTURE_PARAMS_INIT and change what you need. @since 0.12.0
 */
typedef struct gk_gesture_params {
  uint32_t struct_size; /**< `sizeof(gk_gesture_params)`, set by the caller. */
  /** Gap between the thumb tip's and the finger tip's surfaces (centre distance less both OpenXR
   *  tip radii) at which the pinch strength reaches 1, metres (default 0.010, -0.05..). */
  float pinch_closed_gap_m;
  /** Gap at and beyond which the pinch strength is 0, metres (default 0.045, up to 0.2); linear
   *  in between. */
  float pinch_open_gap_m;
  float pinch_begin_strength; /**< A pinch begins at this strength or above (default 0.85). */
  float pinch_end_strength;   /**< ... and ends at this or below (default 0.60, below begin). */
  float grab_open_curl;       /**< Mean long-finger curl of grab strength 0 (default 0.30). */
  float grab_closed_curl;     /**< Mean long-finger curl of grab strength 1 (default 0.70). */
  float grab_begin_strength;  /**< A grab begins at this strength or above (default 0.85). */
  float grab_end_strength;    /**< ... and ends at this or below (default 0.50). */
  /** Flexion of each long finger's MCP, PIP, DIP (index .. little) that counts as fully curled,
   *  rad (default 1.57, 1.75, 1.22; each 0.1..3). */
  float finger_curl_full_rad[GK_FINGER_COUNT][3];
  /** Flexion of the thumb's MCP and IP that counts as fully curled, rad (default 1.0, 1.3). */
  float thumb_curl_full_rad[2];
  /** Angle to the neighbouring finger in the palm plane at which splay is 1, rad (default 0.35,
   *  up to 1.5). */
  float finger_splay_full_rad;
  /** Angle between the thumb and index metacarpals in the palm plane of thumb splay 0, rad
   *  (default 0.20). */
  float thumb_splay_zero_rad;
  /** ... and of thumb splay 1, rad (default 0.90, above the zero, up to 3). */
  float thumb_splay_full_rad;
} gk_gesture_params;

/** The default thresholds (docs/gestures.md). @since 0.12.0 */
#define GK_GESTURE_PARAMS_INIT                                                                     \
  {                                                                                                \
    (uint32_t)sizeof(gk_gesture_params), 0.010f, 0.045f, 0.85f, 0.60f, 0.30f, 0.70f, 0.85f, 0.50f, \
        {{1.57f, 1.75f, 1.22f},                                                                    \
         {1.57f, 1.75f, 1.22f},                                                                    \
         {1.57f, 1.75f, 1.22f},                                                                    \
         {1.57f, 1.75f, 1.22f}},                                                                   \
        {1.0f, 1.3f}, 0.35f, 0.20f, 0.90f                                                          \
  }

/**
 * @brief Bits of gk_hand_gestures::flags. Bits 0-5 have the values of OpenXR's
 *        `XrHandTrackingAimFlagsFB` (XR_FB_hand_tracking_aim), so a layer copies them. @since
 * 0.12.0
 */
typedef enum gk_gesture_flag {
  GK_GESTURE_FLAG_COMPUTED = 1 << 0,  /**< The gestures were computed from a pose. */
  GK_GESTURE_FLAG_AIM_VALID = 1 << 1, /**< `aim` is valid (XR_HAND_TRACKING_AIM_VALID_BIT_FB). */
  GK_GESTURE_FLAG_INDEX_PINCHING = 1 << 2,  /**< The thumb pinches the index finger. */
  GK_GESTURE_FLAG_MIDDLE_PINCHING = 1 << 3, /**< ... the middle finger. */
  GK_GESTURE_FLAG_RING_PINCHING = 1 << 4,   /**< ... the ring finger. */
  GK_GESTURE_FLAG_LITTLE_PINCHING = 1 << 5, /**< ... the little finger. */
  GK_GESTURE_FLAG_GRABBING = 1 << 16,       /**< The hand grabs (grab hysteresis). */
  GK_GESTURE_FLAG_MAX_ENUM = 0x7FFFFFFF     /**< Pins the enum to 32 bits. */
} gk_gesture_flag;

/** @brief The gestures of one pose of one side, in the pose's body frame. @since 0.12.0 */
typedef struct gk_hand_gestures {
  uint32_t struct_size; /**< `sizeof(gk_hand_gestures)`, set by the caller. */
  gk_side side;         /**< The pose's side. */
  uint64_t index;       /**< The pose's `index`. */
  int64_t t_ns;         /**< The pose's `t_ns`. */
  uint32_t flags;       /**< Bitwise OR of ::gk_gesture_flag. */
  /** Pinch strength 0..1 of the thumb with the index, middle, ring, little finger. */
  float pinch_strength[GK_FINGER_COUNT];
  /** The gap between the two tips' surfaces, metres (negative: the model's tips overlap). */
  float pinch_gap_m[GK_FINGER_COUNT];
  uint32_t pinch_valid; /**< Bit f: pinch f rests on two valid tips. */
  float grab_strength;  /**< 0 open hand .. 1 fist: the long fingers' mean curl, normalised. */
  /** Curl 0 straight .. 1 fully curled, thumb = 0 .. little = 4 (OpenGloves' and Unity XR Hands'
   *  "full curl"). */
  float curl[GK_DIGIT_COUNT];
  /** Splay 0 together .. 1 spread, thumb = 0 .. little = 4 (Unity XR Hands' "spread"). */
  float splay[GK_DIGIT_COUNT];
  uint32_t digit_valid; /**< Bit d: curl and splay of digit d rest on valid joints. */
  /** XR_FB_hand_tracking_aim's aimPose: origin between the thumb and index knuckles, -Z along the
   *  ray from the shoulder through it, +Y as near the body's up as the ray allows; `valid` as
   *  ::GK_GESTURE_FLAG_AIM_VALID, `radius_m` 0. */
  gk_joint_pose aim;
} gk_hand_gestures;

/** An empty ::gk_hand_gestures with its struct_size set. @since 0.12.0 */
#define GK_HAND_GESTURES_INIT                                                                    \
  {                                                                                              \
    (uint32_t)sizeof(gk_hand_gestures), GK_SIDE_LEFT, 0, 0, 0, {0}, {0}, 0, 0.0f, {0}, {0}, 0, { \
      {0}, {0}, 0, 0                                                                             \
    }                                                                                            \
  }

/** @brief What a ::gk_gesture_event reports. @since 0.12.0 */
typedef enum gk_gesture_event_kind {
  GK_GESTURE_EVENT_PINCH_BEGIN = 0, /**< The strength of pinch `finger` rose to its begin value. */
  GK_GESTURE_EVENT_PINCH_END = 1,   /**< ... fell to its end value. */
  GK_GESTURE_EVENT_GRAB_BEGIN = 2,  /**< The grab strength rose to its begin value. */
  GK_GESTURE_EVENT_GRAB_END = 3,    /**< ... fell to its end value. */
  GK_GESTURE_EVENT_KIND_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_gesture_event_kind;

/** @brief A pinch or grab that began or ended. @since 0.12.0 */
typedef struct gk_gesture_event {
  uint32_t struct_size;       /**< `sizeof(gk_gesture_event)`. */
  gk_gesture_event_kind kind; /**< What happened. */
  gk_side side;               /**< Which hand. */
  uint32_t finger;            /**< Pinches: 0 index .. 3 little; grabs: 0. */
  uint64_t index;             /**< The `index` of the pose that crossed the threshold. */
  int64_t t_ns;               /**< That pose's `t_ns`. */
  float strength;             /**< The strength that crossed it. */
} gk_gesture_event;

/** A gesture tracker: thresholds and the pinch and grab states of both sides. @since 0.12.0 */
typedef struct gk_gesture_tracker gk_gesture_tracker;

/**
 * @brief Receives a gesture event.
 * @param tracker The tracker that was updated.
 * @param event Valid only during the call.
 * @param payload The pointer given to gk_gesture_tracker_set_callback().
 *
 * Called inside gk_gesture_tracker_update(), on its thread, after the tracker's states changed;
 * it may read the tracker (gk_gesture_tracker_get_params()) but not update or destroy it.
 * @since 0.12.0
 */
typedef void (*gk_gesture_callback)(gk_gesture_tracker *tracker, const gk_gesture_event *event,
                                    void *payload);

/**
 * @brief Creates a gesture tracker.
 * @param out_tracker Receives the tracker; NULL on failure.
 * @param params Thresholds, or NULL for ::GK_GESTURE_PARAMS_INIT.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT naming the bad field of @p params.
 * Thread safety: any thread, any time; a tracker is used by one thread at a time.
 * @since 0.12.0
 */
GK_API gk_result gk_gesture_tracker_create(gk_gesture_tracker **out_tracker,
                                           const gk_gesture_params *params);

/**
 * @brief Destroys a tracker (NULL is ignored).
 * @param tracker A tracker, or NULL.
 * @return ::GK_OK.
 * Thread safety: not while another thread uses @p tracker.
 * @since 0.12.0
 */
GK_API gk_result gk_gesture_tracker_destroy(gk_gesture_tracker *tracker);

/**
 * @brief Replaces the thresholds; the pinch and grab states are kept, the new thresholds apply
 *        from the next update.
 * @param tracker The tracker.
 * @param params The new thresholds.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT naming the bad field, and the old ones stay.
 * Thread safety: the thread that uses @p tracker.
 * @since 0.12.0
 */
GK_API gk_result gk_gesture_tracker_set_params(gk_gesture_tracker *tracker,
                                               const gk_gesture_params *params);

/**
 * @brief Copies the thresholds in use.
 * @param tracker The tracker.
 * @param out_params Receives them; its `struct_size` must be set.
 * @return ::GK_OK or ::GK_ERROR_INVALID_ARGUMENT.
 * Thread safety: the thread that uses @p tracker, or its callback.
 * @since 0.12.0
 */
GK_API gk_result gk_gesture_tracker_get_params(const gk_gesture_tracker *tracker,
                                               gk_gesture_params *out_params);

/**
 * @brief Sets (or with NULL clears) the callback that receives the tracker's events.
 * @param tracker The tracker.
 * @param callback Called as ::gk_gesture_callback says, or NULL.
 * @param payload Passed to @p callback.
 * @return ::GK_OK or ::GK_ERROR_INVALID_ARGUMENT.
 * Thread safety: the thread that uses @p tracker, not from its callback.
 * @since 0.12.0
 */
GK_API gk_result gk_gesture_tracker_set_callback(gk_gesture_tracker *tracker,
                                                 gk_gesture_callback callback, void *payload);

/**
 * @brief The gestures of one pose; updates the pose side's pinch and grab states and reports
 *        their changes to the callback before it returns.
 *
 * A pinch (a grab) whose tips (fingers) are not valid in @p pose keeps its state: one bad frame
 * neither ends a pinch nor begins one. A joint is valid when its `valid` is set and its
 * orientation is a unit quaternion (within 1e-3); the two sides' states are separate.
 * @param tracker The tracker.
 * @param out_gestures Receives the gestures; its `struct_size` must be set; may be NULL when
 *        only the events are wanted.
 * @param pose A solved pose (`struct_size` set; its side ::GK_SIDE_LEFT or ::GK_SIDE_RIGHT).
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT naming the problem (a NULL tracker or pose, a bad
 *         struct_size or side, a joint position, orientation or radius that is not finite, also
 *         in a joint not marked valid), the states unchanged and nothing written;
 *         ::GK_ERROR_BAD_STATE when called from the tracker's own callback.
 * Thread safety: one thread at a time per tracker (e.g. inside the pose callback).
 * @since 0.12.0
 */
GK_API gk_result gk_gesture_tracker_update(gk_gesture_tracker *tracker,
                                           gk_hand_gestures *out_gestures,
                                           const gk_hand_pose *pose);

/**
 * @brief Forgets the pinch and grab states of both sides (no end events are reported).
 * @param tracker The tracker.
 * @return ::GK_OK or ::GK_ERROR_INVALID_ARGUMENT.
 * Thread safety: the thread that uses @p tracker, not from its callback.
 * @since 0.12.0
 */
GK_API gk_result gk_gesture_tracker_reset(gk_gesture_tracker *tracker);

/** @} */

/** @defgroup calibration Calibration
 *  Guided calibration of an open device (docs/calibration.md): start a kind, show its
 *  status to the user while they follow the instructions, finish it. Finishing applies the result
 *  at once; a cancelled or refused calibration changes nothing.
 *  @{ */

/** @brief What a calibration run finds. @since 0.3.0 */
typedef enum gk_calibration_kind {
  GK_CALIBRATION_NONE = 0, /**< No calibration is running (gk_calibration_status::kind). */
  /** Sensor calibration, per unit: accelerometer and magnetometer ellipsoids, gyro gain and bias.
   *  Turn the hand and arm slowly through all orientations, pausing about 1 s in each (palm up,
   *  down, to each side, fingers up and down...) until every unit is done, about a minute.
   *  Replaces the nominal scales (::GK_UNIT_FLAG_UNCALIBRATED clears). */
  GK_CALIBRATION_SENSORS = 1,
  /** Gyro bias: keep the hands still, anywhere, about 2 s. Refreshes the gyro biases only. */
  GK_CALIBRATION_GYRO_BIAS = 2,
  /** Pose calibration: hold the N-pose (arms hanging, palms in, fingers straight) about 2 s, then
   *  the forward pose (arms straight forward, palms down, fingers together) about 2 s. Finds each
   *  unit's mounting on its segment and the body frame, for both sides of the device at once. */
  GK_CALIBRATION_POSE = 3,
  GK_CALIBRATION_KIND_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_calibration_kind;

/** @brief Live progress of one unit. @since 0.3.0 */
typedef struct gk_calibration_unit_status {
  float progress; /**< 0..1: how much of what this unit needs has been collected. */
  uint32_t done;  /**< 1 when this unit has what it needs. */
} gk_calibration_unit_status;

/** @brief Live progress of the running calibration on one side. @since 0.3.0 */
typedef struct gk_calibration_status {
  uint32_t struct_size;     /**< `sizeof(gk_calibration_status)`, set by the caller. */
  gk_calibration_kind kind; /**< The running kind, or ::GK_CALIBRATION_NONE. */
  gk_side side;             /**< Which glove. */
  /** The step the user is at. Pose: 0 hold the N-pose, 1 hold the forward pose, 2 both found. */
  uint32_t step;
  float progress;  /**< 0..1 for the whole side. */
  float still_s;   /**< How long the side has been held still, s (the holds need about 2 s). */
  uint32_t done;   /**< 1 when the side has everything; gk_calibration_finish() may be called. */
  uint64_t frames; /**< Frames of this side seen by the run. */
  gk_calibration_unit_status units[GK_UNITS_PER_SIDE]; /**< Indexed by ::gk_segment. */
  /** Why the side waits, in words for a status line (UTF-8, NUL-terminated, cut to fit): the
   *  unit that keeps it from being still and its rate ("left index_distal: moving 4.1 deg/s,
   *  still below 3.0 deg/s"; gyro rates with the engine's online bias removed), how long the
   *  hold has lasted ("left: still 0.8 s of 1.5 s, hold the N-pose"), or what keeps the step from
   *  succeeding on this input ("left: no unit has a fused orientation yet"). Sensor and gyro-bias
   *  runs name the units not at rest and why. "" when no run is going. A caller whose
   *  `struct_size` ends before this member gets the rest of the struct. @since 0.8.0 */
  char reason[128];
} gk_calibration_status;

/** An empty ::gk_calibration_status with its struct_size set. @since 0.10.0 */
#define GK_CALIBRATION_STATUS_INIT                                                                \
  {                                                                                               \
    (uint32_t)sizeof(gk_calibration_status), GK_CALIBRATION_NONE, GK_SIDE_LEFT, 0, 0.0f, 0.0f, 0, \
        0, {{0.0f, 0}}, {                                                                         \
      0                                                                                           \
    }                                                                                             \
  }

/** @brief Result of one unit. @since 0.3.0 */
typedef struct gk_calibration_unit_result {
  uint32_t accepted; /**< 1 if the unit's result was accepted (and applied when the run was). */
  /** Pose: the two holds' disagreement about the mounting, rad (a held pose not as documented
   *  shows here). Sensors: the accelerometer ellipsoid's residual, fraction of g. Gyro bias: the
   *  bias's standard error, rad/s. */
  float residual;
  char reason[96]; /**< Why the unit was refused, "" when accepted. */
} gk_calibration_unit_result;

/** @brief Result of a finished calibration run. @since 0.3.0 */
typedef struct gk_calibration_report {
  uint32_t struct_size;     /**< `sizeof(gk_calibration_report)`, set by the caller. */
  gk_calibration_kind kind; /**< What was calibrated. */
  uint32_t ok;              /**< 1 if the result was applied. */
  /** Pose: the direction the user faced (body -Z), clockwise from north, rad. */
  float heading_rad;
  char message[512];        /**< Every problem, one per line; "" when ok. */
  uint32_t side_present[2]; /**< Indexed by ::gk_side: 1 if the device has that glove. */
  gk_calibration_unit_result units[2][GK_UNITS_PER_SIDE]; /**< [::gk_side][::gk_segment]. */
} gk_calibration_report;

/** An empty ::gk_calibration_report with its struct_size set. @since 0.10.0 */
#define GK_CALIBRATION_REPORT_INIT                                                     \
  {                                                                                    \
    (uint32_t)sizeof(gk_calibration_report), GK_CALIBRATION_NONE, 0, 0.0f, {0}, {0}, { \
      {                                                                                \
        {                                                                              \
          0, 0.0f, { 0 }                                                               \
        }                                                                              \
      }                                                                                \
    }                                                                                  \
  }

/** @brief Options of gk_calibration_start(). @since 0.3.0 */
typedef enum gk_calibration_flag {
  /** Finish by itself on the stream thread as soon as every glove is done (no frame is lost
   *  between the last hold and the finish, e.g. when solving a recording faster than real time).
   *  A refused result starts the run over; gk_calibration_get_report() gives the outcome. */
  GK_CALIBRATION_FLAG_AUTO_FINISH = 1 << 0,
  /** ::GK_CALIBRATION_SENSORS only: the production line's calibration. An accepted finish
   *  writes the result into each glove's flash only (no file on this computer), marked as the
   *  glove's factory calibration (::GK_CALIBRATION_SOURCE_DEVICE_FACTORY); `glovekit
   *  factory-calibrate` runs it (docs/sensor-calibration.md "Factory calibration").
   *  @since 0.8.0 */
  GK_CALIBRATION_FLAG_FACTORY = 1 << 1,
  GK_CALIBRATION_FLAG_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_calibration_flag;

/**
 * @brief Starts a calibration run of @p kind on every glove of the device.
 * @param device An open device. A run started before gk_device_start() begins with the first
 *        frame, so that no part of the user's sequence is missed.
 * @param kind What to calibrate.
 * @param flags Bitwise OR of ::gk_calibration_flag, or 0.
 * @return ::GK_OK; ::GK_ERROR_BAD_STATE if a run is already going, or for
 *         ::GK_CALIBRATION_SENSORS and ::GK_CALIBRATION_GYRO_BIAS on a glove opened with
 *         `mode=compact` (no raw samples: the message says so); ::GK_ERROR_INVALID_ARGUMENT
 *         for an unknown kind or flag (::GK_CALIBRATION_FLAG_FACTORY with another kind than
 *         ::GK_CALIBRATION_SENSORS); ::GK_ERROR_BAD_STATE for ::GK_CALIBRATION_FLAG_FACTORY on a
 *         glove that takes no commands (a recording).
 * Thread safety: any thread.
 * @since 0.3.0
 */
GK_API gk_result gk_calibration_start(gk_device *device, gk_calibration_kind kind, uint32_t flags);

/**
 * @brief Live progress of the running calibration on one side, for a "hold still" display.
 * @param device An open device.
 * @param side Which glove.
 * @param out_status Receives the status; its `struct_size` must be set. When no run is going, its
 *        `kind` is ::GK_CALIBRATION_NONE and the rest is zero.
 * @return ::GK_OK; ::GK_ERROR_NOT_FOUND for a missing side; ::GK_ERROR_INVALID_ARGUMENT.
 * Thread safety: any thread, concurrently with streaming.
 * @since 0.3.0
 */
GK_API gk_result gk_calibration_get_status(const gk_device *device, gk_side side,
                                           gk_calibration_status *out_status);

/**
 * @brief Ends the running calibration: solves it and, if every required part is good, applies it.
 * @param device An open device.
 * @param out_report Receives per-unit results and the messages (may be NULL); its `struct_size`
 *        must be set.
 * @return ::GK_OK when applied; ::GK_ERROR_CALIBRATION_FAILED when refused (the message and the
 *         report say which side and unit and why; nothing changed and the run starts over from its
 *         first step, so the user can repeat it and finish again); ::GK_ERROR_BAD_STATE if no run
 *         is going; ::GK_ERROR_IO for a ::GK_CALIBRATION_FLAG_FACTORY run whose result a glove
 *         did not store (the message says why; the result is applied for this session only).
 * Thread safety: any thread.
 * @since 0.3.0
 */
GK_API gk_result gk_calibration_finish(gk_device *device, gk_calibration_report *out_report);

/**
 * @brief Abandons the running calibration; nothing changes.
 * @param device An open device.
 * @return ::GK_OK; ::GK_ERROR_BAD_STATE if no run is going.
 * Thread safety: any thread.
 * @since 0.3.0
 */
GK_API gk_result gk_calibration_cancel(gk_device *device);

/**
 * @brief The report of the last finished attempt (by gk_calibration_finish() or by
 *        ::GK_CALIBRATION_FLAG_AUTO_FINISH), accepted or refused.
 * @param device An open device.
 * @param out_report Receives it; its `struct_size` must be set.
 * @return ::GK_OK; ::GK_ERROR_NOT_FOUND if no attempt has finished since the device was opened.
 * Thread safety: any thread.
 * @since 0.3.0
 */
GK_API gk_result gk_calibration_get_report(const gk_device *device,
                                           gk_calibration_report *out_report);

/** @brief One unit's calibration in detail: what the running run has collected, and what the
 *  last finished sensor or gyro-bias run of its glove found. @since 0.4.0 */
typedef struct gk_calibration_unit_detail {
  uint32_t struct_size;     /**< `sizeof(gk_calibration_unit_detail)`, set by the caller. */
  gk_side side;             /**< Which glove. */
  gk_segment segment;       /**< Which unit. */
  gk_calibration_kind kind; /**< The running run's kind, or ::GK_CALIBRATION_NONE. */
  /* While a run is going (zero otherwise): */
  float progress;        /**< 0..1 towards done. */
  uint32_t done;         /**< 1 when the unit has what it needs. */
  uint32_t samples;      /**< Samples taken: sensors and gyro bias, of the unit; pose, frames. */
  float accel_coverage;  /**< Sensors: 0..1, share of the sphere's directions the held still
                              accelerometer has pointed in (a calibration needs 0.25). */
  float mag_coverage;    /**< Sensors: 0..1, the same for the magnetometer's field direction. */
  uint32_t rest_samples; /**< Sensors and gyro bias: samples taken while the unit was still. */
  /* From the last finished sensor or gyro-bias run of this glove (result_kind NONE: none yet): */
  gk_calibration_kind result_kind; /**< ::GK_CALIBRATION_SENSORS or ::GK_CALIBRATION_GYRO_BIAS. */
  uint32_t accepted;               /**< 1 if this unit's result was accepted. */
  float accel_residual; /**< Sensors: accelerometer ellipsoid residual RMS, fraction of g. */
  float mag_residual;   /**< Sensors: magnetometer ellipsoid residual RMS, fraction of |B|. */
  float result_accel_coverage; /**< Sensors: accelerometer coverage after calibration, 0..1. */
  float result_mag_coverage;   /**< Sensors: magnetometer coverage after calibration, 0..1. */
  float gyro_bias_rad_s[3];    /**< The gyro bias found, rad/s, in the unit's axes. */
  float gyro_bias_std_rad_s;   /**< Gyro bias: standard error of the bias, rad/s (0: sensors). */
  char reason[96];             /**< Why the unit was refused, "" when accepted. */
} gk_calibration_unit_detail;

/** An empty ::gk_calibration_unit_detail with its struct_size set. @since 0.10.0 */
#define GK_CALIBRATION_UNIT_DETAIL_INIT                                                           \
  {                                                                                               \
    (uint32_t)sizeof(gk_calibration_unit_detail), GK_SIDE_LEFT, GK_SEGMENT_UPPER_ARM,             \
        GK_CALIBRATION_NONE, 0.0f, 0, 0, 0.0f, 0.0f, 0, GK_CALIBRATION_NONE, 0, 0.0f, 0.0f, 0.0f, \
        0.0f, {0}, 0.0f, {                                                                        \
      0                                                                                           \
    }                                                                                             \
  }

/**
 * @brief One unit's calibration in detail, for a wizard's live view and result table: samples,
 *        sphere coverage and rest of the running run; residuals, coverage and gyro bias of the
 *        last finished sensor or gyro-bias run.
 * @param device An open device.
 * @param side Which glove.
 * @param segment Which unit.
 * @param out_detail Receives it; its `struct_size` must be set.
 * @return ::GK_OK; ::GK_ERROR_NOT_FOUND for a missing side; ::GK_ERROR_INVALID_ARGUMENT for a
 *         bad segment or struct.
 * Thread safety: any thread, concurrently with streaming.
 * @since 0.4.0
 */
GK_API gk_result gk_calibration_get_unit_detail(const gk_device *device, gk_side side,
                                                gk_segment segment,
                                                gk_calibration_unit_detail *out_detail);

/** @defgroup storage Calibration storage
 *  @ingroup calibration
 *  Where a finished calibration is kept: a file per glove on this computer (written atomically,
 *  the previous one kept as `.bak`) and a copy in the glove's flash that travels with it.
 *  gk_device_open() loads the newer of the two; gk_calibration_get_info() says which calibration
 *  each glove uses and where it came from (docs/calibration.md, docs/formats.md).
 *  @{ */

/** @brief Where the active calibration of a glove came from. @since 0.4.0 */
typedef enum gk_calibration_source {
  /** None: nominal datasheet scales, identity mountings (::GK_UNIT_FLAG_UNCALIBRATED). */
  GK_CALIBRATION_SOURCE_FACTORY = 0,
  /** The calibration file of this glove on this computer (gk_calibration_info::path). */
  GK_CALIBRATION_SOURCE_HOST_FILE = 1,
  /** The copy in the glove's own flash memory (it travels with the glove to the next computer). */
  GK_CALIBRATION_SOURCE_DEVICE = 2,
  /** A calibration run of this session, not saved yet (gk_calibration_save() keeps it). */
  GK_CALIBRATION_SOURCE_SESSION = 3,
  /** The glove's factory calibration in its flash, made on the production line
   *  (::GK_CALIBRATION_FLAG_FACTORY, `glovekit factory-calibrate`): a new glove opens with it
   *  until a calibration of its user (the wizard) replaces it. @since 0.8.0 */
  GK_CALIBRATION_SOURCE_DEVICE_FACTORY = 4,
  GK_CALIBRATION_SOURCE_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_calibration_source;

/** Capacity of the path fields of ::gk_calibration_info, bytes with the terminating NUL. */
#define GK_PATH_CAPACITY 1024

/** @brief Which calibration a glove uses and where it came from. @since 0.4.0 */
typedef struct gk_calibration_info {
  uint32_t struct_size;         /**< `sizeof(gk_calibration_info)`, set by the caller. */
  gk_side side;                 /**< Which glove. */
  gk_calibration_source source; /**< Where the active sensor calibration came from. */
  uint32_t calibrated_units;    /**< Bit u set: unit u (::gk_segment) has a sensor calibration. */
  gk_calibration_source pose_source; /**< Where the active pose calibration came from. */
  uint32_t has_pose;                 /**< 1 if a pose calibration is active. */
  uint32_t unsaved;     /**< 1 if the active calibration differs from what is stored. */
  char created_utc[24]; /**< When the active calibration was made, "YYYY-MM-DDThh:mm:ssZ". */
  char
      path[GK_PATH_CAPACITY]; /**< The calibration file of this glove (whether it exists or not). */
  uint32_t device_copy;       /**< 1 if the glove holds a calibration copy in its flash. */
  /** Why a stored copy was not used (corrupt, other device, newer schema...), one per line, with
   *  the file name; "" when nothing was refused. */
  char message[512];
} gk_calibration_info;

/** An empty ::gk_calibration_info with its struct_size set. @since 0.10.0 */
#define GK_CALIBRATION_INFO_INIT                                                           \
  {                                                                                        \
    (uint32_t)sizeof(gk_calibration_info), GK_SIDE_LEFT, GK_CALIBRATION_SOURCE_FACTORY, 0, \
        GK_CALIBRATION_SOURCE_FACTORY, 0, 0, {0}, {0}, 0, {                                \
      0                                                                                    \
    }                                                                                      \
  }

/**
 * @brief Which calibration each glove uses now and where it came from.
 * @param device An open device.
 * @param side Which glove.
 * @param out_info Receives it; its `struct_size` must be set.
 * @return ::GK_OK; ::GK_ERROR_NOT_FOUND for a missing side; ::GK_ERROR_INVALID_ARGUMENT.
 * Thread safety: any thread.
 * @since 0.4.0
 */
GK_API gk_result gk_calibration_get_info(const gk_device *device, gk_side side,
                                         gk_calibration_info *out_info);

/**
 * @brief Stores the active calibration of every glove that has one: the file on this computer
 *        (written atomically, the previous one kept as `.bak`) and, where the glove can hold one,
 *        its flash. A glove with nothing calibrated is skipped.
 * @param device An open device.
 * @param directory The directory of the calibration files, or NULL for the default: the
 *        environment variable `GLOVEKIT_CONFIG_DIR`, else `$XDG_CONFIG_HOME/glovekit` or
 *        `~/.config/glovekit` (Linux), `%APPDATA%\GloveKit` (Windows),
 *        `~/Library/Application Support/GloveKit` (macOS).
 * @return ::GK_OK; ::GK_ERROR_IO (the message names the file and the system's reason; the
 *         calibration stays active and unsaved); ::GK_ERROR_BAD_STATE while a calibration run is
 *         going, or when no glove has a calibration to store (nothing is written).
 * Thread safety: any thread.
 * @since 0.4.0
 */
GK_API gk_result gk_calibration_save(gk_device *device, const char *directory);

/**
 * @brief Loads the stored calibration of every glove, the newer of the host file and the glove's
 *        own copy; gk_calibration_get_info() says which was used. Done by gk_device_open() too.
 * @param device An open device.
 * @param directory As for gk_calibration_save(); NULL for the default.
 * @return ::GK_OK when every glove has a stored calibration; ::GK_ERROR_NOT_FOUND when some glove
 *         has none (it keeps what it had); ::GK_ERROR_CORRUPT_DATA or ::GK_ERROR_VERSION_MISMATCH
 *         when a copy is unusable (the message names the file and the problem; the file is left
 *         as it was and the glove keeps what it had). ::GK_ERROR_BAD_STATE while a run is going.
 * Thread safety: any thread.
 * @since 0.4.0
 */
GK_API gk_result gk_calibration_load(gk_device *device, const char *directory);

/**
 * @brief Back to factory: every glove uses nominal scales and no pose calibration, and its stored
 *        copies are retired (the host file becomes `.bak`, nothing is destroyed).
 * @param device An open device.
 * @param directory As for gk_calibration_save(); NULL for the default.
 * @return ::GK_OK; ::GK_ERROR_IO; ::GK_ERROR_BAD_STATE while a run is going.
 * Thread safety: any thread.
 * @since 0.4.0
 */
GK_API gk_result gk_calibration_reset(gk_device *device, const char *directory);

/** @} */ /* storage */

/** @} */

/** @defgroup sim Simulator
 *  Direct access to the built-in simulated glove, for tools and tests: the exact wire bytes a
 *  glove sends and the ground truth behind them. Devices opened as `sim://` use the same simulator.
 *  @{ */

/** @brief Opaque handle of a simulator. @since 0.2.0 */
typedef struct gk_sim gk_sim;

/** @brief Ground truth of one unit in one simulated frame. @since 0.2.0 */
typedef struct gk_sim_unit_truth {
  float q_world_from_imu[4]; /**< (w, x, y, z); world is East-North-Up. */
  float q_body_from_imu[4];  /**< (w, x, y, z); the body frame of docs/frames.md. */
  gk_unit_sample sample;     /**< The error-free calibrated sample, unit axes, SI units. */
} gk_sim_unit_truth;

/** @brief Ground truth of one side in one simulated frame. @since 0.2.0 */
typedef struct gk_sim_truth {
  uint32_t struct_size;                       /**< `sizeof(gk_sim_truth)`, set by the caller. */
  gk_side side;                               /**< Which glove. */
  double t_s;                                 /**< True time since the first frame, seconds. */
  int64_t device_time_us;                     /**< The frame's device timestamp. */
  uint32_t sequence;                          /**< The frame's sequence number. */
  gk_sim_unit_truth units[GK_UNITS_PER_SIDE]; /**< Indexed by ::gk_segment. */
  gk_joint_pose joints[GK_JOINT_COUNT];       /**< Indexed by ::gk_joint. */
  float joint_angles_rad[GK_DOF_COUNT];       /**< True joint angles, named by gk_dof_name(). */
} gk_sim_truth;

/** An empty ::gk_sim_truth with its struct_size set. @since 0.10.0 */
#define GK_SIM_TRUTH_INIT                                            \
  {                                                                  \
    (uint32_t)sizeof(gk_sim_truth), GK_SIDE_LEFT, 0.0, 0, 0,         \
        {{{0}, {0}, {{0}, {0}, {0}, 0, {0}}}}, {{{0}, {0}, 0, 0}}, { \
      0                                                              \
    }                                                                \
  }

/**
 * @brief Creates a simulator from a `sim://` URI (same parameters as gk_device_open(); the
 *        simulator is never paced in real time here).
 * @param out_sim Receives the handle; NULL on failure.
 * @param uri E.g. "sim://?seed=3&motion=fist&rate=200&side=right".
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT naming a bad parameter.
 * Thread safety: any thread; a simulator is used by one thread at a time.
 * @since 0.2.0
 */
GK_API gk_result gk_sim_open(gk_sim **out_sim, const char *uri);

/** @brief Frees a simulator; NULL is ignored. @param sim The handle. @return ::GK_OK.
 *  Thread safety: not concurrently with other calls on @p sim. @since 0.2.0 */
GK_API gk_result gk_sim_close(gk_sim *sim);

/**
 * @brief The wire bytes of the device-info packet (the hello a glove sends when its link opens).
 * @param sim The simulator.
 * @param side Which glove.
 * @param buffer Receives the frame.
 * @param capacity Bytes @p buffer holds (1024 always suffice).
 * @param out_length Receives the frame's length.
 * @return ::GK_OK; ::GK_ERROR_NOT_FOUND for a side the simulator does not have;
 *         ::GK_ERROR_BUFFER_TOO_SMALL.
 * Thread safety: as gk_sim_open().
 * @since 0.2.0
 */
GK_API gk_result gk_sim_hello(gk_sim *sim, gk_side side, uint8_t *buffer, uint32_t capacity,
                              uint32_t *out_length);

/**
 * @brief Advances one side by one frame: writes its wire bytes and (optionally) its truth.
 * @param sim The simulator.
 * @param side Which glove.
 * @param buffer Receives the sample frame's wire bytes.
 * @param capacity Bytes @p buffer holds (1024 always suffice).
 * @param out_length Receives the frame's length.
 * @param out_truth NULL, or receives the ground truth of this frame (`struct_size` set).
 * @return ::GK_OK; ::GK_ERROR_NOT_FOUND; ::GK_ERROR_BUFFER_TOO_SMALL (nothing advanced).
 * Thread safety: as gk_sim_open().
 * @since 0.2.0
 */
GK_API gk_result gk_sim_next_frame(gk_sim *sim, gk_side side, uint8_t *buffer, uint32_t capacity,
                                   uint32_t *out_length, gk_sim_truth *out_truth);

/** @} */

/** @defgroup filter Orientation filter
 *  The per-unit quaternion EKF of the engine (docs/fusion.md), for offline use on any IMU's
 * samples: gyroscope, accelerometer and (optionally) magnetometer in, `q_world_from_imu` out, world
 * = East-North-Up. The same filter and default parameters that fuse every unit of an open device.
 *  @{ */

/** @brief Opaque handle of one orientation filter. @since 0.2.0 */
typedef struct gk_orientation_filter gk_orientation_filter;

/** @brief Status bits of a filter update (gk_orientation_filter_update()). @since 0.2.0 */
typedef enum gk_filter_flag {
  GK_FILTER_FLAG_VALID = 1 << 0,         /**< The orientation is initialised and finite. */
  GK_FILTER_FLAG_HEADING_VALID = 1 << 1, /**< Heading came from the magnetometer (9D only). */
  GK_FILTER_FLAG_BAD_INPUT =
      1 << 2, /**< A sample or dt was non-finite, saturated or <= 0: skipped. */
  GK_FILTER_FLAG_MAG_DISTURBED =
      1 << 3,                      /**< The field's norm or dip is off: magnetometer not used. */
  GK_FILTER_FLAG_AT_REST = 1 << 4, /**< Rest detected: the gyro bias is being measured. */
  GK_FILTER_FLAG_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_filter_flag;

/** @brief Options of gk_orientation_filter_create(); initialise with ::GK_FILTER_OPTIONS_INIT.
 *  @since 0.2.0 */
typedef struct gk_filter_options {
  uint32_t struct_size;     /**< `sizeof(gk_filter_options)`. */
  int32_t use_magnetometer; /**< 1: 9D, heading from the magnetometer (default); 0: 6D. */
  float mag_delay_s;        /**< How much later than the gyro the magnetometer's samples are, s
                                 (default 0; see docs/fusion.md for measuring it). */
} gk_filter_options;

/** Default gk_filter_options: 9D, no magnetometer delay. @since 0.2.0 */
#define GK_FILTER_OPTIONS_INIT \
  { (uint32_t)sizeof(gk_filter_options), 1, 0.0f }

/**
 * @brief Creates a filter with the engine's default parameters and the given options.
 * @param out_filter Receives the handle; NULL on failure.
 * @param options NULL for ::GK_FILTER_OPTIONS_INIT.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT naming a bad option.
 * Thread safety: any thread; one filter is used by one thread at a time.
 * @since 0.2.0
 */
GK_API gk_result gk_orientation_filter_create(gk_orientation_filter **out_filter,
                                              const gk_filter_options *options);

/** @brief Frees a filter; NULL is ignored. @param filter The handle. @return ::GK_OK.
 *  Thread safety: not concurrently with other calls on @p filter. @since 0.2.0 */
GK_API gk_result gk_orientation_filter_destroy(gk_orientation_filter *filter);

/**
 * @brief Feeds one sample and returns the orientation after it.
 * @param filter The filter.
 * @param q_world_from_imu Receives (w, x, y, z) of q_world_from_imu, world = East-North-Up.
 * @param out_flags Receives ::gk_filter_flag bits; may be NULL.
 * @param gyro_rad_s Angular rate in the IMU's axes, rad/s.
 * @param accel_m_s2 Specific force in the IMU's axes, m/s^2 (+g up at rest).
 * @param mag_uT Magnetic field in the IMU's axes, microtesla; NULL for a sample without one (6D
 *        step, also in a 9D filter).
 * @param dt_s Time since the previous sample, seconds (> 0); for the first sample, the sample
 * period.
 * @return ::GK_OK, also for samples the filter had to skip (see ::GK_FILTER_FLAG_BAD_INPUT);
 *         ::GK_ERROR_INVALID_ARGUMENT for NULL pointers.
 * Thread safety: as gk_orientation_filter_create().
 * @since 0.2.0
 */
GK_API gk_result gk_orientation_filter_update(gk_orientation_filter *filter,
                                              double q_world_from_imu[4], uint32_t *out_flags,
                                              const double gyro_rad_s[3],
                                              const double accel_m_s2[3], const double *mag_uT,
                                              double dt_s);

/** @} */

#ifdef __cplusplus
}
#endif

#include <glovekit/firmware.h> /* firmware images and update, @since 0.6.0 */

#endif /* GLOVEKIT_GLOVEKIT_H */
