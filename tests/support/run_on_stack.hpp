// SPDX-License-Identifier: Apache-2.0
// Runs a test body on a thread with a small stack: GloveKit is called from such threads (a game
// engine's worker), and recursion on an input's depth overflows there long before it does on the
// main thread's 8 MiB (a 10 KB file of brackets was enough to overflow 256 KiB).
#pragma once

#include <gtest/gtest.h>
#include <pthread.h>

#include <cstddef>
#include <functional>

namespace gk::test {

/// Runs @p fn on a new thread whose stack is @p stack_bytes and waits for it. Call through
/// ASSERT_NO_FATAL_FAILURE or check HasFatalFailure() where it matters.
inline void run_on_stack(std::size_t stack_bytes, const std::function<void()> &fn) {
  pthread_attr_t attr;
  ASSERT_EQ(pthread_attr_init(&attr), 0);
  ASSERT_EQ(pthread_attr_setstacksize(&attr, stack_bytes), 0);
  pthread_t thread;
  const auto body = [](void *arg) -> void * {
    (*static_cast<const std::function<void()> *>(arg))();
    return nullptr;
  };
  ASSERT_EQ(pthread_create(&thread, &attr, body, const_cast<std::function<void()> *>(&fn)), 0);
  ASSERT_EQ(pthread_join(thread, nullptr), 0);
  pthread_attr_destroy(&attr);
}

}  // namespace gk::test
