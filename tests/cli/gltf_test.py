# SPDX-License-Identifier: Apache-2.0
"""End-to-end tests of `glovekit export --format gltf` (docs/formats.md "glTF").

Usage: gltf_test.py GLOVEKIT_BINARY TEST_NAME [CHECK_GLTF_BLENDER_SCRIPT] [SECONDS]

The .glb is read back by the small reader below, written from the glTF 2.0 specification and
independent of the C++ writer: it checks the container (header, chunks, padding), the accessors
and buffer views, the skin (every inverse bind matrix inverts its joint's rest transform, weights
sum to 1), the animation samplers, and computes every joint's position at every frame from the
node hierarchy and the animated TRS, compared with the pose CSV the file was made from.
The test `blender` imports the file with Blender's own importer (scripts/check-gltf-blender.sh);
`blender_eval` does that for SECONDS (default 60) of both sides and prints the figures.
"""
import glob
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time

from cli_common import check, gapped_pose_csv, runner

GLOVEKIT, TEST = sys.argv[1], sys.argv[2]
BLENDER_CHECK = sys.argv[3] if len(sys.argv) > 3 else ""
EVAL_SECONDS = float(sys.argv[4]) if len(sys.argv) > 4 else 60.0
TMP = tempfile.mkdtemp(prefix="gk_gltf_")
HEADER = "t_s,side,joint,px_m,py_m,pz_m,qw,qx,qy,qz"
SKIP = 77  # ctest SKIP_RETURN_CODE

run = runner(GLOVEKIT)


def read_pose_csv(path):
    """{side: [ {joint: (x, y, z)} per frame ]} in file order."""
    per_side, last = {}, None
    with open(path) as f:
        check(f.readline().strip() == HEADER, "pose CSV header")
        for line in f:
            t, side, joint, *v = line.strip().split(",")
            if (t, side) != last:
                per_side.setdefault(side, []).append({})
                last = (t, side)
            per_side[side][-1][joint] = tuple(float(x) for x in v[:3])
    return per_side


def sim_truth(name, *args):
    path = os.path.join(TMP, name)
    run("-q", "sim", "--truth", path, *args)
    return path


# --- independent glTF reader ---------------------------------------------------------------------

COMPONENT = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2), 5125: ("I", 4),
             5126: ("f", 4)}
SIZE = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


class Glb:
    def __init__(self, path):
        data = open(path, "rb").read()
        magic, version, length = struct.unpack_from("<4sII", data, 0)
        check(magic == b"glTF" and version == 2, f"GLB header {magic} {version}")
        check(length == len(data), f"GLB length {length} vs file {len(data)}")
        json_len, json_type = struct.unpack_from("<II", data, 12)
        check(json_type == 0x4E4F534A and json_len % 4 == 0, "JSON chunk first, 4-byte padded")
        self.doc = json.loads(data[20:20 + json_len].decode("utf-8"))
        off = 20 + json_len
        bin_len, bin_type = struct.unpack_from("<II", data, off)
        check(bin_type == 0x004E4942 and bin_len % 4 == 0, "BIN chunk second, 4-byte padded")
        check(off + 8 + bin_len == length, "nothing after the BIN chunk")
        self.bin = data[off + 8:off + 8 + bin_len]
        d = self.doc
        check(d["asset"]["version"] == "2.0", "asset.version 2.0")
        check(len(d["buffers"]) == 1 and "uri" not in d["buffers"][0], "one GLB-stored buffer")
        check(bin_len - 3 <= d["buffers"][0]["byteLength"] <= bin_len, "buffer byteLength")
        for v in d["bufferViews"]:
            check(v["byteOffset"] + v["byteLength"] <= d["buffers"][0]["byteLength"],
                  f"buffer view in the buffer: {v}")

    def accessor(self, index):
        """The accessor's elements as tuples; checks its bounds and min/max."""
        a = self.doc["accessors"][index]
        view = self.doc["bufferViews"][a["bufferView"]]
        fmt, size = COMPONENT[a["componentType"]]
        n = SIZE[a["type"]]
        start = view["byteOffset"] + a.get("byteOffset", 0)
        check(start % size == 0, f"accessor {index} aligned to its component size")
        check("byteStride" not in view, "tightly packed views")
        check(a.get("byteOffset", 0) + a["count"] * n * size <= view["byteLength"],
              f"accessor {index} inside its buffer view")
        values = struct.unpack_from(f"<{a['count'] * n}{fmt}", self.bin, start)
        out = [values[i * n:(i + 1) * n] for i in range(a["count"])]
        if "min" in a:
            for c in range(n):
                check(a["min"][c] == min(e[c] for e in out) and
                      a["max"][c] == max(e[c] for e in out), f"accessor {index} min/max")
        return out


def qmul(a, b):
    """Hamilton product of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def qrot(q, v):
    x, y, z, w = q
    r = qmul(qmul(q, (v[0], v[1], v[2], 0.0)), (-x, -y, -z, w))
    return r[:3]


def mat_of(t, q):
    """Column-major 4x4 of translation t and rotation q (x, y, z, w)."""
    cols = [qrot(q, e) for e in ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
    return [*cols[0], 0, *cols[1], 0, *cols[2], 0, *t, 1]


def mat_mul(a, b):
    return [sum(a[r + 4 * k] * b[k + 4 * c] for k in range(4)) for c in range(4) for r in range(4)]


def normalised(q):
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)


class Model:
    """The node tree, skin and animation of a .glb, with forward kinematics per frame."""

    def __init__(self, path):
        self.glb = Glb(path)
        d = self.glb.doc
        self.nodes = d["nodes"]
        self.names = [n.get("name", "") for n in self.nodes]
        self.parent = {}
        for i, n in enumerate(self.nodes):
            for c in n.get("children", []):
                check(c not in self.parent, f"node {c} has one parent")
                self.parent[c] = i
        self.roots = d["scenes"][d.get("scene", 0)]["nodes"]
        check(all(r not in self.parent for r in self.roots), "scene nodes are roots")
        # Animation: per (node, path) the keys; one time input for all channels.
        (anim,) = d["animations"]
        self.channels = {}
        self.times = None
        for ch in anim["channels"]:
            s = anim["samplers"][ch["sampler"]]
            check(s.get("interpolation", "LINEAR") == "LINEAR", "LINEAR samplers")
            key = (ch["target"]["node"], ch["target"]["path"])
            check(key not in self.channels, f"one channel per node and path: {key}")
            inp = d["accessors"][s["input"]]
            check("min" in inp and "max" in inp, "animation input has min and max")
            times = [t[0] for t in self.glb.accessor(s["input"])]
            check(all(b > a for a, b in zip(times, times[1:])), "key times strictly increase")
            out = self.glb.accessor(s["output"])
            check(len(out) == len(times), "one output per key")
            if key[1] == "rotation":
                check(all(abs(math.sqrt(sum(c * c for c in q)) - 1) < 1e-6 for q in out),
                      "unit rotation keys")
            self.channels[key] = out
            self.times = times if self.times is None else self.times
            check(times == self.times, "every channel on the same frames")
        self.frames = len(self.times)

    def local(self, i, k):
        n = self.nodes[i]
        check("matrix" not in n and "scale" not in n, "joints carry TRS without scale")
        t = self.channels.get((i, "translation"), [None] * (k + 1))[k] or n.get("translation",
                                                                                (0, 0, 0))
        q = self.channels.get((i, "rotation"), [None] * (k + 1))[k] or n.get("rotation",
                                                                              (0, 0, 0, 1))
        return tuple(t), normalised(q)

    def world(self, k=None):
        """{node: (position, rotation)} in glTF space at frame k (None: the rest pose)."""
        out = {}

        def visit(i, pt, pq):
            if k is None:
                n = self.nodes[i]
                t, q = tuple(n.get("translation", (0, 0, 0))), normalised(
                    n.get("rotation", (0, 0, 0, 1)))
            else:
                t, q = self.local(i, k)
            p = tuple(a + b for a, b in zip(pt, qrot(pq, t)))
            r = qmul(pq, q)
            out[i] = (p, r)
            for c in self.nodes[i].get("children", []):
                visit(c, p, r)

        for root in self.roots:
            visit(root, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        return out

    def check_skin(self):
        """The skinned mesh: one skin over every joint node, inverse bind matrices that invert the
        rest transforms, vertices bound to skin joints with weights summing to 1."""
        d = self.glb.doc
        (skin,) = d["skins"]
        joints = skin["joints"]
        check(len(set(joints)) == len(joints), "skin joints unique")
        ibm = self.glb.accessor(skin["inverseBindMatrices"])
        check(len(ibm) == len(joints), "one inverse bind matrix per joint")
        rest = self.world()
        worst = 0.0
        for j, m in zip(joints, ibm):
            p, q = rest[j]
            prod = mat_mul(mat_of(p, q), list(m))
            ident = [1.0 if r == c else 0.0 for c in range(4) for r in range(4)]
            worst = max(worst, max(abs(a - b) for a, b in zip(prod, ident)))
        check(worst < 1e-5, f"inverse bind matrices invert the rest pose: {worst}")
        mesh_nodes = [i for i, n in enumerate(self.nodes) if "mesh" in n]
        check(len(mesh_nodes) == 1, "one mesh node")
        m = mesh_nodes[0]
        check(self.nodes[m].get("skin") == 0 and m in self.roots and m not in joints,
              "the mesh node is a skinned scene root outside the skeleton")
        vertices = 0
        for prim in d["meshes"][self.nodes[m]["mesh"]]["primitives"]:
            pos = self.glb.accessor(prim["attributes"]["POSITION"])
            jts = self.glb.accessor(prim["attributes"]["JOINTS_0"])
            wts = self.glb.accessor(prim["attributes"]["WEIGHTS_0"])
            idx = self.glb.accessor(prim["indices"])
            check(len(pos) == len(jts) == len(wts) and len(idx) % 3 == 0, "vertex attributes")
            check(all(i[0] < len(pos) for i in idx), "indices inside the vertices")
            check(all(abs(sum(w) - 1) < 1e-6 for w in wts), "weights sum to 1")
            check(all(max(j) < len(joints) for j in jts), "JOINTS_0 index the skin's joints")
            # Counter-clockwise seen from outside (glTF's front faces; back faces are culled):
            # each bone shape is 6 vertices, its faces' normals point away from its centre.
            for t in range(0, len(idx), 3):
                a, b, c = (pos[i[0]] for i in idx[t:t + 3])
                first = idx[t][0] // 6 * 6
                centre = [sum(pos[first + k][j] for k in range(6)) / 6 for j in range(3)]
                u = [b[j] - a[j] for j in range(3)]
                v = [c[j] - a[j] for j in range(3)]
                n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                     u[0] * v[1] - u[1] * v[0]]
                out = [(a[j] + b[j] + c[j]) / 3 - centre[j] for j in range(3)]
                check(sum(x * y for x, y in zip(n, out)) > 0, f"triangle {t // 3} faces outward")
            vertices += len(pos)
        return len(joints), vertices


def glb_vs_csv(path, csv):
    """Largest distance (metres) between the joint positions of the .glb and the CSV's over every
    frame and joint; frame k of the file is the k-th frame of each side of the CSV."""
    model = Model(path)
    per_side = read_pose_csv(csv)
    check(all(len(v) == model.frames for v in per_side.values()),
          f"{model.frames} glTF frames, CSV frames per side: "
          f"{ {s: len(v) for s, v in per_side.items()} }")
    index = {name: i for i, name in enumerate(model.names)}
    worst, where = 0.0, ""
    for k in range(model.frames):
        world = model.world(k)
        for side, frames in per_side.items():
            for joint, (x, y, z) in frames[k].items():
                name = f"{side}_{joint}"
                check(name in index, f"node {name}")
                p = world[index[name]][0]
                e = math.dist(p, (-x, y, -z))  # body (x, y, z) is glTF (-x, y, -z)
                if e > worst:
                    worst, where = e, f"{name} at frame {k}"
    return worst, where, model


# --- tests ---------------------------------------------------------------------------------------

def test_round_trip():
    """Simulator truth of three motions, both sides and one: the reader's forward kinematics
    within 0.1 mm of the CSV, 1 + 28 joints per side, frame k at k / 100 s, a valid skin."""
    for motion in ("default", "fist", "wrist_circles"):
        truth = sim_truth(f"{motion}.csv", "--duration", "2", "--motion", motion, "--seed", "4")
        glb = os.path.join(TMP, f"{motion}.glb")
        p = run("export", truth, "--format", "gltf", "--out", glb)
        check("glTF binary, 200 frames at 100 Hz, 57 skin joints (left+right)" in p.stdout,
              p.stdout)
        worst, where, model = glb_vs_csv(glb, truth)
        print(f"{motion}: glTF forward kinematics vs pose CSV: max {worst * 1e3:.4f} mm ({where})")
        check(worst < 1e-4, f"{motion}: positions within 0.1 mm: {worst * 1e3:.4f} mm")
        check(all(abs(t - k / 100) < 1e-6 for k, t in enumerate(model.times)), "k / 100 s")
        joints, vertices = model.check_skin()
        check(joints == 57 and vertices == 2 * 27 * 6, f"{joints} joints, {vertices} vertices")
        check(model.names[model.roots[0]] == "body", "one body root")
        check(sum(1 for k in model.channels if k[1] == "rotation") == 56, "56 rotation channels")
        check(not any(k[1] == "translation" for k in model.channels),
              "no translation channel on a rigid skeleton")
    right = os.path.join(TMP, "right.glb")
    p = run("export", truth, "--format", "gltf", "--side", "right", "--out", right)
    check("29 skin joints (right)" in p.stdout, p.stdout)
    model = Model(right)
    check(sorted(n for n in model.names if n.startswith("left")) == [], "no left joints")
    check(model.check_skin()[0] == 29, "body + 28 right joints")


def test_recording():
    """A recording with the simulator's sensor errors, solved by the engine inside export: the
    same poses as `glovekit solve` writes, on the export's grid, within 0.1 mm."""
    rec = os.path.join(TMP, "r.gkrec")
    run("-q", "sim", "--duration", "12", "--seed", "3", "--record", rec)
    glb = os.path.join(TMP, "r.glb")
    p = run("export", rec, "--format", "gltf", "--out", glb)
    rate = 100
    pose = os.path.join(TMP, "r_pose.csv")
    run("-q", "solve", rec, "--out", pose)
    grid = os.path.join(TMP, "r_grid.csv")
    if "(resampled)" in p.stdout:
        run("export", pose, "--format", "csv", "--rate", str(rate), "--out", grid)
    else:
        grid = pose
    worst, where, model = glb_vs_csv(glb, grid)
    print(f"solved recording: {model.frames} frames, max {worst * 1e3:.4f} mm ({where})")
    check(model.frames > 100, f"{model.frames} frames after the calibration")
    check(worst < 1e-4, f"solved poses within 0.1 mm: {worst * 1e3:.4f} mm")


def test_irregular_missing_nonrigid():
    """A gap (resampled, as BVH), a missing row (held and reported), and a joint whose offset is
    not rigid (a translation channel for it alone, positions still within 0.1 mm)."""
    truth = sim_truth("g.csv", "--duration", "1", "--seed", "5", "--motion", "finger_waves")
    lines = open(truth).read().splitlines()
    gap = gapped_pose_csv(truth, os.path.join(TMP, "gap.csv"))
    glb = os.path.join(TMP, "gap.glb")
    p = run("export", gap, "--format", "gltf", "--out", glb)
    check("resampled to 100 Hz" in p.stderr and "index_tip (1 frames)" in p.stderr, p.stderr)
    check("100 frames at 100 Hz (resampled)" in p.stdout, p.stdout)
    grid = os.path.join(TMP, "grid.csv")
    run("export", gap, "--format", "csv", "--rate", "100", "--out", grid)
    worst, where, _ = glb_vs_csv(glb, grid)
    print(f"irregular input: glTF vs resampled CSV max {worst * 1e3:.4f} mm ({where})")
    check(worst < 1e-4, f"resampled within 0.1 mm: {worst * 1e3:.4f} mm")
    # One row missing, not resampled: held from the frame before, reported.
    one = [l for l in lines[1:] if not (round(float(l.split(",")[0]) * 100) == 50
                                        and ",right,ring_tip," in l)]
    one.insert(0, lines[0])
    check(len(one) == len(lines) - 1, "one row dropped")
    missing = os.path.join(TMP, "missing.csv")
    open(missing, "w").write("\n".join(one) + "\n")
    p = run("export", missing, "--format", "gltf", "--out", glb)
    check("1 joint rotations held" in p.stdout, p.stdout)
    worst, where, _ = glb_vs_csv(glb, missing)
    check(worst < 1e-4, f"missing row: {worst * 1e3:.4f} mm ({where})")
    # Non-rigid: the left index tip 3 mm farther out along body x from 0.5 s on.
    stretched = []
    for l in lines:
        f = l.split(",")
        if f[0] != "t_s" and float(f[0]) >= 0.5 and f[1] == "left" and f[2] == "index_tip":
            f[3] = f"{float(f[3]) + 0.003:.6f}"
        stretched.append(",".join(f))
    path = os.path.join(TMP, "stretch.csv")
    open(path, "w").write("\n".join(stretched) + "\n")
    p = run("export", path, "--format", "gltf", "--out", glb)
    check("1 joints have a translation channel" in p.stdout, p.stdout)
    worst, where, model = glb_vs_csv(glb, path)
    check(worst < 1e-4, f"non-rigid offset reproduced: {worst * 1e3:.4f} mm ({where})")
    moving = [model.names[n] for n, path_ in model.channels if path_ == "translation"]
    check(moving == ["left_index_tip"], f"translation channels: {moving}")


def expect_refused(args, code, needle, out):
    p = run("export", *args, expect=code)
    check(needle in p.stderr, f"message '{needle}' in: {p.stderr}")
    check(not os.path.exists(out) and not glob.glob(glob.escape(out) + ".tmp*"),
          f"no output file after: {p.stderr}")


def test_bad_input():
    truth = sim_truth("b.csv", "--duration", "0.2", "--seed", "2")
    out = os.path.join(TMP, "bad.glb")
    expect_refused([truth, "--format", "gltf", "--units", "cm", "--out", out], 2,
                   "--units applies to --format bvh only", out)
    expect_refused([truth, "--format", "gltf", "--rate", "nan", "--out", out], 2,
                   "--rate must be a number of Hz", out)
    lines = open(truth).read().splitlines()
    no_tip = [l for l in lines if ",left,thumb_tip," not in l]
    path = os.path.join(TMP, "notip.csv")
    open(path, "w").write("\n".join(no_tip) + "\n")
    expect_refused([path, "--format", "gltf", "--out", out], 2,
                   "the left side has no frame with both thumb_tip and its parent thumb_distal: "
                   "the glTF needs its offset", out)
    garbage = os.path.join(TMP, "garbage.csv")
    open(garbage, "w").write(HEADER + "\n0.0,left,index_tip,1,2,3,2,0,0,0\n")
    expect_refused([garbage, "--format", "gltf", "--out", out], 2, "garbage.csv:2", out)
    # A missing input exits 1, like every command (docs/cli.md, "Exit codes").
    expect_refused([os.path.join(TMP, "absent.csv"), "--format", "gltf", "--out", out], 1,
                   "no such file", out)
    missing_dir = os.path.join(TMP, "no_such_dir", "x.glb")
    p = run("export", truth, "--format", "gltf", "--out", missing_dir, expect=1)
    check("cannot create" in p.stderr, p.stderr)
    keep = os.path.join(TMP, "keep.glb")
    open(keep, "w").write("old")
    run("export", path, "--format", "gltf", "--out", keep, expect=2)
    check(open(keep).read() == "old", "a failed export leaves the old file")


def blender_check(glb, csv, *extra):
    p = subprocess.run([BLENDER_CHECK, glb, csv, *extra], capture_output=True, text=True,
                       timeout=900)
    print(p.stdout)
    return p


def test_blender():
    """Blender's own glTF importer: every joint a bone, every frame, every bone head within 0.1 mm
    of the CSV; the same file against another motion is a mismatch (the check is not vacuous)."""
    if shutil.which(os.environ.get("BLENDER", "blender")) is None:
        print("blender not installed; skipped")
        sys.exit(SKIP)
    truth = sim_truth("blender.csv", "--duration", "2", "--seed", "7", "--motion", "fist")
    glb = os.path.join(TMP, "blender.glb")
    run("export", truth, "--format", "gltf", "--out", glb)
    p = blender_check(glb, truth)
    check(p.returncode == 0, f"check-gltf-blender.sh exit {p.returncode}\n{p.stderr}")
    check("57 bones, frames 0..199" in p.stdout and "compared 11200 bone heads in 200 frames"
          in p.stdout, "every bone at every frame compared")
    other = sim_truth("other.csv", "--duration", "2", "--seed", "7", "--motion", "pinch")
    p = blender_check(glb, other, "50")
    check(p.returncode == 1 and "MISMATCH: bone heads differ" in p.stdout,
          f"mismatch detected: exit {p.returncode}\n{p.stdout}")


def eval_one(what, source, pose_csv):
    """Exports SOURCE, imports it in Blender, compares with POSE_CSV (on the export's grid)."""
    glb = os.path.join(TMP, f"{what}.glb")
    started = time.monotonic()
    p = run("export", source, "--format", "gltf", "--out", glb)
    print(f"{what}: {p.stdout.strip()} ({time.monotonic() - started:.1f} s)")
    grid = pose_csv
    if "(resampled)" in p.stdout:  # the two gloves' clocks drift apart over a minute
        grid = os.path.join(TMP, f"{what}_grid.csv")
        run("export", pose_csv, "--format", "csv", "--rate", "100", "--out", grid)
    started = time.monotonic()
    p = blender_check(glb, grid)
    print(f"{what}: blender check {time.monotonic() - started:.1f} s wall")
    check(p.returncode == 0, f"{what}: check-gltf-blender.sh exit {p.returncode}\n{p.stderr}")


def test_blender_eval():
    """The target of issue 24: EVAL_SECONDS (60) of both sides into Blender, every joint at every
    frame within 0.1 mm of the pose CSV: the simulator's truth, and a recording with its sensor
    errors solved by the engine. Prints the figures; not a ctest (about a minute)."""
    if shutil.which(os.environ.get("BLENDER", "blender")) is None:
        print("blender not installed; skipped")
        sys.exit(SKIP)
    duration = f"{EVAL_SECONDS:g}"
    truth = sim_truth("eval.csv", "--duration", duration, "--seed", "1")
    eval_one("truth", truth, truth)
    rec = os.path.join(TMP, "eval.gkrec")
    run("-q", "sim", "--duration", duration, "--seed", "1", "--record", rec)
    solved = os.path.join(TMP, "eval_solved.csv")
    run("-q", "solve", rec, "--out", solved)
    eval_one("solved", rec, solved)


TESTS = {
    "round_trip": test_round_trip,
    "recording": test_recording,
    "irregular_missing_nonrigid": test_irregular_missing_nonrigid,
    "bad_input": test_bad_input,
    "blender": test_blender,
    "blender_eval": test_blender_eval,
}
TESTS[TEST]()
shutil.rmtree(TMP, ignore_errors=True)
print("ok")
