# SPDX-License-Identifier: Apache-2.0
# Firmware update (docs/firmware-update.md): the signed .gkfw container (libsodium Ed25519 and
# SHA-256), .dfu files, the DfuSe client and its libusb backend, and the update flow that reboots
# a glove into its bootloader through the device engine.
# Not in the mingw build: libsodium and libusb are not packaged for it (docs/firmware-update.md).
if(WIN32)
  return()
endif()
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
gk_stage(update
  SOURCES gkfw.cpp vendor_key.cpp dfu_file.cpp dfuse.cpp libusb_dfu.cpp updater.cpp
  DEPENDS util protocol device
  LIBS PkgConfig::SODIUM PkgConfig::LIBUSB gk_fmt)
