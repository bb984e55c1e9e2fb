# SPDX-License-Identifier: Apache-2.0
"""The drift check (issue 10 item 5): the ctypes layer against the header's description."""

import copy
import os
import shutil
import subprocess
import sys

import pytest

from glovekit import abi_check, capi


def test_the_binding_matches_the_header(abi_description):
    problems = abi_check.check(abi_description, capi.lib())
    assert problems == []


def test_the_description_covers_the_whole_api(abi_description):
    # Everything the binding declares is checked, and there is a lot of it: a description that
    # lost sections would pass vacuously.
    assert len(abi_description["functions"]) == len(capi.FUNCTIONS) >= 58
    assert len(abi_description["structs"]) == len(capi.STRUCTS) >= 21
    assert len(abi_description["enums"]) == len(capi.ENUMS) >= 14
    assert set(abi_description["callbacks"]) == set(capi.CALLBACKS)
    assert abi_description["constants"]["GK_UNITS_PER_SIDE"] == 18


def test_every_function_is_exported_with_its_prototype(abi_description):
    lib = capi.lib()
    for name, (restype, params) in capi.FUNCTIONS.items():
        fn = getattr(lib, name)
        assert fn.restype is restype, name
        assert list(fn.argtypes) == [t for _, t in params], name


def _remove_field(d):
    d["structs"]["gk_frame"]["fields"] = [f for f in d["structs"]["gk_frame"]["fields"]
                                         if f["name"] != "sequence"]


def _move_field(d):
    # What the compiler reports when radius_m and valid swap places in gk_joint_pose.
    fields = d["structs"]["gk_joint_pose"]["fields"]
    i = [f["name"] for f in fields].index("radius_m")
    fields[i], fields[i + 1] = fields[i + 1], fields[i]
    fields[i]["offset"], fields[i + 1]["offset"] = fields[i + 1]["offset"], fields[i]["offset"]


def _append_field(d):
    s = d["structs"]["gk_stats"]
    s["fields"].append({"name": "resyncs", "type": "uint64_t", "offset": s["size"], "size": 8})
    s["size"] += 8


def _widen_field(d):
    f = d["structs"]["gk_glove_info"]["fields"]
    f[[x["name"] for x in f].index("rate_hz")]["type"] = "double"


def _grow_array(d):
    f = d["structs"]["gk_calibration_unit_result"]["fields"]
    f[-1]["type"], f[-1]["size"] = "char[128]", 128


def _add_function(d):
    d["functions"]["gk_device_reboot"] = {"ret": "gk_result",
                                          "params": [{"name": "device", "type": "gk_device *"}]}


def _remove_function(d):
    del d["functions"]["gk_now_ns"]


def _add_parameter(d):
    d["functions"]["gk_device_start"]["params"].append({"name": "flags", "type": "uint32_t"})


def _change_parameter_type(d):
    d["functions"]["gk_device_wait_frame"]["params"][3]["type"] = "int32_t"


def _change_return_type(d):
    d["functions"]["gk_device_has_side"]["ret"] = "uint32_t"


def _change_enum_value(d):
    d["enums"]["gk_result"]["GK_ERROR_TIMEOUT"] = -16


def _add_enum_value(d):
    d["enums"]["gk_link_state"]["GK_LINK_STATE_SUSPENDED"] = 6


def _add_enum(d):
    d["enums"]["gk_haptics"] = {"GK_HAPTICS_OFF": 0}


def _change_constant(d):
    d["constants"]["GK_DOF_COUNT"] = 29


def _add_constant(d):
    d["constants"]["GK_MAX_DEVICES"] = 8


def _change_version(d):
    d["version"] = "0.13.0"


def _change_callback(d):
    d["callbacks"]["gk_frame_callback"]["params"].insert(1, "gk_side")


def _add_opaque(d):
    d["opaque"].append("gk_haptics")


def _unknown_type(d):
    d["functions"]["gk_now_ns"]["ret"] = "gk_time"


MUTATIONS = {
    "field removed": (_remove_field, "struct gk_frame: fields in C"),
    "field moved": (_move_field, "struct gk_joint_pose.radius_m: offset 32 in C, 28"),
    "field appended": (_append_field, "struct gk_stats: sizeof is 160 in C, 152"),
    "field type changed": (_widen_field, "struct gk_glove_info.rate_hz: C type 'double'"),
    "array grown": (_grow_array, "gk_calibration_unit_result.reason: size 128 in C, 96"),
    "function added": (_add_function, "function gk_device_reboot: missing in the binding"),
    "function removed": (_remove_function, "function gk_now_ns: in the binding but not"),
    "parameter added": (_add_parameter, "function gk_device_start: 2 parameters in C, 1"),
    "parameter type changed": (_change_parameter_type,
                               "function gk_device_wait_frame parameter 3 (timeout_ns)"),
    "return type changed": (_change_return_type, "function gk_device_has_side return"),
    "enum value changed": (_change_enum_value, "GK_ERROR_TIMEOUT is -16 in the header, -6"),
    "enum value added": (_add_enum_value, "GK_LINK_STATE_SUSPENDED missing in the binding"),
    "enum added": (_add_enum, "enum gk_haptics: missing in the binding"),
    "constant changed": (_change_constant, "constant GK_DOF_COUNT: header 29, binding 27"),
    "constant added": (_add_constant, "constant GK_MAX_DEVICES: missing in the binding"),
    "version changed": (_change_version, "version: header 0.13.0, binding 0.12.3"),
    "callback changed": (_change_callback, "callback gk_frame_callback: 4 parameters in C, 3"),
    "opaque handle added": (_add_opaque, "opaque handle gk_haptics: missing in the binding"),
    "unknown C type": (_unknown_type, "C type 'gk_time' has no ctypes mapping"),
}


@pytest.mark.parametrize("name", sorted(MUTATIONS))
def test_a_changed_header_fails_the_check(abi_description, name):
    mutate, expected = MUTATIONS[name]
    changed = copy.deepcopy(abi_description)
    mutate(changed)
    problems = abi_check.check(changed)
    assert problems, f"{name}: the checker did not notice"
    assert any(expected in p for p in problems), problems


def test_the_command_line_fails_on_a_difference(abi_description, tmp_path, capsys):
    changed = copy.deepcopy(abi_description)
    _remove_field(changed)
    path = tmp_path / "abi.json"
    import json
    path.write_text(json.dumps(changed))
    assert abi_check.main([str(path)]) == 1
    assert "struct gk_frame" in capsys.readouterr().out
    good = tmp_path / "good.json"
    good.write_text(json.dumps(abi_description))
    assert abi_check.main([str(good)]) == 0


def test_a_file_that_is_not_a_description_is_refused():
    problems = abi_check.check({"hello": 1})
    assert any("not a glovekit-abi.json" in p for p in problems)


REPO = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir,
                                    os.pardir, os.pardir))


def _tool(variable, *names):
    path = os.environ.get(variable) or next(filter(None, map(shutil.which, names)), None)
    if not path:
        pytest.skip(f"{variable} is not set and none of {names} is installed (ctest sets it)")
    return path


def test_an_edited_header_fails_the_check(tmp_path):
    # End to end, the way the build does it: an edited copy of the public header, described by
    # gk_abi.py with the build's compilers, must fail the binding's check at each edit.
    include = tmp_path / "include"
    shutil.copytree(os.path.join(REPO, "sdk", "include"), include)
    header = include / "glovekit" / "glovekit.h"
    text = header.read_text()
    edits = [
        ("  float accel_range_m_s2;", "  float accel_range_m_s2;\n  float mag_range_uT;"),
        ("  GK_LINK_STATE_ENDED = 4,", "  GK_LINK_STATE_ENDED = 7,"),
        ("GK_API int64_t gk_now_ns(void);",
         "GK_API int64_t gk_now_ns(void);\nGK_API gk_result gk_device_reboot(gk_device *device);"),
    ]
    for old, new in edits:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    header.write_text(text)
    out = tmp_path / "edited-abi.json"
    subprocess.run([sys.executable, os.path.join(REPO, "bindings", "abi", "gk_abi.py"),
                    "--include", str(include), "--out", str(out),
                    "--cc", _tool("GK_CC", "cc", "gcc"),
                    "--clang", _tool("GK_CLANG", "clang-14", "clang")],
                   check=True, capture_output=True, timeout=120)
    problems = abi_check.check(abi_check.load(str(out)))
    text = "\n".join(problems)
    assert "struct gk_glove_info: sizeof is 72 in C, 68 in the binding" in text
    assert "struct gk_glove_info: fields in C" in text
    assert "struct gk_glove_info.mag_range_uT: missing in the binding" in text
    assert "enum gk_link_state: GK_LINK_STATE_ENDED is 7 in the header, 4 in the binding" in text
    assert "function gk_device_reboot: missing in the binding" in text
    assert len(problems) == 5, problems  # nothing else differs
