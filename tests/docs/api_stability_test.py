#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.api_stability: the rules of docs/api-stability.md, checked against the public headers as
the compiler sees them (bindings/abi/gk_abi.py's description, glovekit-abi.json), the header text
and the built library, by someone who has read only that page:

  - the version block shows the header's GK_VERSION_MAJOR/MINOR/PATCH;
  - rule 2: no `bool`, `size_t` or `long` in a public struct;
  - rule 3: every enum has a `<PREFIX>_MAX_ENUM = 0x7FFFFFFF` member;
  - rule 4: result codes are 0 and -1..-N without a gap, GK_ERROR_CALIBRATION_FAILED = -15, and
    gk_result_string() of an unknown value is "GK_ERROR_UNRECOGNIZED";
  - rule 5: every struct with a first member `uint32_t struct_size` is in "The sized structs"
    (first release, size, in/out) with today's sizeof as its last size, and has its `_INIT`
    macro unless only a callback gets it; a struct_size below the first release's is
    GK_ERROR_INVALID_ARGUMENT with a message naming the struct, the size given and the first
    release's size (an input struct, an output struct, no device needed);
  - rule 8: the handle comes first; a `T **` output (the made handle) is the first parameter;
    every callback ends with `void *payload`;
  - rules 10 and the since-tags: every GK_API function has a "Thread safety:" line and `@since`;
    every member appended after a struct's first release (sdk/src/capi/struct_size.hpp) its own
    later `@since`;
  - "Public headers": glovekit.h includes common.h and firmware.h, no header includes glovekit.h;
  - "How the build checks all this": every test the table names is registered with ctest.

    api_stability_test.py ABI_JSON LIBGLOVEKIT SOURCE_DIR BUILD_DIR
"""
import ctypes
import json
import os
import re
import subprocess
import sys

failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def main():
    abi_json, library, source, build = (os.path.abspath(a) for a in sys.argv[1:5])
    with open(abi_json, encoding="utf-8") as f:
        abi = json.load(f)
    with open(os.path.join(source, "docs", "api-stability.md"), encoding="utf-8") as f:
        doc = f.read()
    include = os.path.join(source, "sdk", "include", "glovekit")
    headers = {}
    for name in ("common.h", "glovekit.h", "firmware.h"):
        with open(os.path.join(include, name), encoding="utf-8") as f:
            headers[name] = f.read()

    # The version block.
    block = re.search(r"```c\n(#define GK_VERSION_MAJOR.*?)```", doc, re.S)
    shown = dict(re.findall(r"#define (GK_VERSION_\w+) (\d+)", block.group(1))) if block else {}
    for part in ("MAJOR", "MINOR", "PATCH"):
        key = "GK_VERSION_" + part
        if int(shown.get(key, -1)) != abi["constants"][key]:
            fail("the version block shows %s %s; the header has %d" %
                 (key, shown.get(key), abi["constants"][key]))

    # Rule 2.
    for sname, s in abi["structs"].items():
        for field in s["fields"]:
            if re.search(r"\b(bool|_Bool|size_t|long)\b", field["type"]):
                fail("rule 2: %s.%s is %s" % (sname, field["name"], field["type"]))

    # Rule 3.
    for ename, members in abi["enums"].items():
        if not any(k.endswith("_MAX_ENUM") and v == 0x7FFFFFFF for k, v in members.items()):
            fail("rule 3: enum %s has no _MAX_ENUM = 0x7FFFFFFF" % ename)

    # Rule 4.
    results = {k: v for k, v in abi["enums"]["gk_result"].items() if not k.endswith("_MAX_ENUM")}
    codes = sorted(results.values())
    if codes != list(range(codes[0], 1)):
        fail("rule 4: the result codes are not 0, -1 .. -N without a gap: %s" % codes)
    if results.get("GK_ERROR_CALIBRATION_FAILED") != -15:
        fail("rule 4: GK_ERROR_CALIBRATION_FAILED is %s, the page says -15" %
             results.get("GK_ERROR_CALIBRATION_FAILED"))
    lib = ctypes.CDLL(library)
    lib.gk_result_string.restype = ctypes.c_char_p
    lib.gk_result_string.argtypes = [ctypes.c_int32]
    lib.gk_last_error_message.restype = ctypes.c_char_p
    if lib.gk_result_string(codes[0] - 1) != b"GK_ERROR_UNRECOGNIZED":
        fail("rule 4: gk_result_string(%d) is %r" % (codes[0] - 1,
                                                    lib.gk_result_string(codes[0] - 1)))

    # Rule 5: the table.
    table = {}
    for m in re.finditer(r"^\| `(gk_\w+)` \| (\d+\.\d+\.\d+) \| (\d+) \|([^|]*)\|([^|]+)\|$",
                         doc, re.M):
        later = re.findall(r"(\d+\.\d+\.\d+): (\d+)", m.group(4))
        table[m.group(1)] = (m.group(2), int(m.group(3)), later, m.group(5).strip())
    all_text = "".join(headers.values())
    sized = [n for n, s in abi["structs"].items()
             if s["fields"] and s["fields"][0]["name"] == "struct_size"]
    callback_only = set()
    for cb in abi["callbacks"].values():
        for p in cb["params"]:
            m = re.match(r"const (gk_\w+) \*$", p)
            if m:
                callback_only.add(m.group(1))
    for fn in abi["functions"].values():
        for p in fn["params"]:
            callback_only.discard(re.sub(r"^const |\s*\*+$", "", p["type"]))
    for n in sized:
        macro = n.upper() + "_INIT"
        has_init = re.search(r"#define %s\b" % macro, all_text) is not None
        if n in callback_only:
            if n not in doc:
                fail("rule 5: %s (a callback's only) is not named on the page" % n)
            continue
        if not has_init:
            fail("rule 5: %s has no %s" % (n, macro))
        if n not in table:
            fail('rule 5: %s carries struct_size but is not in "The sized structs"' % n)
            continue
        first, size_then, later, _ = table[n]
        size_now = abi["structs"][n]["size"]
        last = int(later[-1][1]) if later else size_then
        if last != size_now:
            fail("rule 5: the table gives %s %d bytes (LP64) now; sizeof is %d" %
                 (n, last, size_now))
        since = re.search(r"@since (\d+\.\d+\.\d+)\s*\*/\s*typedef struct %s\b" % n, all_text)
        if since is None:
            since = re.search(r"typedef struct %s \{" % n, all_text)
            block_start = all_text.rfind("/**", 0, since.start()) if since else -1
            tag = re.search(r"@since (\d+\.\d+\.\d+)", all_text[block_start:since.start()]) \
                if since else None
            since_version = tag.group(1) if tag else None
        else:
            since_version = since.group(1)
        if since_version != first:
            fail("rule 5: the table's first release of %s is %s; its @since is %s" %
                 (n, first, since_version))
    for n in table:
        if n not in sized:
            fail("rule 5: the table lists %s, which carries no struct_size" % n)

    # Since-tags on appended members: every member after the first release's last one
    # (sdk/src/capi/struct_size.hpp) carries its own @since, later than the struct's.
    with open(os.path.join(source, "sdk", "src", "capi", "struct_size.hpp"),
              encoding="utf-8") as f:
        firsts = re.findall(r'^GK_CAPI_STRUCT_SIZE\((\w+), (\w+), "([\d.]+)"\)', f.read(), re.M)
    for sname, last, first in firsts:
        body = re.search(r"typedef struct %s \{(.*?)\n\} %s;" % (sname, sname), all_text, re.S)
        if not body:
            fail("struct_size.hpp names %s, not a struct of the headers" % sname)
            continue
        names = [f["name"] for f in abi["structs"][sname]["fields"]]
        if last not in names:
            fail("struct_size.hpp: %s has no member %s" % (sname, last))
            continue
        for member in names[names.index(last) + 1:]:
            decl = re.search(r"(/\*\*(?:(?!\*/).)*\*/\s*)?[\w ]+\b%s\b(\[[^]]*\])*;([^\n]*)" %
                             member, body.group(1), re.S)
            member_doc = (decl.group(1) or "") + decl.group(3) if decl else ""
            since = re.search(r"@since (\d+\.\d+\.\d+)", member_doc)
            if not since:
                fail("since-tags: %s.%s, appended after %s, has no @since" % (sname, member, first))
            elif [int(x) for x in since.group(1).split(".")] <= [int(x) for x in first.split(".")]:
                fail("since-tags: %s.%s is @since %s, not after the struct's %s" %
                     (sname, member, since.group(1), first))

    # Rule 5: a struct_size below the first release is refused with a message naming it.
    class InitOptions(ctypes.Structure):
        _fields_ = [("struct_size", ctypes.c_uint32), ("log_level", ctypes.c_int32)]
    opts = InitOptions(4, 3)
    r = lib.gk_init(ctypes.byref(opts))
    msg = lib.gk_last_error_message().decode()
    if r != results["GK_ERROR_INVALID_ARGUMENT"] or not all(
            s in msg for s in ("gk_init_options", "struct_size is 4", "0.1.0", "8 bytes")):
        fail("rule 5: gk_init() with struct_size 4 gives %d: %r" % (r, msg))
    # An output struct: gk_gesture_params (0.12.0, 104 bytes) from a tracker.
    tracker = ctypes.c_void_p()
    if lib.gk_gesture_tracker_create(ctypes.byref(tracker), None) != 0:
        fail("gk_gesture_tracker_create(NULL params) failed: %s" % lib.gk_last_error_message())
    else:
        out = (ctypes.c_uint8 * 104)()
        ctypes.c_uint32.from_buffer(out).value = 100
        r = lib.gk_gesture_tracker_get_params(tracker, out)
        msg = lib.gk_last_error_message().decode()
        if r != results["GK_ERROR_INVALID_ARGUMENT"] or not all(
                s in msg for s in ("gk_gesture_params", "struct_size is 100", "0.12.0")):
            fail("rule 5: gk_gesture_tracker_get_params() with struct_size 100 gives %d: %r" %
                 (r, msg))
        ctypes.c_uint32.from_buffer(out).value = 104
        if lib.gk_gesture_tracker_get_params(tracker, out) != 0:
            fail("gk_gesture_tracker_get_params() at 104 bytes failed")
        lib.gk_gesture_tracker_destroy(tracker)

    # Rule 8 and the callbacks.
    handles = {"gk_" + h if not h.startswith("gk_") else h for h in abi["opaque"]}
    for fname, fn in abi["functions"].items():
        ps = fn["params"]
        for i, p in enumerate(ps):
            if p["type"].endswith("**") and i != 0:
                fail("rule 8: %s takes the handle it makes (%s) as parameter %d, not first" %
                     (fname, p["name"], i + 1))
            base = re.sub(r"^const |\s*\*+$", "", p["type"])
            if base in handles and p["type"].count("*") == 1 and i != 0:
                fail("rule 8: %s takes its handle %s as parameter %d, not first" %
                     (fname, p["name"], i + 1))
    for cname, cb in abi["callbacks"].items():
        if not cb["params"] or cb["params"][-1] != "void *":
            fail("rule 8: callback %s does not end with void *payload" % cname)

    # Thread safety and since on every function.
    for hname, text in headers.items():
        for m in re.finditer(r"/\*\*((?:(?!\*/).)*)\*/\s*GK_API[^;(]*\b(gk_\w+)\s*\(", text, re.S):
            if "Thread safety:" not in m.group(1):
                fail("rule 10: %s (%s) has no 'Thread safety:' line" % (m.group(2), hname))
            if "@since" not in m.group(1):
                fail("since-tags: %s (%s) has no @since" % (m.group(2), hname))
    declared = set(re.findall(r"GK_API[^;(]*\b(gk_\w+)\s*\(", "".join(headers.values())))
    if declared != set(abi["functions"]):
        fail("the GK_API declarations and the description differ: %s" %
             sorted(declared ^ set(abi["functions"])))

    # Public headers.
    for needed in ("common.h", "firmware.h"):
        if not re.search(r"#include <glovekit/%s>" % needed, headers["glovekit.h"]):
            fail("glovekit.h does not include %s" % needed)
    for hname, text in headers.items():
        if "#include <glovekit/glovekit.h>" in text:
            fail("%s includes glovekit.h" % hname)

    # The checks the table names are ctest tests.
    listed = subprocess.run(["ctest", "--test-dir", build, "-N"], capture_output=True,
                            text=True).stdout
    registered = set(re.findall(r"Test +#\d+: (\S+)", listed))
    section = doc.split("## How the build checks all this", 1)[1].split("\n## ", 1)[0]
    for row in re.findall(r"^\| (`[^|]*`) \|", section, re.M):
        for name in re.findall(r"`([\w.]+)`", row):
            if not name.endswith(".sh") and name not in registered:
                fail('"How the build checks all this" names %s, not a ctest test' % name)

    if failures:
        print("%d failure(s)" % len(failures))
        sys.exit(1)
    print("api-stability: %d structs, %d sized, %d enums, %d functions checked" %
          (len(abi["structs"]), len(sized), len(abi["enums"]), len(abi["functions"])))


if __name__ == "__main__":
    main()
