/* SPDX-License-Identifier: Apache-2.0 */
/**
 * @file gk_service_proto.h
 * @brief The GloveKit service protocol: the one format between glovekitd and its clients.
 *
 * The byte-by-byte specification is docs/service-protocol.md; this header is its code, used by
 * the service (samples/service) and by the SDK's `service://` client alike. Pure C99 like the
 * glove protocol (gk_protocol.h), whose framing and CRC it shares:
 *
 *     0x00, COBS(packet || CRC-32C(packet) little-endian), 0x00
 *     packet = major (u8), minor (u8), type (u8), payload
 *
 * with its own, larger packet limit (::GK_SVC_MAX_PACKET_BYTES: a gk_hand_pose does not fit the
 * glove protocol's 508 bytes). Every multi-byte field is little-endian and read and written with
 * explicit shifts; floats travel as their IEEE-754 bits (NaN payloads and -0 arrive unchanged).
 * The codec encodes from and decodes into the PUBLIC structs of glovekit.h field by field
 * (never a struct cast over a buffer); their `struct_size` does not travel, the decoder sets it.
 *
 * Rules of this header (as gk_protocol.h):
 * - No allocation and no I/O: encoders write into caller buffers, the decoder owns fixed buffers.
 * - Functions that can fail return a ::gk_svc_result (zero or a negative code).
 * - Output parameters come first, inputs after.
 * - Append only: no value below is renumbered or removed; new message types, operations, enum
 *   values and trailing fields come with a new minor version.
 * - Reentrant; a decoder object is used by one thread at a time.
 */
#ifndef GK_PROTOCOL_GK_SERVICE_PROTO_H
#define GK_PROTOCOL_GK_SERVICE_PROTO_H

#include <stddef.h>
#include <stdint.h>

#include "glovekit/glovekit.h"

#ifdef __cplusplus
extern "C" {
#endif

/** @defgroup svc_constants Constants
 *  @{ */

/** Major version: the first byte of every packet. Another major is refused (REFUSED VERSION). */
#define GK_SVC_VERSION_MAJOR 1
/** Minor version: the second byte of every packet. A newer minor only appends: the decoder
 *  accepts it and ignores the bytes after the fields it knows. */
#define GK_SVC_VERSION_MINOR 3

/** Packet header: major (u8), minor (u8), type (u8). */
#define GK_SVC_HEADER_BYTES 3
/** CRC-32C trailer after the packet, before COBS (the glove protocol's CRC). */
#define GK_SVC_CRC_BYTES 4
/** Largest packet (header + payload), without CRC and framing. */
#define GK_SVC_MAX_PACKET_BYTES 8192
/** Largest frame on the wire, both delimiters included: a buffer this size holds any message. */
#define GK_SVC_MAX_FRAME_BYTES                  \
  (GK_SVC_MAX_PACKET_BYTES + GK_SVC_CRC_BYTES + \
   (GK_SVC_MAX_PACKET_BYTES + GK_SVC_CRC_BYTES) / 254 + 3)

/** "GKSV" as a u32 little-endian: the first payload field of HELLO and WELCOME. */
#define GK_SVC_MAGIC 0x56534B47u

/** Bytes of the per-user secret token (docs/service-protocol.md "Token"). */
#define GK_SVC_TOKEN_BYTES 32
/** Capacity of a client or service name, NUL included. */
#define GK_SVC_NAME_CAPACITY 64
/** Capacity of the text of REFUSED, LINK_STATE, EVENT and BYE, NUL included. */
#define GK_SVC_TEXT_CAPACITY 256
/** Capacity of a REPLY's message, NUL included. */
#define GK_SVC_MESSAGE_CAPACITY 512

/** Client id of the service itself (an EVENT caused by the service, not by a client). */
#define GK_SVC_CLIENT_ID_SERVICE 0u

/** HELLO/WELCOME wants: the client receives FRAME messages. */
#define GK_SVC_WANT_FRAMES 0x01u
/** HELLO/WELCOME wants: the client receives POSE messages. */
#define GK_SVC_WANT_POSES 0x02u
/** HELLO/WELCOME wants: the client receives EVENT messages. */
#define GK_SVC_WANT_EVENTS 0x04u
/** Every wants bit of this version (others are refused). */
#define GK_SVC_WANT_ALL 0x07u

/** HELLO/WELCOME caps (minor 1): frames and poses through the shared-memory ring
 *  (gk_service_proto_ring.h), for a client on the Unix socket. Asked in HELLO, granted in
 *  WELCOME, whose SCM_RIGHTS then carry the ring's memfd. */
#define GK_SVC_CAP_RING 0x01u
/** Every caps bit of this version (a newer minor's unknown bits are ignored, not refused). */
#define GK_SVC_CAP_ALL 0x01u

/** POSE motion flags (minor 2): `rates_known` and `omega_body_rad_s` are the service's engine's
 *  joint rates of this pose (the ones its own pose history predicts with). */
#define GK_SVC_MOTION_RATES 0x01u
/** POSE motion flags (minor 2): the service's pose history starts afresh with this pose (a new
 *  pose calibration or re-centre, a stream whose time went back, the service's first pose of the
 *  side): the poses before it are in another body frame or stream and must not be blended in. */
#define GK_SVC_MOTION_RESTART 0x02u
/** Every motion flag of this version (others are refused). */
#define GK_SVC_MOTION_ALL 0x03u
/** Every bit of `rates_known`: one per gk_joint. */
#define GK_SVC_JOINTS_ALL ((uint32_t)((1ull << GK_JOINT_COUNT) - 1u))

/** HELLO/WELCOME sides: bit (1 << gk_side). */
#define GK_SVC_SIDE_BIT(side) (1u << (uint32_t)(side))
/** Both sides. */
#define GK_SVC_SIDES_ALL 0x03u

/** @} */

/** @defgroup svc_enums Enumerations
 *  @{ */

/** @brief Result of a codec call: ::GK_SVC_OK or why the bytes or values were refused. */
typedef enum gk_svc_result {
  GK_SVC_OK = 0,                    /**< Success. */
  GK_SVC_ERR_INVALID_ARGUMENT = -1, /**< A null pointer where one is required. */
  GK_SVC_ERR_BUFFER_TOO_SMALL = -2, /**< The output buffer cannot hold the result. */
  GK_SVC_ERR_CRC = -3,              /**< The CRC-32C trailer does not match. */
  GK_SVC_ERR_COBS = -4,             /**< The frame is not valid COBS (or shorter than 7 bytes). */
  GK_SVC_ERR_TOO_LONG = -5,         /**< Longer than ::GK_SVC_MAX_PACKET_BYTES. */
  GK_SVC_ERR_UNKNOWN_TYPE = -6,     /**< A message type this version does not know. */
  GK_SVC_ERR_LENGTH = -7,           /**< Bytes end before the fields, or trail them (same or
                                         older minor). */
  GK_SVC_ERR_VERSION = -8,          /**< Another major version (the message's major, minor and
                                         type are reported; REFUSED is decoded anyway). */
  GK_SVC_ERR_ENUM = -9,             /**< An enum field holds a value this version does not know. */
  GK_SVC_ERR_STRING = -10,          /**< A string is not NUL-terminated, holds a NUL, is longer
                                         than its field or is not valid UTF-8. */
  GK_SVC_ERR_DIRECTION = -11,       /**< A message that does not travel to this receiver. */
  GK_SVC_ERR_FIELD = -12,           /**< Another invalid field: magic, reserved bits, a count. */
  GK_SVC_ERR_UNKNOWN_OP = -13,      /**< A REQUEST/REPLY operation this version does not know. */
  GK_SVC_RESULT_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_svc_result;

/** @brief Who decodes: the decoder refuses messages that do not travel to it. */
typedef enum gk_svc_role {
  GK_SVC_ROLE_SERVICE = 0, /**< The service: receives client messages (0x01..0x3F). */
  GK_SVC_ROLE_CLIENT = 1,  /**< A client: receives service messages (0x40..0x7F). */
  GK_SVC_ROLE_ANY = 2,     /**< Tests and tools (a capture): every message type. */
  GK_SVC_ROLE_MAX_ENUM = 0x7FFFFFFF
} gk_svc_role;

/** @brief Message types: the third byte of every packet. Never renumbered. */
typedef enum gk_svc_type {
  GK_SVC_MSG_NONE = 0x00, /**< Never travels. */
  /* Client to service, 0x01..0x3F. */
  GK_SVC_MSG_HELLO = 0x01,   /**< First message of a client: version, name, token, wants. */
  GK_SVC_MSG_REQUEST = 0x02, /**< A device operation; answered by one REPLY. */
  GK_SVC_MSG_PING = 0x03,    /**< Liveness; answered by PONG. */
  /* Service to client, 0x40..0x7F. */
  GK_SVC_MSG_WELCOME = 0x40,    /**< HELLO accepted: client id and what the service offers. */
  GK_SVC_MSG_REFUSED = 0x41,    /**< HELLO refused (then the service closes). Frozen layout. */
  GK_SVC_MSG_FRAME = 0x42,      /**< One gk_frame, every field. */
  GK_SVC_MSG_POSE = 0x43,       /**< One gk_hand_pose, every field. */
  GK_SVC_MSG_LINK_STATE = 0x44, /**< A glove's link changed. */
  GK_SVC_MSG_GAP = 0x45,        /**< Frames or poses dropped for this client (it read slowly). */
  GK_SVC_MSG_EVENT = 0x46,      /**< Another client (or the service) changed shared state. */
  GK_SVC_MSG_REPLY = 0x47,      /**< Answer to a REQUEST. */
  GK_SVC_MSG_PONG = 0x48,       /**< Answer to a PING. */
  GK_SVC_MSG_BYE = 0x49,        /**< The service closes this connection (shutdown...). */
  GK_SVC_TYPE_MAX_ENUM = 0x7FFFFFFF
} gk_svc_type;

/** @brief Why the service refused a HELLO (REFUSED reason, u8). Never renumbered. */
typedef enum gk_svc_refusal {
  GK_SVC_REFUSED_VERSION = 1,    /**< The client's major version is not the service's. */
  GK_SVC_REFUSED_TOKEN = 2,      /**< No token, or not the user's token (TCP needs one). */
  GK_SVC_REFUSED_FULL = 3,       /**< As many clients as the service takes are connected. */
  GK_SVC_REFUSED_BUSY = 4,       /**< Too many connection attempts now; retry later. */
  GK_SVC_REFUSED_MALFORMED = 5,  /**< The first message was not a valid HELLO. */
  GK_SVC_REFUSED_PERMISSION = 6, /**< The peer is not the service's user. */
  GK_SVC_REFUSAL_MAX_ENUM = 0x7FFFFFFF
} gk_svc_refusal;

/** @brief Which stream a GAP is about (u8). */
typedef enum gk_svc_stream {
  GK_SVC_STREAM_FRAMES = 0,
  GK_SVC_STREAM_POSES = 1,
  GK_SVC_STREAM_MAX_ENUM = 0x7FFFFFFF
} gk_svc_stream;

/** @brief What an EVENT reports (u8). Never renumbered. */
typedef enum gk_svc_event_kind {
  GK_SVC_EVENT_CLIENT_CONNECTED = 1,      /**< A client was welcomed (text: its name). */
  GK_SVC_EVENT_CLIENT_DISCONNECTED = 2,   /**< A client left. */
  GK_SVC_EVENT_CALIBRATION_STARTED = 3,   /**< text: the kind; result GK_OK. */
  GK_SVC_EVENT_CALIBRATION_FINISHED = 4,  /**< result: GK_OK applied, else refused. */
  GK_SVC_EVENT_CALIBRATION_CANCELLED = 5, /**< The run was abandoned. */
  GK_SVC_EVENT_CALIBRATION_SAVED = 6,     /**< gk_calibration_save(). */
  GK_SVC_EVENT_CALIBRATION_LOADED = 7,    /**< gk_calibration_load(). */
  GK_SVC_EVENT_CALIBRATION_RESET = 8,     /**< gk_calibration_reset(). */
  GK_SVC_EVENT_RECORDING_STARTED = 9,     /**< text: the path. */
  GK_SVC_EVENT_RECORDING_STOPPED = 10,    /**< gk_device_record_stop(). */
  GK_SVC_EVENT_SETTING_CHANGED = 11,      /**< text: which setting and its value. */
  GK_SVC_EVENT_RECENTERED = 12,           /**< gk_device_recenter() succeeded. */
  GK_SVC_EVENT_KIND_MAX_ENUM = 0x7FFFFFFF
} gk_svc_event_kind;

/** @brief Why the service closes a connection (BYE reason, u8). Never renumbered. */
typedef enum gk_svc_bye_reason {
  GK_SVC_BYE_SHUTDOWN = 1,       /**< The service stops (a restart may follow: reconnect). */
  GK_SVC_BYE_PROTOCOL_ERROR = 2, /**< The client sent a malformed message (text: why). */
  GK_SVC_BYE_DEVICE_CLOSED = 3,  /**< The service closed the device. */
  GK_SVC_BYE_REASON_MAX_ENUM = 0x7FFFFFFF
} gk_svc_bye_reason;

/** @brief REQUEST/REPLY operations (u16): one per device call a client needs. The arguments
 *  (gk_svc_request_args members) and reply payload of each are in docs/service-protocol.md
 *  "Operations" and next to each value. Never renumbered. */
typedef enum gk_svc_op {
  GK_SVC_OP_GET_GLOVE_INFO = 1,         /**< side -> glove_info */
  GK_SVC_OP_GET_STATS = 2,              /**< side -> stats */
  GK_SVC_OP_GET_LINK_STATE = 3,         /**< side -> value (gk_link_state) */
  GK_SVC_OP_GET_LATEST_FRAME = 4,       /**< side -> frame */
  GK_SVC_OP_GET_LATEST_POSE = 5,        /**< side -> pose */
  GK_SVC_OP_CALIB_START = 6,            /**< kind, flags -> none */
  GK_SVC_OP_CALIB_STATUS = 7,           /**< side -> calibration_status */
  GK_SVC_OP_CALIB_FINISH = 8,           /**< none -> calibration_report (also when refused) */
  GK_SVC_OP_CALIB_CANCEL = 9,           /**< none -> none */
  GK_SVC_OP_CALIB_REPORT = 10,          /**< none -> calibration_report */
  GK_SVC_OP_CALIB_UNIT_DETAIL = 11,     /**< side, segment -> unit_detail */
  GK_SVC_OP_CALIB_INFO = 12,            /**< side -> calibration_info */
  GK_SVC_OP_CALIB_SAVE = 13,            /**< text (directory, "" default) -> none */
  GK_SVC_OP_CALIB_LOAD = 14,            /**< text (directory, "" default) -> none */
  GK_SVC_OP_CALIB_RESET = 15,           /**< text (directory, "" default) -> none */
  GK_SVC_OP_RECORD_START = 16,          /**< text (path on the service's machine) -> none */
  GK_SVC_OP_RECORD_STOP = 17,           /**< none -> none */
  GK_SVC_OP_SET_BODY_MEASUREMENTS = 18, /**< measurements -> none */
  GK_SVC_OP_GET_BODY_MEASUREMENTS = 19, /**< none -> measurements */
  GK_SVC_OP_SET_HAND_GEOMETRY = 20,     /**< side, geometry -> none */
  GK_SVC_OP_GET_HAND_GEOMETRY = 21,     /**< side -> geometry */
  GK_SVC_OP_SET_ANGLE_CONVENTION = 22,  /**< convention -> none */
  GK_SVC_OP_GET_ANGLE_CONVENTION = 23,  /**< none -> value (gk_angle_convention) */
  GK_SVC_OP_SET_LIMIT_MODE = 24,        /**< limit_mode -> none */
  GK_SVC_OP_GET_LIMIT_MODE = 25,        /**< none -> value (gk_limit_mode) */
  GK_SVC_OP_SET_JOINT_LIMIT = 26,       /**< convention, dof, lower_rad, upper_rad -> none */
  GK_SVC_OP_GET_JOINT_LIMIT = 27,       /**< convention, dof -> limit */
  GK_SVC_OP_RECENTER = 28,              /**< timeout_ns -> heading_change_rad */
  GK_SVC_OP_LAST = GK_SVC_OP_RECENTER,  /**< Largest operation of this version. */
  GK_SVC_OP_MAX_ENUM = 0x7FFFFFFF
} gk_svc_op;

/** @} */

/** @defgroup svc_messages Messages (in-memory values; wire layout in docs/service-protocol.md)
 *  Strings are NUL-terminated UTF-8 within their arrays, on the wire as
 *  `u16 n, n bytes` where the n bytes end with the only NUL (docs "Strings").
 *  @{ */

/** @brief HELLO: the client's first message. Its version is the packet header's. */
typedef struct gk_svc_hello {
  uint32_t wants;                         /**< GK_SVC_WANT_* bits. */
  uint32_t sides;                         /**< GK_SVC_SIDE_BIT() bits: the sides it streams. */
  uint8_t has_token;                      /**< 1: token holds the user's token; 0: none. */
  uint8_t token[GK_SVC_TOKEN_BYTES];      /**< The 32 bytes (not the hex text of the file). */
  char client_name[GK_SVC_NAME_CAPACITY]; /**< For the service's log, e.g. "glovekit stream". */
  uint32_t caps; /**< Minor 1: GK_SVC_CAP_* the client can use (0 from a minor-0 client). */
} gk_svc_hello;

/** @brief One side in a WELCOME. */
typedef struct gk_svc_side_state {
  uint8_t present;          /**< 1 if the service's device has this glove (info is valid). */
  uint8_t link_state;       /**< A gk_link_state (0 when not present). */
  gk_glove_info glove_info; /**< The glove; all zero (side = the index) when not present. */
} gk_svc_side_state;

/** @brief WELCOME: the HELLO was accepted. */
typedef struct gk_svc_welcome {
  uint32_t client_id;                      /**< Nonzero; names the client in EVENTs. */
  uint32_t library_version;                /**< gk_version() of the service's library. */
  uint32_t wants;                          /**< GK_SVC_WANT_* granted. */
  uint32_t sides;                          /**< Sides streamed to this client. */
  char service_name[GK_SVC_NAME_CAPACITY]; /**< e.g. "glovekitd 0.11.0". */
  char device_uri[GK_URI_CAPACITY];        /**< The URI the service opened. */
  gk_svc_side_state side[2];               /**< Indexed by gk_side. */
  uint32_t caps; /**< Minor 1: GK_SVC_CAP_* granted (0 from a minor-0 service). */
} gk_svc_welcome;

/** @brief REFUSED: the HELLO was refused; the service closes the connection after it. Its
 *  payload layout is frozen in every major version, so a client of any version can read why. */
typedef struct gk_svc_refused {
  uint8_t reason;                  /**< A ::gk_svc_refusal. */
  char text[GK_SVC_TEXT_CAPACITY]; /**< For humans: what to do. */
} gk_svc_refused;

/** @brief LINK_STATE: a glove's link changed (gk_link_callback of the service). */
typedef struct gk_svc_link_state {
  uint8_t side;                    /**< A gk_side. */
  uint8_t state;                   /**< A gk_link_state. */
  char text[GK_SVC_TEXT_CAPACITY]; /**< The link callback's message. */
  uint64_t ring_head; /**< Minor 2: the shared ring's `head` when the service sent this (0: no
                           ring, or a peer of minor < 2); a ring client takes the state once it
                           has read the ring up to there, so that it sees the frames sent before
                           it first. */
} gk_svc_link_state;

/** @brief GAP: the service dropped messages of one stream for this client, whose queue was
 *  full. Sent before the next message of that stream that reaches the client. */
typedef struct gk_svc_gap {
  uint8_t side;           /**< A gk_side. */
  uint8_t stream;         /**< A ::gk_svc_stream. */
  uint64_t dropped;       /**< Messages dropped since the previous GAP of this side and stream. */
  uint64_t total_dropped; /**< Since the client connected. */
} gk_svc_gap;

/** @brief EVENT: shared state changed, told to the other clients. */
typedef struct gk_svc_event {
  uint8_t kind;                    /**< A ::gk_svc_event_kind. */
  uint32_t client_id;              /**< Who did it; GK_SVC_CLIENT_ID_SERVICE: the service. */
  int32_t result;                  /**< A gk_result (<= 0): the outcome. */
  char text[GK_SVC_TEXT_CAPACITY]; /**< Details for humans (a path, a setting and its value). */
  uint64_t ring_head; /**< Minor 2: as gk_svc_link_state's (an applied calibration is told after
                           the ring's frames and poses of before it). */
} gk_svc_event;

/** @brief PING and PONG: PONG echoes the PING's values. */
typedef struct gk_svc_ping {
  uint64_t nonce; /**< Chosen by the sender of PING. */
  int64_t t_ns;   /**< The PING sender's gk_now_ns() (round-trip measurements). */
} gk_svc_ping;

/** @brief BYE: the service closes this connection. */
typedef struct gk_svc_bye {
  uint8_t reason;                  /**< A ::gk_svc_bye_reason. */
  char text[GK_SVC_TEXT_CAPACITY]; /**< For humans. */
} gk_svc_bye;

/** @brief Arguments of a REQUEST; only the members its operation names travel (gk_svc_op). */
typedef struct gk_svc_request_args {
  uint8_t side;       /**< A gk_side. */
  uint8_t segment;    /**< A gk_segment (CALIB_UNIT_DETAIL). */
  uint8_t kind;       /**< A gk_calibration_kind (CALIB_START). */
  uint8_t convention; /**< A gk_angle_convention. */
  uint8_t limit_mode; /**< A gk_limit_mode. */
  uint32_t flags;     /**< gk_calibration_flag bits (CALIB_START; passed as they are). */
  uint32_t dof;       /**< Joint angle index (JOINT_LIMIT; range checked by the device API). */
  float lower_rad;    /**< SET_JOINT_LIMIT. */
  float upper_rad;    /**< SET_JOINT_LIMIT. */
  int64_t timeout_ns; /**< RECENTER. */
  /** CALIB_SAVE/LOAD/RESET: the directory on the service's machine ("" the default);
   *  RECORD_START: the recording's path on the service's machine. */
  char text[GK_PATH_CAPACITY];
  gk_body_measurements measurements; /**< SET_BODY_MEASUREMENTS. */
  gk_hand_geometry geometry;         /**< SET_HAND_GEOMETRY. */
} gk_svc_request_args;

/** @brief REQUEST: a device operation. */
typedef struct gk_svc_request {
  uint32_t request_id; /**< Chosen by the client; echoed by the REPLY. */
  uint16_t op;         /**< A ::gk_svc_op. */
  gk_svc_request_args args;
} gk_svc_request;

/** @brief A joint limit (GET_JOINT_LIMIT's payload). */
typedef struct gk_svc_limit {
  float lower_rad;
  float upper_rad;
} gk_svc_limit;

/** @brief REPLY: the answer to one REQUEST. */
typedef struct gk_svc_reply {
  uint32_t request_id;                   /**< The REQUEST's. */
  uint16_t op;                           /**< The REQUEST's operation. */
  int32_t result;                        /**< The device call's gk_result (<= 0). */
  char message[GK_SVC_MESSAGE_CAPACITY]; /**< gk_last_error_message() when it failed. */
  uint8_t has_payload;                   /**< 1: payload holds the operation's result. */
  union {
    gk_glove_info glove_info;                 /**< GET_GLOVE_INFO */
    gk_stats stats;                           /**< GET_STATS */
    gk_frame frame;                           /**< GET_LATEST_FRAME */
    gk_hand_pose pose;                        /**< GET_LATEST_POSE */
    gk_calibration_status calibration_status; /**< CALIB_STATUS */
    gk_calibration_report calibration_report; /**< CALIB_FINISH, CALIB_REPORT */
    gk_calibration_unit_detail unit_detail;   /**< CALIB_UNIT_DETAIL */
    gk_calibration_info calibration_info;     /**< CALIB_INFO */
    gk_body_measurements measurements;        /**< GET_BODY_MEASUREMENTS */
    gk_hand_geometry geometry;                /**< GET_HAND_GEOMETRY */
    uint32_t value;           /**< GET_LINK_STATE, GET_ANGLE_CONVENTION, GET_LIMIT_MODE (enums) */
    gk_svc_limit limit;       /**< GET_JOINT_LIMIT */
    float heading_change_rad; /**< RECENTER */
  } payload;
} gk_svc_reply;

/** @brief What minor 2 appends to a POSE: the joint rates the service's engine keeps with the
 *  pose in its pose history (device/pose_history.hpp), so that a client's history of the same
 *  poses interpolates and predicts as the service's does (docs/pose.md). All zero from a sender
 *  of an older minor, whose POSE ends before it. */
typedef struct gk_svc_pose_motion {
  uint32_t flags;       /**< GK_SVC_MOTION_* bits. */
  uint32_t rates_known; /**< Bit (1 << gk_joint): that joint's angular rate is known (RATES). */
  /** Each joint's angular rate, body frame axes, rad/s (0 where not known). */
  float omega_body_rad_s[GK_JOINT_COUNT][3];
} gk_svc_pose_motion;

/** @brief Any message: `type` says which member of `body` is valid. */
typedef struct gk_svc_message {
  uint8_t major;    /**< Decoded: the packet's major. Ignored by encoders (they write ours). */
  uint8_t minor;    /**< Decoded: the packet's minor. Ignored by encoders. */
  gk_svc_type type; /**< Selects the body member. */
  union {
    gk_svc_hello hello;           /**< HELLO */
    gk_svc_request request;       /**< REQUEST */
    gk_svc_ping ping;             /**< PING, PONG */
    gk_svc_welcome welcome;       /**< WELCOME */
    gk_svc_refused refused;       /**< REFUSED */
    gk_frame frame;               /**< FRAME */
    gk_hand_pose pose;            /**< POSE */
    gk_svc_link_state link_state; /**< LINK_STATE */
    gk_svc_gap gap;               /**< GAP */
    gk_svc_event event;           /**< EVENT */
    gk_svc_reply reply;           /**< REPLY */
    gk_svc_bye bye;               /**< BYE */
  } body;
  gk_svc_pose_motion pose_motion; /**< POSE: the fields minor 2 appended (zero when older). */
} gk_svc_message;

/** @brief Why a frame was refused: for the log and for REFUSED/BYE texts. */
typedef struct gk_svc_error {
  gk_svc_result result; /**< The reason (negative). */
  uint8_t major;        /**< The packet's major, minor and type when the header was read. */
  uint8_t minor;
  uint8_t type;
  uint16_t op;       /**< REQUEST/REPLY operation when read, else 0. */
  uint32_t offset;   /**< Byte offset in the packet of the field at fault. */
  const char *field; /**< Static name of the field at fault, e.g. "FRAME.side"; "" if none. */
} gk_svc_error;

/** @} */

/** @defgroup svc_codec Encoding and parsing
 *  @{ */

/** @brief Name of a result, e.g. "GK_SVC_ERR_CRC"; "GK_SVC_ERR_UNRECOGNIZED" otherwise. */
const char *gk_svc_result_string(gk_svc_result result);
/** @brief Name of a message type, e.g. "FRAME"; "UNKNOWN" otherwise. */
const char *gk_svc_type_string(uint32_t type);
/** @brief Name of an operation, e.g. "CALIB_START"; "UNKNOWN" otherwise. */
const char *gk_svc_op_string(uint32_t op);
/** @brief Name of a refusal, e.g. "TOKEN"; "UNKNOWN" otherwise. */
const char *gk_svc_refusal_string(uint32_t reason);
/** @brief Name of an event kind, e.g. "CALIBRATION_SAVED"; "UNKNOWN" otherwise. */
const char *gk_svc_event_kind_string(uint32_t kind);

/** @brief Writes the packet bytes (header, payload; no CRC, no framing) of @p message.
 *  Validates every value as the decoder does (enums, strings, counts): what it writes, the
 *  decoder accepts. ::GK_SVC_MAX_PACKET_BYTES of capacity always suffice. */
gk_svc_result gk_svc_serialize(uint8_t *out, size_t capacity, size_t *out_len,
                               const gk_svc_message *message);

/** @brief Parses packet bytes (CRC checked and removed) for @p receiver. Fills @p out, or fails
 *  with the reason and, if @p error is not NULL, the field at fault. */
gk_svc_result gk_svc_parse(gk_svc_message *out, gk_svc_error *error, const uint8_t *bytes,
                           size_t len, gk_svc_role receiver);

/** @brief Serializes and frames @p message: the wire bytes of one frame. A buffer of
 *  ::GK_SVC_MAX_FRAME_BYTES always suffices. */
gk_svc_result gk_svc_encode(uint8_t *out, size_t capacity, size_t *out_len,
                            const gk_svc_message *message);

/** @brief gk_svc_encode() as minor @p minor (0 ..= ::GK_SVC_VERSION_MINOR, else
 *  ::GK_SVC_ERR_INVALID_ARGUMENT): the header says @p minor and the fields a later minor
 *  appended are left out, so that a peer which announced that minor gets exactly what it knows
 *  (the service answers each client in the minor of its HELLO; docs/service-protocol.md
 *  "Versioning"). */
gk_svc_result gk_svc_encode_as(uint8_t *out, size_t capacity, size_t *out_len,
                               const gk_svc_message *message, uint8_t minor);

/** @brief gk_svc_encode() of a FRAME, straight from the public struct (no gk_svc_message). */
gk_svc_result gk_svc_encode_frame(uint8_t *out, size_t capacity, size_t *out_len,
                                  const gk_frame *frame);

/** @brief gk_svc_encode() of a POSE, straight from the public struct (no gk_svc_message). */
gk_svc_result gk_svc_encode_pose(uint8_t *out, size_t capacity, size_t *out_len,
                                 const gk_hand_pose *pose);

/** @brief gk_svc_encode_pose() with minor 2's @p motion (NULL: all zero, no rates). */
gk_svc_result gk_svc_encode_pose_motion(uint8_t *out, size_t capacity, size_t *out_len,
                                        const gk_hand_pose *pose, const gk_svc_pose_motion *motion);

/** @brief Cuts @p text to fit @p capacity (NUL included) at a character boundary and replaces
 *  every byte that is not part of valid UTF-8 by '?': a text from elsewhere (an OS message, a
 *  path) that the encoder will then accept. */
void gk_svc_text_sanitize(char *text, size_t capacity);

/** @brief 1 if @p a and @p b (GK_SVC_TOKEN_BYTES each) are equal, else 0, in time that does not
 *  depend on where they differ. */
int gk_svc_token_equal(const uint8_t *a, const uint8_t *b);

/** @} */

/** @defgroup svc_decoder Streaming decoder
 *  @{ */

/** @brief Decoder counters; they only grow (until gk_svc_decoder_init()). */
typedef struct gk_svc_decoder_stats {
  uint64_t bytes_in;       /**< Bytes fed. */
  uint64_t messages;       /**< Messages delivered. */
  uint64_t refused;        /**< Frames refused (each of the counters below counts one). */
  uint64_t crc_errors;     /**< GK_SVC_ERR_CRC */
  uint64_t cobs_errors;    /**< GK_SVC_ERR_COBS */
  uint64_t too_long;       /**< GK_SVC_ERR_TOO_LONG */
  uint64_t unknown_types;  /**< GK_SVC_ERR_UNKNOWN_TYPE, GK_SVC_ERR_UNKNOWN_OP */
  uint64_t version_errors; /**< GK_SVC_ERR_VERSION */
  uint64_t invalid;        /**< LENGTH, ENUM, STRING, DIRECTION, FIELD */
  uint64_t bytes_skipped;  /**< Bytes of refused frames and before the first delimiter. */
  uint64_t empty_frames;   /**< Two delimiters in a row: harmless, not refused. */
} gk_svc_decoder_stats;

/** @brief A streaming decoder (about 17 KB). Only `stats` is for reading. */
typedef struct gk_svc_decoder {
  gk_svc_decoder_stats stats;              /**< Counters. */
  uint8_t role;                            /**< Private: a ::gk_svc_role. */
  uint8_t state;                           /**< Private: hunting / in frame / discarding. */
  uint32_t len;                            /**< Private: bytes in buf. */
  uint8_t buf[GK_SVC_MAX_FRAME_BYTES];     /**< Private: encoded bytes of a split frame. */
  uint8_t decoded[GK_SVC_MAX_FRAME_BYTES]; /**< Private: decoded bytes. */
} gk_svc_decoder;

/** @brief What gk_svc_decoder_next() found. */
typedef enum gk_svc_next {
  GK_SVC_NEXT_NONE = 0,    /**< The bytes ran out without a complete frame. */
  GK_SVC_NEXT_MESSAGE = 1, /**< A message is in `*out`. */
  GK_SVC_NEXT_REFUSED = 2, /**< A frame was refused; `*error` says why. */
  GK_SVC_NEXT_MAX_ENUM = 0x7FFFFFFF
} gk_svc_next;

/** @brief Resets @p decoder for @p receiver: counters zero, hunting for the first delimiter. */
void gk_svc_decoder_init(gk_svc_decoder *decoder, gk_svc_role receiver);

/**
 * @brief Consumes bytes from `*bytes` (advancing it, decreasing `*len`) up to the end of the next
 * frame. Returns ::GK_SVC_NEXT_MESSAGE with @p out filled, ::GK_SVC_NEXT_REFUSED with @p error
 * filled (bytes may remain in both cases: call again), or ::GK_SVC_NEXT_NONE when every byte was
 * consumed. A refused frame never disturbs the next: the decoder is in step at the next 0x00.
 * @p error may be NULL.
 */
gk_svc_next gk_svc_decoder_next(gk_svc_decoder *decoder, const uint8_t **bytes, size_t *len,
                                gk_svc_message *out, gk_svc_error *error);

/** @brief End of stream: a partial frame is dropped (counted as bytes_skipped); returns 1 if
 *  there was one (the peer closed in the middle of a message). */
int gk_svc_decoder_finish(gk_svc_decoder *decoder);

/** @} */

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* GK_PROTOCOL_GK_SERVICE_PROTO_H */
