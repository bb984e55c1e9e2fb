#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Each layout rule of check_package.py fails on the package broken in its one way, and names it.

Stages the package once with pack.py (no tarball), checks that the copy as packed passes every
layout and .meta rule, then for each case breaks a fresh copy in one way and checks that the
rules report exactly that. Also: --require-windows without a DLL fails before packing, and the
functions the DLL may lack are firmware.h's guarded ones, all of them in the ABI list.

Usage: check_package_rules_test.py --out DIR --linux-lib PATH --abi-json PATH
                                   --sdk-version X.Y.Z --homepage URL
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import check_package as cp  # noqa: E402  (the module under test, beside this file)

failures = []


def run_rules(pkg, homepage, sdk_version):
    cp.errors.clear()
    with open(os.path.join(pkg, "package.json")) as fh:
        manifest = json.load(fh)
    cp.check_layout(pkg, manifest, homepage, sdk_version)
    cp.check_metas(pkg)
    return list(cp.errors)


def edit(path, old, new):
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    if old not in text:
        raise SystemExit(f"check_package_rules_test: '{old}' not in {path}: the case needs updating")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text.replace(old, new, 1))


def empty_first_section(path, heading):
    """Leaves the first section under HEADING with no text: its bullets, however many, gone."""
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    start = text.find(heading + "\n")
    if start < 0:
        raise SystemExit(f"check_package_rules_test: '{heading}' not in {path}: the case needs updating")
    body = start + len(heading) + 1
    end = len(text)
    for marker in ("\n### ", "\n## "):
        i = text.find(marker, body)
        if i >= 0:
            end = min(end, i)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text[:body] + "\n" + text[end:])


def edit_manifest(pkg, key, value):
    path = os.path.join(pkg, "package.json")
    with open(path) as fh:
        manifest = json.load(fh)
    manifest[key] = value
    with open(path, "w") as fh:
        json.dump(manifest, fh, indent=2)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--linux-lib", required=True)
    ap.add_argument("--abi-json", required=True)
    ap.add_argument("--sdk-version", required=True)
    ap.add_argument("--homepage", required=True)
    args = ap.parse_args()

    packed = cp.pack(args.out, args.linux_lib, tarball=False, quiet=True)
    clean = run_rules(packed, args.homepage, args.sdk_version)
    if clean:
        failures.append("the package as packed does not pass: " + "; ".join(clean))

    v = args.sdk_version
    major, minor, patch = (int(x) for x in v.split("."))
    newer = f"{major}.{minor + 1}.0"
    changelog = "CHANGELOG.md"
    sample_readme = "Samples~/HandRig/README.md"
    # (name, how to break the copy, a regular expression the report must match)
    cases = [
        ("no CHANGELOG.md", lambda p: os.remove(os.path.join(p, changelog)), r"CHANGELOG\.md is missing"),
        ("empty notices", lambda p: open(os.path.join(p, "Third Party Notices.md"), "w").close(),
         r"Third Party Notices\.md is missing or empty"),
        ("no Documentation~ file", lambda p: os.remove(os.path.join(p, cp.DOC_FILE)),
         r"Documentation~/com\.glovekit\.unity\.md is missing"),
        ("two Documentation~ files", lambda p: open(os.path.join(p, "Documentation~", "index.md"), "w").write("x"),
         r"Documentation~ holds .*index\.md"),
        ("an unlinked Documentation~ page",
         lambda p: open(os.path.join(p, "Documentation~", "extra.md"), "w").write("x"),
         r"Documentation~/extra\.md is not linked"),
        ("documentationUrl of another version",
         lambda p: edit_manifest(p, "documentationUrl", f"{args.homepage}/unity/0.1.0/{cp.DOC_FILE}"),
         r"documentationUrl is .*0\.1\.0"),
        ("licensesUrl elsewhere",
         lambda p: edit_manifest(p, "licensesUrl", "https://www.apache.org/licenses/LICENSE-2.0"),
         r"licensesUrl is 'https://www\.apache\.org"),
        ("no changelogUrl", lambda p: edit_manifest(p, "changelogUrl", ""), r"changelogUrl is ''"),
        ("version not the SDK's", lambda p: edit_manifest(p, "version", newer),
         rf"version {re.escape(newer)} is not the SDK's {re.escape(v)}"),
        ("bad unity field", lambda p: edit_manifest(p, "unity", "2019"), r"unity is not YYYY\.N"),
        ("changelog newest entry not the version",
         lambda p: edit(os.path.join(p, changelog), f"## [{v}]", f"## [{newer}] - 2027-01-01\n\n### Added\n\n"
                        f"- More.\n\n## [{v}]"),
         rf"newest entry is {re.escape(newer)}, package.json has {re.escape(v)}"),
        ("changelog out of order",
         lambda p: edit(os.path.join(p, changelog), "## [0.6.0]", f"## [{newer}]"),
         rf"{re.escape('0.7.0')} is listed above {re.escape(newer)}"),
        ("changelog heading not Keep a Changelog's",
         lambda p: edit(os.path.join(p, changelog), f"## [{v}] - ", f"## {v} "), r"not '## \[X\.Y\.Z\] - YYYY-MM-DD'"),
        ("changelog section not Keep a Changelog's",
         lambda p: edit(os.path.join(p, changelog), "### Fixed", "### Improved"), r"unknown section 'Improved'"),
        ("changelog empty section",
         lambda p: empty_first_section(os.path.join(p, changelog), "### Fixed"),
         r"\d+\.\d+\.\d+ has an empty entry or section"),  # the newest entry with a Fixed section
        ("a .meta inside Samples~",
         lambda p: open(os.path.join(p, sample_readme + ".meta"), "w").write("fileFormatVersion: 2\n"),
         r"a \.meta in a folder Unity does not import: Samples~/HandRig/README\.md\.meta"),
        ("a .meta inside Documentation~",
         lambda p: open(os.path.join(p, cp.DOC_FILE + ".meta"), "w").write("fileFormatVersion: 2\n"),
         r"a \.meta in a folder Unity does not import: Documentation~"),
        ("an asset without its .meta", lambda p: os.remove(os.path.join(p, "CHANGELOG.md.meta")),
         r"no meta for CHANGELOG\.md"),
        ("no sample README", lambda p: os.remove(os.path.join(p, sample_readme)), r"Samples~/HandRig: no README\.md"),
        ("sample README without the tarball step",
         lambda p: edit(os.path.join(p, sample_readme), "**Add package from\n   tarball...**", "**Add package**"),
         r"does not start from 'Add package from tarball'"),
        ("sample README missing a field",
         lambda p: edit(os.path.join(p, sample_readme), "| `extraDisplayLatencyMs` |", "| extra latency |"),
         r"does not describe the field extraDisplayLatencyMs"),
        ("sample outside Samples~",
         lambda p: edit_manifest(p, "samples", [{"displayName": "x", "description": "y", "path": "Runtime"}]),
         r"sample Runtime: not under Samples~/"),
    ]
    for name, breaker, expected in cases:
        copy = os.path.join(args.out, "case")
        if os.path.exists(copy):
            shutil.rmtree(copy)
        shutil.copytree(packed, copy)
        breaker(copy)
        report = run_rules(copy, args.homepage, args.sdk_version)
        if not any(re.search(expected, e) for e in report):
            failures.append(f"{name}: no report matching /{expected}/; got {report}")
        else:
            print(f"check_package_rules_test: {name}: {next(e for e in report if re.search(expected, e))}")
    shutil.rmtree(os.path.join(args.out, "case"), ignore_errors=True)

    # The DLL's allowed gaps are exactly firmware.h's guarded functions, all in the ABI list.
    with open(args.abi_json) as fh:
        functions = set(json.load(fh)["functions"])
    guarded = cp.firmware_guarded_functions()
    firmware = {f for f in functions if f.startswith("gk_firmware_")}
    if guarded != firmware:
        failures.append(f"firmware.h's GK_HAS_FIRMWARE_UPDATE block has {sorted(guarded)}, the ABI list "
                        f"{sorted(firmware)}")

    # --require-windows without the DLL: a clear failure, before anything is packed.
    r = subprocess.run([sys.executable, os.path.join(HERE, "check_package.py"), "--out",
                        os.path.join(args.out, "nodll"), "--linux-lib", args.linux_lib, "--abi-json",
                        args.abi_json, "--mcs", "mcs", "--sdk-version", v, "--homepage", args.homepage,
                        "--windows-dll", os.path.join(args.out, "absent.dll"), "--require-windows"],
                       capture_output=True, text=True)
    if r.returncode != 1 or "--require-windows: no glovekit.dll at" not in r.stdout:
        failures.append(f"--require-windows without a DLL: exit {r.returncode}, {r.stdout.strip()} {r.stderr.strip()}")
    if os.path.exists(os.path.join(args.out, "nodll", "com.glovekit.unity")):
        failures.append("--require-windows without a DLL still packed the package")

    return cp.finish("check_package_rules_test", failures,
                     f"{len(cases)} broken packages each reported, the clean one passes")


if __name__ == "__main__":
    sys.exit(main())
