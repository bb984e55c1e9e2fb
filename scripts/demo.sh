#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Sets everything up, builds, and runs GloveKit's main job: the glovekit CLI streaming the built-in
# simulated glove. Extra arguments go to `glovekit stream` (e.g. --frames 500).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake --preset dev >/dev/null
cmake --build --preset dev -j "$(nproc)" --target glovekit_cli
exec build/dev/samples/cli/glovekit stream sim:// "$@"
