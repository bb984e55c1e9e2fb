#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.angle_tables: docs/joint-angles.md's tables against the C API (through the Python
binding): every slot's name in both conventions ("Every angle"), its typical range
(gk_typical_range) and the default joint limits ("Default ranges", gk_device_get_joint_limit).

    angle_tables_test.py SOURCE_DIR        (GLOVEKIT_LIBRARY names the library)
"""
import math
import os
import re
import sys

failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def cells(line):
    return [c.strip() for c in line.strip().strip("|").split("|")]


def span(text):
    m = re.fullmatch(r"(-?\d+)\.\.(-?\d+)", text)
    return (float(m.group(1)), float(m.group(2))) if m else None


def main():
    source = sys.argv[1]
    sys.path.insert(0, os.path.join(source, "bindings", "python", "src"))
    import glovekit

    with open(os.path.join(source, "docs", "joint-angles.md"), encoding="utf-8") as f:
        text = f.read()
    every = text.split("## Every angle", 1)[1].split("\n## ", 1)[0]
    names = {"forward": glovekit.dof_names("forward"),
             "anatomical": glovekit.dof_names("anatomical")}
    want = {}  # (convention, slot) -> (name, (lo, hi))
    rows = [cells(line) for line in every.splitlines() if re.match(r"\| \d+ ", line)]
    for c in rows:
        if len(c) == 7:  # shoulder, elbow, wrist: both conventions
            slot = int(c[0])
            want[("anatomical", slot)] = (c[1].strip("`"), span(c[3]))
            want[("forward", slot)] = (c[4].strip("`"), span(c[6]))
        elif len(c) == 6 and c[1].startswith("`thumb"):
            slot = int(c[0])
            for conv in ("forward", "anatomical"):
                want[(conv, slot)] = (c[1].strip("`"), span(c[5]))
    finger_rows = [cells(line) for line in every.splitlines()
                   if re.match(r"\| \d+ \+ 4k ", line)]
    abduction = {cells(line)[0]: cells(line) for line in every.splitlines()
                 if re.match(r"\| (index|middle|ring|little) \|", line)}
    for k, finger in enumerate(("index", "middle", "ring", "little")):
        for c in finger_rows:
            slot = int(c[0].split()[0]) + 4 * k
            name = c[1].strip("`").replace("F_", finger + "_")
            for conv in ("forward", "anatomical"):
                rng = span(c[5])
                if rng is None and finger in abduction:
                    a = abduction[finger]
                    rng = span(a[2] if conv == "anatomical" else a[4])
                want[(conv, slot)] = (name, rng)
    if len(want) != 54:
        fail("docs/joint-angles.md \"Every angle\": %d of 54 slots read" % len(want))
    for (conv, slot), (name, rng) in sorted(want.items()):
        if names[conv][slot] != name:
            fail("%s slot %d: the C API names it %s, the doc %s" %
                 (conv, slot, names[conv][slot], name))
        lo, hi = (math.degrees(v) for v in glovekit.typical_range(slot, conv))
        if rng is None or abs(lo - rng[0]) > 0.01 or abs(hi - rng[1]) > 0.01:
            fail("%s %s: typical range %.2f..%.2f deg, the doc %s" % (conv, name, lo, hi, rng))

    defaults = text.split("### Default ranges", 1)[1].split("\n####", 1)[0]
    rows = re.findall(r"^\| (\*?[a-z]*\*?[a-z_]+) \| (-?\d+) \.\. (-?\d+)", defaults, re.M)
    checked = 0
    with glovekit.open("sim://?realtime=0&side=right") as device:
        for name, lo_doc, hi_doc in rows:
            pattern = name.replace("*finger*", "(index|middle|ring|little)")
            for slot, n in enumerate(names["forward"]):
                if not re.fullmatch(pattern, n):
                    continue
                lo, hi = (math.degrees(v) for v in device.joint_limit(slot))
                checked += 1
                if abs(lo - float(lo_doc)) > 0.01 or abs(hi - float(hi_doc)) > 0.01:
                    fail("default limit of %s: %.2f..%.2f deg, the doc %s..%s" %
                         (n, lo, hi, lo_doc, hi_doc))
    if checked != 27:
        fail("\"Default ranges\": %d of 27 slots checked" % checked)
    if failures:
        print("%d failure(s)" % len(failures))
        sys.exit(1)
    print("angle tables: 54 names and typical ranges, 27 default limits as documented")


if __name__ == "__main__":
    main()
