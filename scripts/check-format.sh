#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Checks (default) or applies (--fix) clang-format 14 with the repository's .clang-format on every
# C and C++ source and header of the project: sdk/, tests/, samples/, bindings/ (native code) and
# firmware/. Build directories and third-party code are excluded (patterns below).
#
# Usage: scripts/check-format.sh          exit 1 and show the start of each offending file's diff
#        scripts/check-format.sh --fix    rewrite the files in place
#        scripts/check-format.sh --list   print the files that would be checked
# The ctest format.check runs the first form, the build target `format` the second.
set -euo pipefail
cd "$(dirname "$0")/.."

mode=check
case "${1:-}" in
  "") ;;
  --fix) mode=fix ;;
  --list) mode=list ;;
  *)
    echo "usage: $0 [--fix|--list]" >&2
    exit 2
    ;;
esac

clang_format=""
for candidate in "${CLANG_FORMAT:-}" clang-format-14 clang-format; do
  [ -n "$candidate" ] || continue
  if command -v "$candidate" >/dev/null && "$candidate" --version | grep -q 'version 14\.'; then
    clang_format=$candidate
    break
  fi
done
if [ -z "$clang_format" ]; then
  echo "check-format: clang-format 14 not found (apt-get install clang-format)" >&2
  exit 1
fi

dirs=(sdk tests samples bindings firmware)
# Extended regular expressions on paths relative to the repository root.
exclude='(^|/)(build|build[-_.][^/]*|cmake-build-[^/]*|_deps|third_party|thirdparty|3rdparty|vendor|external|extern)/'
sources='\.(c|h|cc|hh|cpp|hpp|cxx|hxx|inl|ipp)$'

list_files() {
  local existing=() d
  for d in "${dirs[@]}"; do
    if [ -d "$d" ]; then existing+=("$d"); fi
  done
  [ "${#existing[@]}" -gt 0 ] || return 0
  # In a git checkout: tracked and new (not ignored) files; otherwise every file on disk.
  if git ls-files --cached --others --exclude-standard -- "${existing[@]}" >/dev/null 2>&1; then
    git ls-files --cached --others --exclude-standard -- "${existing[@]}"
  else
    find "${existing[@]}" -type f
  fi | grep -E "$sources" | grep -Ev "$exclude" | while read -r f; do
    if [ -f "$f" ]; then printf '%s\n' "$f"; fi
  done | sort -u
}

mapfile -t files < <(list_files)
if [ "${#files[@]}" -eq 0 ]; then
  echo "check-format: no C/C++ files found" >&2
  exit 1
fi

case $mode in
  list)
    printf '%s\n' "${files[@]}"
    ;;
  fix)
    "$clang_format" -i --style=file "${files[@]}"
    echo "check-format: formatted ${#files[@]} files with $clang_format"
    ;;
  check)
    if "$clang_format" --dry-run --Werror --style=file "${files[@]}" >/dev/null 2>&1; then
      echo "check-format: ${#files[@]} files clang-formatted ($clang_format)"
      exit 0
    fi
    # Then one call per file, so that the report names each file once with the start of its diff.
    bad=()
    for f in "${files[@]}"; do
      if ! "$clang_format" --dry-run --Werror --style=file "$f" >/dev/null 2>&1; then
        bad+=("$f")
        echo "--- $f is not clang-formatted; first differences:"
        "$clang_format" --style=file "$f" | diff -u "$f" - | sed -n '3,22p' || true
      fi
    done
    if [ "${#bad[@]}" -gt 0 ]; then
      echo "check-format: ${#bad[@]} of ${#files[@]} files not clang-formatted:" "${bad[@]}" >&2
      echo "check-format: fix with 'scripts/check-format.sh --fix' or" \
        "'cmake --build <build-dir> --target format'" >&2
      exit 1
    fi
    echo "check-format: ${#files[@]} files clang-formatted ($clang_format)"
    ;;
esac
