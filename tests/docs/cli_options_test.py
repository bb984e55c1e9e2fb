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


def run_fuse(glovekit, csv_text):
    """`glovekit fuse` on a CSV file holding @p csv_text, in a temporary directory."""
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        csv = os.path.join(tmp, "input.csv")
        with open(csv, "w", encoding="ascii") as f:
            f.write(csv_text)
        return subprocess.run([glovekit, "fuse", "--input", csv, "--output",
                               os.path.join(tmp, "q.csv")], capture_output=True, text=True,
                              timeout=30)


def check_fuse_columns(glovekit, source):
    """fuse's help and its refusal of a multi-IMU CSV point at the doc that lists its columns."""
    p = run_fuse(glovekit, "t_s,side,unit,gyr_x_rad_s\n0,left,hand,0\n")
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
    # A pose CSV (docs/formats.md "Pose CSV") is not sent to `solve`, which refuses it too.
    p = run_fuse(glovekit, "t_s,side,joint,px_m,py_m,pz_m,qw,qx,qy,qz\n0,left,palm,0,0,0,1,0,0,0\n")
    if p.returncode != 2 or "pose CSV" not in p.stderr or "glovekit solve" in p.stderr:
        fail("fuse of a pose CSV: exit %d, %s" % (p.returncode, p.stderr.strip()))


def commands_named(sentence):
    return set(re.findall(r"`([a-z][a-z-]*)`", sentence))


def check_sim_keys(glovekit, source):
    """docs/transports.md "sim://": the table's keys are the ones the parser knows (its refusal
    lists them), docs/cli.md names each, and every default the table gives is the default: a URI
    of every key at its documented value records the same wire bytes as one without them."""
    import tempfile
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import doc_formats as doc
    table = section_text(source, "transports.md", "sim://")
    rows = re.findall(r"^\| `([a-z_]+)` \| [^|]* \| (`[^`]*`|none) \|", table, re.M)
    documented = {k: d.strip("`") for k, d in rows}
    p = subprocess.run([glovekit, "stream", "sim://?no_such_key=1", "--frames", "1"],
                       capture_output=True, text=True, timeout=30)
    m = re.search(r"\(known: ([a-z_, ]+)\)", p.stderr)
    known = set(m.group(1).split(", ")) if m else set()
    if not known:
        fail("sim:// with an unknown key: no list of known keys: %s" % p.stderr.strip())
    for k in sorted(known - set(documented)):
        fail('sim:// key %s is not in docs/transports.md "sim://"' % k)
    for k in sorted(set(documented) - known):
        fail('docs/transports.md "sim://" gives key %s, which the parser refuses' % k)
    with open(os.path.join(source, "docs", "cli.md"), encoding="utf-8") as f:
        cli = f.read()
    m = re.search(r"`sim://` with (.*?)docs/transports\.md\s+\"sim://\"", cli, re.S)
    named = set(re.findall(r"`([a-z_]+)`", m.group(1))) if m else set()
    for k in sorted(known - named):
        fail("docs/cli.md's list of sim:// keys lacks %s" % k)
    # Defaults: the same bytes with every documented default spelled out.
    fixed = {"realtime": "0", "frames": "40", "side": "right"}
    keys = "&".join("%s=%s" % (k, fixed.get(k, v)) for k, v in sorted(documented.items())
                    if v != "none")
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, GLOVEKIT_CONFIG_DIR=tmp)
        streams = []
        for i, uri in enumerate(("sim://?realtime=0&frames=40&side=right", "sim://?" + keys)):
            out = os.path.join(tmp, "%d.gkrec" % i)
            r = subprocess.run([glovekit, "record", uri, out, "--seconds", "1.5"], env=env,
                               capture_output=True, text=True, timeout=60)
            if r.returncode != 0:
                fail("glovekit record %s: exit %d: %s" % (uri, r.returncode, r.stderr.strip()))
                return
            with open(out, "rb") as f:
                rec = doc.read_gkrec(f.read())
            stream = b"".join(x["data"] for x in rec.records if x["kind"] == 0)
            frames = sum(1 for q in doc.split_frames(stream)[0] if q[1] == doc.RAW_SAMPLES)
            if frames != 40:
                fail("glovekit record %s recorded %d of its 40 frames" % (uri, frames))
            streams.append(stream)
        if streams[0] != streams[1] or len(streams[0]) < 1000:
            fail("sim:// with every documented default (%s) streams other bytes than without "
                 "them" % keys)
    print("sim:// keys: %d, as documented" % len(known))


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
    check_sim_keys(glovekit, source)
    if failures:
        print("%d failure(s)" % len(failures))
        sys.exit(1)
    print("cli options: ok")


if __name__ == "__main__":
    main()
