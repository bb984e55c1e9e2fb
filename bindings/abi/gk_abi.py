#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The C API as data: one description of sdk/include/glovekit/*.h that every binding is checked
against, so that a header change a binding misses fails its tests (issue 10 item 5).

What it reads is the header itself, twice over:
  - clang's JSON syntax tree (-Xclang -ast-dump=json) gives the enums with their values, the
    structs with their fields and declared types, the callback typedefs, the opaque handles and
    every function with its parameter names and types;
  - a small C program, generated here and built with the same C compiler as the library, prints
    sizeof, alignment and every field's offset and size, so the layout is the compiler's and not
    a guess of ours;
  - the preprocessor (-dM) gives the integer constants (GK_UNITS_PER_SIDE, ...).

Usage: gk_abi.py --include DIR --out FILE.json [--cc CC] [--clang CLANG]
The output is sorted and stable, so a diff between two versions reads as the API's change.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

HEADERS = ["glovekit/glovekit.h", "glovekit/firmware.h"]


def fail(message):
    print(f"gk_abi: {message}", file=sys.stderr)
    sys.exit(1)


def run(cmd, **kwargs):
    try:
        return subprocess.run(cmd, check=True, capture_output=True, text=True, **kwargs).stdout
    except FileNotFoundError:
        fail(f"{cmd[0]} not found (Debian: apt-get install clang)")
    except subprocess.CalledProcessError as e:
        fail(f"{' '.join(cmd)} failed:\n{e.stderr}")


def umbrella(include_dir):
    """A translation unit that includes every public header once."""
    return "".join(f'#include "{os.path.join(include_dir, h)}"\n' for h in HEADERS)


def qual_type(node):
    return node.get("type", {}).get("qualType", "")


def int_value(expr_node):
    """The value of an enumerator's initialiser: clang wraps it in a ConstantExpr with 'value'."""
    stack = [expr_node]
    while stack:
        n = stack.pop()
        if "value" in n and n.get("kind") in ("ConstantExpr", "IntegerLiteral"):
            return int(n["value"])
        stack.extend(reversed(n.get("inner", [])))
    return None


def parse_ast(clang, include_dir):
    src = umbrella(include_dir)
    out = run([clang, "-x", "c", "-std=c99", "-fsyntax-only", "-Xclang", "-ast-dump=json",
               "-I", include_dir, "-"], input=src)
    tree = json.loads(out)

    enums, structs, callbacks, functions, opaque = {}, {}, {}, {}, []
    # Typedefs name the anonymous-or-tagged records and enums: `typedef struct gk_frame {...}
    # gk_frame;` gives a RecordDecl followed by its TypedefDecl.
    record_fields = {}
    enum_members = {}
    for d in tree.get("inner", []):
        kind, name = d.get("kind"), d.get("name", "")
        if not name.startswith("gk_") and kind != "TypedefDecl":
            continue
        if kind == "RecordDecl" and d.get("completeDefinition"):
            fields = [{"name": f["name"], "type": qual_type(f)}
                      for f in d.get("inner", []) if f.get("kind") == "FieldDecl"]
            record_fields[name] = fields
        elif kind == "RecordDecl":
            record_fields.setdefault(name, None)  # only declared: an opaque handle
        elif kind == "EnumDecl":
            members, nxt = {}, 0
            for c in d.get("inner", []):
                if c.get("kind") != "EnumConstantDecl":
                    continue
                v = int_value(c)
                nxt = nxt if v is None else v
                members[c["name"]] = nxt
                nxt += 1
            enum_members[name] = members
        elif kind == "TypedefDecl" and name.startswith("gk_"):
            t = qual_type(d)
            m = re.fullmatch(r"(struct|enum) (\w+)", t)
            if m and m.group(1) == "struct":
                if record_fields.get(m.group(2)) is None:
                    opaque.append(name)
                else:
                    structs[name] = {"fields": record_fields[m.group(2)]}
            elif m and m.group(1) == "enum":
                enums[name] = enum_members[m.group(2)]
            elif "(*)" in t:
                ret, params = t.split("(*)", 1)
                callbacks[name] = {"ret": ret.strip(),
                                   "params": split_params(params.strip()[1:-1])}
        elif kind == "FunctionDecl" and name.startswith("gk_"):
            params = [{"name": p.get("name", ""), "type": qual_type(p)}
                      for p in d.get("inner", []) if p.get("kind") == "ParmVarDecl"]
            ret = qual_type(d).split("(", 1)[0].strip()
            functions[name] = {"ret": ret, "params": params}
    return enums, structs, callbacks, functions, sorted(opaque)


def split_params(text):
    if text in ("", "void"):
        return []
    return [p.strip() for p in text.split(",")]


def measure_layouts(cc, include_dir, structs):
    """sizeof/_Alignof/offsetof from the compiler that builds the library."""
    lines = ["#include <stddef.h>", "#include <stdio.h>", umbrella(include_dir),
             "int main(void) {"]
    for s, info in sorted(structs.items()):
        lines.append(f'  printf("S {s} %zu %zu\\n", sizeof({s}), _Alignof({s}));')
        for f in info["fields"]:
            n = f["name"]
            lines.append(f'  printf("F {s} {n} %zu %zu\\n", offsetof({s}, {n}), '
                         f'sizeof((({s} *)0)->{n}));')
    lines += ["  return 0;", "}"]
    with tempfile.TemporaryDirectory(prefix="gk_abi_") as tmp:
        c_file, exe = os.path.join(tmp, "layout.c"), os.path.join(tmp, "layout")
        with open(c_file, "w") as fh:
            fh.write("\n".join(lines) + "\n")
        run([cc, "-std=c11", "-I", include_dir, c_file, "-o", exe])
        out = run([exe])
    for line in out.splitlines():
        parts = line.split()
        if parts[0] == "S":
            structs[parts[1]]["size"] = int(parts[2])
            structs[parts[1]]["align"] = int(parts[3])
        else:
            for f in structs[parts[1]]["fields"]:
                if f["name"] == parts[2]:
                    f["offset"], f["size"] = int(parts[3]), int(parts[4])


def constants(clang, include_dir):
    out = run([clang, "-x", "c", "-std=c99", "-E", "-dM", "-I", include_dir, "-"],
              input=umbrella(include_dir))
    result = {}
    for line in out.splitlines():
        m = re.fullmatch(r"#define (GK_\w+) (0x[0-9A-Fa-f]+|\d+)u?", line.strip())
        if m:
            result[m.group(1)] = int(m.group(2), 0)
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--include", required=True, help="the sdk/include directory")
    ap.add_argument("--out", required=True, help="where to write the JSON description")
    ap.add_argument("--cc", default=os.environ.get("CC", "cc"), help="C compiler for layouts")
    ap.add_argument("--clang", default=shutil.which("clang") or "clang")
    args = ap.parse_args()
    include_dir = os.path.abspath(args.include)
    for h in HEADERS:
        if not os.path.isfile(os.path.join(include_dir, h)):
            fail(f"no {h} under {include_dir}")

    enums, structs, callbacks, functions, opaque = parse_ast(args.clang, include_dir)
    if not functions or not structs:
        fail("the syntax tree had no gk_ functions or structs: wrong include directory?")
    measure_layouts(args.cc, include_dir, structs)
    consts = constants(args.clang, include_dir)
    version = "%d.%d.%d" % (consts["GK_VERSION_MAJOR"], consts["GK_VERSION_MINOR"],
                            consts["GK_VERSION_PATCH"])
    doc = {"version": version, "constants": consts, "enums": enums, "structs": structs,
           "callbacks": callbacks, "opaque": opaque, "functions": functions}
    text = json.dumps(doc, indent=1, sort_keys=True) + "\n"
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    # Rewrite only on change, so that the targets depending on it do not rebuild for nothing.
    if not os.path.exists(args.out) or open(args.out).read() != text:
        with open(args.out, "w") as fh:
            fh.write(text)
    print(f"gk_abi: {len(functions)} functions, {len(structs)} structs, {len(enums)} enums, "
          f"{len(callbacks)} callbacks -> {args.out}")


if __name__ == "__main__":
    main()
