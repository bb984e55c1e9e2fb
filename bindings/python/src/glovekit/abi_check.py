# SPDX-License-Identifier: Apache-2.0
"""The drift check (issue 10 item 5): compares the ctypes layer (glovekit.capi) with the
description of the C API that the build generates from the header (glovekit-abi.json, made by
bindings/abi/gk_abi.py: enums from clang's syntax tree, struct layouts measured by the C
compiler, functions with their parameter types, integer constants).

``check(description)`` returns every difference as a line of text; an empty list means the
binding matches the header. Checked:
  - constants: the same names and values;
  - enums: every C enum has a Python class with the same members and values, and no extras;
  - structs: sizeof, alignment, field names in order, each field's offset, size and ctypes type
    (the type mapped from the field's C type, below);
  - callbacks: return and parameter types;
  - opaque handles: declared, with no fields;
  - functions: the same set, the same arity, restype and every argtype mapped from the C types;
    with a library given, each one is exported by it.

C types map to ctypes like this: fixed-width ints and float/double to their ctypes; every enum to
c_int32 (the header pins each to 32 bits); ``char[N]`` to c_char*N, ``T[N][M]`` to (T*M)*N;
``const char *`` to c_char_p; ``void *`` to c_void_p; a callback typedef to its CFUNCTYPE;
``T *`` (const or not) to POINTER(T), opaque handles included. A C type that is not mapped is
itself a difference: the header grew a kind of declaration this binding does not know.

Command line: ``python3 -m glovekit.abi_check glovekit-abi.json`` prints the differences and
exits 1 if there are any.
"""

import ctypes
import json
import re
import sys

from . import capi

_SCALARS = {
    "int8_t": ctypes.c_int8, "uint8_t": ctypes.c_uint8, "int16_t": ctypes.c_int16,
    "uint16_t": ctypes.c_uint16, "int32_t": ctypes.c_int32, "uint32_t": ctypes.c_uint32,
    "int64_t": ctypes.c_int64, "uint64_t": ctypes.c_uint64, "float": ctypes.c_float,
    "double": ctypes.c_double, "char": ctypes.c_char, "size_t": ctypes.c_size_t,
}


class UnmappedType(Exception):
    pass


def ctype_of(c_type, description):
    """The ctypes type a C type string of the description maps to (see the module docstring)."""
    t = " ".join(c_type.replace("*", " * ").split())
    m = re.fullmatch(r"(.+?) ((?:\[\d+\])+)", t.replace(" [", "[").replace("[", " [", 1))
    if m:
        element = ctype_of(m.group(1), description)
        dims = [int(d) for d in re.findall(r"\[(\d+)\]", m.group(2))]
        for n in reversed(dims):
            element = element * n
        return element
    if t.endswith(" *"):
        inner = t[:-2].strip()
        bare = inner[6:] if inner.startswith("const ") else inner
        if bare == "char":
            return ctypes.c_char_p
        if bare == "void":
            return ctypes.c_void_p
        return ctypes.POINTER(ctype_of(bare, description))
    if t.startswith("const "):
        t = t[6:]
    if t in _SCALARS:
        return _SCALARS[t]
    if t in description.get("enums", {}):
        return ctypes.c_int32
    if t in description.get("callbacks", {}):
        if t not in capi.CALLBACKS:
            raise UnmappedType(f"callback {t}")
        return capi.CALLBACKS[t]
    if t in description.get("opaque", []):
        if t not in capi.OPAQUE:
            raise UnmappedType(f"opaque {t}")
        return capi.OPAQUE[t]
    if t in description.get("structs", {}):
        if t not in capi.STRUCTS:
            raise UnmappedType(f"struct {t}")
        return capi.STRUCTS[t]
    if t == "void":
        return None
    raise UnmappedType(t)


def describe(ctype):
    """A readable name of a ctypes type, for messages."""
    if ctype is None:
        return "void"
    if hasattr(ctype, "_length_"):
        return f"{describe(ctype._type_)}[{ctype._length_}]"
    if hasattr(ctype, "_type_") and isinstance(ctype._type_, type):
        return f"{describe(ctype._type_)} *"
    return getattr(ctype, "__name__", repr(ctype))


def _same(a, b):
    return a is b


def _compare_type(problems, where, c_type, actual, description):
    try:
        expected = ctype_of(c_type, description)
    except UnmappedType as e:
        problems.append(f"{where}: C type '{c_type}' has no ctypes mapping ({e})")
        return
    if not _same(expected, actual):
        problems.append(f"{where}: C type '{c_type}' needs {describe(expected)}, the binding "
                        f"has {describe(actual)}")


def _check_constants(description, problems):
    header = description.get("constants", {})
    for name, value in sorted(header.items()):
        if name not in capi.CONSTANTS:
            problems.append(f"constant {name}: missing in the binding")
        elif capi.CONSTANTS[name] != value:
            problems.append(f"constant {name}: header {value}, binding {capi.CONSTANTS[name]}")
    for name in sorted(set(capi.CONSTANTS) - set(header)):
        problems.append(f"constant {name}: in the binding but not in the header")


def _check_enums(description, problems):
    header = description.get("enums", {})
    for name, members in sorted(header.items()):
        if name not in capi.ENUMS:
            problems.append(f"enum {name}: missing in the binding")
            continue
        ours = capi.enum_members(*capi.ENUMS[name])
        for member, value in sorted(members.items()):
            if member not in ours:
                problems.append(f"enum {name}: {member} missing in the binding")
            elif ours[member] != value:
                problems.append(f"enum {name}: {member} is {value} in the header, "
                                f"{ours[member]} in the binding")
        for member in sorted(set(ours) - set(members)):
            problems.append(f"enum {name}: {member} in the binding but not in the header")
    for name in sorted(set(capi.ENUMS) - set(header)):
        problems.append(f"enum {name}: in the binding but not in the header")


def _check_structs(description, problems):
    header = description.get("structs", {})
    for name, info in sorted(header.items()):
        cls = capi.STRUCTS.get(name)
        if cls is None:
            problems.append(f"struct {name}: missing in the binding")
            continue
        if ctypes.sizeof(cls) != info["size"]:
            problems.append(f"struct {name}: sizeof is {info['size']} in C, "
                            f"{ctypes.sizeof(cls)} in the binding")
        if "align" in info and ctypes.alignment(cls) != info["align"]:
            problems.append(f"struct {name}: alignment is {info['align']} in C, "
                            f"{ctypes.alignment(cls)} in the binding")
        ours = [f[0] for f in cls._fields_]
        theirs = [f["name"] for f in info["fields"]]
        if ours != theirs:
            problems.append(f"struct {name}: fields in C {theirs}, in the binding {ours}")
        types = dict((f[0], f[1]) for f in cls._fields_)
        for f in info["fields"]:
            where = f"struct {name}.{f['name']}"
            if f["name"] not in types:
                problems.append(f"{where}: missing in the binding")
                continue
            field = getattr(cls, f["name"])
            if field.offset != f["offset"]:
                problems.append(f"{where}: offset {f['offset']} in C, {field.offset} in the "
                                "binding")
            if field.size != f["size"]:
                problems.append(f"{where}: size {f['size']} in C, {field.size} in the binding")
            _compare_type(problems, where, f["type"], types[f["name"]], description)
    for name in sorted(set(capi.STRUCTS) - set(header)):
        problems.append(f"struct {name}: in the binding but not in the header")


def _check_callbacks(description, problems):
    header = description.get("callbacks", {})
    for name, info in sorted(header.items()):
        cb = capi.CALLBACKS.get(name)
        if cb is None:
            problems.append(f"callback {name}: missing in the binding")
            continue
        _compare_type(problems, f"callback {name} return", info["ret"], cb._restype_,
                      description)
        if len(info["params"]) != len(cb._argtypes_):
            problems.append(f"callback {name}: {len(info['params'])} parameters in C, "
                            f"{len(cb._argtypes_)} in the binding")
            continue
        for i, (c_type, actual) in enumerate(zip(info["params"], cb._argtypes_)):
            _compare_type(problems, f"callback {name} parameter {i}", c_type, actual,
                          description)
    for name in sorted(set(capi.CALLBACKS) - set(header)):
        problems.append(f"callback {name}: in the binding but not in the header")


def _check_opaque(description, problems):
    header = set(description.get("opaque", []))
    for name in sorted(header):
        cls = capi.OPAQUE.get(name)
        if cls is None:
            problems.append(f"opaque handle {name}: missing in the binding")
        elif getattr(cls, "_fields_", []):
            problems.append(f"opaque handle {name}: the binding gives it fields")
    for name in sorted(set(capi.OPAQUE) - header):
        problems.append(f"opaque handle {name}: in the binding but not in the header")


def _check_functions(description, problems, library):
    header = description.get("functions", {})
    for name, info in sorted(header.items()):
        if name not in capi.FUNCTIONS:
            problems.append(f"function {name}: missing in the binding")
            continue
        restype, params = capi.FUNCTIONS[name]
        _compare_type(problems, f"function {name} return", info["ret"], restype, description)
        if len(info["params"]) != len(params):
            problems.append(f"function {name}: {len(info['params'])} parameters in C, "
                            f"{len(params)} in the binding")
            continue
        for i, (p, (_, actual)) in enumerate(zip(info["params"], params)):
            _compare_type(problems, f"function {name} parameter {i} ({p['name']})", p["type"],
                          actual, description)
        if library is not None:
            if not hasattr(library, name):
                problems.append(f"function {name}: not exported by the library")
            else:
                fn = getattr(library, name)
                if fn.restype is not restype or list(fn.argtypes or []) != [t for _, t in params]:
                    problems.append(f"function {name}: the loaded prototype differs from "
                                    "capi.FUNCTIONS")
    for name in sorted(set(capi.FUNCTIONS) - set(header)):
        problems.append(f"function {name}: in the binding but not in the header")


def check(description, library=None):
    """Every difference between the binding and @p description (a dict of glovekit-abi.json);
    @p library: optionally the loaded library (capi.lib()), whose exports are checked too."""
    problems = []
    for key in ("constants", "enums", "structs", "callbacks", "opaque", "functions"):
        if key not in description:
            problems.append(f"the description has no '{key}': not a glovekit-abi.json")
    if "version" in description:
        ours = f"{capi.GK_VERSION_MAJOR}.{capi.GK_VERSION_MINOR}.{capi.GK_VERSION_PATCH}"
        if description["version"] != ours:
            problems.append(f"version: header {description['version']}, binding {ours}")
    _check_constants(description, problems)
    _check_enums(description, problems)
    _check_structs(description, problems)
    _check_callbacks(description, problems)
    _check_opaque(description, problems)
    _check_functions(description, problems, library)
    return problems


def load(path):
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python3 -m glovekit.abi_check GLOVEKIT-ABI.JSON", file=sys.stderr)
        return 2
    problems = check(load(argv[0]))
    for p in problems:
        print(p)
    print(f"glovekit.abi_check: {len(problems)} difference(s) against {argv[0]}",
          file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
