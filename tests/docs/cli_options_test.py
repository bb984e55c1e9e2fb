#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.cli_options: every option of every `glovekit` command, as its --help lists it, is in
docs/cli.md, and every option docs/cli.md gives a command exists in its --help.

    cli_options_test.py GLOVEKIT SOURCE_DIR

docs/cli.md gives a command's options in its row of the command table (the synopsis in the first
cell; for `firmware`, each subcommand's in the second), plus the options shared by several
commands in the paragraphs that name them: the user's lengths ("... also take the user's
lengths") and the joint limits ("## Joint limits: --limits, --limit").
"""
import os
import re
import subprocess
import sys

failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


HELP_TEXTS = []


def help_options(glovekit, *command):
    p = subprocess.run([glovekit, *command, "--help"], capture_output=True, text=True, timeout=30)
    if p.returncode != 0:
        fail("glovekit %s --help exits %d" % (" ".join(command), p.returncode))
    HELP_TEXTS.append(("glovekit %s --help" % " ".join(command), p.stdout))
    opts = set(re.findall(r"^\s+(?:-\w,)?(--[a-z][a-z0-9-]*)", p.stdout, re.M))
    opts.discard("--help")
    return opts


def check_doc_references(source, where, text):
    """Every docs/NAME.md a text names exists, and so does the section it names with it."""
    for name, title in re.findall(r'docs/([a-z0-9-]+)\.md(?: \\?"([^"\\]+)\\?")?', text):
        doc = os.path.join(source, "docs", name + ".md")
        if not os.path.isfile(doc):
            fail("%s names docs/%s.md, which does not exist" % (where, name))
            continue
        if title:
            with open(doc, encoding="utf-8") as f:
                headings = re.findall(r"^#+ (.*)$", f.read(), re.M)
            if title not in headings:
                fail('%s names docs/%s.md "%s": no such section' % (where, name, title))


def section_text(source, doc, title):
    with open(os.path.join(source, "docs", doc), encoding="utf-8") as f:
        text = f.read()
    parts = re.split(r"^## ", text, flags=re.M)
    return next((p for p in parts if p.startswith(title + "\n")), "")


def check_fuse_columns(glovekit, source):
    """fuse's help and its refusal of a multi-IMU CSV point at the doc that lists its columns."""
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        csv = os.path.join(tmp, "multi.csv")
        with open(csv, "w", encoding="ascii") as f:
            f.write("t_s,side,unit,gyr_x_rad_s\n0,left,hand,0\n")
        p = subprocess.run([glovekit, "fuse", "--input", csv, "--output",
                            os.path.join(tmp, "q.csv")], capture_output=True, text=True,
                           timeout=30)
    check_doc_references(source, "glovekit fuse's refusal", p.stderr)
    table = section_text(source, "formats.md", "IMU CSV (BROAD layout)")
    named = re.findall(r"\b((?:gyr|acc|mag)_[xyz]_\w+|t_s)\b", p.stderr.split("reads the columns")[-1])
    if p.returncode != 2 or 'docs/formats.md "IMU CSV (BROAD layout)"' not in p.stderr:
        fail("fuse of a multi-IMU CSV: exit %d, %s" % (p.returncode, p.stderr.strip()))
    for column in named:
        if "`%s" % column not in table and ",%s" % column not in table:
            fail('fuse names column %s, docs/formats.md "IMU CSV (BROAD layout)" lacks it' %
                 column)
    if len(named) < 7:
        fail("fuse's refusal names %d columns: %s" % (len(named), p.stderr.strip()))


def commands_named(sentence):
    return set(re.findall(r"`([a-z][a-z-]*)`", sentence))


def main():
    glovekit, source = sys.argv[1], sys.argv[2]
    with open(os.path.join(source, "docs", "cli.md"), encoding="utf-8") as f:
        text = f.read()
    documented = {}
    firmware_row = None
    for line in text.splitlines():
        m = re.match(r"\| `glovekit ([a-z-]+)([^`]*)` \|(.*)", line)
        if not m:
            continue
        command, synopsis, rest = m.groups()
        if command == "firmware":
            firmware_row = rest
            continue
        documented[command] = set(re.findall(r"--[a-z][a-z0-9-]*", synopsis))
    # Shared options, from the paragraphs that give them.
    m = re.search(r"\n((?:`[a-z-]+`(?:, | and )?)+) also take the user's lengths: `\[(.*?)\n\n",
                  text, re.S)
    if not m:
        fail("docs/cli.md: no paragraph \"... also take the user's lengths\"")
    else:
        lengths = set(re.findall(r"--[a-z][a-z0-9-]*", m.group(2)))
        for command in commands_named(m.group(1)):
            documented.setdefault(command, set()).update(lengths)
    m = re.search(r"## Joint limits: --limits, --limit\n\n(.*?) take `--limits", text, re.S)
    if not m:
        fail("docs/cli.md: no \"## Joint limits\" paragraph naming its commands")
    else:
        for command in commands_named(m.group(1)):
            documented.setdefault(command, set()).update({"--limits", "--limit"})
    for command, opts in sorted(documented.items()):
        actual = help_options(glovekit, command)
        for o in sorted(actual - opts):
            fail("glovekit %s --help has %s; docs/cli.md does not give it" % (command, o))
        for o in sorted(opts - actual):
            fail("docs/cli.md gives glovekit %s %s; its --help has no such option" % (command, o))
        print("%s: %d options" % (command, len(actual)))
    if firmware_row is None:
        fail("docs/cli.md: no row for glovekit firmware")
    else:
        subs = dict(re.findall(r"`(keygen|pack|verify|info|dfu|update) ([^`]*)`", firmware_row))
        for sub in ("keygen", "pack", "verify", "info", "dfu", "update"):
            opts = set(re.findall(r"--[a-z][a-z0-9-]*", subs.get(sub, "")))
            actual = help_options(glovekit, "firmware", sub)
            for o in sorted(actual - opts):
                fail("glovekit firmware %s --help has %s; docs/cli.md does not give it" % (sub, o))
            for o in sorted(opts - actual):
                fail("docs/cli.md gives glovekit firmware %s %s; --help has no such option" %
                     (sub, o))
    help_options(glovekit)
    for where, text in HELP_TEXTS:
        check_doc_references(source, where, text)
    fuse_help = dict(HELP_TEXTS).get("glovekit  --help", "")
    if 'fuse' in fuse_help and 'docs/formats.md "IMU CSV (BROAD layout)"' not in fuse_help:
        fail('glovekit --help: fuse does not point at docs/formats.md "IMU CSV (BROAD layout)"')
    check_fuse_columns(glovekit, source)
    if failures:
        print("%d failure(s)" % len(failures))
        sys.exit(1)
    print("cli options: ok")


if __name__ == "__main__":
    main()
