#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Regenerates the ABI baseline sdk/abi/libglovekit.abi (+ .version) from a built libglovekit.so,
# on purpose, together with a version bump (docs/api-stability.md, "ABI baseline").
#
# Usage: scripts/update-abi-baseline.sh [BUILD_DIR]        (default: build/dev, the dev preset)
#        scripts/update-abi-baseline.sh --force [BUILD_DIR] (skip the version-bump rule)
#
# The library must be built with debug info (-g; the dev preset is RelWithDebInfo). Before it
# writes, the script compares the old baseline with the new library and refuses when the ABI
# changed but the header's version did not change the way the change requires:
#   abidiff bit 8 (incompatible change: removed function, changed struct, renumbered enum)
#       -> GK_VERSION_MAJOR must be higher than the baseline's;
#   abidiff bit 4 only (compatible change: appended function or enumerator)
#       -> the version must be higher than the baseline's, at the same or a higher major.
# The baseline holds only types defined in the public headers and no build paths, so it is the
# same from any checkout directory and any optimisation level.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

force=0
if [ "${1:-}" = "--force" ]; then
  force=1
  shift
fi
build_dir=${1:-build/dev}
lib="$build_dir/sdk/src/capi/libglovekit.so"
baseline=sdk/abi/libglovekit.abi
version_file=$baseline.version
headers=sdk/include/glovekit

for tool in abidw abidiff; do
  command -v "$tool" >/dev/null || { echo "update-abi-baseline: $tool missing (apt-get install abigail-tools)" >&2; exit 1; }
done
[ -e "$lib" ] || { echo "update-abi-baseline: $lib not found; build first (cmake --build $build_dir)" >&2; exit 1; }
if ! readelf -S "$(readlink -f "$lib")" | grep -q '\.debug_info'; then
  echo "update-abi-baseline: $lib has no debug info; use a -g build (the dev preset)" >&2
  exit 1
fi

header_version() {
  local part
  for part in MAJOR MINOR PATCH; do
    sed -n "s/^#define GK_VERSION_${part} \([0-9][0-9]*\).*/\1/p" "$headers/glovekit.h"
  done | paste -sd.
}
new_version=$(header_version)

tmp=$(mktemp)
trap 'rm -f "$tmp"' EXIT
abidw --headers-dir "$headers" --drop-private-types --exported-interfaces-only \
  --no-corpus-path --no-comp-dir-path --no-show-locs --type-id-style hash \
  --out-file "$tmp" "$lib"
# The translation units' source paths are the only absolute paths left; make them relative to the
# repository so the committed file does not depend on where the checkout lives.
sed -i "s|path='$root/|path='|g" "$tmp"

if [ -e "$baseline" ] && [ -e "$version_file" ] && [ "$force" = 0 ]; then
  old_version=$(head -n1 "$version_file")
  set +e
  abidiff "$baseline" "$tmp" >/dev/null 2>&1
  rc=$?
  set -e
  if [ $((rc & 3)) -ne 0 ]; then
    echo "update-abi-baseline: abidiff failed (exit $rc)" >&2
    exit 1
  fi
  IFS=. read -r old_major old_minor old_patch <<<"$old_version"
  IFS=. read -r new_major new_minor new_patch <<<"$new_version"
  old_packed=$(( (old_major << 22) | (old_minor << 12) | old_patch ))
  new_packed=$(( (new_major << 22) | (new_minor << 12) | new_patch ))
  if [ $((rc & 8)) -ne 0 ] && [ "$new_major" -le "$old_major" ]; then
    echo "update-abi-baseline: incompatible ABI change but GK_VERSION_MAJOR is still $new_major;" \
      "bump it (docs/api-stability.md) or undo the change. abidiff says:" >&2
    abidiff "$baseline" "$tmp" >&2 || true
    exit 1
  fi
  if [ $((rc & 4)) -ne 0 ] && [ "$new_packed" -le "$old_packed" ]; then
    echo "update-abi-baseline: the ABI changed but the version is still $new_version" \
      "(baseline: $old_version); bump GK_VERSION_MINOR for an addition. abidiff says:" >&2
    abidiff "$baseline" "$tmp" >&2 || true
    exit 1
  fi
  if [ "$rc" -eq 0 ] && [ "$new_version" = "$old_version" ]; then
    echo "update-abi-baseline: ABI and version $new_version unchanged; nothing to do"
    exit 0
  fi
fi

mkdir -p "$(dirname "$baseline")"
cp "$tmp" "$baseline"
echo "$new_version" >"$version_file"
echo "update-abi-baseline: wrote $baseline and $version_file for version $new_version;" \
  "commit them with the header change"
