#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The Debian packages of GloveKit, from the `release` preset (docs/packaging.md):
#
#   libglovekit0     the shared library, in the multiarch directory, with its SONAME
#   libglovekit-dev  headers, the CMake package, the pkg-config file, the libglovekit.so link
#   glovekit-tools   glovekit, gk_viewer, glovekitd and its systemd user unit, udev rules, man pages
#   glovekit-doc     the guides of docs/ and the Doxygen HTML
#
# Usage: scripts/package-deb.sh [OUT_DIR]     (default build/release/debs)
# Builds only the targets that are packaged, installs each CMake install component into its own
# staging tree (`cmake --install --component --strip`), writes the control files (Depends from
# dpkg-shlibdeps; shlibs and the ldconfig trigger for the library) and runs dpkg-deb. The
# checks are scripts/package-test.sh. Also writes build/release/dist/glovekit-*.whl, the Python
# wheel that carries the same library (scripts/package-wheel.sh). Needs dpkg-dev, help2man and doxygen (scripts/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
umask 022
build=build/release
out=${1:-$build/debs}
jobs=$(nproc)

for tool in dpkg-deb dpkg-shlibdeps dpkg-parsechangelog help2man doxygen gzip file; do
  command -v "$tool" >/dev/null ||
    { echo "package-deb: $tool is missing (bash scripts/setup.sh installs it)" >&2; exit 1; }
done
cmake --preset release >/dev/null
# Only what the packages carry (the preset sets CMAKE_SKIP_INSTALL_ALL_DEPENDENCY, so installing
# builds nothing else): no samples, tests, benchmarks or bindings.
nice cmake --build --preset release -j "$jobs" --target glovekit glovekit_cli gk_viewer glovekitd \
  gk_openxr_layer docs gk_man gk_deb_changelog

cache() { sed -n "s/^$1:[A-Z]*=//p" "$build/CMakeCache.txt"; }
upstream=$(cache CMAKE_PROJECT_VERSION)
version="$upstream-$(cache GK_DEB_REVISION)"
major=${upstream%%.*}
libdir=$(cache CMAKE_INSTALL_LIBDIR)
arch=$(dpkg --print-architecture)
changelog_version=$(dpkg-parsechangelog -l cmake/debian/changelog -S Version)
if [ "$changelog_version" != "$version" ]; then
  echo "package-deb: cmake/debian/changelog starts with $changelog_version, the packages are" \
       "$version: add a changelog entry for $version (dch -v $version -c cmake/debian/changelog)" >&2
  exit 1
fi
case "$libdir" in
  lib/*-*-*) ;;
  *) echo "package-deb: CMAKE_INSTALL_LIBDIR is '$libdir', not lib/<multiarch>" >&2; exit 1 ;;
esac

maintainer="GloveKit maintainers <maintainers@glovekit.org>"
homepage="https://glovekit.org"
stage=$PWD/$build/deb-stage
rm -rf "$stage" "$out"
mkdir -p "$stage" "$out"
out=$(cd "$out" && pwd)

install_component() {  # component package
  DESTDIR="$stage/$2" cmake --install "$build" --component "$1" --strip >/dev/null
  mkdir -p "$stage/$2/DEBIAN"
}

# Depends of the ELF files in a staging tree, from dpkg-shlibdeps; libglovekit is resolved in the
# library's staging tree (-S), whose DEBIAN/shlibs says which package provides it.
shlibdeps() {  # package
  local dir=$stage/$1 work=$stage/.shlibdeps elfs=()
  while IFS= read -r -d '' f; do
    if file -b "$f" | grep -q '^ELF'; then elfs+=("-e$f"); fi
  done < <(find "$dir" -type f ! -path "$dir/DEBIAN/*" -print0)
  rm -rf "$work" && mkdir -p "$work/debian" && : > "$work/debian/control"
  (cd "$work" && dpkg-shlibdeps -O -S"$stage/libglovekit$major" "${elfs[@]}") |
    sed -n 's/^shlibs:Depends=//p'
}

write_control() {  # package architecture multi-arch section depends extra-fields description...
  local pkg=$1 dir=$stage/$1 size
  size=$(du -s --apparent-size -k --exclude=DEBIAN "$dir" | cut -f1)
  {
    echo "Package: $pkg"
    echo "Source: glovekit"
    echo "Version: $version"
    echo "Architecture: $2"
    echo "Multi-Arch: $3"
    echo "Maintainer: $maintainer"
    echo "Installed-Size: $size"
    if [ -n "$5" ]; then echo "Depends: $5"; fi
    if [ -n "$6" ]; then printf '%s\n' "$6"; fi
    echo "Section: $4"
    echo "Priority: optional"
    echo "Homepage: $homepage"
    shift 6
    echo "Description: $1"
    shift
    local line
    for line in "$@"; do
      if [ -z "$line" ]; then echo " ."; else echo " $line"; fi
    done
  } > "$dir/DEBIAN/control"
}

build_deb() {  # package architecture
  local dir=$stage/$1
  # Every directory 0755, every file 0644 or 0755 (what dpkg-deb and lintian expect); owner root.
  find "$dir" -type d -exec chmod 0755 {} +
  find "$dir" -type f ! -perm /111 -exec chmod 0644 {} +
  (cd "$dir" && find . -type f ! -path './DEBIAN/*' -printf '%P\0' | sort -z | xargs -0 -r md5sum) \
    > "$dir/DEBIAN/md5sums"
  chmod 0644 "$dir"/DEBIAN/*
  dpkg-deb --root-owner-group -Zxz --build "$dir" "$out/${1}_${version}_$2.deb" >/dev/null
  echo "package-deb: $out/${1}_${version}_$2.deb"
}

about="GloveKit reads two motion-capture gloves (18 nine-axis IMUs per side),
calibrates and fuses every unit and solves the arm-hand skeleton, from USB-HID,
serial, Bluetooth, the local service, recordings or its simulator."
mapfile -t about_lines <<< "$about"

# --- libglovekit0 -------------------------------------------------------------------------------
lib=libglovekit$major
install_component lib "$lib"
echo "libglovekit $major $lib (>= $upstream)" > "$stage/$lib/DEBIAN/shlibs"
echo "activate-noawait ldconfig" > "$stage/$lib/DEBIAN/triggers"
write_control "$lib" "$arch" same libs "$(shlibdeps "$lib")" "Suggests: glovekit-tools" \
  "motion-capture glove SDK - shared library" "${about_lines[@]}" "" \
  "This package holds the shared library libglovekit.so.$major with its C API."
build_deb "$lib" "$arch"

# --- libglovekit-dev ----------------------------------------------------------------------------
install_component dev libglovekit-dev
write_control libglovekit-dev "$arch" same libdevel "$lib (= $version)" "Suggests: glovekit-doc" \
  "motion-capture glove SDK - development files" "${about_lines[@]}" "" \
  "This package holds the C headers (and the header-only C++ wrapper), the CMake" \
  "package (find_package(GloveKit) gives GloveKit::glovekit) and the pkg-config" \
  "file glovekit.pc."
build_deb libglovekit-dev "$arch"

# --- glovekit-tools -----------------------------------------------------------------------------
install_component tools glovekit-tools
write_control glovekit-tools "$arch" foreign utils "$(shlibdeps glovekit-tools)" \
  "Suggests: glovekit-doc" \
  "motion-capture glove SDK - command-line tool, viewer and service" "${about_lines[@]}" "" \
  "This package holds glovekit (list, stream, record, calibrate, export, firmware" \
  "update and more), the 3D viewer gk_viewer, the service glovekitd with its" \
  "systemd user unit, and the udev rules that let the user at the seat open the" \
  "gloves and their DFU bootloader."
build_deb glovekit-tools "$arch"

# --- openxr-layer-glovekit ----------------------------------------------------------------------
# The OpenXR API layer (docs/openxr.md), laid out as Debian's openxr-layer-corevalidation: the
# library in /usr/lib/<multiarch>/openxr/1/api_layers, its manifests (implicit: enabled by
# GLOVEKIT_OPENXR=1; explicit: XR_ENABLE_API_LAYERS) in /usr/share/openxr/1/api_layers.
install_component openxr openxr-layer-glovekit
write_control openxr-layer-glovekit "$arch" same graphics "$(shlibdeps openxr-layer-glovekit)" \
  "Recommends: libopenxr-loader1" \
  "motion-capture glove SDK - OpenXR hand-tracking layer" "${about_lines[@]}" "" \
  "This package holds the OpenXR API layer XR_APILAYER_GLOVEKIT_hand_tracking: any" \
  "OpenXR application gets XR_EXT_hand_tracking (with joint velocities)," \
  "XR_EXT_hand_joints_motion_range and XR_FB_hand_tracking_aim from the gloves." \
  "The implicit layer is off until GLOVEKIT_OPENXR=1 is set in the environment."
build_deb openxr-layer-glovekit "$arch"

# --- glovekit-doc -------------------------------------------------------------------------------
install_component doc glovekit-doc
write_control glovekit-doc all foreign doc "" "" \
  "motion-capture glove SDK - documentation" "${about_lines[@]}" "" \
  "This package holds the guides (frames, calibration, fusion, formats, the CLI," \
  "the service, ...) and the API reference in HTML, in /usr/share/doc/glovekit."
build_deb glovekit-doc all
rm -rf "$stage/.shlibdeps"

# --- the Python wheel with the same library (bindings/python/README.md) ------------------------
bash scripts/package-wheel.sh "$build/sdk/src/capi/libglovekit.so.$upstream" "$build/dist"
