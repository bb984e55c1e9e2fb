#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Assembles the Unity package com.glovekit.unity from the repository and the built libraries.

The C# binding has one home, bindings/csharp/src/; the package in the repository (bindings/unity/)
holds only what is Unity's own: package.json, the Runtime's .asmdef, the frame conversion
(Runtime/Conversion/), the plugin import settings (Runtime/Plugins/**/*.meta) and Samples~.
This script stages the package outside the source tree:

  OUT/com.glovekit.unity/                  the package folder (Unity: "Add package from disk")
    package.json, README.md, CHANGELOG.md, Third Party Notices.md
    LICENSE.md                             the repository's LICENSE (Apache-2.0)
    Documentation~/com.glovekit.unity.md   what the Package Manager's "Documentation" opens
    Runtime/GloveKit.Runtime.asmdef
    Runtime/Conversion/UnityFrames.cs
    Runtime/GloveKit/*.cs                  copied from bindings/csharp/src at pack time
    Runtime/Plugins/Linux/x86_64/libglovekit.so       from --linux-lib (the build's libglovekit)
    Runtime/Plugins/Windows/x86_64/glovekit.dll       from --windows-dll (the mingw build), if given
    Samples~/HandRig/                      the sample, with its README
  OUT/com.glovekit.unity-VERSION.tgz       the same as a tarball (Unity: "Add package from tarball")

Every asset gets a .meta file: the plugin ones from the repository (platform settings), the
others generated with a GUID derived from the asset's path, so that repacking keeps GUIDs stable
and an immutable (tarball) package has the metas Unity requires. Folders ending in ~
(Documentation~, Samples~) are not imported by Unity and get no metas. Tests~ is not packed.
The package CI ships, with both libraries, is made by scripts/test-windows.sh into build/unity/.

Usage: pack.py --out DIR --linux-lib PATH [--windows-dll PATH] [--no-tarball] [--keep-debug]
(the Linux library is packed with its debug info stripped, the DLL with its debug info and COFF
symbol table, unless --keep-debug)
"""

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tarfile

HERE = os.path.dirname(os.path.abspath(__file__))
CSHARP_SRC = os.path.join(HERE, "..", "csharp", "src")
NAME = "com.glovekit.unity"
LINUX_PLUGIN = "Runtime/Plugins/Linux/x86_64/libglovekit.so"
WINDOWS_PLUGIN = "Runtime/Plugins/Windows/x86_64/glovekit.dll"

IMPORTERS = {
    ".cs": "MonoImporter:\n  externalObjects: {}\n  serializedVersion: 2\n  defaultReferences: []\n"
           "  executionOrder: 0\n  icon: {instanceID: 0}\n",
    ".asmdef": "AssemblyDefinitionImporter:\n  externalObjects: {}\n",
    ".json": "TextScriptImporter:\n  externalObjects: {}\n",
    ".md": "TextScriptImporter:\n  externalObjects: {}\n",
}
TAIL = "  userData: \n  assetBundleName: \n  assetBundleVariant: \n"


def fail(message):
    print(f"pack.py: {message}", file=sys.stderr)
    sys.exit(1)


def guid(relpath):
    return hashlib.md5(f"{NAME}/{relpath}".encode()).hexdigest()


def meta_text(relpath, is_dir):
    head = f"fileFormatVersion: 2\nguid: {guid(relpath)}\n"
    if is_dir:
        return head + "folderAsset: yes\nDefaultImporter:\n  externalObjects: {}\n" + TAIL
    importer = IMPORTERS.get(os.path.splitext(relpath)[1], "DefaultImporter:\n  externalObjects: {}\n")
    return head + importer + TAIL


def copy_tree(src, dst, skip_names=()):
    for root, dirs, files in os.walk(src):
        dirs[:] = [d for d in dirs if d not in skip_names]
        rel = os.path.relpath(root, src)
        os.makedirs(os.path.join(dst, rel), exist_ok=True)
        for f in files:
            shutil.copy2(os.path.join(root, f), os.path.join(dst, rel, f))


def write_metas(package):
    """A .meta beside every file and folder Unity imports (not inside Samples~)."""
    for root, dirs, files in os.walk(package):
        dirs[:] = [d for d in dirs if not d.endswith("~")]
        for name in dirs + files:
            if name.endswith(".meta"):
                continue
            path = os.path.join(root, name)
            rel = os.path.relpath(path, package)
            if not os.path.exists(path + ".meta"):
                with open(path + ".meta", "w") as fh:
                    fh.write(meta_text(rel, os.path.isdir(path)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--linux-lib", required=True, help="libglovekit.so of a Linux x86_64 build")
    ap.add_argument("--windows-dll", help="glovekit.dll of the mingw build (build/win/sdk/src/capi)")
    ap.add_argument("--no-tarball", action="store_true")
    ap.add_argument("--keep-debug", action="store_true", help="do not strip the libraries")
    args = ap.parse_args()

    with open(os.path.join(HERE, "package.json")) as fh:
        version = json.load(fh)["version"]
    if not os.path.isfile(args.linux_lib):
        fail(f"no Linux library at {args.linux_lib} (build the target glovekit)")
    if args.windows_dll and not os.path.isfile(args.windows_dll):
        fail(f"no Windows DLL at {args.windows_dll} (cmake --preset mingw, target glovekit)")

    package = os.path.join(os.path.abspath(args.out), NAME)
    if os.path.exists(package):
        shutil.rmtree(package)
    copy_tree(HERE, package, skip_names=("Tests~", "__pycache__"))
    os.remove(os.path.join(package, "pack.py"))
    # Unity's package layout: the licence as LICENSE.md at the package root.
    shutil.copy2(os.path.join(HERE, os.pardir, os.pardir, "LICENSE"), os.path.join(package, "LICENSE.md"))
    copy_tree(CSHARP_SRC, os.path.join(package, "Runtime", "GloveKit"))
    # realpath: the build's libglovekit.so is a symlink chain to libglovekit.so.MAJOR.MINOR.PATCH;
    # Unity loads the plugin by its file name, so the real file goes in under the link's name.
    linux_dst = os.path.join(package, LINUX_PLUGIN)
    strip = shutil.which("strip")
    if strip and not args.keep_debug:
        # A development build carries line tables (30 MB); a player needs none of them.
        subprocess.run([strip, "--strip-debug", "-o", linux_dst, os.path.realpath(args.linux_lib)], check=True)
    else:
        shutil.copy2(os.path.realpath(args.linux_lib), linux_dst)
    if args.windows_dll:
        windows_dst = os.path.join(package, WINDOWS_PLUGIN)
        mingw_strip = shutil.which("x86_64-w64-mingw32-strip")
        if mingw_strip and not args.keep_debug:
            # The mingw runtime's debug info and the COFF symbol table (4.9 MB -> 2.7 MB): Windows
            # binds a DLL's functions through its export table, which stripping keeps.
            subprocess.run([mingw_strip, "--strip-unneeded", "-o", windows_dst, args.windows_dll], check=True)
        else:
            shutil.copy2(args.windows_dll, windows_dst)
    else:
        # No DLL: drop its folder and import settings, so no meta is left without its asset.
        shutil.rmtree(os.path.join(package, "Runtime", "Plugins", "Windows"))
        print("pack.py: no --windows-dll: the package has the Linux plugin only")
    write_metas(package)

    if not args.no_tarball:
        tgz = os.path.join(os.path.abspath(args.out), f"{NAME}-{version}.tgz")
        with tarfile.open(tgz, "w:gz") as tar:  # npm pack layout: everything under package/
            tar.add(package, arcname="package")
        print(f"pack.py: {tgz}")
    print(f"pack.py: {package}")


if __name__ == "__main__":
    main()
