#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""One way to write a file (STYLE.md practice 17, docs/conventions.md "How GloveKit reads and
writes files"): every writer of sdk/ and samples/ goes through sdk/src/util/files.hpp. This check
fails, naming file:line, on any other way to create or write a file:

  fopen/freopen/_wfopen/fdopen with a mode holding w, a or +   std::ofstream, std::fstream
  open()/openat()/creat() with O_CREAT, O_WRONLY, O_TRUNC or O_APPEND   CreateFile(A/W)
  png_image_write_to_file

A line may opt out with the marker `files-check: allow (<why>)` on it or on the line before, for
what is not a file (a serial port) or writes no data (a lock file). Comments are not scanned.

Usage: no_raw_writers.py ROOT [ROOT...]  (each ROOT a directory of sources, e.g. sdk samples)
"""
import os
import re
import sys

# The one files module: the only place allowed to create files.
ALLOWED_FILES = re.compile(r"(^|/)sdk/src/util/files(_posix|_win32|_detail)?\.(cpp|hpp)$")
SOURCE = re.compile(r"\.(c|cc|cpp|cxx|h|hh|hpp|hxx|inl|mm)$")
MARKER = "files-check: allow"

class ModeCall:
    """A stdio open (fopen, freopen, _wfopen, fdopen) whose mode, the last string literal of the
    call (up to its ';'), holds w, a or +."""

    def __init__(self):
        self.call = re.compile(r"\b(?:std::)?(?:_w|_)?f(?:re|d)?open\s*\(")

    def search(self, text):
        for m in self.call.finditer(text):
            end = text.find(";", m.end())
            literals = re.findall(r'L?"((?:[^"\\]|\\.)*)"', text[m.end():end if end >= 0 else None])
            if literals and re.search(r"[wa+]", literals[-1]):
                return m
        return None


PATTERNS = [
    (ModeCall(), "fopen() for writing"),
    (re.compile(r"\b(?:std::)?(?:basic_|w)?ofstream\b"), "std::ofstream"),
    (re.compile(r"(?<![\w:</])(?:std::)?(?:basic_|w)?fstream\b"), "std::fstream"),
    (re.compile(r"\b(?:open|openat|creat|_open|_wopen)\s*\([^;]*\b_?O_(?:CREAT|WRONLY|TRUNC|APPEND)\b"),
     "open() for writing"),
    (re.compile(r"\bcreat\s*\("), "creat()"),
    (re.compile(r"\bCreateFile[AW2]?\s*\("), "CreateFile()"),
    (re.compile(r"\bpng_image_write_to_file\s*\("), "png_image_write_to_file()"),
]


def strip_comments(text):
    """The text with // and /* */ comments blanked (line breaks kept) and string literals kept."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == '"' or c == "'":
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            out.append(text[i:j + 1])
            i = j + 1
        elif text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            keep = MARKER if MARKER in text[i:j] else ""
            out.append(keep)
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("".join("\n" if ch == "\n" else " " for ch in text[i:j]))
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def scan(path, rel):
    with open(path, encoding="utf-8", errors="replace") as f:
        lines = strip_comments(f.read()).split("\n")
    hits = []
    for k, line in enumerate(lines):
        allowed = MARKER in line or (k > 0 and MARKER in lines[k - 1])
        # A call whose arguments go on over the next lines: look at them too.
        joined = " ".join(lines[k:k + 3])
        for pattern, what in PATTERNS:
            m = pattern.search(joined)
            if m and m.start() < len(line) and not allowed:
                hits.append(f"{rel}:{k + 1}: {what} outside sdk/src/util/files: {line.strip()}")
                break
    return hits


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    hits, scanned = [], 0
    for root in argv[1:]:
        base = os.path.dirname(os.path.abspath(root))
        for d, _, names in os.walk(root):
            for name in sorted(names):
                path = os.path.join(d, name)
                rel = os.path.relpath(path, base).replace(os.sep, "/")
                if not SOURCE.search(name) or ALLOWED_FILES.search(rel):
                    continue
                scanned += 1
                hits += scan(path, rel)
    if hits:
        print("\n".join(hits))
        print(f"FAILED: {len(hits)} file writers outside sdk/src/util/files.hpp; write through "
              "gk::files::write_file() or gk::files::OutputFile (docs/conventions.md)")
        return 1
    print(f"no_raw_writers: {scanned} sources of {', '.join(argv[1:])}: every file is written "
          "through sdk/src/util/files")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
