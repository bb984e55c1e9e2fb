# SPDX-License-Identifier: Apache-2.0
"""firmware.h through the binding: keys, signed images, .dfu files, a refused update."""

import pytest

import glovekit as gk
from glovekit import capi, firmware

SIM_HARDWARE_ID = 0x53494D01  # the simulated glove's DEVICE_INFO hardware id (docs)


@pytest.fixture
def signed_image(tmp_path):
    secret, public = tmp_path / "k.secret", tmp_path / "k.pub"
    firmware.keygen(str(secret), str(public))
    binary = tmp_path / "fw.bin"
    binary.write_bytes(bytes(range(256)) * 16)
    image = tmp_path / "fw.gkfw"
    firmware.pack(str(image), str(binary), capi.make_version(9, 1, 0), 0x1234, 0x08000000,
                  str(secret))
    return image, public, tmp_path


def test_pack_verify_and_write_dfu(signed_image):
    image, public, tmp = signed_image
    info = firmware.verify(str(image), str(public))
    assert info.signature_checked and info.failure == gk.FirmwareFailure.NONE
    assert info.hardware_id == 0x1234 and info.load_address == 0x08000000
    assert info.payload_length == 4096 and capi.version_parts(info.firmware_version) == (9, 1, 0)
    assert len(info.payload_sha256) == 32 and len(info.key_id) == 8
    dfu = tmp / "fw.dfu"
    firmware.write_dfu(str(dfu), str(image), str(public))
    assert dfu.read_bytes()[:5] == b"DfuSe"
    inspected = firmware.verify(str(image), "")  # no signature check: inspection only
    assert not inspected.signature_checked


def test_a_foreign_key_or_an_altered_image_is_refused(signed_image):
    image, public, tmp = signed_image
    other_secret, other_public = tmp / "o.secret", tmp / "o.pub"
    firmware.keygen(str(other_secret), str(other_public))
    with pytest.raises(firmware.FirmwareError) as e:
        firmware.verify(str(image), str(other_public))
    assert e.value.result == gk.Result.ERROR_CORRUPT_DATA
    assert e.value.failure == gk.FirmwareFailure.SIGNATURE
    data = bytearray(image.read_bytes())
    data[200] ^= 0xFF
    altered = tmp / "altered.gkfw"
    altered.write_bytes(bytes(data))
    with pytest.raises(firmware.FirmwareError) as e:
        firmware.verify(str(altered), str(public))
    assert e.value.failure in (gk.FirmwareFailure.HASH, gk.FirmwareFailure.SIGNATURE)
    assert firmware.failure_string(gk.FirmwareFailure.HASH) == "GK_FIRMWARE_FAILURE_HASH"
    with pytest.raises(gk.GloveKitError) as e:
        firmware.keygen(str(tmp / "same"), str(tmp / "same"))
    assert e.value.result == gk.Result.ERROR_INVALID_ARGUMENT


def test_an_update_for_other_hardware_never_touches_the_glove(signed_image):
    image, public, _ = signed_image
    phases = []
    with gk.Library():
        with pytest.raises(firmware.FirmwareError) as e:
            firmware.update(str(image), device_uri="sim://?side=right",
                            public_key_path=str(public),
                            progress=lambda phase, done, total: phases.append(phase))
    assert e.value.result == gk.Result.ERROR_VERSION_MISMATCH
    report = e.value.report
    assert report.failure == gk.FirmwareFailure.WRONG_HARDWARE
    assert not report.device_touched
    assert report.has_glove and report.glove_hardware_id == SIM_HARDWARE_ID
    assert gk.FirmwarePhase.ERASE not in phases


def test_keygen_never_replaces_a_key(tmp_path):
    # The C API itself refuses an existing name of either file (no check-then-write in the
    # caller), and writes neither file then.
    secret, public = tmp_path / "k.secret", tmp_path / "k.pub"
    firmware.keygen(str(secret), str(public))
    old_secret, old_public = secret.read_bytes(), public.read_bytes()
    with pytest.raises(gk.GloveKitError) as err:
        firmware.keygen(str(secret), str(tmp_path / "new.pub"))
    assert err.value.result == gk.Result.ERROR_INVALID_ARGUMENT and "never overwritten" in str(err.value)
    assert not (tmp_path / "new.pub").exists()
    with pytest.raises(gk.GloveKitError):
        firmware.keygen(str(tmp_path / "new.secret"), str(public))
    assert not (tmp_path / "new.secret").exists(), "no half pair is left"
    assert secret.read_bytes() == old_secret and public.read_bytes() == old_public
