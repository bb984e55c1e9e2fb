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


def help_options(glovekit, *command):
    p = subprocess.run([glovekit, *command, "--help"], capture_output=True, text=True, timeout=30)
    if p.returncode != 0:
        fail("glovekit %s --help exits %d" % (" ".join(command), p.returncode))
    opts = set(re.findall(r"^\s+(?:-\w,)?(--[a-z][a-z0-9-]*)", p.stdout, re.M))
    opts.discard("--help")
    return opts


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
    if failures:
        print("%d failure(s)" % len(failures))
        sys.exit(1)
    print("cli options: ok")


if __name__ == "__main__":
    main()
