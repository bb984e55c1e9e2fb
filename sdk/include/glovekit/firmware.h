/* SPDX-License-Identifier: Apache-2.0 */
/**
 * @file firmware.h
 * @brief Firmware images and the firmware update of a glove (docs/firmware-update.md).
 *
 * Included by glovekit.h (include that); the conventions stated there hold here too. It includes
 * only common.h, never glovekit.h, so that the public headers form no include cycle. A firmware
 * image is a
 * `.gkfw` file (docs/formats.md ".gkfw firmware image"): header, the raw flash image, and an
 * Ed25519 signature over both. The library checks images against the vendor public key compiled
 * into it, or against a key file the caller names, and updates a glove over USB: it asks the
 * running firmware to reboot into the STM32 system bootloader (CMD_REBOOT_BOOTLOADER) and
 * programs it with the DfuSe protocol (ST AN3156) through libusb.
 *
 * Key files are text, one line each: `glovekit-ed25519-public-v1 HEX` (32 bytes) and
 * `glovekit-ed25519-secret-v1 HEX` (64 bytes, libsodium's seed followed by the public key).
 *
 * These functions need no gk_init() except gk_firmware_update() with a glove URI, which opens
 * the glove through the engine.
 */
#ifndef GLOVEKIT_FIRMWARE_H
#define GLOVEKIT_FIRMWARE_H

#include <glovekit/common.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** @defgroup firmware Firmware images and update
 *  Signed `.gkfw` images, `.dfu` files, and the update of a glove over USB DfuSe.
 *  @{ */

/** @brief Why an image was refused or an update failed (gk_firmware_info::failure,
 *  gk_firmware_report::failure). The command-line tool maps each to an exit code.
 *  @since 0.6.0 */
typedef enum gk_firmware_failure {
  GK_FIRMWARE_FAILURE_NONE = 0,           /**< No failure. */
  GK_FIRMWARE_FAILURE_MALFORMED = 1,      /**< Not a .gkfw, unknown format version, bad field,
                                               truncated or with trailing bytes. */
  GK_FIRMWARE_FAILURE_HASH = 2,           /**< The payload does not match the header's SHA-256. */
  GK_FIRMWARE_FAILURE_SIGNATURE = 3,      /**< The signature does not verify with the key. */
  GK_FIRMWARE_FAILURE_WRONG_HARDWARE = 4, /**< The image is for another board. */
  GK_FIRMWARE_FAILURE_DOWNGRADE = 5,      /**< Older than the glove's firmware, not allowed. */
  GK_FIRMWARE_FAILURE_DEVICE = 6,         /**< The glove cannot be opened or refused the reboot. */
  GK_FIRMWARE_FAILURE_NO_BOOTLOADER = 7,  /**< No DfuSe bootloader appeared on USB. */
  GK_FIRMWARE_FAILURE_TRANSFER = 8,       /**< A DfuSe transfer failed; the device stays in its
                                               bootloader and a new update (`dfu://`) completes it. */
  GK_FIRMWARE_FAILURE_VERIFY = 9,         /**< The flash read back differs from the image. */
  GK_FIRMWARE_FAILURE_IO = 10,            /**< A local file could not be read or written. */
  GK_FIRMWARE_FAILURE_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_firmware_failure;

/** @brief The header of a `.gkfw` image and the outcome of checking it.
 *  @since 0.6.0 */
typedef struct gk_firmware_info {
  uint32_t struct_size;       /**< sizeof(gk_firmware_info); set by GK_FIRMWARE_INFO_INIT. */
  uint32_t format_version;    /**< Container format version (1). */
  uint32_t hardware_id;       /**< The board the image is for (DEVICE_INFO hardware_id). */
  uint32_t firmware_version;  /**< Packed as GK_MAKE_VERSION(). */
  uint32_t load_address;      /**< Flash address of the payload's first byte. */
  uint32_t payload_length;    /**< Payload bytes. */
  uint8_t payload_sha256[32]; /**< SHA-256 of the payload, as the header states it. */
  uint8_t key_id[8];          /**< First 8 bytes of SHA-256 of the signer's public key. */
  int32_t signature_checked;  /**< 1 if the signature was checked and is good, else 0. */
  int32_t failure;            /**< A ::gk_firmware_failure; NONE for a good image. */
} gk_firmware_info;

/** Initialiser of ::gk_firmware_info. @since 0.6.0 */
#define GK_FIRMWARE_INFO_INIT \
  { (uint32_t)sizeof(gk_firmware_info), 0, 0, 0, 0, 0, {0}, {0}, 0, 0 }

/** @brief Update phases, reported to the progress callback. @since 0.6.0 */
typedef enum gk_firmware_phase {
  GK_FIRMWARE_PHASE_CHECK = 0,    /**< The image and the glove were checked. */
  GK_FIRMWARE_PHASE_REBOOT = 1,   /**< The glove ACKed the reboot; waiting for its bootloader. */
  GK_FIRMWARE_PHASE_ERASE = 2,    /**< Erasing the sectors the image covers (bytes). */
  GK_FIRMWARE_PHASE_DOWNLOAD = 3, /**< Writing the image (bytes). */
  GK_FIRMWARE_PHASE_VERIFY = 4,   /**< Reading it back and comparing (bytes). */
  GK_FIRMWARE_PHASE_LEAVE = 5,    /**< Done: the bootloader starts the new image. */
  GK_FIRMWARE_PHASE_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_firmware_phase;

/**
 * @brief Progress of gk_firmware_update(), called on the updating thread.
 * @param phase The phase.
 * @param done Bytes done in this phase (0 or 1 for CHECK, REBOOT and LEAVE).
 * @param total Bytes of this phase (1 for CHECK, REBOOT and LEAVE).
 * @param payload gk_firmware_update_options::progress_payload.
 * @since 0.6.0
 */
typedef void (*gk_firmware_progress_callback)(gk_firmware_phase phase, uint64_t done,
                                              uint64_t total, void *payload);

/** @brief Options of gk_firmware_update(). @since 0.6.0 */
typedef struct gk_firmware_update_options {
  uint32_t struct_size; /**< sizeof(gk_firmware_update_options); set by the _INIT macro. */
  /** Where to update: a glove URI (`serial://`, `hid://`, `sim://`: the glove is checked, then
   *  rebooted into its bootloader), or `dfu://` / `dfu://VID:PID` for a device already in its
   *  DfuSe bootloader (recovery after a failed update; needs expected_hardware_id). NULL:
   *  `dfu://`. */
  const char *device_uri;
  /** Public key file to check the image with; NULL: the vendor key compiled in. */
  const char *public_key_path;
  int32_t allow_downgrade; /**< Nonzero: accept an image older than the glove's firmware. */
  /** Nonzero: expected_hardware_id is set and must equal the image's (required for `dfu://`). */
  int32_t has_expected_hardware_id;
  uint32_t expected_hardware_id; /**< See has_expected_hardware_id. */
  /** Milliseconds to wait for the bootloader after the glove ACKed the reboot; 0: 10000. */
  uint32_t bootloader_wait_ms;
  gk_firmware_progress_callback progress; /**< May be NULL. */
  void *progress_payload;                 /**< Passed to progress. */
} gk_firmware_update_options;

/** Initialiser of ::gk_firmware_update_options. @since 0.6.0 */
#define GK_FIRMWARE_UPDATE_OPTIONS_INIT \
  { (uint32_t)sizeof(gk_firmware_update_options), NULL, NULL, 0, 0, 0, 0, NULL, NULL }

/** @brief What gk_firmware_update() did. @since 0.6.0 */
typedef struct gk_firmware_report {
  uint32_t struct_size; /**< sizeof(gk_firmware_report); set by GK_FIRMWARE_REPORT_INIT. */
  int32_t failure;      /**< A ::gk_firmware_failure; NONE after a good update. */
  /** 1 if any DfuSe request reached the device (its image area may be erased): 0 guarantees
   *  the flash is as it was. */
  int32_t device_touched;
  int32_t has_glove;          /**< 1 if the glove's hello was read (the fields below). */
  uint32_t glove_hardware_id; /**< The glove's hardware id. */
  /** The glove's firmware before the update, packed (saturated as gk_glove_info::firmware_version:
   *  a patch above 4095 reads as 4095; the downgrade rule compared the full version). */
  uint32_t glove_firmware_version;
  uint32_t image_firmware_version; /**< The image's version, packed. */
} gk_firmware_report;

/** Initialiser of ::gk_firmware_report. @since 0.6.0 */
#define GK_FIRMWARE_REPORT_INIT \
  { (uint32_t)sizeof(gk_firmware_report), 0, 0, 0, 0, 0, 0 }

/**
 * @brief 1 where the library has the functions below, 0 where it does not: the Windows build has
 *        no firmware update yet (libsodium and libusb are not packaged for its cross compiler;
 *        docs/firmware-update.md). The types above are declared everywhere; the functions only
 *        where they exist, so that code using them fails to compile, not to link or load.
 * @since 0.7.0
 */
#if defined(_WIN32)
#define GK_HAS_FIRMWARE_UPDATE 0
#else
#define GK_HAS_FIRMWARE_UPDATE 1
#endif

#if GK_HAS_FIRMWARE_UPDATE

/**
 * @brief Writes a new Ed25519 key pair: the secret key to @p secret_key_path (mode 0600, from
 *        its creation), the public key to @p public_key_path. Both files are new or neither is
 *        written: an existing file of either name (a file, a directory or a symlink) is never
 *        replaced, and the test is the atomic creation itself, not a check before it.
 * @param secret_key_path Path of the secret key file; must not exist.
 * @param public_key_path Path of the public key file; must not exist.
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT for NULL or equal paths, or a path that exists
 *         (0.7.0 replaced existing files); ::GK_ERROR_IO if a file cannot be written.
 * Thread safety: any thread.
 * @since 0.6.0
 */
GK_API gk_result gk_firmware_keygen(const char *secret_key_path, const char *public_key_path);

/**
 * @brief Packs and signs a raw flash image into a `.gkfw` image.
 * @param out_path The image file to write (written only on success).
 * @param bin_path The raw image (e.g. `glovekit-fw.bin`).
 * @param firmware_version Its version, packed with GK_MAKE_VERSION(); at most 255.255.4095 (a
 *        glove reports major and minor in 8 bits, so an image may not claim more).
 * @param hardware_id The board it is for.
 * @param load_address Its flash address (0x08000000 for the board image); it must lie in the
 *        image area 0x08000000-0x080BFFFF, word-aligned.
 * @param secret_key_path The signing key (gk_firmware_keygen()).
 * @return ::GK_OK; ::GK_ERROR_INVALID_ARGUMENT for NULL arguments, an empty image or one that does
 *         not fit the image area; ::GK_ERROR_NOT_FOUND for a missing file; ::GK_ERROR_CORRUPT_DATA
 *         for a malformed key file; ::GK_ERROR_IO for a file that cannot be read or written.
 * Thread safety: any thread.
 * @since 0.6.0
 */
GK_API gk_result gk_firmware_pack(const char *out_path, const char *bin_path,
                                  uint32_t firmware_version, uint32_t hardware_id,
                                  uint32_t load_address, const char *secret_key_path);

/**
 * @brief Reads a `.gkfw` image and checks its structure, its payload hash and, unless
 *        @p public_key_path is the empty string "", its signature.
 * @param info Receives the header and the outcome (also on a refusal, as far as it was read).
 * @param image_path The image.
 * @param public_key_path The key to check the signature with; NULL: the vendor key compiled in;
 *        "": do not check the signature (inspection only; signature_checked stays 0).
 * @return ::GK_OK for a good image; ::GK_ERROR_CORRUPT_DATA for a refused one (info->failure and
 *         the message say why); ::GK_ERROR_NOT_FOUND / ::GK_ERROR_IO for a file that cannot be
 *         read; ::GK_ERROR_INVALID_ARGUMENT for NULL arguments or a too-small struct_size.
 * Thread safety: any thread.
 * @since 0.6.0
 */
GK_API gk_result gk_firmware_verify(gk_firmware_info *info, const char *image_path,
                                    const char *public_key_path);

/**
 * @brief Writes the DfuSe file (`.dfu`, ST UM0391, with the DFU suffix and its CRC) of a verified
 *        image, for `dfu-util -D` or ST's tools.
 * @param dfu_path The file to write (written only on success).
 * @param image_path The `.gkfw` image.
 * @param public_key_path As for gk_firmware_verify(), but "" is not allowed: only verified
 *        images are converted.
 * @return As gk_firmware_verify(); ::GK_ERROR_IO if the output cannot be written.
 * Thread safety: any thread.
 * @since 0.6.0
 */
GK_API gk_result gk_firmware_write_dfu(const char *dfu_path, const char *image_path,
                                       const char *public_key_path);

/**
 * @brief Updates a glove's firmware: checks the image (structure, hash, signature), checks it
 *        against the glove (hardware id, no downgrade), reboots the glove into its bootloader,
 *        erases the sectors the image covers, writes it, reads it back, and starts it.
 *
 * Every refusal of the image (bad signature, wrong hardware id, truncated or altered image,
 * downgrade) happens before anything is sent to the bootloader: report->device_touched is 0 and
 * the glove's flash is unchanged. A failure after that leaves the device in its bootloader,
 * where a second update with `dfu://` completes it, or, after a power loss in the middle of the
 * transfer, with an incomplete image that never runs (its vector table is written last): it then
 * starts only in its bootloader (BOOT0 high). gk_last_error_message() says which state the glove
 * is in and what to do (docs/firmware-update.md, "If an update is interrupted").
 * @param report Receives what happened; may be NULL.
 * @param image_path The `.gkfw` image.
 * @param options Options; NULL for the defaults (GK_FIRMWARE_UPDATE_OPTIONS_INIT).
 * @return ::GK_OK; ::GK_ERROR_CORRUPT_DATA for a refused image; ::GK_ERROR_VERSION_MISMATCH for
 *         a wrong hardware id or a refused downgrade; ::GK_ERROR_NOT_INITIALIZED for a glove URI
 *         without gk_init(); ::GK_ERROR_NOT_FOUND when no bootloader appears; ::GK_ERROR_IO for a
 *         failed transfer or read-back; ::GK_ERROR_PROTOCOL when the glove cannot be opened or
 *         refuses to reboot.
 *         report->failure tells the kinds apart.
 * Thread safety: any thread; one update per device at a time.
 * @since 0.6.0
 */
GK_API gk_result gk_firmware_update(gk_firmware_report *report, const char *image_path,
                                    const gk_firmware_update_options *options);

/**
 * @brief The name of a ::gk_firmware_failure, e.g. "GK_FIRMWARE_FAILURE_SIGNATURE".
 * @param failure Any value; unknown values give "GK_FIRMWARE_FAILURE_UNRECOGNIZED".
 * @return A static string.
 * Thread safety: any thread.
 * @since 0.6.0
 */
GK_API const char *gk_firmware_failure_string(int32_t failure);

#endif /* GK_HAS_FIRMWARE_UPDATE */

/** @} */

#ifdef __cplusplus
}
#endif

#endif /* GLOVEKIT_FIRMWARE_H */
