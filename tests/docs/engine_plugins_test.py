#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.engine_plugins: what the Unity and Unreal plug-ins' docs tell a game developer, against
their sources (no engine runs here, so statically):

Unity (bindings/unity):
  - the sample's field table (Samples~/HandRig/README.md "The component's fields") names exactly
    the public fields of GloveKitHandRig.cs, with their defaults; the package README and the
    manual (Documentation~) give the same default device URI;
  - package.json's samples are the folders of Samples~, each with its README.md, and its
    version, the three URLs' version and the CHANGELOG's newest entry are the SDK's;
  - the asmdef names the docs give exist under Runtime/ and Samples~/.
Unreal (bindings/unreal/GloveKit):
  - the settings the README names (**Device Uri**, ...) are the UPROPERTYs of
    GloveKitLiveLinkSourceSettings.h, the default URI the README gives is theirs, and the
    factory's tooltip says the same;
  - the .uplugin's modules are the Source/ folders with a Build.cs, its VersionName the SDK's;
  - the functions the README names on FGloveKitLiveLinkSource are declared there.
The viewer (samples/viewer): the default URI its README gives is main.cpp's.

    engine_plugins_test.py SOURCE_DIR
"""
import glob
import json
import os
import re
import sys

failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def read(*parts):
    with open(os.path.join(*parts), encoding="utf-8") as f:
        return f.read()


def csharp_default(value):
    value = value.strip()
    if value.startswith('"'):
        return value.strip('"')
    if value in ("true", "false"):
        return {"true": "on", "false": "off"}[value]
    m = re.match(r"KeyCode\.(\w+)", value)
    if m:
        return m.group(1)
    value = re.sub(r"(?<=\d)f$", "", value)  # 0f, 1.5f
    return value.rstrip("0").rstrip(".") if "." in value else value


def unity(source, version):
    root = os.path.join(source, "bindings", "unity")
    rig = read(root, "Samples~", "HandRig", "GloveKitHandRig.cs")
    fields = {}
    for m in re.finditer(r"^\s*(?:\[[^\]]*\]\s*)*public (?:string|bool|float|int|KeyCode) (\w+)"
                         r"(?: = ([^;]+))?;", rig, re.M):
        fields[m.group(1)] = csharp_default(m.group(2)) if m.group(2) else None
    sample_readme = read(root, "Samples~", "HandRig", "README.md")
    table = sample_readme.split("The component's fields", 1)[1].split("\n## ", 1)[0]
    documented = {}
    for names, default in re.findall(r"^\| ((?:`\w+`(?:, )?)+) \| ([^|]+) \|", table, re.M):
        for name in re.findall(r"`(\w+)`", names):
            documented[name] = default.strip().strip("`")
    if set(documented) != set(fields):
        fail("HandRig README's fields %s; GloveKitHandRig.cs has %s" %
             (sorted(documented), sorted(fields)))
    for name, default in documented.items():
        if default.startswith("("):  # "(read only)": the component writes it
            continue
        if name in fields and fields[name] is not None and default != fields[name]:
            fail("HandRig README gives %s default %s; the component's is %s" %
                 (name, default, fields[name]))
    uri = fields.get("deviceUri")
    for doc, text in (("bindings/unity/README.md", read(root, "README.md")),
                      ("Documentation~/com.glovekit.unity.md",
                       read(root, "Documentation~", "com.glovekit.unity.md"))):
        for m in re.finditer(r"`deviceUri` \(default `([^`]+)`", text):
            if m.group(1) != uri:
                fail("%s: deviceUri default %s; the component's is %s" % (doc, m.group(1), uri))
        m = re.search(r"- `(\w+://)` \(default\)", text)
        if m and m.group(1) != uri:
            fail("%s: the default URI is %s; the component's is %s" % (doc, m.group(1), uri))

    manifest = json.loads(read(root, "package.json"))
    if manifest["version"] != version:
        fail("package.json version %s; the SDK is %s" % (manifest["version"], version))
    for key in ("documentationUrl", "changelogUrl", "licensesUrl"):
        if "/%s/" % version not in manifest.get(key, ""):
            fail("package.json %s does not name %s: %s" % (key, version, manifest.get(key)))
    newest = re.search(r"^## \[([^\]]+)\]", read(root, "CHANGELOG.md"), re.M)
    if not newest or newest.group(1) != version:
        fail("CHANGELOG.md's newest entry is %s; the package is %s" %
             (newest.group(1) if newest else None, version))
    listed = sorted(s["path"] for s in manifest.get("samples", []))
    present = sorted(os.path.relpath(d, root) for d in glob.glob(os.path.join(root, "Samples~", "*"))
                     if os.path.isdir(d))
    if listed != present:
        fail("package.json lists samples %s; Samples~ has %s" % (listed, present))
    for s in present:
        if not os.path.isfile(os.path.join(root, s, "README.md")):
            fail("%s has no README.md" % s)
    asmdefs = {}
    for path in glob.glob(os.path.join(root, "**", "*.asmdef"), recursive=True):
        asmdefs[json.loads(read(path))["name"]] = os.path.relpath(path, root)
    manual = read(root, "Documentation~", "com.glovekit.unity.md")
    for name in re.findall(r"\| Assembly \| `([\w.]+)`", manual):
        if name not in asmdefs:
            fail("the manual's assembly %s has no .asmdef (there are %s)" % (name, asmdefs))
    return len(fields)


def unreal(source, version):
    root = os.path.join(source, "bindings", "unreal", "GloveKit")
    readme = read(root, "README.md")
    settings = read(root, "Source", "GloveKit", "Public", "GloveKitLiveLinkSourceSettings.h")
    props = dict(re.findall(r"UPROPERTY\([^)]*\)\s*\w+ (\w+) = (?:TEXT\(\")?([^\";)]+)", settings))
    usage = readme.split("## Live Link usage", 1)[1].split("\n## ", 1)[0]
    step = re.search(r"^2\. Select the source.*?(?=^\d\. )", usage, re.M | re.S).group(0)
    for label in re.findall(r"\*\*([A-Z][\w ]+)\*\*", step):
        name = label.replace(" ", "")
        if name not in props and "b" + name not in props:
            fail("the README's setting **%s** is not a UPROPERTY of the settings (%s)" %
                 (label, sorted(props)))
    for name in props:
        label = re.sub(r"(?<!^)([A-Z])", r" \1", name[1:] if name.startswith("b") else name)
        if "**%s**" % label not in step:
            fail("the settings' %s is not in the README's step 2 (as **%s**)" % (name, label))
    uri = props.get("DeviceUri")
    m = re.search(r"\*\*Device Uri\*\* \(default `([^`]+)`", step)
    if not m or m.group(1) != uri:
        fail("the README gives Device Uri's default as %s; the settings' is %s" %
             (m.group(1) if m else None, uri))
    m = re.search(r"^1\. .*?The source opens\s+`([^`]+)`", usage, re.M | re.S)
    if not m or m.group(1) != uri:
        fail("the README's step 1 opens %s; the source opens %s" % (m.group(1) if m else None, uri))
    factory = read(root, "Source", "GloveKit", "Private", "GloveKitLiveLinkSourceFactory.cpp")
    for other in set(re.findall(r"(\w+://)", factory)) - {uri}:
        fail("GloveKitLiveLinkSourceFactory.cpp names %s as what the source opens; it opens %s" %
             (other, uri))

    plugin = json.loads(read(root, "GloveKit.uplugin"))
    if plugin["VersionName"] != version:
        fail(".uplugin VersionName %s; the SDK is %s" % (plugin["VersionName"], version))
    modules = sorted(m["Name"] for m in plugin["Modules"])
    built = sorted(os.path.basename(os.path.dirname(p))
                   for p in glob.glob(os.path.join(root, "Source", "*", "*.Build.cs")))
    if modules != built:
        fail(".uplugin modules %s; Source/ has Build.cs of %s" % (modules, built))
    source_h = read(root, "Source", "GloveKit", "Public", "GloveKitLiveLinkSource.h")
    for fn in re.findall(r"`FGloveKitLiveLinkSource::(\w+)\(\)`", readme):
        if not re.search(r"\b%s\(" % fn, source_h):
            fail("the README's FGloveKitLiveLinkSource::%s() is not declared" % fn)
    for header in re.findall(r"`Public/(\w+\.h)`", readme):
        if not os.path.isfile(os.path.join(root, "Source", "GloveKit", "Public", header)):
            fail("the README's Public/%s does not exist" % header)
    return len(props)


def viewer(source):
    readme = read(source, "samples", "viewer", "README.md")
    main_cpp = read(source, "samples", "viewer", "main.cpp")
    code = re.search(r'std::string uri = "([^"]+)";', main_cpp).group(1)
    m = re.search(r"The default URI is `([^`]+)`", readme)
    if not m or m.group(1) != code:
        fail("samples/viewer/README.md gives the default URI %s; main.cpp's is %s" %
             (m.group(1) if m else None, code))
    m = re.search(r"gk_viewer +# (\w+://)", readme)
    if not m or m.group(1) != code:
        fail("samples/viewer/README.md's first run opens %s; main.cpp's default is %s" %
             (m.group(1) if m else None, code))


def main():
    source = os.path.abspath(sys.argv[1])
    header = read(source, "sdk", "include", "glovekit", "glovekit.h")
    version = ".".join(re.search(r"#define GK_VERSION_%s (\d+)" % p, header).group(1)
                       for p in ("MAJOR", "MINOR", "PATCH"))
    n_unity = unity(source, version)
    n_unreal = unreal(source, version)
    viewer(source)
    if failures:
        print("%d failure(s)" % len(failures))
        sys.exit(1)
    print("engine plug-ins: %d HandRig fields, %d Live Link settings as documented" %
          (n_unity, n_unreal))


if __name__ == "__main__":
    main()
