# SPDX-License-Identifier: Apache-2.0
"""What every glovekit CLI test script shares: running the tool and failing with a message."""
import subprocess
import sys


def check(cond, what):
    """Fails the test with `what` unless `cond`."""
    if not cond:
        sys.exit("FAILED: " + what)


def runner(glovekit, timeout=300):
    """run(*args, expect=0): runs glovekit with args, fails the test on another exit code, returns
    the CompletedProcess (text stdout and stderr)."""

    def run(*args, expect=0):
        p = subprocess.run([glovekit, *args], capture_output=True, text=True, timeout=timeout)
        if p.returncode != expect:
            sys.exit(f"glovekit {' '.join(args)}: exit {p.returncode}, expected {expect}\n"
                     f"stdout: {p.stdout}\nstderr: {p.stderr}")
        return p

    return run
