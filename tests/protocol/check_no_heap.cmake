# SPDX-License-Identifier: Apache-2.0
cmake_policy(SET CMP0057 NEW)  # if(... IN_LIST ...) in a -P script
# ctest protocol.no_heap: the protocol library references no allocator and no I/O, because the
# firmware has neither (DESIGN.md "Quality habits": no allocation on the per-frame path).
# Usage: cmake -DNM=<nm> -DLIB=<libgk_protocol.a> -P check_no_heap.cmake
execute_process(COMMAND ${NM} -u ${LIB} OUTPUT_VARIABLE undefined RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "nm failed on ${LIB}")
endif()
string(REGEX MATCHALL "[^ \n\t]+\n" symbols "${undefined}")
# strlen and strcmp: the calibration blob codec (gk_calib_blob.c) measures and compares the
# serial number; string functions without heap or I/O, in every libc the firmware links.
set(allowed memchr memcpy memmove memset strlen strcmp __stack_chk_fail _GLOBAL_OFFSET_TABLE_)
# The one exception, by object: the service protocol's shared-memory ring (gk_service_proto_ring.c,
# docs/service-protocol.md "The ring") maps the service's memfd read-only and waits on its futex.
# Only glovekitd and the service:// client link it, never the firmware; it allocates nothing.
# clock_gettime: FUTEX_WAIT_BITSET takes an absolute CLOCK_MONOTONIC deadline (the reader's
# backstop wait, "Waking" there); nanosleep: attaching waits out a writer preempted mid-record;
# clock_nanosleep: a pacing reader sleeps on its own timer until its next record is due, and
# prctl sets that reader thread's timer slack (PR_SET_TIMERSLACK; "Waking", pacing);
# __errno_location (glibc's errno) tells a futex wait that timed out from one interrupted, which
# the reader counts (protocol 1.3's waiter page, "Waking" 8.).
set(ring_object gk_service_proto_ring.c.o)
set(ring_allowed fstat fcntl mmap munmap syscall clock_gettime nanosleep clock_nanosleep prctl
                 __errno_location)
set(object "")
foreach(sym IN LISTS symbols)
  string(STRIP "${sym}" sym)
  if(sym MATCHES ":$")
    string(REGEX REPLACE ":$" "" object "${sym}")
    continue()
  endif()
  if(sym MATCHES "^(U|w)$" OR sym STREQUAL "")
    continue()
  endif()
  if(object STREQUAL ring_object AND sym IN_LIST ring_allowed)
    continue()
  endif()
  if(sym MATCHES "^gk_proto_" OR sym MATCHES "^gk_svc_")
    continue()  # defined in another object of the library (the glove and service protocols)
  endif()
  if(sym MATCHES "^__(a|ub|tsan|sanitizer|sancov|asan)")
    continue()  # sanitizer instrumentation in sanitizer builds
  endif()
  list(FIND allowed "${sym}" found)
  if(found EQUAL -1)
    message(FATAL_ERROR "gk_protocol references '${sym}': the protocol stage may use only "
                        "${allowed} (no heap, no I/O, no libc beyond memory functions)")
  endif()
endforeach()
message(STATUS "gk_protocol references only: ${allowed}")
