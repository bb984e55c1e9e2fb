#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Packs com.glovekit.unity with pack.py and checks what Unity would get (no Unity here):
Unity's package layout (README.md, CHANGELOG.md, LICENSE.md, Third Party Notices.md,
Documentation~/<name>.md, Samples~ with a README per sample; Unity's cus-layout and
upm-manifestPkg pages), package.json's fields and that its URLs name files of the package, the
changelog's Keep a Changelog form with the package's version as its newest entry, the version
equal to the SDK's, the Runtime's .asmdef, the binding's sources copied once and unchanged, a
native plugin per platform with its import settings, a .meta for every asset with unique GUIDs
and none inside the folders Unity does not import (Documentation~, Samples~), the tarball's npm
layout, and that the packed Runtime and the sample compile with mcs (C# 7.2; the sample against
a stub of the UnityEngine types it uses).

Usage: check_package.py --out DIR --linux-lib PATH --abi-json PATH --mcs PATH
                        --sdk-version X.Y.Z --homepage URL [--windows-dll PATH] [--require-windows]
--windows-dll is packed and checked only if the file exists (the dev ctest: the mingw build is
optional); --require-windows fails without it (scripts/test-windows.sh: the package CI ships).
The package and its tarball are left in DIR; the check's scratch files go to DIR/check/.
"""

import argparse
import ctypes
import glob
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tarfile

HERE = os.path.dirname(os.path.abspath(__file__))
UNITY = os.path.dirname(HERE)
CSHARP_SRC = os.path.join(UNITY, "..", "csharp", "src")
# How Unity compiles a package's C# (C# 7.2, warnings as errors), for every check that compiles.
MCS_FLAGS = ["-nologo", "-langversion:7.2", "-target:library", "-warnaserror+"]
errors = []


def pack(out, linux_lib, windows_dll=None, tarball=True, quiet=False):
    """Packs com.glovekit.unity into OUT with pack.py (and its tarball unless TARBALL is false);
    returns the package folder. Raises CalledProcessError when pack.py fails."""
    cmd = [sys.executable, os.path.join(UNITY, "pack.py"), "--out", out, "--linux-lib", linux_lib]
    if windows_dll:
        cmd += ["--windows-dll", windows_dll]
    if not tarball:
        cmd.append("--no-tarball")
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL if quiet else None)
    return os.path.join(out, "com.glovekit.unity")


def mcs(mcs_path, out, sources, refs=(), defines=()):
    """Compiles SOURCES into the library OUT with MCS_FLAGS; returns the finished process (its
    output captured) for the caller to judge."""
    cmd = [mcs_path] + MCS_FLAGS + ["-out:" + out] + ["-r:" + r for r in refs] + \
          ["-define:" + d for d in defines] + list(sources)
    return subprocess.run(cmd, capture_output=True, text=True)


def finish(name, failures, ok_line):
    """The check's last line and exit status: FAILED with every failure, or NAME: ok: OK_LINE."""
    if failures:
        print(f"{name}: FAILED\n  " + "\n  ".join(failures))
        return 1
    print(f"{name}: ok: {ok_line}")
    return 0


def check(condition, message):
    if not condition:
        errors.append(message)
    return condition


def elf_x86_64_shared(path):
    with open(path, "rb") as fh:
        head = fh.read(20)
    # e_ident: \x7fELF, class 2 (64-bit); e_type 3 (ET_DYN) at 16, e_machine 62 (x86-64) at 18.
    return head[:4] == b"\x7fELF" and head[4] == 2 and struct.unpack("<HH", head[16:20]) == (3, 62)


def pe_x86_64(path):
    with open(path, "rb") as fh:
        data = fh.read(4096)
    if data[:2] != b"MZ":
        return False
    pe = struct.unpack("<I", data[0x3C:0x40])[0]
    return data[pe:pe + 4] == b"PE\0\0" and struct.unpack("<H", data[pe + 4:pe + 6])[0] == 0x8664

NAME = "com.glovekit.unity"
DOC_FILE = f"Documentation~/{NAME}.md"
# Unity's package layout (docs.unity3d.com/Manual/cus-layout.html): the files at the root and the
# documentation as Documentation~/<package-name>.md.
REQUIRED_FILES = ["package.json", "README.md", "CHANGELOG.md", "LICENSE.md", "Third Party Notices.md", DOC_FILE]
LINUX_PLUGIN_REL = "Runtime/Plugins/Linux/x86_64/libglovekit.so"
WINDOWS_PLUGIN_REL = "Runtime/Plugins/Windows/x86_64/glovekit.dll"
# package.json's links, each to the file of the package that Unity opens when the link cannot be
# reached (PackageManager UI: Documentation~'s .md, CHANGELOG.md, LICENSE.md).
URL_FILES = {"documentationUrl": DOC_FILE, "changelogUrl": "CHANGELOG.md", "licensesUrl": "LICENSE.md"}
KEEP_A_CHANGELOG_SECTIONS = {"Added", "Changed", "Deprecated", "Removed", "Fixed", "Security"}


def firmware_guarded_functions():
    """The functions firmware.h declares inside `#if GK_HAS_FIRMWARE_UPDATE` (0 on _WIN32)."""
    with open(os.path.join(UNITY, os.pardir, os.pardir, "sdk", "include", "glovekit", "firmware.h")) as fh:
        text = fh.read()
    m = re.search(r"^#if GK_HAS_FIRMWARE_UPDATE\n(.*?)^#endif /\* GK_HAS_FIRMWARE_UPDATE \*/", text, re.S | re.M)
    if not m:
        return set()
    body = re.sub(r"/\*.*?\*/", "", m.group(1), flags=re.S)
    return set(re.findall(r"\b(gk_[a-z0-9_]+)\s*\(", body))


def version_key(text):
    return tuple(int(x) for x in text.split("."))


def check_changelog(path, version):
    """Keep a Changelog: '# Changelog', then '## [X.Y.Z] - YYYY-MM-DD' entries, newest first, the
    newest the package's version, each with '### Added' (Changed, ...) sections of bullets."""
    with open(path, encoding="utf-8") as fh:
        lines = fh.read().split("\n")
    check(lines[0] == "# Changelog", "CHANGELOG.md does not start with '# Changelog'")
    entries = []  # [version, date, {section: bullets}]
    section = None
    for n, line in enumerate(lines, 1):
        if line.startswith("## "):
            m = re.fullmatch(r"## \[(\d+\.\d+\.\d+)\] - (\d{4}-\d{2}-\d{2})", line)
            check(m is not None, f"CHANGELOG.md:{n}: not '## [X.Y.Z] - YYYY-MM-DD': {line}")
            if m:
                entries.append([m.group(1), m.group(2), {}])
            section = None
        elif line.startswith("### "):
            name = line[4:]
            check(name in KEEP_A_CHANGELOG_SECTIONS, f"CHANGELOG.md:{n}: unknown section '{name}'")
            check(bool(entries), f"CHANGELOG.md:{n}: a section before the first version")
            if entries:
                section = name
                entries[-1][2].setdefault(name, 0)
        elif line.startswith("- ") and entries and section:
            entries[-1][2][section] += 1
    check(bool(entries), "CHANGELOG.md has no version entry")
    if not entries:
        return
    check(entries[0][0] == version, f"CHANGELOG.md's newest entry is {entries[0][0]}, package.json has {version}")
    for (v1, d1, _), (v2, d2, _) in zip(entries, entries[1:]):
        check(version_key(v1) > version_key(v2), f"CHANGELOG.md: {v1} is listed above {v2}, not newer")
        check(d1 >= d2, f"CHANGELOG.md: {v1} ({d1}) is dated before {v2} ({d2})")
    for v, _, sections in entries:
        check(sections and all(sections.values()), f"CHANGELOG.md: {v} has an empty entry or section")


def check_metas(pkg):
    """A .meta beside every asset Unity imports, unique GUIDs, no orphans, none in ~ folders."""
    # Every asset has a .meta (Samples~ and Tests~ are not imported), GUIDs unique, no orphan metas.
    guids = {}
    for root, dirs, files in os.walk(pkg):
        dirs[:] = [d for d in dirs if not d.endswith("~")]
        for name in dirs + files:
            path = os.path.join(root, name)
            rel = os.path.relpath(path, pkg)
            if name.endswith(".meta"):
                check(os.path.exists(path[:-5]), "orphan meta " + rel)
                with open(path) as fh:
                    g = [l.split()[1] for l in fh if l.startswith("guid:")]
                check(len(g) == 1 and len(g[0]) == 32, "bad guid in " + rel)
                if g:
                    check(g[0] not in guids, f"guid of {rel} also in {guids.get(g[0])}")
                    guids[g[0]] = rel
            else:
                check(os.path.exists(path + ".meta"), "no meta for " + rel)
    # Folders ending in ~ are not imported (Unity's "hidden" rule); a .meta there would be
    # stale the day the sample is imported into Assets/, where Unity writes its own.
    for root, dirs, files in os.walk(pkg):
        if any(part.endswith("~") for part in os.path.relpath(root, pkg).split(os.sep)):
            for name in files:
                check(not name.endswith(".meta"),
                      "a .meta in a folder Unity does not import: " + os.path.relpath(os.path.join(root, name), pkg))
    return guids


def check_layout(pkg, manifest, homepage, sdk_version):
    """The files and package.json fields of Unity's layout and manifest pages."""
    for rel in REQUIRED_FILES:
        path = os.path.join(pkg, rel)
        check(os.path.isfile(path) and open(path, "rb").read().strip() != b"", f"{rel} is missing or empty")
    check(re.fullmatch(r"[a-z0-9][a-z0-9._-]*", manifest["name"]) is not None and len(manifest["name"]) <= 214,
          "package.json: name is not a lower-case reverse-domain name")
    check(re.fullmatch(r"\d+\.\d+\.\d+", manifest["version"]) is not None, "package.json: version is not X.Y.Z")
    check(manifest["version"] == sdk_version,
          f"package.json version {manifest['version']} is not the SDK's {sdk_version} (CMakeLists.txt)")
    check(re.fullmatch(r"\d{4}\.\d+", manifest.get("unity", "")) is not None, "package.json: unity is not YYYY.N")
    for key in ("displayName", "description"):
        check(bool(str(manifest.get(key, "")).strip()), f"package.json: no {key}")
    check(bool(manifest.get("author", {}).get("name")), "package.json: author has no name")
    # Each link names the file of this package at this version under the project's home page, so a
    # version bump that misses one fails here.
    base = f"{homepage.rstrip('/')}/unity/{manifest['version']}/"
    for key, rel in URL_FILES.items():
        url = manifest.get(key, "")
        check(url == base + rel, f"package.json: {key} is '{url}', expected '{base + rel}'")
        check(os.path.isfile(os.path.join(pkg, rel)), f"package.json: {key} names {rel}, not in the package")
    docs = [f for f in os.listdir(os.path.join(pkg, "Documentation~")) if f.endswith(".md")] \
        if os.path.isdir(os.path.join(pkg, "Documentation~")) else []
    # Unity opens index.md, else tableofcontents.md, else the first .md in name order: the
    # package's page must be the one it opens; every other page is reached from it by a link.
    main_doc = os.path.basename(DOC_FILE)
    opened = next((f for f in ("index.md", "tableofcontents.md") if f in docs), min(docs, default=None))
    check(opened == main_doc, f"Documentation~ holds {sorted(docs)}: Unity would open {opened}, not {DOC_FILE}")
    if main_doc in docs:
        with open(os.path.join(pkg, DOC_FILE), encoding="utf-8") as fh:
            main_text = fh.read()
        for other in sorted(set(docs) - {main_doc}):
            check(f"({other})" in main_text, f"Documentation~/{other} is not linked from {DOC_FILE}")
    if os.path.isfile(os.path.join(pkg, "CHANGELOG.md")):
        check_changelog(os.path.join(pkg, "CHANGELOG.md"), manifest["version"])
    for sample in manifest.get("samples", []):
        for key in ("displayName", "description", "path"):
            check(bool(sample.get(key)), f"package.json: a sample without {key}")
        path = sample.get("path", "")
        check(path.startswith("Samples~/"), f"sample {path}: not under Samples~/")
        readme = os.path.join(pkg, path, "README.md")
        check(os.path.isfile(readme), f"sample {path}: no README.md")
        if os.path.isfile(readme):
            with open(readme, encoding="utf-8") as fh:
                text = fh.read()
            check("Add package from tarball" in " ".join(text.split()),
                  f"sample {path}: README.md does not start from 'Add package from tarball'")
            # Every Inspector field of the sample's components is described in its README.
            for cs in glob.glob(os.path.join(pkg, path, "*.cs")):
                with open(cs, encoding="utf-8") as fh:
                    fields = re.findall(r"^\s*(?:\[[^\]]*\]\s*)*public (?!static|const|sealed|void)[\w.<>\[\]]+ (\w+)"
                                        r"\s*(?:=|;)", fh.read(), re.M)
                check(bool(fields), f"{os.path.basename(cs)}: no public fields found")
                for field in fields:
                    check(f"`{field}`" in text, f"sample {path}: README.md does not describe the field {field}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--linux-lib", required=True)
    ap.add_argument("--abi-json", required=True)
    ap.add_argument("--mcs", required=True)
    ap.add_argument("--sdk-version", required=True, help="the SDK's version (CMake's PROJECT_VERSION)")
    ap.add_argument("--homepage", required=True, help="the project's home page (CMake's HOMEPAGE_URL)")
    ap.add_argument("--windows-dll")
    ap.add_argument("--require-windows", action="store_true",
                    help="fail unless --windows-dll is a PE x86-64 DLL exporting the C API")
    args = ap.parse_args()
    windows = args.windows_dll if args.windows_dll and os.path.isfile(args.windows_dll) else None
    if args.require_windows and not windows:
        print(f"check_package: FAILED\n  --require-windows: no glovekit.dll at {args.windows_dll} "
              "(scripts/build-windows.sh builds it)")
        return 1
    scratch = os.path.join(args.out, "check")
    os.makedirs(scratch, exist_ok=True)

    pkg = pack(args.out, args.linux_lib, windows)

    # package.json: the name, the library's version, the sample's folder.
    with open(os.path.join(pkg, "package.json")) as fh:
        manifest = json.load(fh)
    with open(args.abi_json) as fh:
        abi_version = json.load(fh)["version"]
    check(manifest["name"] == "com.glovekit.unity", "package name " + manifest["name"])
    check(manifest["version"] == abi_version,
          f"package.json version {manifest['version']} is not the header's {abi_version}")
    check_layout(pkg, manifest, args.homepage, args.sdk_version)
    check("unity" in manifest and "displayName" in manifest, "package.json lacks unity/displayName")
    check(manifest.get("license") == "Apache-2.0", "package.json: license is not Apache-2.0")
    with open(os.path.join(UNITY, os.pardir, os.pardir, "LICENSE"), "rb") as a, \
            open(os.path.join(pkg, "LICENSE.md"), "rb") as b:
        check(a.read() == b.read(), "LICENSE.md is not the repository's LICENSE")
    for sample in manifest.get("samples", []):
        check(os.path.isdir(os.path.join(pkg, sample["path"])), "sample folder missing: " + sample["path"])
    check(len(manifest.get("samples", [])) == 1, "one sample expected")

    with open(os.path.join(pkg, "Runtime", "GloveKit.Runtime.asmdef")) as fh:
        asmdef = json.load(fh)
    check(asmdef["name"] == "GloveKit.Runtime", "asmdef name " + asmdef["name"])
    check(asmdef.get("noEngineReferences") is True, "the Runtime must not depend on UnityEngine")

    # The binding's sources: all of them, byte for byte, and nothing else.
    src = sorted(os.path.basename(p) for p in glob.glob(os.path.join(CSHARP_SRC, "*.cs")))
    packed = sorted(os.path.basename(p) for p in glob.glob(os.path.join(pkg, "Runtime", "GloveKit", "*.cs")))
    check(src == packed, f"Runtime/GloveKit has {packed}, bindings/csharp/src has {src}")
    for name in src:
        with open(os.path.join(CSHARP_SRC, name), "rb") as a, open(os.path.join(pkg, "Runtime", "GloveKit", name), "rb") as b:
            check(a.read() == b.read(), name + " differs from bindings/csharp/src")

    # Native plugins with their platform settings.
    linux = os.path.join(pkg, "Runtime", "Plugins", "Linux", "x86_64", "libglovekit.so")
    check(os.path.isfile(linux) and elf_x86_64_shared(linux), "no x86-64 ELF shared object at " + linux)
    if os.path.isfile(linux):
        # The packed (stripped) file is the working library of the header's version.
        lib = ctypes.CDLL(os.path.abspath(linux))
        lib.gk_version.restype = ctypes.c_uint32
        major, minor, patch = (int(x) for x in abi_version.split("."))
        check(lib.gk_version() == (major << 22) | (minor << 12) | patch,
              f"the packed libglovekit.so reports version {lib.gk_version():#x}, not {abi_version}")
    with open(linux + ".meta") as fh:
        lmeta = fh.read()
    check("PluginImporter" in lmeta and "OS: Linux" in lmeta and "Standalone: Linux64" in lmeta,
          "the Linux plugin's meta does not enable Linux64 and the Linux editor")
    win = os.path.join(pkg, "Runtime", "Plugins", "Windows", "x86_64", "glovekit.dll")
    if windows:
        check(os.path.isfile(win) and pe_x86_64(win), "no x86-64 PE DLL at " + win)
        with open(win + ".meta") as fh:
            check("Standalone: Win64" in fh.read(), "the Windows plugin's meta does not enable Win64")
        objdump = shutil.which("x86_64-w64-mingw32-objdump")
        check(objdump or not args.require_windows,
              "--require-windows: x86_64-w64-mingw32-objdump is missing (binutils-mingw-w64)")
        if objdump:
            # The DLL's export table: every function of the C API but those firmware.h declares
            # only where GK_HAS_FIRMWARE_UPDATE is 1, which it is not on Windows.
            out = subprocess.run([objdump, "-p", win], check=True, capture_output=True, text=True).stdout
            exports = set(re.findall(r"\b(gk_[a-z0-9_]+)\b", out))
            with open(args.abi_json) as fh:
                functions = set(json.load(fh)["functions"])
            not_on_windows = firmware_guarded_functions()
            check(not_on_windows and not_on_windows <= functions,
                  f"firmware.h's GK_HAS_FIRMWARE_UPDATE block: {sorted(not_on_windows)} not in the ABI list")
            missing = sorted(functions - not_on_windows - exports)
            check(not missing, "glovekit.dll does not export " + ", ".join(missing))
            print(f"check_package: glovekit.dll exports {len(functions & exports)} of the {len(functions)} "
                  f"functions; without GK_HAS_FIRMWARE_UPDATE: {', '.join(sorted(functions - exports))}")
    else:
        check(not os.path.exists(os.path.dirname(win)), "a Windows plugin folder without a DLL")
        print("check_package: no mingw DLL, Linux plugin only")

    guids = check_metas(pkg)
    check(not os.path.exists(os.path.join(pkg, "Tests~")), "Tests~ was packed")
    check(not os.path.exists(os.path.join(pkg, "pack.py")), "pack.py was packed")

    tgz = os.path.join(args.out, f"com.glovekit.unity-{manifest['version']}.tgz")
    with tarfile.open(tgz) as tar:
        names = tar.getnames()
    check(all(n == "package" or n.startswith("package/") for n in names), "tarball entries outside package/")
    staged = set()
    for root, dirs, files in os.walk(pkg):
        for name in dirs + files:
            staged.add("package/" + os.path.relpath(os.path.join(root, name), pkg).replace(os.sep, "/"))
    check(set(names) - {"package"} == staged,
          f"the tarball and the package folder differ: {sorted(set(names) ^ staged - {'package'})[:5]}")
    for required in REQUIRED_FILES + ["Runtime/GloveKit/Device.cs", LINUX_PLUGIN_REL]:
        check("package/" + required in names, "the tarball lacks " + required)
    if windows:
        check("package/" + WINDOWS_PLUGIN_REL in names, "the tarball lacks " + WINDOWS_PLUGIN_REL)

    # The packed Runtime compiles on its own, and the sample against it.
    runtime_dll = os.path.join(scratch, "GloveKit.Runtime.dll")
    runtime_src = sorted(glob.glob(os.path.join(pkg, "Runtime", "**", "*.cs"), recursive=True))
    r = mcs(args.mcs, runtime_dll, runtime_src)
    check(r.returncode == 0, "the packed Runtime does not compile:\n" + r.stdout + r.stderr)
    stub_dll = os.path.join(scratch, "UnityEngine.dll")
    r = mcs(args.mcs, stub_dll, [os.path.join(HERE, "UnityEngineStub.cs")])
    check(r.returncode == 0, "the UnityEngine stub does not compile:\n" + r.stdout + r.stderr)
    sample_src = sorted(glob.glob(os.path.join(pkg, "Samples~", "**", "*.cs"), recursive=True))
    check(len(sample_src) >= 1, "no sample source")
    r = mcs(args.mcs, os.path.join(scratch, "GloveKit.Samples.HandRig.dll"), sample_src, [runtime_dll, stub_dll])
    check(r.returncode == 0, "the sample does not compile:\n" + r.stdout + r.stderr)
    # The README's example (the ```csharp block under "## Use") compiles as written too.
    with open(os.path.join(HERE, os.pardir, "README.md"), encoding="utf-8") as fh:
        use = fh.read().split("\n## Use\n", 1)
    m = re.search(r"```csharp\n(.*?)```", use[1], re.S) if len(use) == 2 else None
    check(m is not None, "README.md: no ```csharp block under '## Use'")
    if m is not None:
        check("errors=0" not in m.group(1), "README.md's example hides behind errors=0")
        example = os.path.join(scratch, "readme_example.cs")
        with open(example, "w", encoding="utf-8") as fh:
            fh.write(m.group(1))
        r = mcs(args.mcs, os.path.join(scratch, "readme_example.dll"), [example], [runtime_dll, stub_dll])
        check(r.returncode == 0, "README.md's example does not compile as written:\n" + r.stdout
              + r.stderr)

    return finish("check_package", errors,
                  f"{len(guids)} metas, {len(names)} tarball entries, {len(runtime_src)} runtime sources")


if __name__ == "__main__":
    sys.exit(main())
