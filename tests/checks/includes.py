#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Include discipline (issue 21, DESIGN.md "Layout and data flow"); fails naming file:line.

1. The public headers (sdk/include/glovekit/*.h) include each other without a cycle: glovekit.h
   includes common.h and firmware.h, firmware.h only common.h (a header that needs a name of
   another includes the small header that declares it, never the umbrella).
2. Each stage of sdk/src sees only its own headers and those of the stages it depends on, directly
   or through them: a file of sdk/src/S may `#include "D/..."` only when D is S or in the closure
   of S's DEPENDS (gk_stage(), cmake/GkStage.cmake, which only allows stages listed before S).
   Linking is ordered at configure time; this makes the includes follow the same graph, so a
   header of a later stage cannot be used (inline code, types) by an earlier one. libglovekit
   (sdk/src/capi) links every stage and may include them all. The public headers
   (<glovekit/...>) are every stage's dependency.

Explicit exceptions, each with its reason, are in EXCEPTIONS below; an exception that no longer
matches anything fails too, so the list cannot go stale.

Usage: includes.py --source-dir ROOT --stages "util:;protocol:;transport:util,protocol;..."
  (the stages in GK_STAGES order, each with its DEPENDS as configured; tests/checks/CMakeLists.txt
  passes them from the GK_STAGE_DEPENDS_* properties that gk_stage() records)
"""
import argparse
import os
import re
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]')
SOURCE = re.compile(r"\.(c|cc|cpp|cxx|h|hh|hpp|hxx|inl)$")

# (file relative to sdk/src, included stage): why it is allowed. Keep this empty where possible.
EXCEPTIONS = {}


def parse_stages(text):
    order, deps = [], {}
    for item in filter(None, text.split(";")):
        name, _, dep_text = item.partition(":")
        order.append(name)
        deps[name] = [d for d in dep_text.split(",") if d]
    return order, deps


def closure(stage, deps):
    seen, pending = set(), list(deps.get(stage, []))
    while pending:
        d = pending.pop()
        if d not in seen:
            seen.add(d)
            pending.extend(deps.get(d, []))
    return seen


def includes_of(path):
    with open(path, encoding="utf-8", errors="replace") as fh:
        for number, line in enumerate(fh, 1):
            m = INCLUDE.match(line)
            if m:
                yield number, m.group(1)


def check_public_headers(include_dir, problems):
    headers = sorted(f for f in os.listdir(include_dir) if f.endswith(".h"))
    graph = {}
    for h in headers:
        graph[h] = [inc.split("/", 1)[1] for _, inc in includes_of(os.path.join(include_dir, h))
                    if inc.startswith("glovekit/")]
    state = {}

    def visit(h, stack):
        state[h] = "open"
        for d in graph.get(h, []):
            if state.get(d) == "open":
                cycle = stack[stack.index(d):] + [d] if d in stack else [h, d]
                problems.append("public headers include each other in a cycle: " +
                                " -> ".join(cycle))
            elif d not in state:
                visit(d, stack + [d])
        state[h] = "done"

    for h in headers:
        if h not in state:
            visit(h, [h])
    edges = sum(len(v) for v in graph.values())
    return f"{len(headers)} public headers, {edges} includes among them"


def check_stages(src_dir, order, deps, problems, used_exceptions):
    folders = set(order)
    allowed = {s: closure(s, deps) | {s} for s in order}
    allowed["capi"] = set(order) | {"capi"}  # libglovekit links every stage
    files = includes = 0
    for stage in sorted(os.listdir(src_dir)):
        root = os.path.join(src_dir, stage)
        if not os.path.isdir(root):
            continue
        if stage not in allowed:
            problems.append(f"sdk/src/{stage}: a folder that is not a stage of GK_STAGES")
            continue
        for dirpath, _, names in os.walk(root):
            for name in sorted(names):
                if not SOURCE.search(name):
                    continue
                path = os.path.join(dirpath, name)
                rel = os.path.relpath(path, src_dir).replace(os.sep, "/")
                files += 1
                for number, inc in includes_of(path):
                    head = inc.split("/", 1)[0]
                    if "/" not in inc or head not in folders:
                        continue
                    includes += 1
                    if head in allowed[stage]:
                        continue
                    if (rel, head) in EXCEPTIONS:
                        used_exceptions.add((rel, head))
                        continue
                    problems.append(
                        f"sdk/src/{rel}:{number}: #include \"{inc}\": stage '{stage}' may include "
                        f"only {', '.join(s for s in order if s in allowed[stage])} (its DEPENDS "
                        f"and theirs); '{head}' is not among them")
    return f"{files} files of {len(order)} stages, {includes} includes of stage headers"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--stages", required=True)
    args = ap.parse_args()
    order, deps = parse_stages(args.stages)
    for s, ds in deps.items():
        for d in ds:
            if d not in order or order.index(d) >= order.index(s):
                print(f"includes: stage '{s}' depends on '{d}', not a stage before it")
                return 1
    problems, used = [], set()
    public = check_public_headers(os.path.join(args.source_dir, "sdk", "include", "glovekit"),
                                  problems)
    stages = check_stages(os.path.join(args.source_dir, "sdk", "src"), order, deps, problems, used)
    for stale in sorted(set(EXCEPTIONS) - used):
        problems.append(f"includes.py: exception {stale} matches no include any more: remove it")
    if problems:
        print("\n".join(problems))
        print(f"includes: {len(problems)} problem(s) ({public}; {stages})")
        return 1
    print(f"includes: ok ({public}, no cycle; {stages}, each within its stage's dependencies)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
