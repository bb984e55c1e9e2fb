#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.dependencies: docs/dependencies.md says every package scripts/setup.sh installs has a row
on the page, stating why, and that a new one goes to both in the same commit. This checks the two
lists are the same set (setup.sh's PACKAGES, the Windows ones included; the page's table rows),
and that each row's version is the start of the installed package's version where the package is
installed here (dpkg-query; a package not installed is not judged).

    dependencies_test.py SOURCE_DIR
"""
import os
import re
import subprocess
import sys


def setup_packages(text):
    body = text[text.index("PACKAGES=(") + len("PACKAGES=("):text.index("\n)\n")]
    names = []
    for line in body.splitlines():
        names += line.split("#", 1)[0].split()
    for extra in re.findall(r"PACKAGES\+=\(([^)]*)\)", text):
        names += extra.split()
    return names


def page_rows(text):
    """{package: version} from every table row whose first cell names packages in backticks."""
    rows = {}
    for first, version in re.findall(r"^\| ((?:`[^`]+`(?:, )?)+) \| ([^|]+) \|", text, re.M):
        names = re.findall(r"`([^`]+)`", first)
        version = re.sub(r"\s*\([^)]*\)", "", version)  # "1.8.1 (pkgconf)"
        versions = [v.strip() for v in version.split(",")]
        for i, name in enumerate(names):
            rows[name] = versions[min(i, len(versions) - 1)]
    return rows


def installed_version(name):
    p = subprocess.run(["dpkg-query", "-W", "-f=${Status} ${Version}", name],
                       capture_output=True, text=True)
    if p.returncode != 0 or not p.stdout.startswith("install ok installed"):
        return None
    version = p.stdout.split()[-1]
    version = re.sub(r"^\d+:", "", version)  # the epoch
    return re.sub(r"^[\d.]+\+really", "", version)  # ccache's "4.8+really4.7.5"


def main():
    source = os.path.abspath(sys.argv[1])
    with open(os.path.join(source, "scripts", "setup.sh"), encoding="utf-8") as f:
        setup = setup_packages(f.read())
    with open(os.path.join(source, "docs", "dependencies.md"), encoding="utf-8") as f:
        rows = page_rows(f.read())
    failures = []
    for name in setup:
        if name not in rows:
            failures.append("scripts/setup.sh installs %s; docs/dependencies.md has no row" % name)
    for name in rows:
        if name not in setup:
            failures.append("docs/dependencies.md has a row for %s; scripts/setup.sh does not "
                            "install it" % name)
    have_dpkg = subprocess.run(["which", "dpkg-query"], capture_output=True).returncode == 0
    judged = 0
    for name, version in sorted(rows.items()):
        got = installed_version(name) if have_dpkg else None
        if got is None:
            continue
        judged += 1
        if not got.startswith(version):
            failures.append("docs/dependencies.md gives %s %s; installed is %s" %
                            (name, version, got))
    for f in failures:
        print("FAIL: " + f)
    if failures:
        sys.exit(1)
    print("dependencies: %d packages, a row each; %d versions checked against dpkg" %
          (len(setup), judged))


if __name__ == "__main__":
    main()
