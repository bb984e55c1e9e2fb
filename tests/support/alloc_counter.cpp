// SPDX-License-Identifier: Apache-2.0
// The one counting replacement of the global allocation functions for the test programs that
// prove a path does not allocate. It is its own translation unit on purpose: where the replaced
// operator new and delete are visible to the optimiser next to std::allocator, GCC 12 at -O1 and
// above inlines them and reports a false -Wmismatched-new-delete (free() on memory that, as far as
// it can see, came from operator new). Out of line, both sides only see the declarations.
#include "support/alloc_counter.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

namespace {

std::atomic<long> g_allocations_total{0};
thread_local long g_allocations_this_thread = 0;

void *counted_malloc(std::size_t size) {
  g_allocations_total.fetch_add(1, std::memory_order_relaxed);
  ++g_allocations_this_thread;
  if (void *p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}

void *counted_aligned_alloc(std::size_t size, std::align_val_t align) {
  g_allocations_total.fetch_add(1, std::memory_order_relaxed);
  ++g_allocations_this_thread;
  // aligned_alloc wants a size that is a multiple of the alignment.
  const auto a = static_cast<std::size_t>(align);
  if (void *p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}

}  // namespace

namespace gk::test {
long allocations_total() { return g_allocations_total.load(std::memory_order_relaxed); }
long allocations_this_thread() { return g_allocations_this_thread; }
}  // namespace gk::test

void *operator new(std::size_t size) { return counted_malloc(size); }
void *operator new[](std::size_t size) { return counted_malloc(size); }
void *operator new(std::size_t size, std::align_val_t align) {
  return counted_aligned_alloc(size, align);
}
void *operator new[](std::size_t size, std::align_val_t align) {
  return counted_aligned_alloc(size, align);
}
void operator delete(void *p) noexcept { std::free(p); }
void operator delete[](void *p) noexcept { std::free(p); }
void operator delete(void *p, std::size_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t) noexcept { std::free(p); }
void operator delete(void *p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void *p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void *p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t, std::align_val_t) noexcept { std::free(p); }
