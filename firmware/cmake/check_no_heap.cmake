# SPDX-License-Identifier: Apache-2.0
# Fails the build of an image that contains a heap allocator: the firmware allocates nothing
# at run time (fixed buffers in the device state; the fusion core's Eigen matrices are fixed
# size). Run as: cmake -DNM=<nm> -DELF=<image> -P check_no_heap.cmake
execute_process(COMMAND ${NM} ${ELF} OUTPUT_VARIABLE symbols RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "check_no_heap: ${NM} ${ELF} failed (${rc})")
endif()
# malloc and friends (newlib's reentrant _r forms), sbrk, C++ operator new / new[] (Itanium
# mangling, 32-bit size_t) and exception allocation.
string(REGEX MATCHALL "[ \t](malloc|_malloc_r|calloc|_calloc_r|realloc|_realloc_r|_sbrk|_sbrk_r|_Znwj|_Znaj|_ZnwjRKSt9nothrow_t|__cxa_allocate_exception)\n"
       found "${symbols}\n")
if(found)
  string(REPLACE "\n" "" found "${found}")
  message(FATAL_ERROR "check_no_heap: ${ELF} contains heap allocation symbols:${found}")
endif()
