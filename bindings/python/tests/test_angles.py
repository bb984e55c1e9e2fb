# SPDX-License-Identifier: Apache-2.0
"""Joint angles in Python (glovekit.read_angles, Angles, glovekit.plots.plot_rom) against the angles
CSV the CLI writes of a simulated recording (default sensor errors): the same numbers, the C API's
names, pandas optional, the range-of-motion figure as PNG and SVG."""

import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import glovekit as gk
from glovekit import plots

CLI = os.environ.get("GLOVEKIT_CLI")
FIGURE_DIR = os.environ.get("GLOVEKIT_FIGURE_DIR")



def cli(*args):
    p = subprocess.run([CLI, *args], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, f"glovekit {' '.join(args)}: {p.returncode}\n{p.stderr}"
    return p.stdout


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    if not CLI:
        pytest.skip("GLOVEKIT_CLI (the glovekit binary) is not set")
    d = tmp_path_factory.mktemp("angles")
    rec = str(d / "rec.gkrec")
    cli("-q", "sim", "--duration", "14", "--seed", "6", "--record", rec)
    out = {"dir": d, "rec": rec}
    for convention in ("forward", "anatomical"):
        path = str(d / f"{convention}.csv")
        cli("-q", "export", rec, "--format", "angles", "--out", path, "--convention", convention)
        out[convention] = path
    return out


def read_csv_plain(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.mark.parametrize("convention", ["forward", "anatomical"])
def test_read_angles_gives_the_files_numbers(recording, convention):
    a = gk.read_angles(recording[convention])
    header, data = read_csv_plain(recording[convention])
    n_sides = len(a.sides)
    assert a.sides == [gk.Side.LEFT, gk.Side.RIGHT] and a.convention == convention
    assert a.values_deg.shape == (len(data), n_sides * gk.DOF_COUNT) == (len(a), len(a.names))
    assert a.names == header[1:1 + n_sides * gk.DOF_COUNT]
    # The names are the C API's: gk_dof_name / gk_dof_name_in, "<side>_<dof>_deg".
    names = gk.dof_names(convention)
    assert a.names[:gk.DOF_COUNT] == [f"left_{n}_deg" for n in names]
    assert a.names[gk.DOF_COUNT:] == [f"right_{n}_deg" for n in names]
    np.testing.assert_array_equal(a.t_s, data[:, 0])
    np.testing.assert_array_equal(a.values_deg, data[:, 1:1 + n_sides * gk.DOF_COUNT])
    masks = data[:, 1 + n_sides * gk.DOF_COUNT:].astype(int)
    for k in range(a.values_deg.shape[1]):
        side, dof = divmod(k, gk.DOF_COUNT)
        np.testing.assert_array_equal(a.valid[:, k], (masks[:, side] >> dof) & 1 == 1)
    assert a.valid.mean() > 0.9
    assert np.array_equal(a.column("right", names[3]), a.values_deg[:, gk.DOF_COUNT + 3])


def test_range_of_motion_is_the_clis(recording):
    a = gk.read_angles(recording["forward"])
    rom = a.range_of_motion()
    j = json.loads(cli("rom", recording["forward"], "--json"))
    got = {(r.side.name.lower(), r.name): r for r in rom}
    assert len(got) == 2 * gk.DOF_COUNT
    for side in j["sides"]:
        for d in side["dofs"]:
            r = got[(side["side"], d["dof"])]
            assert r.valid_frames == d["valid_frames"]
            assert r.min_deg == pytest.approx(d["min_deg"], abs=1e-9)
            assert r.max_deg == pytest.approx(d["max_deg"], abs=1e-9)
            assert r.t_min_s == pytest.approx(d["t_min_s"], abs=1e-9)
            assert r.t_max_s == pytest.approx(d["t_max_s"], abs=1e-9)
    typical = gk.typical_range_deg("forward")
    assert typical.shape == (gk.DOF_COUNT, 2) and np.all(typical[:, 0] < typical[:, 1])
    assert rom[3].typical_lo_deg == pytest.approx(typical[3, 0])


def test_to_dataframe_with_pandas(recording):
    pd = pytest.importorskip("pandas")
    a = gk.read_angles(recording["forward"])
    df = a.to_dataframe()
    assert isinstance(df, pd.DataFrame) and len(df) == len(a)
    assert df.index.name == "t_s"
    np.testing.assert_array_equal(df[a.names].to_numpy(), a.values_deg)
    assert df["right_elbow_flexion_valid"].dtype == bool


def test_works_without_pandas(recording, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas raises ImportError
    a = gk.read_angles(recording["forward"])
    assert a.values_deg.shape[1] == 2 * gk.DOF_COUNT
    with pytest.raises(ImportError, match="needs pandas"):
        a.to_dataframe()


def test_bad_files_are_refused(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,side,joint\n0,left,palm\n")
    with pytest.raises(ValueError, match="not that of an angles CSV"):
        gk.read_angles(str(bad))
    bad.write_text("x,y\n")
    with pytest.raises(ValueError, match="first column must be t_s"):
        gk.read_angles(str(bad))


def test_plot_rom_writes_png_and_svg(recording):
    from test_plots import assert_a_picture
    out = FIGURE_DIR or str(recording["dir"])
    os.makedirs(out, exist_ok=True)
    stem = os.path.join(out, "rom")
    a = gk.read_angles(recording["anatomical"])
    fig = plots.plot_rom(a, stem + ".png")
    assert_a_picture(stem + ".png", min_width=1200)
    svg = open(stem + ".svg").read()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    # One panel per finger and one for the arm, titled; the figure is returned for restyling.
    titles = [ax.get_title(loc="left") for ax in fig.axes]
    assert titles == ["Shoulder, elbow, wrist", "Thumb", "Index", "Middle", "Ring", "Little"]
    labels = [t.get_text().split("\n") for t in fig.axes[2].get_yticklabels()]
    assert [x[0] for x in labels] == ["MCP flexion", "MCP abduction", "PIP flexion",
                                      "DIP flexion"]
    typical = gk.typical_range_deg("anatomical")
    assert labels[2][1] == f"typical {typical[13, 0]:.0f}\u00b0 to {typical[13, 1]:.0f}\u00b0"
    # The red marks are what rom flags: the forward-pose hold's 90 deg internal rotation.
    flagged = [r for r in a.range_of_motion() if r.beyond_typical]
    assert fig.beyond_typical == bool(flagged) and any(
        r.name == "shoulder_internal_rotation" for r in flagged)
    fig.axes[0].set_title("restyled", loc="left")
    fig.savefig(stem + "_restyled.png")
    assert os.path.getsize(stem + "_restyled.png") > 10_000


@pytest.fixture(scope="module")
def solved_poses():
    """Poses the library solved (default sensor errors), in the anatomical convention."""
    uri = "sim://?realtime=0&side=right&seed=4&motion=calibration&frames=1400"
    poses = []
    with gk.open(uri) as device:
        device.angle_convention = "anatomical"
        device.on_pose(poses.append)  # every pose, however fast the simulator runs
        # Auto finish: the poses start right after the holds, not when a poll sees them done.
        device.calibration_start(gk.CalibrationKind.POSE, auto_finish=True)
        device.start()
        for _ in device.frames(gk.Side.RIGHT, timeout_s=5.0):  # until the simulation ends
            pass
        device.on_pose(None)
    assert len(poses) > 100
    return poses


def test_angles_from_the_joint_orientations_are_the_solvers(solved_poses):
    """gk_joint_angles_from_joints on a solved pose's joints gives that pose's own angles."""
    worst = 0.0
    for pose in solved_poses[::10]:
        for convention in ("anatomical", "forward"):
            angles, valid = gk.joint_angles_from_pose(pose, convention)
            if convention == "anatomical":
                worst = max(worst, float(np.max(np.abs(angles - pose.joint_angles_rad))))
                assert valid == pose.dof_valid or valid & pose.dof_valid == pose.dof_valid
    print(f"angles from joint orientations vs the solver's: largest difference "
          f"{np.degrees(worst):.5f} deg")
    assert np.degrees(worst) < 0.01


def test_angles_from_poses_is_a_table_in_degrees(solved_poses):
    a = gk.angles_from_poses(solved_poses, "anatomical")
    assert a.sides == [gk.Side.RIGHT] and len(a) == len(solved_poses)
    assert a.names[4] == "right_forearm_pronation_deg"
    np.testing.assert_allclose(a.values_deg[-1], np.degrees(solved_poses[-1].joint_angles_rad))
    assert np.all(np.diff(a.t_s) > 0)


def test_joint_angles_from_joints_refuses_bad_input(solved_poses):
    import ctypes
    lib = gk.capi.lib()
    joints = (gk.capi.gk_joint_pose * gk.JOINT_COUNT)()
    for j in range(gk.JOINT_COUNT):
        joints[j].orientation[:] = [1.0, 0.0, 0.0, 0.0]
    out = (ctypes.c_float * gk.DOF_COUNT)()
    ok = lib.gk_joint_angles_from_joints(1, 0, joints, out, None)
    assert ok == gk.Result.OK and np.allclose(out[:], 0.0, atol=1e-6)  # the forward pose
    out[:] = [7.0] * gk.DOF_COUNT
    for side, convention in ((2, 0), (-1, 0), (1, 2)):
        assert lib.gk_joint_angles_from_joints(side, convention, joints, out, None) == \
            gk.Result.ERROR_INVALID_ARGUMENT
    assert lib.gk_joint_angles_from_joints(1, 0, None, out, None) == \
        gk.Result.ERROR_INVALID_ARGUMENT
    joints[gk.Joint.INDEX_PROXIMAL].orientation[:] = [0.5, 0.0, 0.0, 0.0]
    assert lib.gk_joint_angles_from_joints(1, 0, joints, out, None) == \
        gk.Result.ERROR_INVALID_ARGUMENT
    assert "index_proximal" in gk.last_error_message()
    assert out[:] == [7.0] * gk.DOF_COUNT  # nothing written
