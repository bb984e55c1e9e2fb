// SPDX-License-Identifier: Apache-2.0
// The engine's result for calls where failing is a normal event and nothing is thrown: a wait
// that times out, a link that ended, no frame yet. The code is the engine's Errc (util/error.hpp);
// the C boundary maps it with capi::to_gk_result(), as it maps a thrown util::Error's code.
#pragma once

#include "util/error.hpp"

namespace gk::util {

/// Success, or the Errc that says why not. The caller branches on it (`if (!r) ...`,
/// `r == Errc::timeout`); it carries no message, the layer that reports the failure words it.
class [[nodiscard]] Result {
 public:
  /// Success.
  constexpr Result() noexcept = default;
  /// A failure with @p code; implicit, so that a function can `return Errc::timeout;`.
  constexpr Result(Errc code) noexcept : ok_(false), code_(code) {}  // NOLINT

  constexpr bool ok() const noexcept { return ok_; }
  constexpr explicit operator bool() const noexcept { return ok_; }
  /// Why it failed; Errc::unknown for a success (check ok() first).
  constexpr Errc code() const noexcept { return code_; }

  friend constexpr bool operator==(Result a, Result b) noexcept {
    return a.ok_ == b.ok_ && (a.ok_ || a.code_ == b.code_);
  }
  friend constexpr bool operator!=(Result a, Result b) noexcept { return !(a == b); }

 private:
  bool ok_ = true;
  Errc code_ = Errc::unknown;
};

}  // namespace gk::util
