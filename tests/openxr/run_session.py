#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Runs the OpenXR hello sample for a session under Khronos' core validation layer and judges it.

The loader's environment (runtime, layer paths, enabled layers) comes from the caller (the ctest
ENVIRONMENT of tests/openxr/CMakeLists.txt). The validation layer writes its messages as text to a
file of our own (XR_CORE_VALIDATION_FILE_NAME); any VALID_ERROR or VALID_WARNING fails the run, as
do a failed sample and a hand that never had poses. The figures it prints are the issue's target
"no validation error over a 60 s session" when run with --seconds 60:

    python3 tests/openxr/run_session.py --sample build/dev/samples/openxr/gk_openxr_hello --seconds 60
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile
import time


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sample", required=True, help="the gk_openxr_hello program")
    parser.add_argument("--seconds", type=float, default=3.0, help="session length (s)")
    parser.add_argument("--calibrate", metavar="PROGRAM",
                        help="gk_openxr_store_calibration: store a pose calibration first, so that "
                        "the hands are active from the start (else the layer calibrates, which "
                        "takes the simulator's script about 9 s)")
    parser.add_argument("--glovekitd", metavar="PROGRAM",
                        help="run the gloves in this glovekitd (sim://, the stored calibration) "
                        "and point the layer at it (GLOVEKIT_OPENXR_URI=service://): the hands "
                        "come through a service:// client's pose history")
    parser.add_argument("--aim", action="store_true",
                        help="the sample also asks XR_FB_hand_tracking_aim's "
                        "XrHandTrackingAimStateFB (Debian's core validation layer 1.0.20 reports "
                        "it as an invalid structure in XrHandJointLocationsEXT's next chain: "
                        "docs/openxr.md)")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="gk-openxr-") as tmp:
        log = os.path.join(tmp, "validation.txt")
        env = dict(os.environ)
        env["XR_CORE_VALIDATION_EXPORT_TYPE"] = "text"
        env["XR_CORE_VALIDATION_FILE_NAME"] = log
        # A fresh calibration store, never the user's.
        env["GLOVEKIT_CONFIG_DIR"] = os.path.join(tmp, "config")
        os.mkdir(env["GLOVEKIT_CONFIG_DIR"])
        seconds = args.seconds
        if args.calibrate:
            subprocess.run([args.calibrate, env["GLOVEKIT_CONFIG_DIR"]], env=env, check=True,
                           timeout=120)
        else:
            seconds += 9.0  # the layer's own pose calibration on the simulator's script
        service = None
        if args.glovekitd:
            socket = os.path.join(tmp, "service.sock")
            ready = os.path.join(tmp, "ready")
            service = subprocess.Popen([args.glovekitd, "--foreground", "--device", "sim://",
                                        "--socket", socket, "--ready-file", ready,
                                        "--log-level", "warning"], env=env)
            deadline = time.monotonic() + 30
            while (not os.path.exists(ready) and service.poll() is None
                   and time.monotonic() < deadline):
                time.sleep(0.05)
            if not os.path.exists(ready):
                print("glovekitd did not start")
                service.kill()
                return 1
            env["GLOVEKIT_OPENXR_URI"] = "service://?socket=" + socket
        start = time.monotonic()
        command = [args.sample, "--seconds", str(seconds), "--require-active"]
        if args.aim:
            command.append("--aim")
        run = subprocess.run(command,
                             env=env, capture_output=True, text=True, timeout=seconds + 60)
        wall = time.monotonic() - start
        if service is not None:
            service.terminate()
            service.wait(timeout=30)
        sys.stdout.write(run.stdout)
        sys.stderr.write(run.stderr)
        messages = open(log, encoding="utf-8", errors="replace").read() if os.path.exists(log) else ""

    errors = len(re.findall(r"VALID_ERROR", messages))
    warnings = len(re.findall(r"VALID_WARNING", messages))
    active_lines = {side: len(re.findall(rf"^t=.* {side} +palm [-+]", run.stdout, re.M))
                    for side in ("left", "right")}
    # With XR_FB_hand_tracking_aim (where the headers and the layer have it) the sample chains
    # XrHandTrackingAimStateFB to every locate: the validation layer judges it, and each hand
    # must print a valid aim pose.
    aim_enabled = re.search(r"^aim: XR_FB_hand_tracking_aim enabled", run.stdout, re.M) is not None
    aim_lines = {side: len(re.findall(rf"^t=.* {side} +palm .* aim [-+]", run.stdout, re.M))
                 for side in ("left", "right")}
    frames = re.search(r"^frames (\d+) over", run.stdout, re.M)
    print(f"session: {seconds:.1f} s of frames ({wall:.1f} s wall), "
          f"{frames.group(1) if frames else '?'} frames; printed poses: left {active_lines['left']}, "
          f"right {active_lines['right']}; aim poses: left {aim_lines['left']}, "
          f"right {aim_lines['right']} ({'chained' if aim_enabled else 'not enabled'}); "
          f"validation: {errors} errors, {warnings} warnings")
    if errors or warnings:
        print("validation layer messages:\n" + messages[:4000])
        return 1
    if run.returncode != 0:
        print(f"sample exited {run.returncode}")
        return 1
    if min(active_lines.values()) == 0:
        print("a hand printed no pose")
        return 1
    if aim_enabled and min(aim_lines.values()) == 0:
        print("a hand printed no valid aim pose (XR_FB_hand_tracking_aim)")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
