// SPDX-License-Identifier: Apache-2.0
// Text into the fixed char arrays of the C structs (gk_*::message, reason, serial ...).
#pragma once

#include <algorithm>
#include <cstddef>
#include <string_view>

namespace gk::util {

/// Copies @p text into @p out, cut to N - 1 bytes, always NUL-terminated.
template <std::size_t N>
void copy_text(char (&out)[N], std::string_view text) {
  const std::size_t n = std::min(text.size(), N - 1);
  std::copy_n(text.data(), n, out);
  out[n] = '\0';
}

}  // namespace gk::util
