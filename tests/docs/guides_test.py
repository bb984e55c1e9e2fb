#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.guides: the guides of docs/ are all in the manual, and their Markdown holds together.

  - every guide docs/NAME.md is a chapter's @subpage in docs/guides.dox (else it is missing from
    the manual's tree), and guides.dox names no guide that does not exist;
  - every table row is one line: a table ends at the first line that does not start with `|`,
    so a row that runs on to the next line ends the table there (on GitHub as in Doxygen) and
    the rest of it reads as a paragraph;
  - docs/doxygen_filter.py, on small inputs: heading labels as GitHub's ids, repeated titles,
    anchor links, guide mentions, code left alone.

    guides_test.py SOURCE_DIR
"""
import importlib.util
import os
import re
import sys

failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def check_chapters(docs):
    guides = sorted(f[:-3] for f in os.listdir(docs) if f.endswith(".md") and f != "mainpage.md")
    with open(os.path.join(docs, "guides.dox"), encoding="utf-8") as f:
        named = re.findall(r"@subpage (md_docs_\w+)", f.read())
    pages = {"md_docs_" + g.replace("-", "_"): g for g in guides}
    for page, guide in pages.items():
        if page not in named:
            fail("docs/%s.md is in no chapter: add `- @subpage %s` to docs/guides.dox" % (guide, page))
    for page in named:
        if page not in pages:
            fail("docs/guides.dox names %s, but there is no such guide in docs/" % page)
    dupes = {p for p in named if named.count(p) > 1}
    for page in sorted(dupes):
        fail("docs/guides.dox names %s in more than one chapter" % page)
    print("chapters: %d guides, %d named in docs/guides.dox" % (len(guides), len(set(named))))
    return guides


def check_tables(docs, guides):
    rows = 0
    for guide in guides:
        path = os.path.join(docs, guide + ".md")
        with open(path, encoding="utf-8") as f:
            lines = f.read().split("\n")
        fence = False
        for n, line in enumerate(lines, 1):
            if line.lstrip().startswith(("```", "~~~")):
                fence = not fence
            if fence or not line.startswith("|"):
                continue
            rows += 1
            after = lines[n] if n < len(lines) else ""
            if after.strip() and not after.startswith("|"):
                fail("docs/%s.md:%d: the table row runs on to line %d, which ends the table: "
                     "make the row one line" % (guide, n, n + 1))
    print("tables: %d rows, each on one line" % rows)


def check_filter(docs):
    spec = importlib.util.spec_from_file_location("doxygen_filter",
                                                  os.path.join(docs, "doxygen_filter.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    source = [
        "# The `glovekit` tool\n",
        "## Packet header\n",
        "See [framing](#framing-and-crc) and [token](service.md#token), docs/frames.md.\n",
        "## Framing and `CRC`\n",
        "## Packet header\n",
        "## Named {#own-label}\n",
        "```sh\n",
        "## not a heading\n",
        "[x](#in-code)\n",
        "```\n",
        "Code `docs/frames.md x` and `open(path, 'rU')` stay code; docs/missing.md stays text.\n",
        "The span `service.md` is a link, `proto.md` (this page) and `docs/missing.md` are not.\n",
        "**`rom FILE`** prints; `[x](#not-a-link)` in code stays, **bold\n",
        "over two** lines.\n",
    ]
    expected = [
        "# The glovekit tool\n",
        "## Packet header {#proto-packet-header}\n",
        "See [framing](@ref proto-framing-and-crc) and [token](@ref service-token), "
        '@ref md_docs_frames "docs/frames.md".\n',
        "## Framing and CRC {#proto-framing-and-crc}\n",
        "## Packet header {#proto-packet-header-1}\n",
        "## Named {#own-label}\n",
        "```sh\n",
        "## not a heading\n",
        "[x](#in-code)\n",
        "```\n",
        "Code `docs/frames.md x` and ``open(path, 'rU')`` stay code; docs/missing.md stays text.\n",
        'The span @ref md_docs_service "service.md"'
        " is a link, `proto.md` (this page) and `docs/missing.md` are not.\n",
        "<b>`rom FILE`</b> prints; `[x](#not-a-link)` in code stays, <b>bold\n",
        "over two</b> lines.\n",
    ]
    got = mod.filter_guide(source, "proto", {"proto", "frames", "service"})
    if len(got) != len(source):
        fail("doxygen_filter: %d lines in, %d out (Doxygen's line numbers would be wrong)"
             % (len(source), len(got)))
    for n, (want, have) in enumerate(zip(expected, got), 1):
        if want != have:
            fail("doxygen_filter line %d:\n  expected %r\n  got      %r" % (n, want, have))
    slug = mod.github_slug("Unit state (extension, protocol 1.2)")
    if slug != "unit-state-extension-protocol-12":
        fail("github_slug: %r" % slug)
    print("filter: %d lines as expected" % len(expected))


def check_versions(source):
    """A file name with a version in it (a library, a wheel, a package) that a newcomer copies
    from a README or guide is of this version (sdk/include/glovekit/glovekit.h): the Python
    README's wheel commands named 0.11.0 in 0.12.1."""
    with open(os.path.join(source, "sdk", "include", "glovekit", "glovekit.h"),
              encoding="utf-8") as f:
        header = f.read()
    version = ".".join(re.search(r"#define GK_VERSION_%s +(\d+)" % part, header).group(1)
                       for part in ("MAJOR", "MINOR", "PATCH"))
    files = [os.path.join(source, "README.md")]
    files += [os.path.join(source, "docs", f) for f in os.listdir(os.path.join(source, "docs"))
              if f.endswith(".md")]
    bindings = os.path.join(source, "bindings")
    files += [os.path.join(bindings, d, "README.md") for d in sorted(os.listdir(bindings))
              if os.path.isfile(os.path.join(bindings, d, "README.md"))]
    named = re.compile(r"(?:libglovekit\.so\.|glovekit-|glovekit\.unity-|glovekit-tools_|"
                       r"libglovekit0_)(\d+\.\d+\.\d+)")
    count = 0
    for path in files:
        with open(path, encoding="utf-8") as f:
            for n, line in enumerate(f, 1):
                for v in named.findall(line):
                    count += 1
                    if v != version:
                        fail("%s:%d: names version %s in a file name; this is %s (use a glob "
                             "or the current version)" % (os.path.relpath(path, source), n, v,
                                                          version))
    print("versions: %d versioned file names checked against %s" % (count, version))


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: guides_test.py SOURCE_DIR")
    docs = os.path.join(sys.argv[1], "docs")
    guides = check_chapters(docs)
    check_tables(docs, guides)
    check_filter(docs)
    check_versions(sys.argv[1])
    if failures:
        sys.exit("docs.guides: %d problem(s)" % len(failures))
    print("docs.guides: ok")


if __name__ == "__main__":
    main()
