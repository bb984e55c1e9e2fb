# SPDX-License-Identifier: Apache-2.0
"""Joint angles as numpy arrays with names, and their range of motion.

The angles CSV (docs/formats.md "Angles CSV") is what ``glovekit export REC --format angles`` and
``glovekit solve REC --angles-out FILE`` write: one row per frame, ``t_s``, then one column per
side and joint angle in degrees (``right_elbow_flexion_deg``), then one validity bit mask per side
(``right_dof_valid``). ``read_angles(path)`` reads it into an :class:`Angles`::

    a = glovekit.read_angles("a.csv")
    a.t_s            # (N,) seconds
    a.names          # K column names, "right_index_pip_flexion_deg", ...
    a.values_deg     # (N, K) degrees
    a.valid          # (N, K) bool: the angle rests on two measured segments in that frame
    a.to_dataframe() # pandas.DataFrame indexed by t_s (pandas is optional)
    a.range_of_motion()  # per side and angle: min, max, range, the time of each extreme

The numbers are the CLI's (the same file), and the names are checked against the C API's DOF
names (glovekit.dof_names(convention): gk_dof_name_in), never a copy: a file whose header the library would not
write is refused. :func:`angles_from_poses` makes the same table from poses the binding solved
(``Device.poses()``).
"""

import dataclasses

import numpy as np

from . import capi
from ._core import angle_convention, call, dof_names, typical_range

CONVENTIONS = ("forward", "anatomical")
_DEG_SUFFIX = "_deg"
_VALID_SUFFIX = "_dof_valid"
_SIDE_NAMES = {capi.Side.LEFT: "left", capi.Side.RIGHT: "right"}


#: An angle is beyond its typical range when it passes an end by more than this, as glovekit rom
#: flags it: the accuracy the solver is held to (joint orientation RMSE <= 1 deg).
BEYOND_MARGIN_DEG = 1.0


def typical_range_deg(convention="forward"):
    """(GK_DOF_COUNT, 2) typical adult active range of motion (lower, upper) in degrees, per DOF,
    from the C API (gk_typical_range; docs/joint-angles.md cites the source)."""
    return np.rad2deg([typical_range(d, convention) for d in range(capi.GK_DOF_COUNT)])


def _header(sides, convention):
    names = dof_names(convention)
    cols = ["t_s"]
    for s in sides:
        cols += [f"{_SIDE_NAMES[s]}_{n}{_DEG_SUFFIX}" for n in names]
    cols += [f"{_SIDE_NAMES[s]}{_VALID_SUFFIX}" for s in sides]
    return cols


@dataclasses.dataclass
class RomRow:
    """The range of one angle of one side over the frames where it is valid, degrees."""
    side: capi.Side
    dof: int
    name: str
    valid_frames: int
    min_deg: float
    t_min_s: float
    max_deg: float
    t_max_s: float
    typical_lo_deg: float = float("nan")
    typical_hi_deg: float = float("nan")

    @property
    def range_deg(self):
        return self.max_deg - self.min_deg

    @property
    def beyond_typical(self):
        """True when the measured min or max lies outside the typical range by more than
        BEYOND_MARGIN_DEG (as glovekit rom flags it)."""
        return bool(self.min_deg < self.typical_lo_deg - BEYOND_MARGIN_DEG or
                    self.max_deg > self.typical_hi_deg + BEYOND_MARGIN_DEG)


class Angles:
    """Joint angles of one or both sides, one row per frame (see the module's doc).

    ``values_deg[:, k]`` is the angle named ``names[k]``; ``sides[k // GK_DOF_COUNT]`` and
    ``dofs[k]`` say which side and DOF it is."""

    def __init__(self, t_s, sides, convention, values_deg, valid):
        self.t_s = np.asarray(t_s, dtype=float)
        self.sides = [capi.Side(s) for s in sides]
        self.convention = convention
        self.values_deg = np.asarray(values_deg, dtype=float)
        self.valid = np.asarray(valid, dtype=bool)
        self.names = _header(self.sides, convention)[1:1 + len(self.sides) * capi.GK_DOF_COUNT]
        self.dofs = np.tile(np.arange(capi.GK_DOF_COUNT), len(self.sides))
        n, k = len(self.t_s), len(self.names)
        if self.values_deg.shape != (n, k) or self.valid.shape != (n, k):
            raise ValueError(f"values_deg and valid must be ({n}, {k})")

    def __len__(self):
        return len(self.t_s)

    def __repr__(self):
        sides = "+".join(_SIDE_NAMES[s] for s in self.sides)
        return (f"<glovekit.Angles {len(self)} frames, {sides}, {self.convention} convention, "
                f"{len(self.names)} angles, deg>")

    def column(self, side, dof):
        """The angle of ``side`` (capi.Side or "left"/"right") named ``dof`` (a name in this
        convention, or an index), degrees, (N,)."""
        side = capi.Side[side.upper()] if isinstance(side, str) else capi.Side(side)
        if side not in self.sides:
            raise KeyError(f"no {_SIDE_NAMES[side]} side")
        if isinstance(dof, str):
            dof = dof_names(self.convention).index(dof)
        return self.values_deg[:, self.sides.index(side) * capi.GK_DOF_COUNT + int(dof)]

    def to_dataframe(self):
        """A pandas.DataFrame indexed by t_s with one column per angle (``names``) and a boolean
        ``<name>_valid`` column per angle. Needs pandas (python3-pandas)."""
        try:
            import pandas as pd
        except ImportError as e:
            raise ImportError("Angles.to_dataframe() needs pandas (apt-get install "
                              "python3-pandas); values_deg and names hold the same data") from e
        frame = pd.DataFrame(self.values_deg, columns=self.names,
                             index=pd.Index(self.t_s, name="t_s"))
        for k, name in enumerate(self.names):
            frame[name[: -len(_DEG_SUFFIX)] + "_valid"] = self.valid[:, k]
        return frame

    def range_of_motion(self, with_typical=True):
        """Per side and angle, a :class:`RomRow`: min, max and the first time of each over the
        frames where the angle is valid (as ``glovekit rom`` does); NaN where it never is. With
        ``with_typical``, the typical range of the C API (gk_typical_range) as well."""
        typical = typical_range_deg(self.convention) if with_typical else None
        names = dof_names(self.convention)
        rows = []
        for k, name in enumerate(self.names):
            side = self.sides[k // capi.GK_DOF_COUNT]
            d = int(self.dofs[k])
            ok = self.valid[:, k]
            row = RomRow(side, d, names[d], int(ok.sum()), float("nan"), float("nan"),
                         float("nan"), float("nan"))
            if ok.any():
                v = np.where(ok, self.values_deg[:, k], np.nan)
                i_min, i_max = int(np.nanargmin(v)), int(np.nanargmax(v))  # first occurrence
                row.min_deg, row.t_min_s = float(v[i_min]), float(self.t_s[i_min])
                row.max_deg, row.t_max_s = float(v[i_max]), float(self.t_s[i_max])
            if typical is not None:
                row.typical_lo_deg, row.typical_hi_deg = (float(x) for x in typical[d])
            rows.append(row)
        return rows


def read_angles(path):
    """Reads an angles CSV (``glovekit export --format angles``, ``glovekit solve
    --angles-out``) into an :class:`Angles`. Raises ValueError naming the line or column when the
    file is not one (its header must be exactly what the library's names make)."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().rstrip("\r\n").split(",")
    header = [h.strip() for h in header]
    if len(header) < 2 or header[0] != "t_s":
        raise ValueError(f"{path}:1: not an angles CSV (its first column must be t_s)")
    found = None
    for convention in CONVENTIONS:
        for sides in ([capi.Side.LEFT, capi.Side.RIGHT], [capi.Side.LEFT], [capi.Side.RIGHT]):
            if _header(sides, convention) == header:
                found = (convention, sides)
                break
        if found:
            break
    if found is None:
        raise ValueError(f"{path}:1: the header is not that of an angles CSV of this library "
                         "(docs/formats.md \"Angles CSV\")")
    convention, sides = found
    k = len(sides) * capi.GK_DOF_COUNT
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as e:
        raise ValueError(f"{path}: a row is not {len(header)} numbers: {e}") from None
    if data.shape[0] == 0:
        raise ValueError(f"{path}: no rows after the header")
    if data.shape[1] != len(header) or not np.all(np.isfinite(data)):
        raise ValueError(f"{path}: every row must hold {len(header)} finite numbers")
    masks = data[:, 1 + k:].astype(np.int64)
    bits = 1 << np.arange(capi.GK_DOF_COUNT, dtype=np.int64)
    valid = np.concatenate([(masks[:, [s]] & bits) != 0 for s in range(len(sides))], axis=1)
    return Angles(data[:, 0], sides, convention, data[:, 1:1 + k], valid)


def joint_angles_from_pose(pose, convention="forward"):
    """The joint angles (rad, (GK_DOF_COUNT,)) and the validity bit mask of a
    :class:`glovekit.Pose` computed from its joint orientations alone
    (gk_joint_angles_from_joints: each segment relative to its parent projected onto the joint's
    axes), in ``convention``. For a pose the library solved these are its own joint_angles_rad
    (in that convention) within float precision."""
    import ctypes
    joints = (capi.gk_joint_pose * capi.GK_JOINT_COUNT)()
    for j in range(capi.GK_JOINT_COUNT):
        joints[j].orientation[:] = [float(x) for x in pose.orientations[j]]
        joints[j].position_m[:] = [float(x) for x in pose.positions_m[j]]
        joints[j].valid = 1 if pose.valid[j] else 0
    out = (ctypes.c_float * capi.GK_DOF_COUNT)()
    valid = ctypes.c_uint32(0)
    call("gk_joint_angles_from_joints", int(pose.side), int(angle_convention(convention)), joints,
         out, ctypes.byref(valid))
    return np.array(out[:], dtype=float), int(valid.value)


def angles_from_poses(poses, convention="forward"):
    """An :class:`Angles` from a list of :class:`glovekit.Pose` (one or both sides, the angles in
    the device's convention ``convention``), one row per frame index both sides have; t_s from
    the first side's t_ns."""
    by_side = {}
    for p in poses:
        by_side.setdefault(p.side, {})[p.index] = p
    sides = [s for s in (capi.Side.LEFT, capi.Side.RIGHT) if s in by_side]
    if not sides:
        raise ValueError("no poses")
    indices = sorted(set.intersection(*(set(by_side[s]) for s in sides)))
    first = by_side[sides[0]]
    t0 = first[indices[0]].t_ns if indices else 0
    t_s = np.array([(first[i].t_ns - t0) * 1e-9 for i in indices])
    values = np.array([np.concatenate([np.rad2deg(by_side[s][i].joint_angles_rad) for s in sides])
                       for i in indices]).reshape(len(indices), -1)
    bits = 1 << np.arange(capi.GK_DOF_COUNT)
    valid = np.array([np.concatenate([(by_side[s][i].dof_valid & bits) != 0 for s in sides])
                      for i in indices]).reshape(len(indices), -1)
    return Angles(t_s, sides, convention, values, valid)
