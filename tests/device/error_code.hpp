// The gk_result a set-up call of the engine fails with (util::Error::code()), GK_OK if it returns.
#pragma once

#include <glovekit/glovekit.h>

#include <functional>

#include "util/error.hpp"

namespace gk::device {

inline gk_result code_of(const std::function<void()> &f) {
  try {
    f();
  } catch (const util::Error &e) {
    return e.code();
  }
  return GK_OK;
}

}  // namespace gk::device
