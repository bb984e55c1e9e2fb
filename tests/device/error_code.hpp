// SPDX-License-Identifier: Apache-2.0
// The engine error a set-up call of the engine fails with (util::Error::code()), nullopt if it
// returns.
#pragma once

#include <functional>
#include <optional>
#include <ostream>

#include "util/error.hpp"

namespace gk::util {

// googletest prints an Errc by its name ("bad_state") rather than as a byte.
inline void PrintTo(Errc code, std::ostream *os) { *os << errc_name(code); }

}  // namespace gk::util

namespace gk::device {

inline std::optional<util::Errc> code_of(const std::function<void()> &f) {
  try {
    f();
  } catch (const util::Error &e) {
    return e.code();
  }
  return std::nullopt;
}

}  // namespace gk::device
