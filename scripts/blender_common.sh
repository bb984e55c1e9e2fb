#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# What the Blender import checks share (scripts/check-bvh-blender.sh, check-gltf-blender.sh):
# sourced, not run. Their exit statuses: 0 the import matches, 1 mismatch or import failure,
# 2 usage, 77 blender not installed (ctest's SKIP_RETURN_CODE). Environment: BLENDER (default
# `blender`).

blender=${BLENDER:-blender}
blender_scripts_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

# blender_require FILE...: exits 2 unless every FILE is readable, 77 when blender is missing.
blender_require() {
  local f
  for f in "$@"; do
    if [[ ! -r $f ]]; then
      echo "$0: cannot read $f" >&2
      exit 2
    fi
  done
  if ! command -v "$blender" > /dev/null; then
    echo "$0: $blender not found (Debian: apt-get install blender); skipped" >&2
    exit 77
  fi
}

# blender_run CHECK_PY INPUT CSV ARG...: runs CHECK_PY (Python that may `import blender_common`
# and reads its arguments, ARG..., with blender_common.check_args()) in a background Blender,
# prints the check's lines and any traceback, and exits 1 unless it printed "RESULT: ok".
blender_run() {
  local check_py=$1 input=$2 csv=$3 out blender_dir
  shift 3
  # The scripts folder comes first after `--`, for the check to import blender_common from.
  local prelude='import sys; sys.path.insert(0, sys.argv[sys.argv.index("--") + 1])'
  # Blender's embedded Python finds its prefix through the first `python3` on PATH: under a pyenv
  # (or venv) python that is another interpreter, whose site-packages lack the numpy that the
  # glTF importer imports. Blender's own directory first keeps Debian's /usr/bin/python3 (and
  # numpy).
  blender_dir=$(dirname "$(command -v "$blender")")
  out=$(PATH="$blender_dir:$PATH" "$blender" --background --factory-startup --python-exit-code 1 \
    --python-expr "$prelude"$'\n'"$check_py" -- "$blender_scripts_dir" "$@" 2>&1) || {
    echo "$out"
    echo "$0: blender failed" >&2
    exit 1
  }
  # Blender's own start-up chatter is dropped; the check's lines are kept.
  echo "$out" |
    grep -E '^(armature|import took|check took|compared|frame |largest|MISMATCH|RESULT)' || true
  # A failure shows Python's traceback.
  echo "$out" | grep -E '^(Traceback|  File|[A-Za-z]*Error)' | head -40 || true
  if ! grep -q '^RESULT: ok$' <<< "$out"; then
    echo "$0: $input does not match $csv in Blender" >&2
    exit 1
  fi
}
