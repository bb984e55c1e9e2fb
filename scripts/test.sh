#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The whole test suite, from a fresh Debian 12 machine: installs what is missing, builds with
# warnings as errors, runs every test and check, then the sanitizer builds.
# Usage: scripts/test.sh            (everything; what CI runs)
#        GK_TEST_QUICK=1 scripts/test.sh   (dev build and its tests only)
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)

step() { printf '\n==== %s (%s)\n' "$1" "$(date +%H:%M:%S)"; }

step "setup"
bash scripts/setup.sh

# ccache, so the release preset's objects (the same -O2 -g1 -DNDEBUG flags as dev, at the same
# depth under build/) are the dev build's: the packaging step then costs links, not a second
# compile of the library and the tools (CMake reads these variables at configure time).
export CCACHE_DIR="$PWD/build/ccache" CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
# The CLI's and the tests' precompiled headers: ccache caches their users only when told to.
export CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
export CMAKE_C_COMPILER_LAUNCHER=ccache CMAKE_CXX_COMPILER_LAUNCHER=ccache
# Unity builds (GK_UNITY_BUILD, CMakeLists.txt, docs/testing.md): the CLI in every build below
# that compiles it (dev, release, mingw), a third of its compile time; the stages and libglovekit
# in the Linux builds but fuzz (dev, ASan, TSan, release).
export GK_UNITY_BUILD=1

step "dev build: -Wall -Wextra -Werror, tests, checks"
cmake --preset dev >/dev/null
cmake --build --preset dev -j "$jobs"
# The QEMU firmware image: the serial end-to-end test (label firmware) streams from it.
bash firmware/build.sh qemu
ctest --preset dev -j "$jobs"

if [ "${GK_TEST_QUICK:-0}" = 1 ]; then exit 0; fi

step "ASan + UBSan build: unit tests"
cmake --preset asan >/dev/null
# Only the programs of the tests it runs (label unit): the samples, the CLI and the evaluations
# are not rebuilt with the sanitizers.
cmake --build --preset asan -j "$jobs" --target gk_unit_tests
ctest --preset asan -j "$jobs"

step "TSan build: the engine's threaded tests and the service"
cmake --preset tsan >/dev/null
# The service's tests start glovekitd and glovekit (`list`) of this build: building them builds
# those two as well, with TSan. (gk_service_client_uri_tests only parses URIs: no thread, not here.)
cmake --build --preset tsan -j "$jobs" --target gk_api_tests gk_api_alloc_tests \
  gk_reconnect_tests gk_fault_tests gk_hid_engine_tests gk_discover_probe_tests \
  gk_api_pose_at_tests gk_service_ring_tests \
  gk_glovekitd_unit_tests gk_service_server_tests gk_service_client_tests
# Run the programs themselves: every threaded test of the C API (streaming, callbacks, waits,
# init/shutdown from many threads), the link lost and reopened under a streaming device, faults
# on the wire, the HID link on its own thread (unplugged and back), discovery's probe threads;
# TSan fails each on the first race.
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1"
export GLOVEKIT_CONFIG_DIR="$PWD/build/tsan/test-config"
mkdir -p "$GLOVEKIT_CONFIG_DIR"
build/tsan/tests/api/gk_api_tests
build/tsan/tests/api/gk_api_alloc_tests
build/tsan/tests/device/gk_reconnect_tests
build/tsan/tests/transport/gk_fault_tests
build/tsan/tests/transport/gk_hid_engine_tests
build/tsan/tests/device/gk_discover_probe_tests
build/tsan/tests/api/gk_api_pose_at_tests  # the pose history read while the stream thread writes it
build/tsan/tests/service/gk_service_ring_tests  # the service's shared ring: a reader woken by the writer
# The service: glovekitd's stream, loop and request threads under real clients (the server
# tests), the service:// client's reader and ring threads against a real glovekitd (the client
# tests), and the POSE motion read back on an engine's stream thread (the unit tests). A race in
# a glovekitd or glovekit these tests started ends that process (halt_on_error), which its test
# may only see as a lost connection, and its report would go to the service's log: so every
# process writes its reports to a file of its own (log_path), and any file fails the step.
tsan_reports="$PWD/build/tsan/service-reports"
rm -rf "$tsan_reports" && mkdir -p "$tsan_reports"
# The three run at once: the server and client tests mostly wait on the simulator's 100 Hz
# (about 2.5 min each under TSan), so side by side they take the time of the longest.
service_failed=0
service_pids=()
for program in gk_glovekitd_unit_tests gk_service_server_tests gk_service_client_tests; do
  TSAN_OPTIONS="$TSAN_OPTIONS log_path=$tsan_reports/report" \
    "build/tsan/tests/service/$program" >"$tsan_reports/$program.log" 2>&1 &
  service_pids+=($!)
done
for i in "${!service_pids[@]}"; do wait "${service_pids[$i]}" || service_failed=1; done
for log in "$tsan_reports"/*.log; do
  tail -n 3 "$log"  # gtest's summary line of each program; the whole log when it failed
  if grep -q "FAILED" "$log"; then cat "$log"; fi
done
if compgen -G "$tsan_reports/report*" >/dev/null; then
  cat "$tsan_reports"/report*
  service_failed=1
fi
[ "$service_failed" = 0 ] || { echo "TSan: the service's tests failed or reported races"; exit 1; }
unset GLOVEKIT_CONFIG_DIR

step "fuzz: libFuzzer targets, a short run of each over its committed corpus"
# Only the fuzz targets and the stages they link (docs/fuzzing.md): clang, ASan + UBSan. Each
# ctest (label fuzz) fuzzes GK_FUZZ_SECONDS; a crash fails it, and its output names the
# reproducer written under build/fuzz/fuzz-artifacts/.
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz -j "$jobs" --target gk_fuzz_targets
ctest --preset fuzz -j "$jobs"

step "release packages: the release preset, four .debs, lintian, dpkg -i, consumers"
# Builds only the packaged targets (library, glovekit, gk_viewer, glovekitd, docs, man pages);
# scripts/package-test.sh installs the packages into an empty dpkg root (docs/packaging.md).
bash scripts/package-deb.sh build/release/debs
bash scripts/package-test.sh build/release/debs

step "firmware: host unit tests, QEMU on-target tests, pty end to end" && bash firmware/test.sh
step "Windows: mingw-w64 cross build, C API and COM port tests under wine" && bash scripts/test-windows.sh
step "all tests passed"
