#!/usr/bin/env python3
"""Every source file of GloveKit starts with its licence: `SPDX-License-Identifier: Apache-2.0`.

  scripts/spdx-headers.py          check: name each source file without the line, exit 1 if any
  scripts/spdx-headers.py --fix    add the line where it is missing (after a #! line)

Source files: C and C++ (.c .h .cpp .hpp), C# (.cs), linker scripts (.ld), Python (.py), shell
(.sh), CMake (CMakeLists.txt, .cmake), the configured templates (.in) and TOML. The file list is
`git ls-files` in a clone, else every file under the tree (a release tarball). The line must be
within the first three lines of the file; its comment style is the language's.
"""
import os
import subprocess
import sys

TAG = "SPDX-License-Identifier: Apache-2.0"
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STYLE = {".cpp": "//", ".hpp": "//", ".cs": "//", ".c": "/*", ".h": "/*", ".ld": "/*",
         ".py": "#", ".sh": "#", ".cmake": "#", ".in": "#", ".toml": "#"}
SKIP_DIRS = {".git", "build", "node_modules", "__pycache__"}


def source_files():
    try:
        out = subprocess.run(["git", "-C", ROOT, "ls-files"], capture_output=True, text=True,
                             check=True).stdout.split("\n")
        files = [f for f in out if f]
    except (OSError, subprocess.CalledProcessError):
        files = []
        for d, dirs, names in os.walk(ROOT):
            dirs[:] = [x for x in dirs if x not in SKIP_DIRS and not x.startswith("build")]
            files += [os.path.relpath(os.path.join(d, n), ROOT) for n in names]
    for rel in sorted(files):
        name = os.path.basename(rel)
        style = "#" if name == "CMakeLists.txt" else STYLE.get(os.path.splitext(name)[1])
        if style and os.path.isfile(os.path.join(ROOT, rel)):
            yield rel, style


def has_tag(text):
    return any(TAG in line for line in text.split("\n", 3)[:3])


def main():
    fix = "--fix" in sys.argv[1:]
    missing = []
    for rel, style in source_files():
        path = os.path.join(ROOT, rel)
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        if has_tag(text):
            continue
        if not fix:
            missing.append(rel)
            continue
        line = f"/* {TAG} */\n" if style == "/*" else f"{style} {TAG}\n"
        if text.startswith("#!"):
            first, _, rest = text.partition("\n")
            text = first + "\n" + line + rest
        else:
            text = line + text
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
        missing.append(rel)
    if fix:
        print(f"spdx-headers: added the licence line to {len(missing)} files")
        return 0
    if missing:
        for rel in missing:
            print(f"{rel}: no '{TAG}' in its first three lines (scripts/spdx-headers.py --fix)")
        print(f"spdx-headers: {len(missing)} source files without their licence line")
        return 1
    print("spdx-headers: every source file carries its licence line")
    return 0


if __name__ == "__main__":
    sys.exit(main())
