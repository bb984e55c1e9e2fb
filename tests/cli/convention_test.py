#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""glovekit --convention forward|anatomical (docs/joint-angles.md, docs/cli.md), through
`stream --pose`. Default sensor errors, an empty calibration directory.

  convention_test.py GLOVEKIT CASE
  bad_value: --convention sideways is refused before anything runs (exit 2), naming both choices.
  stream_anatomical: motion=calibration in real time; after the pose calibration the table names
      the angles anatomically and, in the rest pose that follows (arms hanging), reads the
      shoulder a few degrees from zero (forward reads -83 there).
"""
import os
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cli_common import check  # noqa: E402


def run(glovekit, args, timeout_s=60):
    with tempfile.TemporaryDirectory() as config:
        env = dict(os.environ, GLOVEKIT_CONFIG_DIR=config)
        p = subprocess.run([glovekit] + args, capture_output=True, text=True, env=env,
                           timeout=timeout_s)
        return p.returncode, p.stdout, p.stderr


def test_bad_value(glovekit):
    rc, out, err = run(glovekit, ["stream", "sim://?realtime=0&side=right", "--pose",
                                  "--frames", "10", "--convention", "sideways"])
    check(rc == 2, f"exit {rc}\n{err}")
    check("--convention: must be forward or anatomical (docs/joint-angles.md), got 'sideways'"
          in err, err)
    check("final statistics" not in out, out)


def test_stream_anatomical(glovekit):
    rc, out, err = run(glovekit, ["stream", "sim://?side=right&motion=calibration", "--pose",
                                  "--frames", "1200", "--convention", "anatomical"])
    check(rc == 0, f"exit {rc}\n{err}")
    tables = out.split("right pose of frame")
    check(len(tables) > 1, f"no pose table:\n{out[-2000:]}")
    last = tables[-1]
    check("shoulder_elevation" not in last, last)
    angles = {m.group(1): float(m.group(2)) for m in re.finditer(r"(\w+)=([+-]\d+)", last)}
    for name in ("shoulder_flexion", "shoulder_abduction", "shoulder_internal_rotation",
                 "forearm_pronation", "wrist_ulnar_deviation"):
        check(name in angles, f"{name} missing:\n{last}")
    # The rest pose: 6.9, 4.6 and 6.9 deg (forward -83, 4.6, -83).
    for name in ("shoulder_flexion", "shoulder_abduction", "shoulder_internal_rotation"):
        check(abs(angles[name]) < 15, f"{name} = {angles[name]} at rest:\n{last}")
    print("rest pose, anatomical: " + ", ".join(
        f"{n} {angles[n]:+.0f}" for n in ("shoulder_flexion", "shoulder_abduction",
                                          "shoulder_internal_rotation")))


if __name__ == "__main__":
    {"bad_value": test_bad_value, "stream_anatomical": test_stream_anatomical}[sys.argv[2]](
        sys.argv[1])
    print("ok")
