#!/bin/bash
# SPDX-License-Identifier: Apache-2.0
# expect_failure.sh CODE PATTERN PROGRAM [ARGS...]
# Passes when PROGRAM exits with status CODE and its standard error matches the extended regular
# expression PATTERN: bad input must give a clear message and a non-zero exit.
set -u
code=$1
pattern=$2
shift 2
err=$("$@" 2>&1 >/dev/null)
rc=$?
echo "exit status $rc; stderr:"
echo "$err"
if [ "$rc" -ne "$code" ]; then
  echo "FAIL: expected exit status $code"
  exit 1
fi
if ! grep -Eq -- "$pattern" <<<"$err"; then
  echo "FAIL: stderr does not match: $pattern"
  exit 1
fi
echo "ok"
