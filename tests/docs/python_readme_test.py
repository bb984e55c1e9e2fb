#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.python_readme: bindings/python/README.md and the package's docstring read as an outsider
who has only them, against the binding as built (the source tree on PYTHONPATH, as after
`pip install`):

  - the "Joint angles" block runs as written on an angles CSV the CLI exports, as the block's
    comment says to make it (a short simulated session), and writes rom.png and rom.svg;
  - the "Plotting helpers" block runs as written and writes figure4.png;
  - the example of `help(glovekit)` (the package docstring) runs as written;
  - every method, property and attribute the "More of the API" list names exists where the list
    puts it (Device, Frame, Pose, Simulator, OrientationFilter, the module);
  - the "Tests" section names the ctest entries bindings/python/CMakeLists.txt registers.

    python_readme_test.py GLOVEKIT LIBGLOVEKIT SOURCE_DIR
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile
import textwrap

failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def python_block(text, heading):
    parts = text.split("\n## " + heading + "\n", 1)
    if len(parts) != 2:
        return None
    m = re.search(r"```python\n(.*?)```", parts[1].split("\n## ", 1)[0], re.S)
    return m.group(1) if m else None


def run_python(name, code, work, env):
    p = subprocess.run([sys.executable, "-c", code], cwd=work, env=env, capture_output=True,
                       text=True, timeout=120)
    if p.returncode != 0:
        fail("%s exits %d\nstdout: %s\nstderr: %s" % (name, p.returncode, p.stdout[-1500:],
                                                      p.stderr[-1500:]))
    else:
        print("ok: " + name)
    return p


def check_names(readme, source, env):
    """The names of the "More of the API" list, each looked up where the list puts it."""
    part = readme.split("More of the API", 1)[1].split("\nErrors:", 1)[0]
    probe = r"""
import re, sys, glovekit as gk
text = sys.stdin.read()
scopes = {"Device": gk.Device, "Frame": gk.Frame, "Pose": gk.Pose, "Simulator": gk.Simulator,
          "OrientationFilter": gk.OrientationFilter}
def has(cls, name):
    return hasattr(cls, name) or name in getattr(cls, "__slots__", ())
missing = []
for bullet in re.split(r"\n- ", text):
    # "A `Frame` has ..." / "a `Pose` has ...": those attributes are the class's.
    for sentence in re.split(r"(?<=[.;])\s", bullet):
        owner = re.search(r"\b[Aa] `(Frame|Pose)` has", sentence)
        # the classes the sentence names: their members may follow ("`gk.Simulator(uri)`
        # (`hello`, `next_frame` ...)")
        named = [scopes[n] for n in re.findall(r"`gk\.(\w+)\(", sentence) if n in scopes]
        for m in re.finditer(r"`(?:gk\.)?([A-Za-z_][\w.]*)(\(([^)]*)\))?", sentence):
            dotted = m.group(1)
            if dotted.startswith(("gk_", "feed", "sim")) or dotted.upper() == dotted:
                continue  # the C struct, a URI scheme, a constant in a value list
            if dotted in scopes:
                continue  # the class itself
            parts = dotted.split(".")
            if len(parts) == 1:
                where = ([scopes[owner.group(1)]] if owner else []) + named + [gk.Device]
                ok = any(has(c, dotted) for c in where) or hasattr(gk, dotted)
            else:
                obj = gk
                try:
                    for p in parts:
                        obj = getattr(obj, p)
                    ok = True
                except AttributeError:
                    ok = False
            if not ok:
                missing.append(dotted + (" (of %s)" % owner.group(1) if owner else ""))
print("\n".join(missing))
"""
    p = subprocess.run([sys.executable, "-c", probe], input=part, env=env, capture_output=True,
                       text=True, timeout=60)
    if p.returncode != 0:
        fail("the name probe failed: " + p.stderr[-1500:])
    for name in p.stdout.split("\n"):
        if name.strip():
            fail('README.md "More of the API" names `%s`, which the package does not have' % name)
    print("names checked")


def check_test_entries(readme, source):
    with open(os.path.join(source, "bindings", "python", "CMakeLists.txt"), encoding="utf-8") as f:
        cmake = f.read()
    m = re.search(r"foreach\(part ([^)]*)\)", cmake)
    parts = m.group(1).split()
    tests = readme.split("\n## Tests\n", 1)[1]
    m = re.search(r"(\d+) ctest entries \(([^)]*)\)", tests)
    if not m:
        fail('README.md "Tests": no "N ctest entries (...)" sentence')
        return
    named = [n.strip(" `.") for n in m.group(2).split(",")]
    named = [n.split(".")[-1] for n in named]
    if int(m.group(1)) != len(parts) or sorted(named) != sorted(parts):
        fail('README.md "Tests" says %s ctest entries %s; CMakeLists.txt registers %d: %s' %
             (m.group(1), named, len(parts), parts))
    else:
        print("ctest entries: %d" % len(parts))


def main():
    glovekit, library, source = (os.path.abspath(a) for a in sys.argv[1:4])
    with open(os.path.join(source, "bindings", "python", "README.md"), encoding="utf-8") as f:
        readme = f.read()
    work = tempfile.mkdtemp(prefix="gk-docs-python-")
    env = dict(os.environ, PYTHONPATH=os.path.join(source, "bindings", "python", "src"),
               GLOVEKIT_LIBRARY=library, MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1",
               GLOVEKIT_CONFIG_DIR=os.path.join(work, ".config"))
    os.makedirs(env["GLOVEKIT_CONFIG_DIR"])

    # "glovekit export REC --format angles --out angles.csv", REC a short simulated session.
    for cmd in ([glovekit, "sim", "--duration", "10", "--seed", "1", "--record", "s.gkrec"],
                [glovekit, "export", "s.gkrec", "--format", "angles", "--out", "angles.csv"]):
        p = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=120)
        if p.returncode != 0:
            fail("`%s` exits %d: %s" % (" ".join(cmd[1:]), p.returncode, p.stderr[-800:]))
    block = python_block(readme, "Joint angles")
    if block is None:
        fail('README.md "Joint angles": no ```python block')
    elif not failures:
        run_python('README.md "Joint angles"', block, work, env)
        for out in ("rom.png", "rom.svg"):
            if not os.path.isfile(os.path.join(work, out)):
                fail('README.md "Joint angles": wrote no %s' % out)

    block = python_block(readme, "Plotting helpers")
    if block is None:
        fail('README.md "Plotting helpers": no ```python block')
    else:
        run_python('README.md "Plotting helpers"', block, work, env)
        if not os.path.isfile(os.path.join(work, "figure4.png")):
            fail('README.md "Plotting helpers": wrote no figure4.png')

    # help(glovekit): the indented example of the package docstring.
    p = subprocess.run([sys.executable, "-c", "import glovekit; print(glovekit.__doc__)"],
                       env=env, capture_output=True, text=True, timeout=60)
    m = re.search(r"((?:^ {4,}\S.*\n)+)", p.stdout, re.M)
    if not m:
        fail("the glovekit package docstring has no example")
    else:
        code = textwrap.dedent(m.group(1))
        done = run_python("help(glovekit) example", code, work, env)
        if done.returncode == 0 and len(done.stdout.splitlines()) != 100:
            fail("help(glovekit) example printed %d lines, not its 100 frames" %
                 len(done.stdout.splitlines()))

    check_names(readme, source, env)
    check_test_entries(readme, source)
    if failures:
        print("%d failure(s); the files are in %s" % (len(failures), work))
        sys.exit(1)
    shutil.rmtree(work, ignore_errors=True)
    print("python readme: ok")


if __name__ == "__main__":
    main()
