#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.threading: what docs/threading.md allows, done, and what it forbids, shown refused, through
the C API (the Python binding's ctypes layer, glovekit.capi, one to one with the header) on
sim:// and feed:// (no hardware):

  - the library starts no thread in gk_init(); a device's stream thread appears at
    gk_device_start() and is gone after gk_device_stop();
  - the last error is per thread: "" on a thread where nothing failed, kept by a later success;
  - the log callback runs on the thread that logs (gk_init's "GloveKit X.Y.Z initialised" on the
    caller's) and may call the functions that never log;
  - frame and pose callbacks run on the side's stream thread, the pose after its frame; the
    read-only calls work there; gk_device_stop, gk_device_close, gk_device_recenter and the
    three set_*_callback refuse there with GK_ERROR_BAD_STATE and a message, and the stream
    goes on; installing NULL returns after a running callback has finished;
  - the link callback reports STREAMING on the thread calling gk_device_start() and ENDED (the
    end of a finite simulation) on the stream thread, where it may not replace itself;
  - feed://: gk_device_push_samples runs the callbacks on the pushing thread; a push from the
    device's own callback is refused.

    threading_test.py LIBGLOVEKIT SOURCE_DIR
"""
import ctypes
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time

failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def expect(condition, message):
    if not condition:
        fail(message)
    return condition


def threads():
    return len(os.listdir("/proc/self/task"))


def main():
    library, source = sys.argv[1], sys.argv[2]
    os.environ["GLOVEKIT_LIBRARY"] = os.path.abspath(library)
    config = tempfile.mkdtemp(prefix="gk-docs-threading-")  # no stored calibration takes part
    os.environ["GLOVEKIT_CONFIG_DIR"] = config
    sys.path.insert(0, os.path.join(source, "bindings", "python", "src"))
    from glovekit import capi
    lib = capi.lib()
    R = capi.Result
    err = lambda: lib.gk_last_error_message().decode()  # noqa: E731

    # --- gk_init starts no thread; the log callback runs on the logging thread ------------------
    logged = []
    nested = {}

    def on_log(level, message, _payload):
        # Allowed in the log callback: the functions that never log.
        lib.gk_version()
        lib.gk_result_string(-1)
        lib.gk_is_initialized()
        logged.append((threading.get_ident(), level, message.decode()))
        if len(logged) == 1:
            # A call that fails logs at debug level: dropped here, no deadlock, its error returned.
            inner = ctypes.POINTER(capi.gk_device)()
            nested["open"] = lib.gk_device_open(ctypes.byref(inner), b"nosuch://x")
            # Replacing the callback waits for it: refused.
            nested["set"] = (lib.gk_set_log_callback(log_cb, capi.LogLevel.INFO, None),
                             lib.gk_last_error_message().decode())

    log_cb = capi.gk_log_callback(on_log)
    expect(lib.gk_set_log_callback(log_cb, capi.LogLevel.INFO, None) == R.OK, "set_log_callback")
    before = threads()
    options = capi.gk_init_options.new(log_level=int(capi.LogLevel.INFO))
    expect(lib.gk_init(ctypes.byref(options)) == R.OK, "gk_init: " + err())
    expect(threads() == before, "gk_init started %d thread(s)" % (threads() - before))
    version = lib.gk_version_string().decode()
    hello = [entry for entry in logged if entry[2] == "GloveKit %s initialised" % version]
    expect(hello and hello[0][0] == threading.get_ident(),
           "gk_init did not log 'GloveKit %s initialised' on the calling thread: %s" %
           (version, logged))
    expect(nested.get("open") is not None and nested["open"] < 0,
           "gk_device_open inside the log callback gave %s" % nested.get("open"))
    result, message = nested.get("set", (None, ""))
    expect(result == R.ERROR_BAD_STATE and "from the log callback" in message,
           "gk_set_log_callback inside the log callback gave %s %r" % (result, message))
    expect(lib.gk_set_log_callback(capi.gk_log_callback(), capi.LogLevel.WARNING, None) == R.OK,
           "set_log_callback(NULL)")
    # Without a callback: standard error, WARNING and above by default, min_level with NULL.
    probe = ("import ctypes, sys; sys.path.insert(0, %r); from glovekit import capi; "
             "lib = capi.lib(); d = ctypes.POINTER(capi.gk_device)(); %s"
             "lib.gk_init(None); lib.gk_device_open(ctypes.byref(d), b'nosuch://x')" %
             (os.path.join(source, "bindings", "python", "src"), "%s"))
    for level_set, wanted in (("", ()), ("lib.gk_set_log_callback(capi.gk_log_callback(), 1, None); ",
                                         ("info: GloveKit", "debug: gk_device_open"))):
        p = subprocess.run([sys.executable, "-c", probe % level_set], capture_output=True,
                           text=True, timeout=60, env=dict(os.environ))
        lines = [line for line in p.stderr.splitlines() if line.startswith("glovekit ")]
        if not wanted:
            expect(lines == [], "without a callback, info and debug reached stderr: %s" % lines)
        for w in wanted:
            expect(any(w in line for line in lines),
                   "with NULL at DEBUG, stderr lacks %r: %s" % (w, lines))

    # --- the last error is per thread -----------------------------------------------------------
    device = ctypes.POINTER(capi.gk_device)()
    expect(lib.gk_device_open(ctypes.byref(device), b"nosuch://x") != R.OK, "nosuch:// opened")
    mine = err()
    seen = {}
    t = threading.Thread(target=lambda: seen.update(other=err()))
    t.start()
    t.join()
    expect(mine != "" and seen["other"] == "",
           "last error: this thread %r, a fresh thread %r" % (mine, seen["other"]))
    lib.gk_version_string()
    info = capi.gk_glove_info.new()
    expect(err() == mine, "a successful call changed the last error")

    # --- frame and pose callbacks: their thread, what they may and may not call -----------------
    uri = b"sim://?realtime=0&side=right&seed=4&motion=calibration&frames=1500"
    expect(lib.gk_device_open(ctypes.byref(device), uri) == R.OK, "open: " + err())
    opened = threads()
    state = {"frames": 0, "poses": 0, "frame_threads": set(), "pose_threads": set(),
             "order_ok": True, "last_frame": {}, "refusals": {}, "read_only": [], "slow": None}
    main_thread = threading.get_ident()

    def refused(name, result):
        if name not in state["refusals"]:
            state["refusals"][name] = (result, err())

    def on_frame(dev, frame, _payload):
        f = frame.contents
        me = threading.get_ident()
        state["frames"] += 1
        state["frame_threads"].add(me)
        state["last_frame"][me] = f.index
        if state["frames"] == 5:
            # Allowed: the device's read-only functions.
            latest = capi.gk_frame.new()
            stats = capi.gk_stats.new()
            status = capi.gk_calibration_status.new()
            state["read_only"] = [
                lib.gk_device_get_latest_frame(dev, capi.Side.RIGHT, ctypes.byref(latest)),
                lib.gk_device_get_stats(dev, capi.Side.RIGHT, ctypes.byref(stats)),
                lib.gk_calibration_get_status(dev, capi.Side.RIGHT, ctypes.byref(status)),
                lib.gk_device_get_glove_info(dev, capi.Side.RIGHT, ctypes.byref(info))]
            # Forbidden: each would wait for this very callback.
            refused("gk_device_stop", lib.gk_device_stop(dev))
            refused("gk_device_close", lib.gk_device_close(dev))
            refused("gk_device_set_frame_callback",
                    lib.gk_device_set_frame_callback(dev, capi.gk_frame_callback(), None))
            refused("gk_device_set_pose_callback",
                    lib.gk_device_set_pose_callback(dev, capi.gk_pose_callback(), None))
            refused("gk_device_set_link_callback",
                    lib.gk_device_set_link_callback(dev, capi.gk_link_callback(), None))
        if state["slow"] == "enter":
            state["slow"] = "inside"
            time.sleep(0.2)
            state["slow"] = "finished"

    def on_pose(dev, pose, _payload):
        p = pose.contents
        me = threading.get_ident()
        state["poses"] += 1
        state["pose_threads"].add(me)
        # (Once the frame callback is removed, before the pose callback is, poses come alone.)
        if state["slow"] != "finished" and state["last_frame"].get(me) != p.index:
            state["order_ok"] = False
        if state["poses"] == 1:
            refused("gk_device_recenter", lib.gk_device_recenter(dev, 10**9, None))

    frame_cb = capi.gk_frame_callback(on_frame)
    pose_cb = capi.gk_pose_callback(on_pose)
    expect(lib.gk_device_set_frame_callback(device, frame_cb, None) == R.OK, "set frame cb")
    expect(lib.gk_device_set_pose_callback(device, pose_cb, None) == R.OK, "set pose cb")
    expect(lib.gk_calibration_start(device, capi.CalibrationKind.POSE,
                                    int(capi.CalibrationFlag.AUTO_FINISH)) == R.OK,
           "calibration_start: " + err())
    expect(lib.gk_device_start(device) == R.OK, "start: " + err())
    expect(threads() > opened, "no stream thread after gk_device_start")
    deadline = time.monotonic() + 60
    while state["poses"] < 20 and time.monotonic() < deadline:
        time.sleep(0.01)
    frames_then = state["frames"]
    state["slow"] = "enter"
    while state["slow"] == "enter" and time.monotonic() < deadline:
        time.sleep(0.001)
    # The callback sleeps inside; replacing it returns only once it has returned.
    expect(lib.gk_device_set_frame_callback(device, capi.gk_frame_callback(), None) == R.OK,
           "set frame cb NULL")
    expect(state["slow"] == "finished",
           "gk_device_set_frame_callback(NULL) returned while the callback ran (%s)" %
           state["slow"])
    expect(lib.gk_device_set_pose_callback(device, capi.gk_pose_callback(), None) == R.OK,
           "set pose cb NULL")
    expect(lib.gk_device_stop(device) == R.OK, "stop: " + err())
    expect(threads() == opened, "%d thread(s) left after gk_device_stop" % (threads() - opened))

    expect(state["poses"] >= 20, "only %d poses (a pose calibration ran)" % state["poses"])
    expect(frames_then > 5, "the stream stopped after the refused calls (%d frames)" % frames_then)
    expect(len(state["frame_threads"]) == 1 and main_thread not in state["frame_threads"],
           "frame callbacks on %s (main %s)" % (state["frame_threads"], main_thread))
    expect(state["pose_threads"] == state["frame_threads"],
           "pose callbacks on %s, frames on %s" % (state["pose_threads"], state["frame_threads"]))
    expect(state["order_ok"], "a pose callback came before its frame's callback")
    expect(state["read_only"] == [R.OK] * 4, "read-only calls in a callback gave %s" %
           state["read_only"])
    for name in ("gk_device_stop", "gk_device_close", "gk_device_set_frame_callback",
                 "gk_device_set_pose_callback", "gk_device_set_link_callback",
                 "gk_device_recenter"):
        result, message = state["refusals"].get(name, (None, ""))
        expect(result == R.ERROR_BAD_STATE and message.startswith(name) and
               "from a callback of this device" in message,
               "%s from a callback gave %s %r, not GK_ERROR_BAD_STATE" % (name, result, message))
    lib.gk_device_close(device)

    # --- the link callback: STREAMING on the starting thread, ENDED on the stream thread --------
    links = []

    def on_link(dev, side, link_state, message, _payload):
        links.append((threading.get_ident(), link_state))
        if link_state == capi.LinkState.ENDED:
            refused("link: gk_device_set_link_callback",
                    lib.gk_device_set_link_callback(dev, capi.gk_link_callback(), None))

    link_cb = capi.gk_link_callback(on_link)
    expect(lib.gk_device_open(ctypes.byref(device), b"sim://?realtime=0&side=right&frames=200")
           == R.OK, "open: " + err())
    expect(lib.gk_device_set_link_callback(device, link_cb, None) == R.OK, "set link cb")
    expect(lib.gk_device_start(device) == R.OK, "start")
    frame = capi.gk_frame.new()
    after = 0
    while lib.gk_device_wait_frame(device, capi.Side.RIGHT, after, 2 * 10**9,
                                   ctypes.byref(frame)) == R.OK:
        after = frame.index
    lib.gk_device_stop(device)
    lib.gk_device_close(device)
    streaming = [tid for tid, s in links if s == capi.LinkState.STREAMING]
    ended = [tid for tid, s in links if s == capi.LinkState.ENDED]
    expect(streaming[:1] == [main_thread], "STREAMING reported on %s" % streaming)
    expect(len(ended) == 1 and ended[0] != main_thread, "ENDED reported on %s" % ended)
    result, message = state["refusals"].get("link: gk_device_set_link_callback", (None, ""))
    expect(result == R.ERROR_BAD_STATE, "set_link_callback from the link callback gave %s %r" %
           (result, message))

    # --- feed://: callbacks on the pushing thread; no push from the device's own callback -------
    pushed = {}

    def on_feed_frame(dev, frame, _payload):
        pushed["thread"] = threading.get_ident()
        units = (capi.gk_unit_sample * 1)()
        pushed["again"] = (lib.gk_device_push_samples(dev, capi.Side.RIGHT, 20000, units, 1),
                           err())

    feed_cb = capi.gk_frame_callback(on_feed_frame)
    expect(lib.gk_device_open(ctypes.byref(device), b"feed://?side=right") == R.OK,
           "open feed: " + err())
    expect(lib.gk_device_set_frame_callback(device, feed_cb, None) == R.OK, "feed frame cb")
    expect(lib.gk_device_start(device) == R.OK, "feed start: " + err())
    units = (capi.gk_unit_sample * capi.GK_UNITS_PER_SIDE)()
    for u in units:
        u.accel_m_s2[2] = 9.81
        u.mag_uT[1] = 20.0
    expect(lib.gk_device_push_samples(device, capi.Side.RIGHT, 10000, units,
                                      capi.GK_UNITS_PER_SIDE) == R.OK, "push: " + err())
    expect(pushed.get("thread") == main_thread, "feed:// frame callback on %s, pushed on %s" %
           (pushed.get("thread"), main_thread))
    again = pushed.get("again", (None, ""))
    expect(again[0] == R.ERROR_BAD_STATE and "from a callback of this device" in again[1],
           "a push from the feed's own callback gave %s %r" % again)
    lib.gk_device_stop(device)
    lib.gk_device_close(device)
    lib.gk_shutdown()
    shutil.rmtree(config, ignore_errors=True)

    if failures:
        print("%d failure(s)" % len(failures))
        sys.exit(1)
    print("threading: ok (%d frames, %d poses in the callbacks; %d refusals shown)" %
          (state["frames"], state["poses"], len(state["refusals"])))


if __name__ == "__main__":
    main()
