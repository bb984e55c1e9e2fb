#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Checks the Debian packages that scripts/package-deb.sh made (docs/packaging.md):
#
#   1. lintian on every package: no error and no warning (overrides, each with its reason, are in
#      cmake/debian/PACKAGE.lintian-overrides);
#   2. each package holds what it must (library with its SONAME in the multiarch directory;
#      every public header, CMake package and pkg-config file; each program with its man page,
#      one page per glovekit command, the udev rules and the user unit; the HTML; in each the
#      copyright and changelog), and their Depends can be met from the machine's apt sources;
#   3. apt's resolver meets their Depends from this machine's sources (`apt-get --simulate`), and
#      `dpkg -i` installs the four into an empty dpkg root (nothing of GloveKit can come from
#      elsewhere, and the machine is left as it was: other builds and tests run beside this);
#   4. from the installed files only: a find_package(GloveKit) consumer and a pkg-config
#      consumer (tests/consumer/) build and run, and the installed programs run.
#
# Usage: scripts/package-test.sh [DEB_DIR]      (default build/release/debs)
set -euo pipefail
cd "$(dirname "$0")/.."
debs=$(cd "${1:-build/release/debs}" && pwd)
work=$(mktemp -d /tmp/gk-package-test.XXXXXX)
trap 'rm -rf "$work"' EXIT

fail() { echo "package-test: $*" >&2; exit 1; }
step() { echo "package-test: $*"; }

lib_deb=$(ls "$debs"/libglovekit[0-9]*_*.deb)
version=$(dpkg-deb -f "$lib_deb" Version)
upstream=${version%-*}
major=${upstream%%.*}
arch=$(dpkg --print-architecture)
multiarch=$(dpkg-architecture -qDEB_HOST_MULTIARCH)
lib=usr/lib/$multiarch
packages=("libglovekit$major" libglovekit-dev glovekit-tools glovekit-doc openxr-layer-glovekit)
files=()
for p in "${packages[@]}"; do
  f=$(ls "$debs/${p}_${version}"_*.deb 2>/dev/null) || fail "no $p package in $debs"
  files+=("$f")
done

# --- 1. lintian ---------------------------------------------------------------------------------
step "lintian ${packages[*]}"
lintian --fail-on error,warning "${files[@]}" ||
  fail "lintian reports errors or warnings (above)"

# --- 2. contents --------------------------------------------------------------------------------
listing() { dpkg-deb -c "$debs/${1}_${version}"_*.deb | awk '{ $1=$2=$3=$4=$5=""; print substr($0, 6) }'; }
expect() {  # package path...
  local p=$1 l
  shift
  l=$(listing "$p")
  for f in "$@"; do
    grep -qxF -- "./$f" <<< "$l" || fail "$p lacks /$f"
  done
}
problems=0
for p in "${packages[@]}"; do
  expect "$p" "usr/share/doc/$p/copyright" "usr/share/doc/$p/changelog.Debian.gz"
  if listing "$p" | grep -v '^\./usr/' | grep -qv '^\./$'; then fail "$p has files outside /usr"; fi
done
expect "libglovekit$major" "$lib/libglovekit.so.$upstream" \
  "$lib/libglovekit.so.$major -> libglovekit.so.$upstream"
headers=()
for h in sdk/include/glovekit/*.h sdk/include/glovekit/*.hpp; do
  [ -e "$h" ] && headers+=("usr/include/glovekit/${h##*/}")
done
expect libglovekit-dev "$lib/libglovekit.so -> libglovekit.so.$major" "$lib/pkgconfig/glovekit.pc" \
  "$lib/cmake/GloveKit/GloveKitConfig.cmake" "$lib/cmake/GloveKit/GloveKitConfigVersion.cmake" \
  "$lib/cmake/GloveKit/GloveKitTargets.cmake" "${headers[@]}"
expect glovekit-tools usr/bin/glovekit usr/bin/gk_viewer usr/bin/glovekitd \
  usr/lib/systemd/user/glovekitd.service usr/lib/udev/rules.d/70-glovekit.rules \
  usr/share/man/man1/glovekit.1.gz usr/share/man/man1/gk_viewer.1.gz \
  usr/share/man/man1/glovekitd.1.gz
expect glovekit-doc usr/share/doc/glovekit/html/index.html usr/share/doc/glovekit/README.md \
  usr/share/doc/glovekit/cli.md
xr_layers=usr/share/openxr/1/api_layers
expect openxr-layer-glovekit "$lib/openxr/1/api_layers/libXrApiLayer_glovekit.so" \
  "$xr_layers/implicit.d/XrApiLayer_glovekit.$multiarch.json" \
  "$xr_layers/explicit.d/XrApiLayer_glovekit.$multiarch.json"
if [ "$(dpkg-deb -f "$lib_deb" Multi-Arch)" != same ]; then fail "libglovekit$major is not Multi-Arch: same"; fi
dpkg-deb --info "$lib_deb" shlibs | grep -qx "libglovekit $major libglovekit$major (>= $upstream)" ||
  fail "libglovekit$major: no shlibs line for libglovekit $major"
dpkg-deb --info "$lib_deb" triggers | grep -qx "activate-noawait ldconfig" ||
  fail "libglovekit$major: no ldconfig trigger"
step "contents: library, ${#headers[@]} headers, CMake and pkg-config files, programs, docs"

# --- 3. install ---------------------------------------------------------------------------------
# An empty dpkg database; the system libraries the packages depend on are checked by apt's
# resolver instead (hence dpkg --force-depends). The packages have no maintainer scripts.
root=$work/root
mkdir -p "$root/var/lib/dpkg/info" "$root/var/lib/dpkg/updates"
: > "$root/var/lib/dpkg/status"
: > "$root/var/lib/dpkg/available"
step "apt-get --simulate install: the packages' Depends can be met on this machine"
apt-get install --simulate -qq "${files[@]}" > "$work/apt.log" 2>&1 ||
  { cat "$work/apt.log"; fail "the packages' dependencies cannot be met"; }
step "dpkg -i into an empty root $root"
dpkg --root="$root" --log=/dev/null --force-depends --force-script-chrootless -i "${files[@]}" \
  > "$work/dpkg.log" 2>&1 || { cat "$work/dpkg.log"; fail "dpkg -i of the packages failed"; }
for p in "${packages[@]}"; do
  status=$(dpkg-query --admindir="$root/var/lib/dpkg" -W -f='${Status}' "$p")
  [ "$status" = "install ok installed" ] || fail "$p is '$status' after dpkg -i"
done

# --- 4. consumers and programs, from the installed files only --------------------------------
usr=$root/usr
run_env=(LD_LIBRARY_PATH="$root/$lib")
check_consumer() {  # name executable
  local out loaded
  loaded=$(env "${run_env[@]}" ldd "$2" | sed -n "s/.*libglovekit\.so\.$major => \([^ ]*\).*/\1/p")
  [ "$(readlink -f "$loaded")" = "$(readlink -f "$root/$lib/libglovekit.so.$upstream")" ] ||
    fail "$1 loads '$loaded', not the installed library"
  out=$(env "${run_env[@]}" "$2")
  [[ "$out" == "GloveKit $upstream "* ]] || fail "$1 printed '$out'"
  step "$1: $out (libglovekit from $loaded)"
}
cmake -S tests/consumer/cmake -B "$work/cmake-consumer" -DCMAKE_PREFIX_PATH="$usr" \
  -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF \
  -DGK_EXPECTED_VERSION="$upstream" -DGK_EXPECTED_PREFIX="$usr" > "$work/cmake.log" 2>&1 ||
  { cat "$work/cmake.log"; fail "configuring the find_package consumer failed"; }
cmake --build "$work/cmake-consumer" > "$work/cmake-build.log" 2>&1 ||
  { cat "$work/cmake-build.log"; fail "building the find_package consumer failed"; }
check_consumer "find_package(GloveKit) consumer" "$work/cmake-consumer/gk_cmake_consumer"

pc_env=(PKG_CONFIG_LIBDIR="$usr/lib/$multiarch/pkgconfig" PKG_CONFIG_SYSROOT_DIR="$root")
mkdir -p "$work/pc-consumer"
env "${pc_env[@]}" make --no-print-directory -C tests/consumer/pkgconfig OUT="$work/pc-consumer" \
  EXPECTED_VERSION="$upstream" > "$work/make.log" 2>&1 ||
  { cat "$work/make.log"; fail "building the pkg-config consumer failed"; }
check_consumer "pkg-config consumer ($(env "${pc_env[@]}" pkg-config --libs glovekit))" \
  "$work/pc-consumer/gk_pkgconfig_consumer"

for program in glovekit glovekitd; do
  out=$(env "${run_env[@]}" "$usr/bin/$program" --version)
  [ "$out" = "$program $upstream" ] || fail "$usr/bin/$program --version printed '$out'"
done
env "${run_env[@]}" "$usr/bin/gk_viewer" --help > /dev/null || fail "gk_viewer --help failed"
export GLOVEKIT_CONFIG_DIR="$work/config"
env "${run_env[@]}" "$usr/bin/glovekit" sim --duration 0.2 --side left --truth "$work/truth.csv" \
  > "$work/sim.log" 2>&1 && [ -s "$work/truth.csv" ] ||
  { cat "$work/sim.log"; fail "the installed glovekit sim failed"; }
step "installed glovekit, glovekitd and gk_viewer run"

# The layer as Debian's OpenXR loader finds it: the installed manifests (their library_path is
# relative to them) through XDG_DATA_DIRS, the library loaded from the path the manifest gives.
env "${run_env[@]}" XDG_DATA_DIRS="$usr/share" XDG_DATA_HOME="$work/xdg-home" \
  XDG_CONFIG_DIRS="$work/xdg-config" GLOVEKIT_OPENXR=1 \
  python3 tests/consumer/openxr_layer_check.py --root "$root" --multiarch "$multiarch" ||
  fail "the installed OpenXR layer is not found or does not load (above)"
step "all checks passed"
