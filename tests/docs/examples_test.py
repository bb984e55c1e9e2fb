#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.examples: the command examples a newcomer copies from README.md and docs/cli.md, run as
written, line by line, in an empty directory (`glovekit` on the PATH, `scripts/` and
`build/dev/samples/cli/glovekit` where the examples expect them, the Python binding importable as
after `pip install`). Every line must exit 0; the Blender checks count as skipped (exit 77)
where blender is not installed.

    examples_test.py GLOVEKIT LIBGLOVEKIT SOURCE_DIR

The examples (each a block of the doc, extracted here, so an edit of the doc is what is run):
  docs/cli.md "Export to Blender", "Export to glTF", "Joint angles and range of motion";
  README.md "Joint angles and range of motion".
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def section(text, heading):
    parts = text.split("\n## " + heading + "\n", 1)
    if len(parts) != 2:
        return None
    return parts[1].split("\n## ", 1)[0]


def indented_block(body):
    """The first block of lines indented by 4 spaces (a Markdown code block)."""
    m = re.search(r"((?:^    \S.*\n)+)", body, re.M)
    return [line[4:] for line in m.group(1).splitlines()] if m else []


def fenced_block(body):
    m = re.search(r"```sh\n(.*?)```", body, re.S)
    return m.group(1).splitlines() if m else []


def main():
    glovekit, library, source = (os.path.abspath(a) for a in sys.argv[1:4])
    with open(os.path.join(source, "docs", "cli.md"), encoding="utf-8") as f:
        cli = f.read()
    with open(os.path.join(source, "README.md"), encoding="utf-8") as f:
        readme = f.read()
    examples = []
    for heading in ("Export to Blender", "Export to glTF", "Joint angles and range of motion"):
        body = section(cli, heading)
        lines = indented_block(body) if body else []
        if not lines:
            fail('docs/cli.md "%s": no example block found' % heading)
        examples.append(("docs/cli.md " + heading, lines))
    body = section(readme, "Joint angles and range of motion")
    lines = fenced_block(body) if body else []
    if not lines:
        fail('README.md "Joint angles and range of motion": no ```sh block found')
    examples.append(("README.md Joint angles and range of motion", lines))

    for name, lines in examples:
        work = tempfile.mkdtemp(prefix="gk-docs-examples-")
        bindir = os.path.join(work, ".bin")
        os.makedirs(bindir)
        os.symlink(glovekit, os.path.join(bindir, "glovekit"))
        os.symlink(sys.executable, os.path.join(bindir, "python3"))
        os.symlink(os.path.join(source, "scripts"), os.path.join(work, "scripts"))
        os.makedirs(os.path.join(work, "build", "dev", "samples", "cli"))
        os.symlink(glovekit, os.path.join(work, "build", "dev", "samples", "cli", "glovekit"))
        env = dict(os.environ, PATH=bindir + os.pathsep + os.environ.get("PATH", ""),
                   PYTHONPATH=os.path.join(source, "bindings", "python", "src"),
                   GLOVEKIT_LIBRARY=library, MPLBACKEND="Agg",
                   GLOVEKIT_CONFIG_DIR=os.path.join(work, ".config"))
        for line in lines:
            start = time.monotonic()
            p = subprocess.run(["bash", "-c", line], cwd=work, env=env, capture_output=True,
                               text=True, timeout=300)
            took = time.monotonic() - start
            if p.returncode == 77 and "check-" in line:
                print("skipped (no blender): %s" % line)
                continue
            if p.returncode != 0:
                fail("%s: `%s` exits %d\nstdout: %s\nstderr: %s" %
                     (name, line, p.returncode, p.stdout[-1500:], p.stderr[-1500:]))
            else:
                print("ok (%.1f s): %s" % (took, line))
        if name.endswith("Joint angles and range of motion") and name.startswith("docs/cli.md"):
            for out in ("angles.csv", "rom.png", "rom.svg"):
                if not os.path.isfile(os.path.join(work, out)):
                    fail("%s: wrote no %s" % (name, out))
        if not failures:
            shutil.rmtree(work, ignore_errors=True)
    if failures:
        print("%d failure(s)" % len(failures))
        sys.exit(1)
    print("examples: ok")


if __name__ == "__main__":
    main()
