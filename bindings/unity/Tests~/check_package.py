#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Packs com.glovekit.unity with pack.py and checks what Unity would get (no Unity here):
package.json, the Runtime's .asmdef, the binding's sources copied once and unchanged, a native
plugin per platform with its import settings, a .meta for every asset with unique GUIDs, the
tarball's npm layout, and that the packed Runtime and the sample compile with mcs (C# 7.2; the
sample against a stub of the UnityEngine types it uses).

Usage: check_package.py --out DIR --linux-lib PATH --abi-json PATH --mcs PATH [--windows-dll PATH]
(--windows-dll is packed and checked only if the file exists: the mingw build is optional.)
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
errors = []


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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--linux-lib", required=True)
    ap.add_argument("--abi-json", required=True)
    ap.add_argument("--mcs", required=True)
    ap.add_argument("--windows-dll")
    args = ap.parse_args()
    windows = args.windows_dll if args.windows_dll and os.path.isfile(args.windows_dll) else None

    cmd = [sys.executable, os.path.join(UNITY, "pack.py"), "--out", args.out, "--linux-lib", args.linux_lib]
    if windows:
        cmd += ["--windows-dll", windows]
    subprocess.run(cmd, check=True)
    pkg = os.path.join(args.out, "com.glovekit.unity")

    # package.json: the name, the library's version, the sample's folder.
    with open(os.path.join(pkg, "package.json")) as fh:
        manifest = json.load(fh)
    with open(args.abi_json) as fh:
        abi_version = json.load(fh)["version"]
    check(manifest["name"] == "com.glovekit.unity", "package name " + manifest["name"])
    check(manifest["version"] == abi_version,
          f"package.json version {manifest['version']} is not the header's {abi_version}")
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
        if objdump:
            # The DLL's export table: every function of the header but firmware.h's, which the
            # mingw build leaves out (no libusb/libsodium for mingw-w64).
            out = subprocess.run([objdump, "-p", win], check=True, capture_output=True, text=True).stdout
            exports = set(re.findall(r"\b(gk_[a-z0-9_]+)\b", out))
            with open(args.abi_json) as fh:
                functions = set(json.load(fh)["functions"])
            missing = sorted(f for f in functions - exports if not f.startswith("gk_firmware_"))
            check(not missing, "glovekit.dll does not export " + ", ".join(missing))
            print("check_package: glovekit.dll lacks " + ", ".join(sorted(functions - exports)))
    else:
        check(not os.path.exists(os.path.dirname(win)), "a Windows plugin folder without a DLL")
        print("check_package: no mingw DLL, Linux plugin only")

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
    check(not os.path.exists(os.path.join(pkg, "Tests~")), "Tests~ was packed")
    check(not os.path.exists(os.path.join(pkg, "pack.py")), "pack.py was packed")

    tgz = os.path.join(args.out, f"com.glovekit.unity-{manifest['version']}.tgz")
    with tarfile.open(tgz) as tar:
        names = tar.getnames()
    check(all(n == "package" or n.startswith("package/") for n in names), "tarball entries outside package/")
    check("package/package.json" in names and "package/Runtime/GloveKit/Device.cs" in names, "tarball incomplete")

    # The packed Runtime compiles on its own, and the sample against it.
    runtime_dll = os.path.join(args.out, "GloveKit.Runtime.dll")
    runtime_src = sorted(glob.glob(os.path.join(pkg, "Runtime", "**", "*.cs"), recursive=True))
    r = subprocess.run([args.mcs, "-langversion:7.2", "-target:library", "-warnaserror+", "-out:" + runtime_dll]
                       + runtime_src, capture_output=True, text=True)
    check(r.returncode == 0, "the packed Runtime does not compile:\n" + r.stdout + r.stderr)
    stub_dll = os.path.join(args.out, "UnityEngine.dll")
    r = subprocess.run([args.mcs, "-langversion:7.2", "-target:library", "-warnaserror+", "-out:" + stub_dll,
                        os.path.join(HERE, "UnityEngineStub.cs")], capture_output=True, text=True)
    check(r.returncode == 0, "the UnityEngine stub does not compile:\n" + r.stdout + r.stderr)
    sample_src = sorted(glob.glob(os.path.join(pkg, "Samples~", "**", "*.cs"), recursive=True))
    check(len(sample_src) >= 1, "no sample source")
    r = subprocess.run([args.mcs, "-langversion:7.2", "-target:library", "-warnaserror+",
                        "-out:" + os.path.join(args.out, "GloveKit.Samples.HandRig.dll"),
                        "-r:" + runtime_dll, "-r:" + stub_dll] + sample_src, capture_output=True, text=True)
    check(r.returncode == 0, "the sample does not compile:\n" + r.stdout + r.stderr)
    # The README's example (the ```csharp block under "## Use") compiles as written too.
    with open(os.path.join(HERE, os.pardir, "README.md"), encoding="utf-8") as fh:
        use = fh.read().split("\n## Use\n", 1)
    m = re.search(r"```csharp\n(.*?)```", use[1], re.S) if len(use) == 2 else None
    check(m is not None, "README.md: no ```csharp block under '## Use'")
    if m is not None:
        check("errors=0" not in m.group(1), "README.md's example hides behind errors=0")
        example = os.path.join(args.out, "readme_example.cs")
        with open(example, "w", encoding="utf-8") as fh:
            fh.write(m.group(1))
        r = subprocess.run([args.mcs, "-langversion:7.2", "-target:library", "-warnaserror+",
                            "-out:" + os.path.join(args.out, "readme_example.dll"),
                            "-r:" + runtime_dll, "-r:" + stub_dll, example],
                           capture_output=True, text=True)
        check(r.returncode == 0, "README.md's example does not compile as written:\n" + r.stdout
              + r.stderr)

    if errors:
        print("check_package: FAILED\n  " + "\n  ".join(errors))
        return 1
    print(f"check_package: ok: {len(guids)} metas, {len(names)} tarball entries, {len(runtime_src)} runtime sources")
    return 0


if __name__ == "__main__":
    sys.exit(main())
