#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs everything GloveKit needs to build and test, from Debian 12 packages only.
# Idempotent: packages already present are skipped, so a second run costs a few seconds.
set -euo pipefail

PACKAGES=(
  # build
  build-essential cmake ninja-build pkg-config git python3
  # engine libraries
  libeigen3-dev libhidapi-dev libusb-1.0-0-dev
  # CLI and file formats (docs/dependencies.md says why each one)
  libcli11-dev nlohmann-json3-dev libfmt-dev
  libsodium-dev dfu-util  # firmware update: image signatures; the judge of .dfu files
  liblo-dev liblo-tools python3-liblo  # VMC over OSC (docs/vmc.md); oscdump and pyliblo judge it
  # tests, benchmarks, fuzzing, sanitizers
  googletest libgtest-dev libgmock-dev libbenchmark-dev clang libclang-rt-14-dev
  # checks (blender: the judge of the BVH and glTF exports, tests/cli/export_test.py, gltf_test.py)
  clang-format doxygen graphviz abigail-tools file blender
  chromium  # tests/docs: headless Chromium renders the manual's HTML (docs.render)
  # Debian packages (scripts/package-deb.sh, package-test.sh): shlibdeps, man pages, lintian
  dpkg-dev help2man lintian
  ccache  # scripts/test.sh: the release build reuses the dev build's objects
  # firmware: Cortex-M4F cross compiler, its C library, the STM32F405 emulator (firmware/README.md)
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm
  # bindings (bindings/): C# and Unity under Mono with NUnit; Python with numpy, matplotlib, pytest
  mono-mcs mono-runtime libnunit-cil-dev nunit-console
  python3-numpy python3-matplotlib python3-pytest python3-setuptools python3-pip
  python3-pandas  # glovekit.Angles.to_dataframe() (optional: the package works without it)
  # viewer (samples/viewer): GLFW, OpenGL through libepoxy, Dear ImGui, PNG; Xvfb + Mesa for its test
  libglfw3-dev libepoxy-dev libgl-dev libimgui-dev libpng-dev xvfb xauth libgl1-mesa-dri
  # OpenXR API layer (bindings/openxr, docs/openxr.md): Khronos' loader and headers, and the core
  # validation layer that judges the layer's answers in tests/openxr
  libopenxr-dev libopenxr-loader1 openxr-layer-corevalidation
)

# Windows: the mingw-w64 cross compilers (the -posix ones: std::thread and std::mutex need the
# winpthreads threading model) and wine, which runs the cross-built C API tests
# (scripts/build-windows.sh, scripts/test-windows.sh). Eigen, fmt, nlohmann-json, CLI11 and
# googletest come from the host packages above (headers, and googletest's sources in
# /usr/src/googletest). GK_SETUP_WINDOWS=0 leaves them out.
if [ "${GK_SETUP_WINDOWS:-1}" = 1 ]; then
  PACKAGES+=(gcc-mingw-w64-x86-64-posix g++-mingw-w64-x86-64-posix wine wine64)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done"
