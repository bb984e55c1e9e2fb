# SPDX-License-Identifier: Apache-2.0
"""Firmware images and update (firmware.h), thinly: signed .gkfw images, .dfu files, updates."""

import ctypes
import dataclasses

from . import capi
from ._core import GloveKitError, _text, call, encode, last_error_message
from .capi import FirmwareFailure, FirmwarePhase, Result


@dataclasses.dataclass
class FirmwareInfo:
    format_version: int
    hardware_id: int
    firmware_version: int
    load_address: int
    payload_length: int
    payload_sha256: bytes
    key_id: bytes
    signature_checked: bool
    failure: FirmwareFailure


@dataclasses.dataclass
class FirmwareReport:
    failure: FirmwareFailure
    device_touched: bool
    has_glove: bool
    glove_hardware_id: int
    glove_firmware_version: int
    image_firmware_version: int


class FirmwareError(GloveKitError):
    """A refused image or a failed update; ``info`` (verify) or ``report`` (update) says why."""

    def __init__(self, result, message, function, failure, info=None, report=None):
        super().__init__(result, message, function)
        self.failure = failure
        self.info = info
        self.report = report


def _require():
    if not capi.GK_HAS_FIRMWARE_UPDATE:
        raise OSError("this build of GloveKit has no firmware update (GK_HAS_FIRMWARE_UPDATE is "
                      "0 on Windows: libsodium and libusb are not in its build; "
                      "docs/firmware-update.md)")


def failure_string(failure):
    _require()
    return _text(capi.lib().gk_firmware_failure_string(int(failure)))


def keygen(secret_key_path, public_key_path):
    _require()
    call("gk_firmware_keygen", encode(secret_key_path), encode(public_key_path))


def pack(out_path, bin_path, firmware_version, hardware_id, load_address, secret_key_path):
    """Packs and signs a raw image; firmware_version packed (capi.make_version())."""
    _require()
    call("gk_firmware_pack", encode(out_path), encode(bin_path), int(firmware_version),
         int(hardware_id), int(load_address), encode(secret_key_path))


def _info(i):
    return FirmwareInfo(i.format_version, i.hardware_id, i.firmware_version, i.load_address,
                        i.payload_length, bytes(i.payload_sha256), bytes(i.key_id),
                        bool(i.signature_checked), FirmwareFailure(i.failure))


def verify(image_path, public_key_path=None):
    """Checks an image; public_key_path None: the vendor key, "": no signature check.
    Returns FirmwareInfo; raises FirmwareError (with .info) for a refused image."""
    _require()
    i = capi.gk_firmware_info.new()
    r = capi.lib().gk_firmware_verify(ctypes.byref(i), encode(image_path),
                                      encode(public_key_path))
    if r != Result.OK:
        info = _info(i)
        raise FirmwareError(r, last_error_message(), "gk_firmware_verify", info.failure,
                            info=info)
    return _info(i)


def write_dfu(dfu_path, image_path, public_key_path=None):
    _require()
    call("gk_firmware_write_dfu", encode(dfu_path), encode(image_path), encode(public_key_path))


def update(image_path, device_uri=None, public_key_path=None, allow_downgrade=False,
           expected_hardware_id=None, bootloader_wait_ms=0, progress=None):
    """Updates a glove (gk_firmware_update()). ``progress(phase: FirmwarePhase, done, total)``
    is called on this thread. Returns FirmwareReport; FirmwareError (with .report) on failure."""
    _require()
    uri_b, key_b = encode(device_uri), encode(public_key_path)  # alive during the call
    options = capi.gk_firmware_update_options.new(
        device_uri=uri_b, public_key_path=key_b, allow_downgrade=1 if allow_downgrade else 0,
        has_expected_hardware_id=0 if expected_hardware_id is None else 1,
        expected_hardware_id=0 if expected_hardware_id is None else int(expected_hardware_id),
        bootloader_wait_ms=int(bootloader_wait_ms))
    errors = []
    if progress is not None:
        def trampoline(phase, done, total, _payload):
            try:
                progress(FirmwarePhase(phase), int(done), int(total))
            except BaseException as e:  # noqa: BLE001 - re-raised after the call
                errors.append(e)
        cb = capi.gk_firmware_progress_callback(trampoline)  # alive until the call returns
        options.progress = cb
    report = capi.gk_firmware_report.new()
    r = capi.lib().gk_firmware_update(ctypes.byref(report), encode(image_path),
                                      ctypes.byref(options))
    message = last_error_message() if r != Result.OK else ""
    out = FirmwareReport(FirmwareFailure(report.failure), bool(report.device_touched),
                         bool(report.has_glove), report.glove_hardware_id,
                         report.glove_firmware_version, report.image_firmware_version)
    if errors:
        raise errors[0]
    if r != Result.OK:
        raise FirmwareError(r, message, "gk_firmware_update", out.failure, report=out)
    return out
