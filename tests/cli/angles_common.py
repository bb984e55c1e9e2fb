# SPDX-License-Identifier: Apache-2.0
"""Reading the angles CSV (docs/formats.md "Angles CSV") in the CLI tests, from its documented
form only: t_s, then 27 `<side>_<dof>_deg` columns per side (left first), then one
`<side>_dof_valid` bit mask per side."""
import math
import re

from cli_common import check

DOF_COUNT = 27
ANGLE_COLUMN = re.compile(r"^(left|right)_([a-z0-9_]+)_deg$")


class AnglesCsv:
    def __init__(self, path):
        with open(path) as f:
            self.header = f.readline().rstrip("\n").split(",")
            self.rows = [line.rstrip("\n").split(",") for line in f]
        h = self.header
        check(h[0] == "t_s", f"{path}: first column t_s: {h[:2]}")
        self.sides = [s for s in ("left", "right") if f"{s}_dof_valid" in h]
        n = len(self.sides)
        check(len(h) == 1 + n * DOF_COUNT + n and n > 0,
              f"{path}: {len(h)} columns for sides {self.sides}")
        check(h[1 + n * DOF_COUNT:] == [f"{s}_dof_valid" for s in self.sides],
              f"{path}: validity columns last: {h[1 + n * DOF_COUNT:]}")
        self.names = h[1:1 + n * DOF_COUNT]
        for k, name in enumerate(self.names):
            m = ANGLE_COLUMN.match(name)
            check(m is not None and m.group(1) == self.sides[k // DOF_COUNT],
                  f"{path}: column {k + 2} {name!r} is <side>_<dof>_deg")
        check(len(set(self.names)) == len(self.names), f"{path}: unique column names")
        # The same DOF names on both sides.
        if n == 2:
            strip = [ANGLE_COLUMN.match(x).group(2) for x in self.names]
            check(strip[:DOF_COUNT] == strip[DOF_COUNT:], f"{path}: the sides' DOF names")
        self.dof_names = [ANGLE_COLUMN.match(x).group(2) for x in self.names[:DOF_COUNT]]
        self.t = []
        self.values = []  # per row, the angle values (floats)
        self.valid = []   # per row, per side, the bit mask
        for i, r in enumerate(self.rows):
            check(len(r) == len(h), f"{path}: row {i + 2} has {len(r)} fields, not {len(h)}")
            v = [float(x) for x in r]
            check(all(math.isfinite(x) for x in v), f"{path}: row {i + 2}: a number per cell")
            self.t.append(v[0])
            self.values.append(v[1:1 + n * DOF_COUNT])
            masks = v[1 + n * DOF_COUNT:]
            check(all(m == int(m) and 0 <= m < 2 ** DOF_COUNT for m in masks),
                  f"{path}: row {i + 2}: bit masks")
            self.valid.append([int(m) for m in masks])
        check(all(b > a for a, b in zip(self.t, self.t[1:])), f"{path}: t_s increases")

    def column(self, side, dof_name):
        k = self.sides.index(side) * DOF_COUNT + self.dof_names.index(dof_name)
        return [row[k] for row in self.values]

    def is_valid(self, i, side, dof):
        return bool(self.valid[i][self.sides.index(side)] >> dof & 1)
