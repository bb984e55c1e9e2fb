#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""glovekit stream --pose: the r key re-centres (docs/cli.md "stream --pose: re-centre"), keys read
from a pipe here. Default sensor errors throughout, an empty calibration directory.

  recenter_test.py GLOVEKIT CASE
  refused_without_pose: r before any pose calibration -> "re-centre refused: ... no pose
      calibration yet", and the stream goes on to its end (exit 0).
  after_the_pose_calibration: docs/cli.md's pipe example, as written there: motion=calibration in
      real time: the pose calibration finishes by itself after the two holds; r at 12 s, in the
      rest pose that follows (arms hanging, still) -> "re-centred: forward turned ... deg". Needs
      the pose calibration to find its holds on default sensor errors (issue 19 item 1).
"""
import os
import re
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cli_common import check  # noqa: E402


def stream_with_key(glovekit, uri, frames, key_at_s):
    with tempfile.TemporaryDirectory() as config:
        env = dict(os.environ, GLOVEKIT_CONFIG_DIR=config)
        p = subprocess.Popen([glovekit, "stream", uri, "--pose", "--frames", str(frames)],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env)
        time.sleep(key_at_s)
        p.stdin.write("r\n")
        p.stdin.flush()
        try:
            out, err = p.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            p.kill()
            out, err = p.communicate()
            sys.exit(f"FAILED: glovekit stream did not end\nstdout: {out[-3000:]}\nstderr: {err}")
        check(p.returncode == 0, f"exit {p.returncode}\nstdout: {out[-3000:]}\nstderr: {err}")
        return out


def main():
    glovekit, case = sys.argv[1], sys.argv[2]
    if case == "refused_without_pose":
        out = stream_with_key(glovekit, "sim://?side=right", 300, 0.5)
        check("re-centre refused: gk_device_recenter: no pose calibration yet" in out,
              "no refusal shown:\n" + out[-3000:])
        check("r: re-centre (face forward, arms hanging, 1 s still)" in out,
              "the key's help line is missing:\n" + out[-3000:])
        check("final statistics:" in out, "the stream did not go on to its end")
    elif case == "after_the_pose_calibration":
        doc = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs",
                           "cli.md")
        with open(doc, encoding="utf-8") as f:
            m = re.search(r'`\(sleep ([\d.]+); echo r; sleep [\d.]+\) \| glovekit stream "([^"]+)" '
                          r'--pose --frames (\d+)`', f.read())
        check(m is not None, "docs/cli.md has no re-centre pipe example")
        out = stream_with_key(glovekit, m.group(2), int(m.group(3)), float(m.group(1)))
        check("re-centred: forward turned " in out, "no re-centre shown:\n" + out[-3000:])
    else:
        sys.exit(f"unknown case {case}")
    print(f"{case}: ok")


if __name__ == "__main__":
    main()
