#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.render: the manual's HTML, as a browser shows it.

Headless Chromium loads the main page and one guide page of the built HTML (the `docs` target,
what the glovekit-doc package ships), with its JavaScript run (the tree on the left is built by
it), and writes a screenshot (1280x900) and the page's DOM. The test checks that

  - the screenshot is not blank: many colours, no one colour on nearly every pixel, text (dark
    pixels) in the tree pane on the left and in the page itself;
  - no guide page (all of them, read as files) shows Markdown that was left unrendered outside
    code (`**`, `](`, a `{#label}`, `<tt>` as text);
  - the DOM has what the page must show: the main page's title, its first program (the code of
    samples/c/first_pose.c, cross-linked to the reference), the chapters in the tree; the guide's
    title, a rendered table, a link to another guide and a section link that resolve to files.

    render_test.py --chromium PATH --html DIR --out DIR

The screenshots stay in --out for a person to look at.
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile

import numpy as np
from PIL import Image

WIDTH, HEIGHT = 1280, 900
# (page, strings its DOM must hold)
PAGES = [
    ("index.html", [
        "GloveKit: the manual",
        "How the data flows",
        "A first program",
        "gk_calibration_start",  # the first program's code, from samples/c/first_pose.c
        "GK_JOINT_INDEX_TIP",
        'href="group__pose.html',  # ... cross-linked to the reference
        "Frames and pose",  # the chapters, in the tree and in "Where to go next"
        "Getting started",
    ]),
    ("md_docs_calibration.html", [
        "Pose calibration",
        'class="markdownTable"',
        'href="md_docs_',  # a link to another guide
        "Calibration",  # its chapter in the tree
    ]),
]

failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def read_png(path):
    """The screenshot as a HxWx3 array (Pillow: Debian's python3-pil, which python3-matplotlib of
    scripts/setup.sh pulls in)."""
    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))


def check_screenshot(name, path):
    if not os.path.exists(path):
        fail("%s: Chromium wrote no screenshot" % name)
        return
    image = read_png(path)
    if image.shape[:2] != (HEIGHT, WIDTH):
        fail("%s: screenshot is %dx%d, not %dx%d" % (name, image.shape[1], image.shape[0], WIDTH,
                                                     HEIGHT))
        return
    packed = (image[:, :, 0].astype(np.uint32) << 16) | (image[:, :, 1].astype(np.uint32) << 8) | \
        image[:, :, 2]
    colours, counts = np.unique(packed, return_counts=True)
    top_share = counts.max() / packed.size
    dark = image.max(axis=2) < 110  # text: Doxygen's is black and dark blue on light grounds
    # The tree's entries are link blue (#364D7C: red and green dark, blue not), whichever of
    # them is highlighted as the current page: any dark channel counts there.
    inked = image.min(axis=2) < 110
    tree = inked[110:600, 0:240].mean()
    page = dark[100:880, 270:1270].mean()
    print("%s: %d colours, the commonest on %.1f %% of the pixels, text on %.2f %% of the tree "
          "pane and %.2f %% of the page" % (name, len(colours), 100 * top_share, 100 * tree,
                                            100 * page))
    if len(colours) < 64 or top_share > 0.95:
        fail("%s: the screenshot is (nearly) blank" % name)
    if tree < 0.002:
        fail("%s: no text in the tree on the left (did its JavaScript run?)" % name)
    if page < 0.01:
        fail("%s: no text on the page" % name)


def check_dom(name, dom, must, html_dir):
    for text in must:
        if text not in dom:
            fail("%s: the page does not show %r" % (name, text))
    # Links within the manual must name files that exist (a guide, a section of one, the API).
    targets = set(re.findall(r'href="([\w.-]+\.html)(?:#[\w-]*)?"', dom))
    missing = sorted(t for t in targets if not os.path.exists(os.path.join(html_dir, t)))
    for t in missing:
        fail("%s: links to %s, which is not in the HTML" % (name, t))
    # What Markdown or Doxygen left unrendered would show as its source.
    text = re.sub(r"<[^>]+>", " ", re.sub(r"<(script|style)\b.*?</\1>", " ", dom, flags=re.S))
    for leftover in ("](#", "](@ref", "{#", "@ref ", "@subpage", "\\include"):
        if leftover in text:
            fail("%s: unrendered markup %r in the page's text" % (name, leftover))
    print("%s: %d strings found, %d local link targets, all present" % (name, len(must),
                                                                       len(targets)))


def check_all_guides(html_dir):
    """Every guide page's text, outside code, without what Markdown or Doxygen left unrendered."""
    pages = sorted(f for f in os.listdir(html_dir) if f.startswith("md_docs_") and
                   f.endswith(".html"))
    for page in pages:
        with open(os.path.join(html_dir, page), encoding="utf-8") as f:
            body = f.read()
        body = body[body.find('<div class="contents">'):]
        body = re.sub(r'<div class="fragment">.*?</div><!-- fragment -->', " ", body, flags=re.S)
        body = re.sub(r"<code>.*?</code>", " ", body, flags=re.S)
        text = re.sub(r"<[^>]+>", " ", re.sub(r"<(script|style)\b.*?</\1>", " ", body,
                                             flags=re.S))
        for leftover in ("](", "```", "{#", "**", "&lt;tt&gt;", "&lt;b&gt;"):
            if leftover in text:
                at = text.index(leftover)
                fail("%s: unrendered %r: ...%s..." % (page, leftover,
                                                      " ".join(text[at - 60:at + 40].split())))
    print("guides: %d pages, no unrendered Markdown outside code" % len(pages))
    if len(pages) < 20:
        fail("only %d guide pages in the HTML" % len(pages))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--chromium", required=True)
    parser.add_argument("--html", required=True)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    if not os.path.exists(os.path.join(args.html, "index.html")):
        sys.exit("docs.render: no HTML in %s: build the `docs` target first (cmake --build "
                 "BUILD --target docs)" % args.html)
    os.makedirs(args.out, exist_ok=True)
    check_all_guides(args.html)
    # Both pages at once: Chromium's start is most of the time, and it waits rather than computes.
    runs = []
    for page, must in PAGES:
        shot = os.path.join(args.out, page.replace(".html", ".png"))
        if os.path.exists(shot):
            os.remove(shot)
        profile = tempfile.TemporaryDirectory(prefix="gk-docs-chromium-")
        command = [args.chromium, "--headless", "--no-sandbox", "--disable-gpu",
                   "--hide-scrollbars", "--no-first-run", "--user-data-dir=" + profile.name,
                   "--window-size=%d,%d" % (WIDTH, HEIGHT),
                   # the tree on the left is built by scripts after the page loads
                   "--virtual-time-budget=3000", "--screenshot=" + shot, "--dump-dom",
                   "file://" + os.path.abspath(os.path.join(args.html, page))]
        runs.append((page, must, shot, profile,
                     subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)))
    for page, must, shot, profile, process in runs:
        try:
            dom, err = process.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            process.kill()
            fail("%s: Chromium did not finish within 120 s" % page)
            continue
        finally:
            profile.cleanup()
        if process.returncode != 0:
            fail("%s: Chromium exited %d: %s" % (page, process.returncode,
                                                 err.decode(errors="replace")[-2000:]))
            continue
        check_screenshot(page, shot)
        check_dom(page, dom.decode("utf-8", errors="replace"), must, args.html)
    if failures:
        sys.exit("docs.render: %d problem(s)" % len(failures))
    print("docs.render: ok; screenshots in %s" % args.out)


if __name__ == "__main__":
    main()
