# SPDX-License-Identifier: Apache-2.0
# Cross-compiling GloveKit for 64-bit Windows with Debian's mingw-w64 (scripts/build-windows.sh).
# The -posix compilers: their libstdc++ is built on winpthreads, which std::thread, std::mutex and
# std::condition_variable need (the -win32 ones have no std::thread in GCC 12).
set(CMAKE_SYSTEM_NAME Windows)
set(CMAKE_SYSTEM_PROCESSOR x86_64)
set(GK_MINGW_TRIPLET x86_64-w64-mingw32)

set(CMAKE_C_COMPILER ${GK_MINGW_TRIPLET}-gcc-posix)
set(CMAKE_CXX_COMPILER ${GK_MINGW_TRIPLET}-g++-posix)
set(CMAKE_RC_COMPILER ${GK_MINGW_TRIPLET}-windres)

# Libraries and headers come from the mingw sysroot only; programs (pkg-config, python3, doxygen)
# from the host.
set(CMAKE_FIND_ROOT_PATH /usr/${GK_MINGW_TRIPLET})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# <windows.h> without its min/max macros (they break std::min and Eigen) and its rarely used
# parts; Windows 10 APIs (CancelIoEx, CreateHardLinkW and friends are older, but say what we
# target).
set(CMAKE_C_FLAGS_INIT "-DNOMINMAX -DWIN32_LEAN_AND_MEAN -D_WIN32_WINNT=0x0A00")
# -Wno-restrict: GCC 12's false -Wrestrict inside libstdc++'s own std::string concatenation
# (GCC bug 105329, "bogus restrict warning", fixed in GCC 13), which the mingw build's inlining
# reaches in samples/common/*.cpp; the warning is not ours to fix and -Werror would stop on it.
set(CMAKE_CXX_FLAGS_INIT "-DNOMINMAX -DWIN32_LEAN_AND_MEAN -D_WIN32_WINNT=0x0A00 -Wno-restrict")

# pkg-config sees the mingw sysroot's .pc files only: the host's (hidapi, libusb) would link
# Linux libraries into Windows programs.
set(ENV{PKG_CONFIG_LIBDIR} /usr/${GK_MINGW_TRIPLET}/lib/pkgconfig)
set(ENV{PKG_CONFIG_PATH} "")

# libgcc, libstdc++ and winpthreads linked statically into glovekit.dll and every .exe: the
# programs run under wine (and on a Windows machine) with no mingw runtime DLL beside them, and
# the DLL's only imports are Windows system DLLs. Each module then has its own copy of the C++
# runtime, which is safe because only the C API crosses the DLL boundary.
set(CMAKE_EXE_LINKER_FLAGS_INIT "-static")
set(CMAKE_SHARED_LINKER_FLAGS_INIT "-static")

# The header-only libraries (Eigen, fmt, nlohmann-json, CLI11) from the host's Debian packages,
# and googletest built from the host's sources (/usr/src/googletest): Debian packages none of
# them for mingw. Each config in mingw-deps/ defines the same imported targets as the host
# package, pointing at the headers only (never at /usr/include itself, whose C library headers
# are glibc's).
foreach(_gk_pkg IN ITEMS Eigen3 fmt nlohmann_json CLI11 GTest)
  set(${_gk_pkg}_DIR ${CMAKE_CURRENT_LIST_DIR}/mingw-deps CACHE PATH "mingw build: ${_gk_pkg}")
endforeach()

# ctest runs the cross-built test programs through wine (scripts/test-windows.sh sets the prefix).
find_program(GK_WINE NAMES wine64 wine PATHS /usr/lib/wine)
if(GK_WINE)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${GK_WINE})
endif()
