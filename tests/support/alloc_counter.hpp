// SPDX-License-Identifier: Apache-2.0
// Heap allocations counted by the test program's replacement of the global allocator
// (alloc_counter.cpp, the object library gk_test_alloc_counter). A test proves that a per-frame
// path never allocates (DESIGN.md "Quality habits", STYLE.md practice 8) from the difference of a
// count taken before and after the path runs.
#pragma once

namespace gk::test {

/// Allocations made by every thread of this program since it started.
long allocations_total();

/// Allocations made by the calling thread since it started.
long allocations_this_thread();

}  // namespace gk::test
