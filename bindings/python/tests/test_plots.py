# SPDX-License-Identifier: Apache-2.0
"""The paper's figures: each experiment runs once per session on the simulated glove; the tests
check the numbers behind the figure and that a real PNG with a picture in it was written."""

import os
import struct
import zlib

import numpy as np
import pytest

import glovekit as gk
from glovekit import plots

FIGURE_DIR = os.environ.get("GLOVEKIT_FIGURE_DIR")


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    if FIGURE_DIR:
        os.makedirs(FIGURE_DIR, exist_ok=True)
        return FIGURE_DIR
    return str(tmp_path_factory.mktemp("figures"))


def read_png(path):
    """Width, height and the RGB pixels (0..255) of a PNG, checking its structure first: the
    signature, every chunk's CRC, IHDR first and IEND last."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG signature"
    pos, chunks = 8, []
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])
        assert zlib.crc32(kind + body) == crc, f"bad CRC in {kind!r}"
        chunks.append(kind)
        pos += 12 + length
    assert chunks[0] == b"IHDR" and chunks[-1] == b"IEND" and b"IDAT" in chunks
    width, height = struct.unpack(">II", data[16:24])
    import matplotlib.image
    pixels = matplotlib.image.imread(path)  # decodes it: a truncated IDAT fails here
    assert pixels.shape[:2] == (height, width)
    return width, height, np.round(pixels[:, :, :3] * 255.0).astype(int)


def assert_a_picture(path, min_width=400):
    assert os.path.isfile(path) and os.path.getsize(path) > 10_000
    width, height, rgb = read_png(path)
    assert width >= min_width and height >= 300
    # Not blank: many pixels differ from the background, and there is colour in it.
    background = np.median(rgb.reshape(-1, 3), axis=0)
    drawn = np.any(np.abs(rgb - background) > 30, axis=2)
    assert drawn.mean() > 0.02, f"only {100 * drawn.mean():.1f} % of the pixels are drawn"
    colourful = (rgb.max(axis=2) - rgb.min(axis=2)) > 60
    assert colourful.sum() > 500, "no coloured data in the figure"


@pytest.fixture(scope="module")
def clouds():
    statuses = []
    c = plots.collect_calibration_clouds(progress=statuses.append)
    assert statuses and statuses[-1].done
    return c


def test_figure4_calibration_makes_the_clouds_spheres(clouds, out_dir):
    assert clouds.report.ok
    for s in clouds.segments:
        assert len(clouds.raw_accel_m_s2[s]) >= 200
        assert len(clouds.calibrated_accel_m_s2[s]) >= 200
        assert len(clouds.raw_mag_uT[s]) >= 200 and len(clouds.calibrated_mag_uT[s]) >= 200
        raw_a, cal_a, raw_m, cal_m = clouds.deviations()[s]
        print(f"[figure] {s.name} sphere deviation: accel {100 * raw_a:.2f} % -> "
              f"{100 * cal_a:.2f} %, mag {100 * raw_m:.2f} % -> {100 * cal_m:.2f} %")
        # The simulator's errors (Table 1 size: scale ~5-8 %, biases, hard iron up to 80 uT)
        # put the raw clouds off the sphere; the calibration puts them on it.
        assert cal_a < 0.1 * raw_a and cal_a < 0.005
        assert cal_m < 0.1 * raw_m and cal_m < 0.02
        # Hard iron moves the raw magnetometer cloud's centre; the calibrated one is centred.
        raw_centre = np.linalg.norm(clouds.raw_mag_uT[s].mean(axis=0))
        assert raw_centre > 5.0
        d = clouds.details[s]
        assert d.result_kind == gk.CalibrationKind.SENSORS and d.accepted
        assert d.accel_residual < 0.01 and d.mag_residual < 0.02
        assert d.result_mag_coverage > 0.3
    path = plots.plot_calibration_clouds(clouds, os.path.join(out_dir, "figure4_calibration.png"))
    assert_a_picture(path)


def test_figure6_orientation_traces(out_dir):
    traces = plots.collect_orientation_traces()
    n = len(traces.t_s)
    assert traces.q_estimated.shape == traces.q_truth.shape == (n, 3, 4)
    assert traces.euler_estimated_deg.shape == (n, 3, 3)
    assert traces.t_s[-1] == pytest.approx((n - 1) * 0.01, abs=1e-6)
    rms = traces.angle_error_deg(skip_s=1.0)
    print(f"[figure] orientation RMS error vs truth (deg): {np.round(rms, 3).tolist()}")
    assert np.all(rms < 2.0)
    # The motion moves: the traces are not flat lines.
    assert np.ptp(traces.euler_truth_deg, axis=0).max() > 10.0
    path = plots.plot_orientation_traces(traces, os.path.join(out_dir, "figure6_orientation.png"))
    assert_a_picture(path)


def test_figure9_fingertip_trajectory(out_dir):
    trajectory = plots.collect_fingertip_trajectory()
    assert trajectory.estimated_m.shape == trajectory.truth_m.shape
    assert len(trajectory.t_s) >= 500
    rmse = trajectory.rmse_mm()
    print(f"[figure] right index fingertip RMSE: {rmse:.2f} mm over {len(trajectory.t_s)} poses")
    assert rmse < 8.0  # the C API's own pose test bound (tests/api/pose_test.cpp)
    assert np.ptp(trajectory.truth_m, axis=0).max() > 0.02  # the fingertip travels
    path = plots.plot_fingertip_trajectory(trajectory,
                                           os.path.join(out_dir, "figure9_fingertip.png"))
    assert_a_picture(path)


def test_a_blank_image_is_not_a_picture(tmp_path):
    # The PNG check itself must be able to fail.
    plt = plots._pyplot()
    fig = plt.figure(figsize=(6, 4))
    path = str(tmp_path / "blank.png")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    read_png(path)
    with pytest.raises(AssertionError):
        assert_a_picture(path)
