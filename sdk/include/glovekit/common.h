/* SPDX-License-Identifier: Apache-2.0 */
/**
 * @file common.h
 * @brief What every GloveKit public header shares: the export macro `GK_API` and ::gk_result.
 *
 * Included by glovekit.h and firmware.h (include glovekit.h, which includes them all). It includes
 * no other GloveKit header, so that the public headers include each other without a cycle
 * (tests/checks/includes.py). @since 0.10.0 (the declarations it holds keep their own @since: they
 * were in glovekit.h before).
 */
#ifndef GLOVEKIT_COMMON_H
#define GLOVEKIT_COMMON_H

#include <stdint.h>

/* GK_API, the export macro: not part of the documented API (docs/Doxyfile.in excludes it). Static
 * builds define GK_STATIC; the library's own sources define GK_BUILDING_LIBRARY. */
#if defined(GK_STATIC)
#define GK_API
#elif defined(_WIN32)
#if defined(GK_BUILDING_LIBRARY)
#define GK_API __declspec(dllexport)
#else
#define GK_API __declspec(dllimport)
#endif
#else
#define GK_API __attribute__((visibility("default")))
#endif

/** @addtogroup errors
 *  @{ */

/**
 * @brief Result of a call: ::GK_OK or a negative error code.
 *
 * Values are never renumbered; new codes are appended below the last one.
 * @since 0.1.0
 */
typedef enum gk_result {
  GK_OK = 0,                         /**< Success. */
  GK_ERROR_UNKNOWN = -1,             /**< An internal error without a more specific code. */
  GK_ERROR_INVALID_ARGUMENT = -2,    /**< An argument is null, out of range or malformed. */
  GK_ERROR_NOT_INITIALIZED = -3,     /**< gk_init() has not been called (or was undone). */
  GK_ERROR_NOT_FOUND = -4,           /**< A device, file or item does not exist. */
  GK_ERROR_IO = -5,                  /**< An operating-system I/O call failed. */
  GK_ERROR_TIMEOUT = -6,             /**< The wait ended before the event. */
  GK_ERROR_BUFFER_TOO_SMALL = -7,    /**< A caller's array or string is too short. */
  GK_ERROR_BAD_STATE = -8,           /**< The object is not in a state that allows the call. */
  GK_ERROR_PROTOCOL = -9,            /**< The peer broke the wire protocol. */
  GK_ERROR_CORRUPT_DATA = -10,       /**< A file or blob failed its checks. */
  GK_ERROR_OUT_OF_MEMORY = -11,      /**< An allocation failed. */
  GK_ERROR_DISCONNECTED = -12,       /**< The link to the device is gone. */
  GK_ERROR_PERMISSION_DENIED = -13,  /**< The OS refused access (see the message for the fix). */
  GK_ERROR_VERSION_MISMATCH = -14,   /**< A peer, file or struct is of an incompatible version. */
  GK_ERROR_CALIBRATION_FAILED = -15, /**< A calibration step was refused; the message says why. */
  GK_RESULT_MAX_ENUM = 0x7FFFFFFF    /**< Pins the enum to 32 bits. */
} gk_result;

/** @} */

#endif /* GLOVEKIT_COMMON_H */
