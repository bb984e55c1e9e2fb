// SPDX-License-Identifier: Apache-2.0
// The one source of gk_test_pch (cmake/GkTesting.cmake): the target exists to build the
// precompiled googletest header that every test program reuses, and CMake needs a file to
// compile it for. Nothing is defined here.
