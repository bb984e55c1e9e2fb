#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.packaging: docs/packaging.md's table of packages against the install rules, by a
`cmake --install --component C` of each component into its own temporary prefix (what
scripts/package-deb.sh stages each package from): the components the page names are the ones
that exist and every file lands where the page's table puts it, in the component of its package:

  libglovekit0          lib      lib/libglovekit.so.VERSION (the page's version) and .so.MAJOR
  libglovekit-dev       dev      include/glovekit/*.h (every public header), lib/libglovekit.so,
                                 the CMake package (GloveKit::glovekit) and glovekit.pc
  glovekit-tools        tools    bin/glovekit, bin/gk_viewer, bin/glovekitd, its systemd user unit,
                                 lib/udev/rules.d/70-glovekit.rules naming 1209:0001 and 0483:df11
  glovekit-doc          doc      share/doc/glovekit/: html/index.html, the guides and README.md
  openxr-layer-glovekit openxr   lib/openxr/1/api_layers/libXrApiLayer_glovekit.so, manifests in
                                 share/openxr/1/api_layers/{implicit,explicit}.d/

and no file is installed by two components. A program or the HTML that this build did not make
(its dependencies missing) is skipped, not failed, as the install rules skip it.

    packaging_test.py BUILD_DIR SOURCE_DIR
"""
import glob
import os
import re
import shutil
import subprocess
import sys
import tempfile

failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def files_under(root):
    out = set()
    for d, _dirs, names in os.walk(root):
        for n in names:
            out.add(os.path.relpath(os.path.join(d, n), root))
    return out


def main():
    build, source = (os.path.abspath(a) for a in sys.argv[1:3])
    with open(os.path.join(source, "docs", "packaging.md"), encoding="utf-8") as f:
        doc = f.read()
    with open(os.path.join(source, "sdk", "include", "glovekit", "glovekit.h"),
              encoding="utf-8") as f:
        header = f.read()
    version = ".".join(re.search(r"#define GK_VERSION_%s (\d+)" % p, header).group(1)
                       for p in ("MAJOR", "MINOR", "PATCH"))
    major = version.split(".")[0]

    m = re.search(r"Each CMake install component \(([^;]*);", doc)
    named = re.findall(r"`(\w+)`", m.group(1)) if m else []
    components = set()
    for path in glob.glob(os.path.join(build, "**", "cmake_install.cmake"), recursive=True):
        with open(path, encoding="utf-8") as f:
            components |= set(re.findall(r'CMAKE_INSTALL_COMPONENT STREQUAL "(\w+)"', f.read()))
    if sorted(named) != sorted(components):
        fail('"Each CMake install component (%s; ...)": the install rules have %s' %
             (", ".join(named), sorted(components)))

    m = re.search(r"libglovekit\.so\.VERSION` \(([\d.]+)\)", doc)
    if not m or m.group(1) != version:
        fail("the table gives libglovekit.so.VERSION as %s; the header is %s" %
             (m.group(1) if m else None, version))

    work = tempfile.mkdtemp(prefix="gk-docs-packaging-")
    got = {}
    for c in sorted(components):
        prefix = os.path.join(work, c)
        p = subprocess.run(["cmake", "--install", build, "--prefix", prefix, "--component", c],
                           capture_output=True, text=True)
        if p.returncode != 0:
            fail("cmake --install --component %s: %s" % (c, p.stderr[-600:]))
        got[c] = files_under(prefix)

    def expect(component, path, optional_if=None):
        if optional_if is not None and not os.path.exists(optional_if):
            print("skipped (not built): %s" % path)
            return
        if path not in got.get(component, set()):
            owner = [c for c, fs in got.items() if path in fs]
            fail("%s is not in component %s (the page's package)%s" %
                 (path, component, "; it is in " + owner[0] if owner else ""))

    expect("lib", "lib/libglovekit.so.%s" % version)
    expect("lib", "lib/libglovekit.so.%s" % major)
    expect("dev", "lib/libglovekit.so")
    for h in sorted(os.listdir(os.path.join(source, "sdk", "include", "glovekit"))):
        expect("dev", "include/glovekit/" + h)
    expect("dev", "lib/cmake/GloveKit/GloveKitConfig.cmake")
    expect("dev", "lib/cmake/GloveKit/GloveKitConfigVersion.cmake")
    expect("dev", "lib/pkgconfig/glovekit.pc")
    targets = os.path.join(work, "dev", "lib", "cmake", "GloveKit", "GloveKitTargets.cmake")
    if os.path.isfile(targets):
        with open(targets, encoding="utf-8") as f:
            if "GloveKit::glovekit" not in f.read():
                fail("the CMake package has no GloveKit::glovekit")
    expect("tools", "bin/glovekit", os.path.join(build, "samples", "cli", "glovekit"))
    expect("tools", "bin/gk_viewer", os.path.join(build, "samples", "viewer", "gk_viewer"))
    expect("tools", "bin/glovekitd", os.path.join(build, "samples", "service", "glovekitd"))
    expect("tools", "lib/systemd/user/glovekitd.service",
           os.path.join(build, "samples", "service", "glovekitd"))
    expect("tools", "lib/udev/rules.d/70-glovekit.rules")
    rules = os.path.join(work, "tools", "lib", "udev", "rules.d", "70-glovekit.rules")
    if os.path.isfile(rules):
        with open(rules, encoding="utf-8") as f:
            text = f.read()
        for vid, pid in re.findall(r"the glove (\w{4}):(\w{4}) and its DFU bootloader", doc) + \
                re.findall(r"its DFU bootloader (\w{4}):(\w{4})", doc):
            if 'ATTRS{idVendor}=="%s", ATTRS{idProduct}=="%s"' % (vid, pid) not in text:
                fail("the udev rules do not name %s:%s" % (vid, pid))
    expect("doc", "share/doc/glovekit/html/index.html",
           os.path.join(build, "docs", "html", "index.html"))
    expect("doc", "share/doc/glovekit/README.md")
    for guide in sorted(glob.glob(os.path.join(source, "docs", "*.md"))):
        name = os.path.basename(guide)
        if name != "mainpage.md":  # the HTML's front page only
            expect("doc", "share/doc/glovekit/" + name)
    built_layer = glob.glob(os.path.join(build, "openxr", "libXrApiLayer_glovekit.so*"))
    if "openxr" in components and not built_layer:
        print("skipped (not built): the OpenXR layer")
    elif "openxr" in components:
        expect("openxr", "lib/openxr/1/api_layers/libXrApiLayer_glovekit.so")
        for kind in ("implicit", "explicit"):
            if not any(f.startswith("share/openxr/1/api_layers/%s.d/" % kind)
                       and f.endswith(".json") for f in got["openxr"]):
                fail("no %s manifest in share/openxr/1/api_layers/%s.d/" % (kind, kind))
    seen = {}
    for c, fs in got.items():
        for f in fs:
            if f in seen and not f.startswith("share/"):  # copyright/lintian: per package
                fail("%s is installed by both %s and %s" % (f, seen[f], c))
            seen[f] = c
    shutil.rmtree(work, ignore_errors=True)
    if failures:
        print("%d failure(s)" % len(failures))
        sys.exit(1)
    print("packaging: %d components, %d files where the page puts them" %
          (len(components), sum(len(v) for v in got.values())))


if __name__ == "__main__":
    main()
