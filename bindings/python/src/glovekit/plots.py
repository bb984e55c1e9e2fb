# SPDX-License-Identifier: Apache-2.0
"""The paper's figures from the library, through the public API, written as PNGs.

Three experiments on the simulated glove (``sim://``), each split into a collector that
returns numpy arrays and a plotter that writes a PNG (matplotlib with the Agg backend, so no
display is needed):

- Figure 4, the calibration point clouds: accelerometer and magnetometer samples of a few units
  before (nominal datasheet scales: the simulator's scale, misalignment, bias and hard/soft iron
  errors are in them) and after the engine's own sensor calibration (paper eqs. 5-8), on the
  sphere. ``collect_calibration_clouds()``, ``plot_calibration_clouds()``.
- Figure 6, orientation traces: roll, pitch and yaw of units from the engine's fusion filter
  (eqs. 10-22) over time against the simulator's truth. ``collect_orientation_traces()``,
  ``plot_orientation_traces()``.
- Figure 9, a fingertip trajectory: the right index fingertip's position from the solved pose
  (eqs. 24-25) against the truth. ``collect_fingertip_trajectory()``,
  ``plot_fingertip_trajectory()``.

``sphere_deviation()`` is the number behind Figure 4: the RMS relative distance of samples from
the sphere of the field's norm.
"""

import dataclasses
import threading
import time

import numpy as np

from ._core import GloveKitError, quaternion_angle, quaternion_to_euler
from .capi import CalibrationKind, Joint, Result, Segment, Side, UnitFlag
from .device import Device
from .sim import Simulator

G_M_S2 = 9.80665
#: Rest for an accelerometer sample: the raw gyro below this norm (the guided calibration's own
#: rest gate is 9 deg/s, docs/sensor-calibration.md); eq. 3 holds only at rest.
REST_GYRO_RAD_S = np.deg2rad(9.0)
#: ... and the accelerometer's spread over the window below this (its noise at 100 Hz, 300
#: ug/sqrt(Hz) per axis, gives about 0.036 m/s^2).
REST_ACCEL_STD_M_S2 = 0.06
#: The rest window: 0.25 s at 100 Hz, the rest detector's window.
REST_WINDOW_FRAMES = 25


def _pyplot():
    import matplotlib
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    return plt


def sphere_deviation(samples, norm):
    """RMS of |v| / norm - 1 over samples (n, 3): 0 for points on the sphere of radius norm."""
    r = np.linalg.norm(np.asarray(samples, dtype=float), axis=1)
    return float(np.sqrt(np.mean((r / norm - 1.0) ** 2)))


def _wait(predicate, timeout_s, what):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise GloveKitError(Result.ERROR_TIMEOUT, f"{what} not within {timeout_s} s",
                                "glovekit.plots")
        time.sleep(0.005)


# --- Figure 4 ------------------------------------------------------------------------------------

@dataclasses.dataclass
class CalibrationClouds:
    """Per unit (keyed by Segment): samples before and after the sensor calibration."""
    segments: list
    raw_accel_m_s2: dict       # rest samples only, (n, 3)
    calibrated_accel_m_s2: dict
    raw_mag_uT: dict           # all samples, (n, 3)
    calibrated_mag_uT: dict
    field_norm_uT: dict        # the calibrated field's median norm: the mag sphere's radius
    details: dict              # UnitDetail of the finished run (residuals, coverage)
    report: object             # CalibrationReport

    def deviations(self):
        """{segment: (raw accel, calibrated accel, raw mag, calibrated mag)} sphere_deviation."""
        out = {}
        for s in self.segments:
            n = self.field_norm_uT[s]
            out[s] = (sphere_deviation(self.raw_accel_m_s2[s], G_M_S2),
                      sphere_deviation(self.calibrated_accel_m_s2[s], G_M_S2),
                      sphere_deviation(self.raw_mag_uT[s], n),
                      sphere_deviation(self.calibrated_mag_uT[s], n))
        return out


def _at_rest(gyro_rad_s, accel_m_s2, window=REST_WINDOW_FRAMES):
    """Samples taken at rest, where eq. 3 holds (the accelerometer measures gravity only): in
    the window of consecutive frames centred on the sample the gyro stays below the rest gate
    and the accelerometer's spread, sqrt(trace cov), below REST_ACCEL_STD_M_S2 (the rest
    detector of docs/sensor-calibration.md, with a tighter accelerometer gate)."""
    n = len(gyro_rad_s)
    rest = np.zeros(n, dtype=bool)
    if n < window:
        return rest
    from numpy.lib.stride_tricks import sliding_window_view
    gyro_max = sliding_window_view(np.linalg.norm(gyro_rad_s, axis=1), window).max(axis=1)
    accel_windows = sliding_window_view(np.asarray(accel_m_s2, float), window, axis=0)
    accel_std = np.sqrt(accel_windows.var(axis=2).sum(axis=1))
    half = window // 2
    rest[half:half + len(gyro_max)] = (gyro_max < REST_GYRO_RAD_S) & (
        accel_std < REST_ACCEL_STD_M_S2)
    return rest


def _uncalibrated(records, segments):
    return np.any(records["units"]["flags"][:, segments] & int(UnitFlag.UNCALIBRATED), axis=1)


def collect_calibration_clouds(
        uri="sim://?realtime=0&side=right&motion=sensor_calibration&seed=1&factory=0",
        side=Side.RIGHT, segments=(Segment.HAND, Segment.INDEX_DISTAL), progress=None,
        after_frames=1500, timeout_s=60.0):
    """Runs a sensor calibration (GK_CALIBRATION_SENSORS) on @p uri the way the CLI wizard does
    and keeps the samples of @p segments from every frame (Device.on_frame_records()): the
    frames until the run is done are raw (nominal scales, UNCALIBRATED); then the calibration
    is applied and the next @p after_frames frames of the same motion (the simulator repeats
    its hold sequence) are calibrated. ``progress(CalibrationStatus)`` is called while the run
    collects."""
    sel = [int(s) for s in segments]
    with Device(uri) as device:
        store = device.on_frame_records(side)
        device.calibration_start(CalibrationKind.SENSORS)
        device.start()
        deadline = time.monotonic() + timeout_s
        while True:
            st = device.calibration_status(side)
            if progress is not None:
                progress(st)
            if st.done:
                break
            if time.monotonic() > deadline:
                device.calibration_cancel()
                raise GloveKitError(Result.ERROR_TIMEOUT, "sensor calibration not done",
                                    "collect_calibration_clouds")
            time.sleep(0.01)
        report = device.calibration_finish()
        details = {Segment(s): device.calibration_unit_detail(side, s) for s in segments}
        first = device.wait_frame(side, timeout_s=timeout_s).index
        device.wait_frame(side, after_index=first + after_frames, timeout_s=timeout_s)
        device.stop()
        device.on_frame(None)
    records = store.records()
    records = records[records["index"] <= first + after_frames]
    before = records[_uncalibrated(records, sel)]
    after = records[~_uncalibrated(records, sel)]
    raw, cal = before, after
    clouds = CalibrationClouds([Segment(s) for s in segments], {}, {}, {}, {}, {}, details,
                               report)
    for s in clouds.segments:
        for rec, accel_out, mag_out in ((raw, clouds.raw_accel_m_s2, clouds.raw_mag_uT),
                                        (cal, clouds.calibrated_accel_m_s2,
                                         clouds.calibrated_mag_uT)):
            units = rec["units"][:, int(s)]
            rest = _at_rest(units["gyro_rad_s"], units["accel_m_s2"])
            accel_out[s] = units["accel_m_s2"][rest].astype(float)
            mag_out[s] = units["mag_uT"].astype(float)
        clouds.field_norm_uT[s] = float(np.median(np.linalg.norm(clouds.calibrated_mag_uT[s],
                                                                 axis=1)))
    return clouds


def _sphere(ax, radius):
    u, v = np.mgrid[0:2 * np.pi:24j, 0:np.pi:12j]
    ax.plot_wireframe(radius * np.cos(u) * np.sin(v), radius * np.sin(u) * np.sin(v),
                      radius * np.cos(v), color="0.8", linewidth=0.4)


def plot_calibration_clouds(clouds, path, max_points=600):
    """Figure 4: per unit, accelerometer and magnetometer samples, raw (blue) and calibrated
    (red), with the sphere of the field's norm. Writes a PNG to @p path and returns it."""
    plt = _pyplot()
    n = len(clouds.segments)
    fig = plt.figure(figsize=(9, 4.2 * n))
    dev = clouds.deviations()
    for row, s in enumerate(clouds.segments):
        for col, (raw, cal, radius, unit, label) in enumerate((
                (clouds.raw_accel_m_s2[s], clouds.calibrated_accel_m_s2[s], G_M_S2, "m/s²",
                 "accelerometer"),
                (clouds.raw_mag_uT[s], clouds.calibrated_mag_uT[s], clouds.field_norm_uT[s],
                 "µT", "magnetometer"))):
            ax = fig.add_subplot(n, 2, 2 * row + col + 1, projection="3d")
            _sphere(ax, radius)
            for data, color, name in ((raw, "tab:blue", "raw"), (cal, "tab:red", "calibrated")):
                step = max(1, len(data) // max_points)
                d = data[::step]
                ax.scatter(d[:, 0], d[:, 1], d[:, 2], s=2, color=color, label=name,
                           depthshade=False)
            raw_dev, cal_dev = dev[s][2 * col], dev[s][2 * col + 1]
            ax.set_title(f"{s.name.lower()} {label}\nsphere deviation {100 * raw_dev:.2f} % "
                         f"-> {100 * cal_dev:.2f} %", fontsize=9)
            ax.set_xlabel(f"x ({unit})", fontsize=8)
            ax.set_ylabel(f"y ({unit})", fontsize=8)
            ax.set_zlabel(f"z ({unit})", fontsize=8)
            ax.tick_params(labelsize=6)
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle("Sensor calibration (Fang et al. 2017, Figure 4): raw vs calibrated")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


# --- Figure 6 ------------------------------------------------------------------------------------

@dataclasses.dataclass
class OrientationTraces:
    segments: list
    t_s: np.ndarray              # (n,) time since the first frame
    q_estimated: np.ndarray      # (n, units, 4) q_world_from_imu from the engine
    q_truth: np.ndarray          # (n, units, 4) the simulator's truth
    euler_estimated_deg: np.ndarray  # (n, units, 3) roll, pitch, yaw
    euler_truth_deg: np.ndarray

    def angle_error_deg(self, skip_s=0.0):
        """Per unit, the RMS rotation angle between estimate and truth after @p skip_s."""
        keep = self.t_s >= skip_s
        err = np.rad2deg(quaternion_angle(self.q_estimated[keep], self.q_truth[keep]))
        return np.sqrt(np.mean(err ** 2, axis=0))  # NaN if a unit never became valid


def collect_orientation_traces(uri="sim://?realtime=0&side=right&errors=0&seed=3"
                                   "&motion=wrist_circles",
                               side=Side.RIGHT,
                               segments=(Segment.FOREARM, Segment.HAND,
                                         Segment.INDEX_PROXIMAL),
                               frames=1000, timeout_s=60.0):
    """The engine's fused orientation of @p segments for the first @p frames frames of @p uri,
    with the truth of the same frames from a Simulator on the same URI.

    The default URI has errors=0: the figure shows the filter itself on error-free sensors. On
    the default sensor errors without a sensor calibration the orientation is off by 37-91 deg
    (seed 3: uncalibrated magnetometers); calibrate the sensors first (docs/calibration.md)."""
    sel = [int(s) for s in segments]
    got = {}
    lock = threading.Lock()

    def keep(frame):
        if frame.side == side and frame.index <= frames:
            with lock:
                valid = frame.has_flag(UnitFlag.ORIENTATION_VALID)[sel]
                q = frame.q_world_from_imu[sel].astype(float)
                q[~valid] = np.nan  # not initialised yet: no orientation to draw
                got[frame.index] = (frame.device_time_us, q)

    with Device(uri) as device:
        device.on_frame(keep)
        device.start()
        _wait(lambda: len(got) >= frames, timeout_s, f"{frames} frames")
        device.stop()
        device.on_frame(None)
    indices = sorted(got)
    if indices != list(range(1, frames + 1)):
        raise GloveKitError(Result.ERROR_UNKNOWN, "frames missing from the callback",
                            "collect_orientation_traces")
    t_us = np.array([got[i][0] for i in indices], dtype=float)
    q_est = np.array([got[i][1] for i in indices], dtype=float)
    with Simulator(uri) as sim:
        sim.hello(side)
        q_true = np.array([t.q_world_from_imu[sel] for t in sim.truths(side, frames)],
                          dtype=float)
    # q and -q are one rotation: show the truth's sign for continuous traces.
    flip = np.nan_to_num(np.sum(q_est * q_true, axis=-1)) < 0
    q_est[flip] *= -1
    return OrientationTraces([Segment(s) for s in segments], (t_us - t_us[0]) * 1e-6, q_est,
                             q_true, np.rad2deg(quaternion_to_euler(q_est)),
                             np.rad2deg(quaternion_to_euler(q_true)))


def plot_orientation_traces(traces, path):
    """Figure 6: roll, pitch and yaw of each unit over time, estimate (solid) against the
    simulator's truth (dashed). Writes a PNG to @p path and returns it."""
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    rms = traces.angle_error_deg(skip_s=1.0)
    for a, (ax, name) in enumerate(zip(axes, ("roll", "pitch", "yaw"))):
        for u, s in enumerate(traces.segments):
            c = colors[u % len(colors)]
            ax.plot(traces.t_s, traces.euler_truth_deg[:, u, a], "--", color=c, linewidth=1.0)
            ax.plot(traces.t_s, traces.euler_estimated_deg[:, u, a], "-", color=c,
                    linewidth=0.8,
                    label=f"{s.name.lower()} (RMS {rms[u]:.2f}°)" if a == 0 else None)
        ax.set_ylabel(f"{name} (deg)")
        ax.grid(True, linewidth=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Unit orientations (Fang et al. 2017, Figure 6): estimate (solid) vs truth "
                 "(dashed)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


# --- Figure 9 ------------------------------------------------------------------------------------

@dataclasses.dataclass
class FingertipTrajectory:
    joint: Joint
    t_s: np.ndarray            # (n,) time since the first solved pose
    estimated_m: np.ndarray    # (n, 3) in the body frame
    truth_m: np.ndarray        # (n, 3)

    def rmse_mm(self):
        """Per-axis RMSE over the trajectory, mm (the measure of the API's pose tests)."""
        return float(np.sqrt(np.mean((self.estimated_m - self.truth_m) ** 2)) * 1000.0)


def collect_fingertip_trajectory(uri="sim://?realtime=0&side=right&seed=2",
                                 side=Side.RIGHT, joint=Joint.INDEX_TIP, poses=800,
                                 timeout_s=60.0):
    """A pose calibration (GK_CALIBRATION_POSE, finishing by itself), then the position of
    @p joint in the next @p poses solved poses, with the truth of the same frames."""
    got = {}
    lock = threading.Lock()
    j = int(joint)

    def keep(pose):
        if pose.side == side:
            with lock:
                if len(got) < poses:
                    got[pose.index] = (pose.device_time_us, pose.positions_m[j].copy())

    with Device(uri) as device:
        device.on_pose(keep)
        device.calibration_start(CalibrationKind.POSE, auto_finish=True)
        device.start()
        _wait(lambda: len(got) >= poses, timeout_s, f"{poses} poses")
        device.stop()
        device.on_pose(None)
    indices = sorted(got)
    with Simulator(uri) as sim:
        sim.hello(side)
        truth = {}
        wanted = set(indices)
        for index in range(1, indices[-1] + 1):
            t = sim.next_frame(side)[1]
            if index in wanted:
                truth[index] = t.positions_m[j]
    t_us = np.array([got[i][0] for i in indices], dtype=float)
    return FingertipTrajectory(Joint(joint), (t_us - t_us[0]) * 1e-6,
                               np.array([got[i][1] for i in indices], dtype=float),
                               np.array([truth[i] for i in indices], dtype=float))


def plot_fingertip_trajectory(trajectory, path):
    """Figure 9: the fingertip's x, y, z in the body frame over time, estimate (solid) against
    the truth (dashed), and its path in 3D. Writes a PNG to @p path and returns it."""
    plt = _pyplot()
    fig = plt.figure(figsize=(10, 6))
    est, tru = trajectory.estimated_m * 1000.0, trajectory.truth_m * 1000.0
    for a, name in enumerate("xyz"):
        ax = fig.add_subplot(3, 2, 2 * a + 1)
        ax.plot(trajectory.t_s, tru[:, a], "--", color="k", linewidth=1.0, label="truth")
        ax.plot(trajectory.t_s, est[:, a], "-", color="tab:red", linewidth=0.8,
                label="estimate")
        ax.set_ylabel(f"{name} (mm)")
        ax.grid(True, linewidth=0.3)
        if a == 0:
            ax.legend(fontsize=8)
    ax.set_xlabel("time (s)")
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    ax3.plot(tru[:, 0], tru[:, 1], tru[:, 2], "--", color="k", linewidth=1.0)
    ax3.plot(est[:, 0], est[:, 1], est[:, 2], "-", color="tab:red", linewidth=0.8)
    ax3.set_xlabel("x (mm)", fontsize=8)
    ax3.set_ylabel("y (mm)", fontsize=8)
    ax3.set_zlabel("z (mm)", fontsize=8)
    ax3.tick_params(labelsize=6)
    fig.suptitle(f"{trajectory.joint.name.lower()} position, body frame (Fang et al. 2017, "
                 f"Figure 9): RMSE {trajectory.rmse_mm():.2f} mm")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


# --- Range of motion (docs/cli.md "rom") ---------------------------------------------------------

#: The panels of plot_rom(): a title and the DOF indices it shows (gk_hand_pose order).
ROM_PANELS = (
    ("Shoulder, elbow, wrist", tuple(range(0, 7))),
    ("Thumb", tuple(range(7, 11))),
    ("Index", tuple(range(11, 15))),
    ("Middle", tuple(range(15, 19))),
    ("Ring", tuple(range(19, 23))),
    ("Little", tuple(range(23, 27))),
)
_FINGER_PREFIXES = ("thumb_", "index_", "middle_", "ring_", "little_")
_ACRONYMS = {"cmc": "CMC", "mcp": "MCP", "pip": "PIP", "dip": "DIP", "ip": "IP"}
_SIDE_COLOURS = {Side.LEFT: "#1f5fa8", Side.RIGHT: "#c8641a"}
_BEYOND_COLOUR = "#d11f1f"


def _rom_label(name):
    """"index_pip_flexion" -> "PIP flexion" (the panel names the finger); "elbow_flexion" ->
    "Elbow flexion"."""
    for prefix in _FINGER_PREFIXES:
        if name.startswith(prefix):
            name = name[len(prefix):]
            break
    words = [_ACRONYMS.get(w, w) for w in name.split("_")]
    if words[0] == words[0].lower():
        words[0] = words[0].capitalize()
    return " ".join(words)


def _deg_text(v):
    """"-12°"; never "-0°"."""
    r = round(v)
    return f"{r + 0:d}°" if r != 0 else "0°"


def plot_rom(angles, path=None, title=None, with_typical=True):
    """The range of motion as a clinician reads it: one panel per finger (thumb, index, middle,
    ring, little) plus one for the shoulder, elbow and wrist; per joint angle the measured
    min..max of each side as a bar over its typical range (shaded, gk_typical_range; the source
    is cited in docs/joint-angles.md), the part beyond the typical range in red, the numbers
    written next to the bar.

    ``angles``: a glovekit.Angles or the path of an angles CSV. ``path``: when given, the figure is
    saved as PATH.png and PATH.svg (an extension .png or .svg on PATH is dropped). Returns the
    matplotlib Figure, to be restyled or saved again."""
    from .angles import Angles, read_angles
    if not isinstance(angles, Angles):
        angles = read_angles(angles)
    plt = _pyplot()
    from matplotlib.patches import Patch
    from matplotlib.lines import Line2D
    rows = angles.range_of_motion(with_typical=with_typical)
    by_key = {(r.side, r.dof): r for r in rows}
    sides = angles.sides
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5),
                             gridspec_kw={"height_ratios": [7, 4.6]})
    bar_h = 0.32 if len(sides) == 2 else 0.45
    # Left above right, as the legend lists them.
    offsets = {s: ((len(sides) - 1) / 2 - i) * (bar_h + 0.04) for i, s in enumerate(sides)}
    beyond_any = False
    limits = []
    for ax, (panel, dofs) in zip(axes.flat, ROM_PANELS):
        labels = []
        lo_all, hi_all = [0.0], [0.0]
        for row_i, d in enumerate(dofs):
            y = len(dofs) - 1 - row_i  # first DOF on top
            name = by_key[(sides[0], d)].name
            r0 = by_key[(sides[0], d)]
            label = _rom_label(name)
            if with_typical:  # the typical range's numbers under the name
                label += (f"\ntypical {_deg_text(r0.typical_lo_deg)} to "
                          f"{_deg_text(r0.typical_hi_deg)}")
            labels.append((y, label))
            if with_typical:
                ax.barh(y, r0.typical_hi_deg - r0.typical_lo_deg, left=r0.typical_lo_deg,
                        height=0.86, color="#d9d9d9", edgecolor="#9a9a9a", linewidth=0.6,
                        zorder=1)
                lo_all.append(r0.typical_lo_deg)
                hi_all.append(r0.typical_hi_deg)
            for s in sides:
                r = by_key[(s, d)]
                yy = y + offsets[s]
                if r.valid_frames == 0:
                    ax.text(0, yy, "no valid frame", va="center", ha="left", fontsize=8,
                            color="#555555", zorder=4)
                    continue
                lo_all.append(r.min_deg)
                hi_all.append(r.max_deg)
                ax.barh(yy, max(r.range_deg, 0.4), left=r.min_deg, height=bar_h,
                        color=_SIDE_COLOURS[s], zorder=2)
                if with_typical and r.beyond_typical:  # as glovekit rom flags it (> 1 deg)
                    for a, b in ((r.min_deg, min(r.max_deg, r.typical_lo_deg)),
                                 (max(r.min_deg, r.typical_hi_deg), r.max_deg)):
                        if b > a:
                            beyond_any = True
                            ax.barh(yy, b - a, left=a, height=bar_h, color=_BEYOND_COLOUR,
                                    zorder=3)
                ax.text(r.max_deg, yy, f"  {_deg_text(r.min_deg)} to {_deg_text(r.max_deg)}",
                        va="center", ha="left", fontsize=8, zorder=4)
        limits.append((ax, panel, min(lo_all), max(hi_all)))
        ax.set_ylim(-0.6, len(dofs) - 0.4)
        ax.set_yticks([y for y, _ in labels])
        ax.set_yticklabels([t for _, t in labels], fontsize=9, linespacing=1.1)
        ax.axvline(0, color="#444444", linewidth=0.8, zorder=1.5)
        ax.set_title(panel, fontsize=11, fontweight="bold", loc="left")
        ax.set_xlabel("angle, deg", fontsize=9)
        ax.grid(axis="x", color="#eeeeee", zorder=0)
        ax.set_axisbelow(True)
        ax.tick_params(axis="x", labelsize=8)
    # One degree scale for the five finger panels, so that their bars compare at a glance; the arm
    # panel has its own (its ranges are several times larger). Room on the right for the numbers.
    fingers = [x for x in limits if x[1] != ROM_PANELS[0][0]]
    f_lo, f_hi = min(x[2] for x in fingers), max(x[3] for x in fingers)
    for ax, panel, lo, hi in limits:
        if panel != ROM_PANELS[0][0]:
            lo, hi = f_lo, f_hi
        span = hi - lo
        ax.set_xlim(lo - 0.04 * span - 5, hi + 0.22 * span + 10)
    handles = [Patch(color=_SIDE_COLOURS[s], label=f"{s.name.lower()}: measured min to max")
               for s in sides]
    if with_typical:
        handles.insert(0, Patch(facecolor="#d9d9d9", edgecolor="#9a9a9a",
                                label="typical adult range (AAOS)"))
        handles.append(Patch(color=_BEYOND_COLOUR, label="beyond the typical range"))
    handles.append(Line2D([0], [0], color="#444444", linewidth=0.8,
                          label=f"0 deg ({angles.convention} convention zero)"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=9,
               frameon=False)
    span_s = (angles.t_s[-1] - angles.t_s[0]) if len(angles) else 0.0
    fig.suptitle(title or f"Range of motion, {angles.convention} convention, degrees "
                 f"({len(angles)} frames, {span_s:.1f} s)", fontsize=13)
    fig.tight_layout(rect=(0, 0.05, 1, 0.96))
    fig.beyond_typical = beyond_any  # what the red marks say, for a caller or a test
    if path is not None:
        import os
        stem, ext = os.path.splitext(str(path))
        if ext.lower() not in (".png", ".svg"):
            stem = str(path)
        fig.savefig(stem + ".png", dpi=100)
        fig.savefig(stem + ".svg")
    return fig
