#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The independent check of issue 20: an arm-hand generator of its own (armhand.py, from the docs
only), `glovekit solve` on its raw IMU CSV, per-joint orientation scores against its truth.

    python3 tests/eval/independent/run.py --glovekit build/dev/samples/cli/glovekit \
        --seconds 60 --seed 1

Cases: (a) motion inside the AAOS ranges; (b) (a) plus the shoulder turned inwards past the
model's +15 deg rotation limit (--excess-b deg past it, held 2 s); (c) (b) with --excess-c and a
magnet near the right forearm for 0.5 s during the hold. Exit status 0; with --check, 1 when a
threshold given by --max-rmse-a / --max-jump-excess-deg is missed (the ctest version).
See README.md next to this file.
"""
import argparse
import atexit
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import armhand  # noqa: E402
import fused  # noqa: E402
import score  # noqa: E402
from armhand import PARENT, SEGMENTS  # noqa: E402


def run_case(args, name, excess_deg, magnet_uT, workdir):
    script = armhand.Script(args.seconds, excess_deg=excess_deg, magnet_uT=magnet_uT)
    t0 = time.time()
    t, samples, truth, excess, units = armhand.generate(script, args.rate, args.seed, args.heading,
                                                 args.error_level, args.wrist_order,
                                                 args.mcp_order, args.thumb_axis,
                                                 args.errors.split(","))
    imu = os.path.join(workdir, f"imu_{name}.csv")
    pose = os.path.join(workdir, f"pose_{name}.csv")
    armhand.write_imu_csv(imu, t, samples)
    if args.keep:
        armhand.write_truth_csv(os.path.join(workdir, f"truth_{name}.csv"), t, truth, excess)
    t1 = time.time()
    env = dict(os.environ)
    # solve must not read or write the user's calibration store.
    env["GLOVEKIT_CONFIG_DIR"] = os.path.join(workdir, "config")
    os.makedirs(env["GLOVEKIT_CONFIG_DIR"], exist_ok=True)
    proc = subprocess.run([args.glovekit, "solve", imu, "--out", pose], capture_output=True,
                          text=True, env=env, timeout=1800)
    t2 = time.time()
    if proc.returncode != 0:
        print(f"case {name}: glovekit solve exited {proc.returncode}:\n{proc.stderr.strip()}")
        return None
    posed = score.read_pose_csv(pose)
    mask = script.scored(t)
    solved = {side: score.align(t, posed, side) for side in ("left", "right")}
    coverage = {side: float(np.mean(~np.isnan(solved[side]["hand"][mask, 0, 0])))
                for side in solved}
    # Constant offsets: (1) straight from the docs' frame definitions, nothing fitted;
    # (2) least squares over the scored frames outside the excursion (constant A and C_s only).
    fit_mask = {side: mask & (script.excursion_weight(t) == 0.0) for side in solved}
    a_fit, c_fit = score.fit_offsets(solved, truth, fit_mask)
    c_docs = {side: {seg: score.R_SEG_FROM_JOINT for seg in SEGMENTS} for side in solved}
    res = {"t": t, "mask": mask, "excess": excess, "coverage": coverage,
           "gen_s": t1 - t0, "solve_s": t2 - t1, "a_fit": a_fit}
    for method, a, c in (("docs", score.R_DOCSBODY_FROM_M, c_docs), ("fit", a_fit, c_fit)):
        res[method] = {}
        for side in solved:
            err = score.errors_deg(solved[side], truth[side], a, c[side])
            rel = score.relative_errors_deg(solved[side], truth[side], c[side])
            jm = score.jump_margins(err, excess[side], mask)
            res[method][side] = (err, rel, jm)
    # Offsets fitted against the docs' definitions (how far the docs' frames are from mine).
    if magnet_uT:
        res["fused"] = fused_forearm_error(args, t, samples, units, script, workdir, name)
    if args.fused_units:
        res["units"] = fused.fused_units(args.glovekit, t, samples, units, script, workdir, name)
    if args.engine_units:
        res["engine_units"] = fused.engine_units(args.engine_units, imu, t, units, workdir, name)
    res["elbow"] = {side: (elbow_angles_deg(truth[side]["upper_arm"], truth[side]["forearm"], side),
                           elbow_angles_deg(solved[side]["upper_arm"] @ c_fit[side]["upper_arm"].T,
                                            solved[side]["forearm"] @ c_fit[side]["forearm"].T,
                                            side)) for side in solved}
    res["a_vs_docs_deg"] = float(np.degrees(score.rot.rot_angle(a_fit @ score.R_DOCSBODY_FROM_M.T)))
    res["c_vs_docs_deg"] = {side: {seg: float(np.degrees(score.rot.rot_angle(
        score.R_SEG_FROM_JOINT.T @ c_fit[side][seg]))) for seg in SEGMENTS} for side in solved}
    return res


def elbow_angles_deg(r_upper, r_fore, side):
    """(flexion, pronation) in my parametrisation, R_upper^T R_fore = Rz(s f) Rx(-s p), deg; NaN
    where a pose is missing. The solved rotations are first brought into my segment frames with
    the fitted C_s, so that the solver's elbow reads in the same terms as my truth."""
    s = 1.0 if side == "right" else -1.0
    r = score.rot.tr(r_upper) @ r_fore
    a = np.degrees(np.arctan2(r[:, 1, 0], r[:, 0, 0]))
    b = np.degrees(np.arctan2(r[:, 2, 1], r[:, 2, 2]))
    return s * a, -s * b


def fused_forearm_error(args, t, samples, units, script, workdir, name):
    """The right forearm unit alone through `glovekit fuse` (docs/cli.md; its gyro offset taken
    out first: fuse has no online bias), against the unit's true orientation in ENU: how far the
    fusion itself is off while the magnet is near, before any skeleton solve. (max error during
    the magnet, max error in the 2 s before it) in deg, or None when fuse fails."""
    gyr, acc, mag = samples["right"]["forearm"]
    err, r_enu_imu = units["right"]["forearm"]
    path = os.path.join(workdir, f"forearm_{name}.csv")
    out = os.path.join(workdir, f"forearm_{name}_fused.csv")
    g = gyr - err.gyro_bias
    with open(path, "w") as f:
        f.write("t_s,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,"
                "mag_x_uT,mag_y_uT,mag_z_uT\n")
        for i in range(len(t)):
            f.write(f"{t[i]:.6f},{g[i, 0]:.7f},{g[i, 1]:.7f},{g[i, 2]:.7f},{acc[i, 0]:.6f},"
                    f"{acc[i, 1]:.6f},{acc[i, 2]:.6f},{mag[i, 0]:.4f},{mag[i, 1]:.4f},"
                    f"{mag[i, 2]:.4f}\n")
    proc = subprocess.run([args.glovekit, "fuse", "--input", path, "--output", out,
                           "--mag-delay-ms", "0"], capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        return None
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    keys = {int(round(v * 1e6)): i for i, v in enumerate(rows[:, 0])}
    idx = [keys.get(int(round(v * 1e6))) for v in t]
    ok = np.array([i is not None for i in idx])
    q = np.array([rows[i, 1:5] for i in idx if i is not None])
    e = np.full(len(t), np.nan)
    e[ok] = np.degrees(score.rot.rot_angle(score.rot.tr(r_enu_imu[ok]) @ score.rot.quat_to_mat(q)))
    a0, a1 = script.t_magnet
    during = (t >= a0) & (t <= a1 + 0.2)
    before = (t >= a0 - 2.0) & (t < a0)
    return float(np.nanmax(e[during])), float(np.nanmax(e[before]))


def print_case(name, title, res, method, show_jump):
    m = res["mask"]
    print(f"\n=== case ({name}): {title} — offsets: {method} ===")
    print(f"scored frames {int(m.sum())} ({m.sum() / len(m) * 100:.0f} % of the run); solver "
          f"frames present: left {res['coverage']['left'] * 100:.1f} %, right "
          f"{res['coverage']['right'] * 100:.1f} %; body offset fitted vs docs "
          f"{res['a_vs_docs_deg']:.2f} deg")
    head = f"{'segment (joint row)':40s} {'L rmse':>7s} {'L max':>7s} {'L rel':>7s} " \
           f"{'R rmse':>7s} {'R max':>7s} {'R rel':>7s}"
    exc = {side: res["excess"][side] > 0 for side in ("left", "right")}
    has_exc = any(e.any() for e in exc.values())
    if show_jump:
        head += f" {'L jump':>7s} {'R jump':>7s}"
    if has_exc:
        head += f" {'L exc':>7s} {'R exc':>7s}"
    if method == "fit":
        head += f" {'C-docs L/R':>12s}"
    print(head)
    all_sq = {"left": [], "right": []}
    for seg in SEGMENTS:
        cols = []
        for side in ("left", "right"):
            err, rel, jm = res[method][side]
            e = err[seg][m]
            all_sq[side].append(e[~np.isnan(e)])
            r = rel.get(seg)
            cols += [score.rms(e), float(np.nanmax(e)) if np.any(~np.isnan(e)) else np.nan,
                     score.rms(r[m]) if r is not None else np.nan]
        line = f"{seg + ' (' + score.JOINT_OF_SEGMENT[seg] + ')':40s} " + \
            " ".join(f"{v:7.2f}" for v in cols)
        if show_jump:
            for side in ("left", "right"):
                line += f" {np.nanmax(res[method][side][2][seg]):7.2f}"
        if has_exc:
            for side in ("left", "right"):
                e = res[method][side][0][seg][exc[side]]
                line += f" {np.nanmax(e):7.2f}"
        if method == "fit":
            line += f" {res['c_vs_docs_deg']['left'][seg]:5.1f}/{res['c_vs_docs_deg']['right'][seg]:5.1f}"
        print(line)
    overall = {}
    for side in ("left", "right"):
        e = np.concatenate(all_sq[side])
        overall[side] = float(np.sqrt(np.mean(e * e)))
    both = float(np.sqrt(np.mean(np.concatenate(all_sq["left"] + all_sq["right"]) ** 2)))
    print(f"{'overall (every segment)':40s} {overall['left']:7.2f} {'':7s} {'':7s} "
          f"{overall['right']:7.2f}   both sides {both:.2f} deg")
    if has_exc:
        parts = []
        for side in ("left", "right"):
            err = res[method][side][0]
            e = np.concatenate([err[seg][exc[side]] for seg in SEGMENTS])
            e = e[~np.isnan(e)]
            parts.append(f"{side} {np.sqrt(np.mean(e * e)):.2f} deg ({int(exc[side].sum())} frames)")
        print(f"while the shoulder is past its limit, RMSE over every segment: " + ", ".join(parts))
    # The error over time (drift shows here), 10 s windows of the scored frames, both sides.
    t = res["t"]
    t0 = t[m][0]
    cells = []
    for k in range(int(np.ceil((t[m][-1] - t0) / 10.0))):
        w = m & (t >= t0 + 10 * k) & (t < t0 + 10 * (k + 1))
        e = np.concatenate([res[method][side][0][seg][w] for side in ("left", "right")
                            for seg in SEGMENTS])
        e = e[~np.isnan(e)]
        if len(e):
            cells.append(f"{np.sqrt(np.mean(e * e)):.2f}")
    print("RMSE per 10 s of motion (both sides): " + " ".join(cells) + " deg")
    if res.get("fused"):
        print(f"right forearm unit alone through `glovekit fuse`: max error {res['fused'][0]:.2f} "
              f"deg during the magnet (+0.2 s), {res['fused'][1]:.2f} deg in the 2 s before")
    # How long the arm chain is off by more than the rule allows.
    for side in ("left", "right"):
        jm = res[method][side][2]
        if res["excess"][side].any() or res.get("fused"):
            (tf, tp), (sf, sp) = res["elbow"][side]
            w = exc[side] if res["excess"][side].any() else m
            d = np.abs(sf - tf) + np.abs(sp - tp)
            d = np.where(w, np.nan_to_num(d, nan=0.0), -1.0)
            i = int(np.argmax(d))
            print(f"{side} elbow, worst frame while past the limit (t = {t[i]:.2f} s): flexion "
                  f"{sf[i]:.1f} deg (truth {tf[i]:.1f}), pronation {sp[i]:.1f} (truth {tp[i]:.1f}); "
                  f"solved flexion over that window {np.nanmin(sf[w]):.1f}..{np.nanmax(sf[w]):.1f}, "
                  f"pronation {np.nanmin(sp[w]):.1f}..{np.nanmax(sp[w]):.1f} deg")
        for bound in (2.0, 10.0):
            bad = np.zeros(len(t), dtype=bool)
            for seg in ARM_CHAIN:
                bad |= np.nan_to_num(jm[seg], nan=-np.inf) > bound
            if bad.any():
                idx = np.flatnonzero(bad)
                print(f"{side} elbow/wrist error more than {bound:g} deg beyond parent + excess: "
                      f"{len(idx)} frames ({len(idx) / (len(t) / (t[-1] - t[0])):.2f} s), "
                      f"t = {t[idx[0]]:.2f} .. {t[idx[-1]]:.2f} s")
    return both


ARM_CHAIN = ("forearm", "hand")


def print_jump_source(res, units, jump):
    """At the worst no-jump frame: the child's and the parent's solved error next to their own
    fused orientation's (the engine's filters, before the skeleton solve), so that a jump the
    fusion already has is told from one the solve makes."""
    margin, side, seg, t_jump = jump
    if side is None:
        return
    i = int(np.argmin(np.abs(res["t"] - t_jump)))
    cells = []
    for s in (seg, PARENT[seg]):
        h, tl, tot = units[side][s]
        cells.append(f"{s} solved {res['fit'][side][0][s][i]:.2f}, fused {tot[i]:.2f} (heading "
                     f"{h[i]:+.2f}, tilt {tl[i]:.2f})")
    print(f"worst jump {margin:+.2f} deg, {side} {seg} at t={t_jump:.2f} s: " + "; ".join(cells)
          + " deg")


def worst_jump(res, method, scope="all"):
    """(margin deg, side, segment, t) of the worst child - parent - excess over segments with a
    measured parent (the upper arm's neighbour, the thorax, has no unit); scope "arm": the
    forearm and the hand only, where a limit's error runs down the chain."""
    best = (-np.inf, None, None, None)
    for side in ("left", "right"):
        jm = res[method][side][2]
        for seg in SEGMENTS:
            if PARENT[seg] is None or (scope == "arm" and seg not in ARM_CHAIN):
                continue
            d = jm[seg]
            if np.all(np.isnan(d)):
                continue
            i = int(np.nanargmax(d))
            if d[i] > best[0]:
                best = (float(d[i]), side, seg, float(res["t"][i]))
    return best


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--glovekit", required=True, help="the glovekit CLI binary")
    p.add_argument("--seconds", type=float, default=60.0, help="seconds of free motion per case")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--rate", type=float, default=100.0, help="sample rate, Hz")
    p.add_argument("--heading", type=float, default=35.0, help="wearer faces this many deg E of N")
    p.add_argument("--error-level", type=float, default=1.0,
                   help="sensor error scale (0: error-free sensors, 1: realistic)")
    p.add_argument("--errors", default=",".join(armhand.SensorErrors.COMPONENTS),
                   help="sensor error components, comma-separated (default all: "
                        + ",".join(armhand.SensorErrors.COMPONENTS) + ")")
    p.add_argument("--cases", default="abc")
    p.add_argument("--excess-b", type=float, default=5.0, help="case b: deg past +15")
    p.add_argument("--excess-c", type=float, default=2.0, help="case c: deg past +15")
    p.add_argument("--magnet-uT", type=float, default=80.0, help="case c: magnet field, uT")
    p.add_argument("--wrist-order", choices=("flex-first", "dev-first"), default="flex-first")
    p.add_argument("--mcp-order", choices=("abd-first", "flex-first"), default="abd-first")
    p.add_argument("--thumb-axis", choices=("diagonal", "palmar", "ulnar"), default="diagonal",
                   help="thumb MCP and IP flexion axis: halfway between (default), towards the "
                        "palm (out of the palm plane), or ulnarwards in the palm plane")
    p.add_argument("--fused-units", action="store_true",
                   help="also run every unit alone through `glovekit fuse` and print its heading "
                        "and tilt error next to the solved segment error (fused.py)")
    p.add_argument("--engine-units", metavar="BIN",
                   help="gk_eval_engine_units (build/dev/tests/eval): print every unit's fused "
                        "orientation error from the engine itself next to the solved error")
    p.add_argument("--offsets", choices=("fit", "docs", "both"), default="both")
    p.add_argument("--workdir", help="keep the CSVs here (default: a temporary directory)")
    p.add_argument("--keep", action="store_true", help="also write my truth CSV")
    p.add_argument("--check", action="store_true", help="exit 1 when a threshold is missed")
    p.add_argument("--max-rmse-a", type=float, default=1.0,
                   help="--check: case (a) overall orientation RMSE bound, deg (fitted offsets)")
    p.add_argument("--max-jump-excess-deg", type=float, default=2.0,
                   help="--check: no-jump bound past the excess on (b), (c), deg")
    p.add_argument("--check-scope", choices=("all", "arm"), default="all",
                   help="--check: the no-jump bound on every joint or on the arm chain only")
    args = p.parse_args()
    if not (os.path.isfile(args.glovekit) and os.access(args.glovekit, os.X_OK)):
        p.error(f"--glovekit {args.glovekit}: not an executable file")
    if set(args.cases) - set("abcd") or not args.cases:
        p.error("--cases: letters from abcd")
    if not 50.0 <= args.rate <= 1000.0:
        p.error("--rate: 50..1000 Hz")
    # The excursion takes 5 s centred on the middle of the motion; it must not overlap the blend.
    if args.seconds < (6.0 if set(args.cases) - {"a"} else 1.0):
        p.error("--seconds: at least 6 for cases b, c, d (the excursion takes 5 s), 1 for a")
    workdir = args.workdir or tempfile.mkdtemp(prefix="gk_indep_")
    if not args.workdir:
        atexit.register(shutil.rmtree, workdir, True)
    os.makedirs(workdir, exist_ok=True)
    cases = {"a": ("inside the AAOS ranges", None, 0.0),
             "b": (f"shoulder turned inwards {args.excess_b:g} deg past +15", args.excess_b, 0.0),
             "c": (f"shoulder {args.excess_c:g} deg past +15, magnet {args.magnet_uT:g} uT at the "
                   f"right forearm for 0.5 s", args.excess_c, args.magnet_uT),
             # A control for (c): the same excursion and magnet, the shoulder 5 deg inside.
             "d": (f"control: shoulder 5 deg inside +15, magnet {args.magnet_uT:g} uT at the right "
                   f"forearm for 0.5 s", -5.0, args.magnet_uT)}
    methods = ("fit", "docs") if args.offsets == "both" else (args.offsets,)
    print(f"independent check: seed {args.seed}, {args.seconds:g} s of motion per case, "
          f"{args.rate:g} Hz, error level {args.error_level:g} ({args.errors}), wrist {args.wrist_order}, "
          f"MCP {args.mcp_order}, thumb {args.thumb_axis}, files in {workdir}")
    failures, targets = [], []
    for name in args.cases:
        title, exc, mag = cases[name]
        res = run_case(args, name, exc, mag, workdir)
        if res is None:
            failures.append(f"case ({name}): solve failed")
            continue
        print(f"(generated in {res['gen_s']:.1f} s, solved in {res['solve_s']:.1f} s)")
        for method in methods:
            both = print_case(name, title, res, method, show_jump=True)
            if method == "fit" and res.get("units"):
                fused.print_fused(res, res["units"])
            if method == "fit" and res.get("engine_units"):
                fused.print_fused(res, res["engine_units"], "the engine's filters behind solve, "
                                  "gk_eval_engine_units")
                for scope in ("all", "arm"):
                    print_jump_source(res, res["engine_units"], worst_jump(res, method, scope))
            peak = max(float(res["excess"][s][res["mask"]].max()) for s in ("left", "right"))
            if name == "a":
                ok = both <= args.max_rmse_a
                targets.append(f"target ({method}) case (a): joint orientation RMSE {both:.2f} deg "
                               f"<= {args.max_rmse_a:g}: {'MET' if ok else 'NOT MET'}")
                if method == "fit" and not ok:
                    failures.append(targets[-1])
            for scope in ("all", "arm"):
                jump = worst_jump(res, method, scope)
                ok = jump[0] <= args.max_jump_excess_deg
                what = "every joint" if scope == "all" else "arm chain: elbow, wrist"
                targets.append(f"target ({method}) case ({name}): no jump, {what} (child error - "
                               f"parent error - excess <= {args.max_jump_excess_deg:g} deg, peak "
                               f"excess {peak:.1f} deg): worst {jump[0]:+.2f} deg ({jump[1]} "
                               f"{jump[2]} at t={jump[3]:.2f} s): {'MET' if ok else 'NOT MET'}")
                if method == "fit" and name in "bc" and not ok and \
                        (scope == args.check_scope or args.check_scope == "all"):
                    failures.append(targets[-1])
    print()
    for line in targets:
        print(line)
    if args.check and failures:
        print("\nFAILED:\n  " + "\n  ".join(failures))
        return 1
    if args.check:
        print("\nall checked bounds met")
    return 0


if __name__ == "__main__":
    sys.exit(main())
