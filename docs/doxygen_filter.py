#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Doxygen's input filter for the guides (docs/*.md; FILTER_PATTERNS in docs/Doxyfile.in).

The guides are written for GitHub, whose renderer gives every heading an id from its text
("## Packet header" -> #packet-header) and links within and between guides use those ids:
`[framing](#framing)`, `[token](service-protocol.md#token)`. Doxygen 1.9 gives headings no such
ids, and its labels are global, so both links would break in the HTML. This filter, run by
Doxygen on each guide, leaves the file on disk as it is and hands Doxygen a copy where

  - every heading after the page title gets the label `STEM-SLUG` (`{#protocol-packet-header}`,
    STEM the file name without `.md`, SLUG GitHub's id, `-1`, `-2` for repeated titles), unless
    it has a `{#label}` of its own;
  - `[text](#slug)` becomes `[text](@ref STEM-SLUG)` and `[text](other.md#slug)`
    `[text](@ref other-slug)`, so Doxygen checks every link and warns about a broken one (the
    docs target and docs.doxygen fail on a warning);
  - a code span with a single quote in it (`'rU'`, `'...' is busy`) gets two backticks: Doxygen
    1.9 reads `` `text' `` as its own old quoting and drops the span, so the rest of the
    paragraph would pair the wrong backticks;
  - a mention of another guide, docs/NAME.md in running text or a code span that is just the
    file name (`NAME.md`, `docs/NAME.md`), becomes a link to its page;
  - headings lose their backticks (Doxygen 1.9 would show `<tt>` tags in them and in the tree),
    and **bold** becomes <b>bold</b>, which Doxygen renders in every case (it leaves some bold as
    asterisks: **`rom`**, **.dfu files**, **EVENT**s).

Lines are neither added nor removed, so Doxygen's warnings name the right line of the guide.
Fenced code blocks are copied unchanged.
"""
import os
import re
import sys

HEADING = re.compile(r"^(#{1,6})[ \t]+(.*?)[ \t]*#*[ \t]*$")
EXPLICIT_LABEL = re.compile(r"\{#([\w-]+)\}\s*$")
FENCE = re.compile(r"^[ \t]*(```|~~~)")
LOCAL_LINK = re.compile(r"\]\(#([\w-]+)\)")
GUIDE_LINK = re.compile(r"\]\(([\w.-]+)\.md#([\w-]+)\)")
CODE_SPAN = re.compile(r"(?<!`)`([^`\n]+)`(?!`)")
GUIDE_MENTION = re.compile(r"(?<![\[(/\w])docs/([\w-]+)\.md\b")
GUIDE_SPAN = re.compile(r"(?<!`)`(?:docs/)?([\w-]+)\.md`(?!`)")


def github_slug(title):
    """The id GitHub gives a heading: its text in lower case, markup and punctuation dropped,
    spaces as hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", title)  # a link's text only
    text = text.replace("`", "").replace("*", "")
    text = text.lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def stem_of(path):
    return os.path.splitext(os.path.basename(path))[0]


def page_of(stem):
    """The name Doxygen gives the page of docs/STEM.md (Doxyfile.in's STRIP_FROM_PATH)."""
    return "md_docs_" + stem.replace("-", "_")


def link_mentions(text, stem, guides):
    """`docs/NAME.md` in running text (not in code) becomes a link to that guide's page (not on
    its own page)."""
    def link(m):
        if m.group(1) not in guides or m.group(1) == stem:
            return m.group(0)
        return '@ref %s "docs/%s.md"' % (page_of(m.group(1)), m.group(1))
    return GUIDE_MENTION.sub(link, text)


def link_text(text, stem, guides):
    """The links of running text: anchors as @ref, guide mentions as links."""
    text = link_mentions(text, stem, guides)
    text = LOCAL_LINK.sub(lambda m: "](@ref %s-%s)" % (stem, m.group(1)), text)
    return GUIDE_LINK.sub(lambda m: "](@ref %s-%s)" % (m.group(1), m.group(2)), text)


def link_span(m, stem, guides):
    """A code span that is just a guide's file name (`sensor-calibration.md`) becomes a link."""
    if m.group(1) not in guides or m.group(1) == stem:
        return m.group(0)
    return '@ref %s "%s"' % (page_of(m.group(1)), m.group(0).strip("`"))


def bold_as_html(line, state):
    """**text** outside code becomes <b>text</b>: Doxygen 1.9 leaves bold that starts or ends
    with a code span (**`rom`**), starts with a dot (**.dfu files**), ends inside a word
    (**EVENT**s) or runs on to the next line as asterisks. state["open"] carries a bold that a
    line opened and did not close to the next line (a blank line ends it)."""
    if not line.strip():
        if state["open"]:
            state["open"] = False
            return "</b>" + line
        return line
    if line.count("`") % 2:
        return line
    code = [m.span() for m in re.finditer(r"`+[^`]*`+", line)]
    out, pos = [], 0
    for m in re.finditer(r"\*\*", line):
        if m.start() < pos or any(a <= m.start() < b for a, b in code):
            continue
        out.append(line[pos:m.start()])
        out.append("</b>" if state["open"] else "<b>")
        state["open"] = not state["open"]
        pos = m.end()
    out.append(line[pos:])
    return "".join(out)


def outside_code(line, edit):
    """Applies edit to the parts of a line that are not code spans (a line whose backticks do not
    pair up among themselves is left alone: a span runs on from or into the next line)."""
    if line.count("`") % 2:
        return line
    parts = re.split(r"(`+[^`]*`+)", line)
    return "".join(p if p.startswith("`") else edit(p) for p in parts)


def filter_guide(lines, stem, guides=()):
    """Returns the lines with heading labels added and anchor links turned into @ref links.
    guides: the stems of the guides beside this one, whose mentions become links."""
    out = []
    seen = {}
    in_fence = False
    title_done = False
    bold = {"open": False}
    for line in lines:
        if FENCE.match(line):
            in_fence = not in_fence
            out.append(line)
            continue
        if in_fence:
            out.append(line)
            continue
        heading = HEADING.match(line.rstrip("\n"))
        if heading:
            level, title = heading.groups()
            # Doxygen 1.9 shows a code span in a heading as "<tt>...</tt>", in the heading and
            # in the tree on the left: headings are plain text.
            plain = title.replace("`", "")
            if len(level) == 1 and not title_done:
                title_done = True  # the page title: Doxygen names the page after the file
                line = "%s %s\n" % (level, plain)
            elif not EXPLICIT_LABEL.search(title):
                slug = github_slug(title)
                n = seen.get(slug, 0)
                seen[slug] = n + 1
                if n:
                    slug = "%s-%d" % (slug, n)
                line = "%s %s {#%s-%s}\n" % (level, plain, stem, slug)
            else:
                line = "%s %s\n" % (level, plain)
        # Only lines whose backticks pair up among themselves: a span that runs on to the next
        # line would shift the pairing.
        if line.count("`") % 2 == 0 and "``" not in line:
            line = CODE_SPAN.sub(
                lambda m: "``%s``" % m.group(1) if "'" in m.group(1) else m.group(0), line)
        if line.count("`") % 2 == 0:
            line = outside_code(line, lambda text: link_text(text, stem, guides))
        else:  # a code span runs on from or into the next line: the links only, on all of it
            line = LOCAL_LINK.sub(lambda m: "](@ref %s-%s)" % (stem, m.group(1)), line)
            line = GUIDE_LINK.sub(lambda m: "](@ref %s-%s)" % (m.group(1), m.group(2)), line)
        line = GUIDE_SPAN.sub(lambda m: link_span(m, stem, guides), line)
        line = bold_as_html(line, bold)
        out.append(line)
    return out


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: doxygen_filter.py GUIDE.md  (Doxygen runs it; the result is on stdout)")
    path = sys.argv[1]
    with open(path, encoding="utf-8") as f:
        lines = f.readlines()
    sys.stdout.reconfigure(encoding="utf-8")
    here = os.path.dirname(os.path.abspath(path))
    guides = {stem_of(f) for f in os.listdir(here) if f.endswith(".md") and f != "mainpage.md"}
    sys.stdout.writelines(filter_guide(lines, stem_of(path), guides))


if __name__ == "__main__":
    main()
