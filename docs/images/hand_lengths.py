#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Draws docs/images/hand-lengths.png: the right hand of the model seen from the back (the nail
side), every length of docs/body-model.md labelled. The lengths are the library's own defaults
(gk.HandGeometry.from_measurements(), through the Python binding), so the picture cannot drift
from the code.

Usage (from the repository root, after a build):
  GLOVEKIT_LIBRARY=build/dev/sdk/src/capi/libglovekit.so PYTHONPATH=bindings/python/src \
      /usr/bin/python3 docs/images/hand_lengths.py [OUT.png]
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import glovekit as gk  # noqa: E402

FINGERS = ("index", "middle", "ring", "little")


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__),
                                                             "hand-lengths.png")
    m = gk.BodyMeasurements()
    g = gk.HandGeometry.from_measurements(m)
    mm = 1000.0
    # Seen from the back of the right hand (+Y towards the viewer): x to the right (towards the
    # little finger), -z up the page (towards the fingertips). Millimetres.
    def xy(p):
        return np.array([p[0] * mm, -p[2] * mm])

    fig, ax = plt.subplots(figsize=(9.8, 9.4))
    ax.set_aspect("equal")
    wrist = np.array([0.0, 0.0])
    ax.plot(*wrist, "ks", ms=8)
    ax.annotate("wrist joint centre\n(origin of the hand frame)", wrist, (28, -22),
                fontsize=8, ha="left", arrowprops=dict(arrowstyle="-", lw=0.6))
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    rows = []
    for f, name in enumerate(FINGERS):
        base = xy(g.finger_metacarpal_base_m[f])
        mcp = xy(g.finger_mcp_m[f])
        lengths = g.finger_phalanx_length_m[f]
        pip = mcp + [0, lengths[0] * mm]
        dip = pip + [0, lengths[1] * mm]
        tip = dip + [0, lengths[2] * mm]
        c = colours[f]
        ax.plot([wrist[0], base[0]], [wrist[1], base[1]], color="0.7", lw=0.6)
        ax.plot([base[0], mcp[0]], [base[1], mcp[1]], color=c, lw=1.2, ls="--")
        ax.plot([mcp[0], pip[0], dip[0], tip[0]], [mcp[1], pip[1], dip[1], tip[1]], color=c, lw=3,
                marker="o", ms=5)
        ax.plot(*base, marker="D", color=c, ms=5)
        for a, b in ((mcp, pip), (pip, dip), (dip, tip)):
            mid = (a + b) / 2
            ax.text(mid[0] + 1.8, mid[1], f"{np.linalg.norm(b - a):.1f}", fontsize=7, va="center",
                    color=c)
        ax.text(tip[0], tip[1] + 4, name, ha="center", fontsize=9, color=c, weight="bold")
        p_mcp, p_base = g.finger_mcp_m[f] * mm, g.finger_metacarpal_base_m[f] * mm
        rows.append((f"fingers.{name}", c, f"mcp_m ({p_mcp[0]:.1f}, {p_mcp[1]:.1f}, {p_mcp[2]:.1f})",
                     f"metacarpal_base_m ({p_base[0]:.1f}, {p_base[1]:.1f}, {p_base[2]:.1f})"))
        if name == "little":
            for point, label in ((mcp, "MCP (knuckle, mcp_m)"), (pip, "PIP"), (dip, "DIP"),
                                 (tip, "fingertip"), (base, "metacarpal base")):
                below = label == "metacarpal base"  # under the table of points
                ax.annotate(label, point, (point[0] + 14, point[1] - (9 if below else 1)),
                            fontsize=7, va="center",
                            arrowprops=dict(arrowstyle="-", lw=0.5, color="0.4"))
    # The thumb, drawn straight along -Z from its CMC as in the forward pose (it points along the
    # hand there, beside the index finger; docs/calibration.md "The thumb").
    cmc = xy(g.thumb_cmc_m)
    t = g.thumb_length_m
    mcp_t = cmc + [0, t[0] * mm]
    ip = mcp_t + [0, t[1] * mm]
    tip = ip + [0, t[2] * mm]
    tc = "tab:purple"
    ax.plot([cmc[0], mcp_t[0], ip[0], tip[0]], [cmc[1], mcp_t[1], ip[1], tip[1]], color=tc, lw=3,
            marker="o", ms=5)
    for a, b in ((cmc, mcp_t), (mcp_t, ip), (ip, tip)):
        mid = (a + b) / 2
        ax.text(mid[0] + 1.8, mid[1], f"{np.linalg.norm(b - a):.1f}", fontsize=7, va="center",
                color=tc)
    for point, label in ((cmc, "CMC (thumb.cmc_m, palm side)"), (mcp_t, "MCP"), (ip, "IP"),
                         (tip, "thumb tip")):
        ax.annotate(label, point, (point[0] - 14, point[1]), fontsize=7, va="center", ha="right",
                    arrowprops=dict(arrowstyle="-", lw=0.5, color="0.4"))
    ax.text(tip[0], tip[1] + 4, "thumb", ha="center", fontsize=9, color=tc, weight="bold")
    p_cmc = g.thumb_cmc_m * mm
    rows.append(("thumb", tc, f"cmc_m ({p_cmc[0]:.1f}, {p_cmc[1]:.1f}, {p_cmc[2]:.1f})", ""))
    # The points, (x, y, z) in mm, as a table.
    y_row = 52
    ax.text(62, y_row + 8, "points (x, y, z), mm:", fontsize=7.5, weight="bold")
    for label, c, first, second in rows:
        ax.text(62, y_row, f"{label}: {first}", fontsize=6.8, color=c)
        if second:
            ax.text(62, y_row - 5, f"    {second}", fontsize=6.8, color=c)
        y_row -= 11
    ax.text(-127, 205, "numbers on the bones: lengths in mm, from the palm out:\n"
            "fingers: proximal_m (MCP-PIP), intermediate_m (PIP-DIP), distal_m (DIP-tip)\n"
            "thumb: metacarpal_m (CMC-MCP), proximal_m (MCP-IP), distal_m (IP-tip)",
            fontsize=7, va="top")
    # Hand length and width, the two measurements the defaults scale from.
    mid_tip = xy(g.finger_mcp_m[1]) + [0, g.finger_phalanx_length_m[1].sum() * mm]
    x_len = 140
    ax.annotate("", (x_len, 0), (x_len, m.hand_length_m * mm),
                arrowprops=dict(arrowstyle="<->", lw=0.8))
    ax.text(x_len + 2, m.hand_length_m * mm / 2, f"hand_length_m\n{m.hand_length_m * mm:.0f} mm\n"
            "(wrist crease to\nmiddle fingertip)", fontsize=7, va="center")
    ax.plot([mid_tip[0], x_len], [m.hand_length_m * mm] * 2, color="0.6", lw=0.5, ls=":")
    y_w = -30
    ax.annotate("", (-m.hand_width_m * mm / 2, y_w), (m.hand_width_m * mm / 2, y_w),
                arrowprops=dict(arrowstyle="<->", lw=0.8))
    ax.text(0, y_w - 9, f"hand_width_m {m.hand_width_m * mm:.0f} mm (across the knuckles)",
            fontsize=7, ha="center")
    ax.annotate("", (-115, -32), (-115, -62), arrowprops=dict(arrowstyle="->", lw=1.0))
    ax.text(-113, -36, "-Z (towards the fingertips)", fontsize=7)
    ax.annotate("", (-85, -62), (-115, -62), arrowprops=dict(arrowstyle="->", lw=1.0))
    ax.text(-84, -64, "+X (towards the little finger)", fontsize=7)
    ax.text(-115, -72, "+Y out of the page (back of the hand)", fontsize=7)
    ax.set_title("Right hand of the model, seen from the back (forward pose), default lengths of "
                 f"a {m.hand_length_m * mm:.0f} x {m.hand_width_m * mm:.0f} mm hand\n"
                 "dots: joint centres; diamonds: metacarpal bases; labels: gk_hand_geometry / "
                 "calibration-file names", fontsize=8.5)
    ax.set_xlabel("x, mm (hand frame)")
    ax.set_ylabel("-z, mm (hand frame)")
    ax.set_xlim(-130, 185)
    ax.set_ylim(-78, 215)
    ax.grid(True, lw=0.3, alpha=0.5)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
