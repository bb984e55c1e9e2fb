#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# Lists the commit subjects in a range that break docs/conventions.md "Commits": longer than
# 72 characters, or ending in a full stop. Exit 1 when any does, 0 when none does.
#   scripts/check-commits.sh [RANGE]     default: every commit since the rule was written down
# The rule holds from ee8ee78 on (issue 21); older subjects are history and are not rewritten.
set -eu
cd "$(dirname "$0")/.."
since=ee8ee78
range=${1:-$since..HEAD}
if ! git rev-parse -q --verify HEAD >/dev/null 2>&1; then
  echo "check-commits: not a git checkout; nothing to check"
  exit 0
fi
if [ $# -eq 0 ] && ! git cat-file -e "$since^{commit}" 2>/dev/null; then
  echo "check-commits: $since is not in this clone (shallow?); nothing to check"
  exit 0
fi
bad=0
# %h and %s separated by a tab; a subject has no newline.
list=$(mktemp)
trap 'rm -f "$list"' EXIT
git log --no-merges --format='%h%x09%s' "$range" >"$list" || exit 2
while IFS="$(printf '\t')" read -r hash subject; do
  n=$(printf '%s' "$subject" | wc -m)
  if [ "$n" -gt 72 ]; then
    echo "$hash: subject is $n characters (at most 72): $subject"
    bad=1
  fi
  case $subject in
    *.) echo "$hash: subject ends in a full stop: $subject"; bad=1 ;;
  esac
done <"$list"
[ $bad -eq 0 ] && echo "check-commits: every subject in $range keeps the rule"
exit $bad
