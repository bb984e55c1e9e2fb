// SPDX-License-Identifier: Apache-2.0
// The names of the two sides in every CSV format ("left", "right"), both ways.
#pragma once

#include <glovekit/glovekit.h>

#include <optional>
#include <string_view>

namespace gk::csv {

/// "left" or "right".
inline const char *side_name(gk_side side) { return side == GK_SIDE_LEFT ? "left" : "right"; }

/// The side named exactly "left" or "right"; nothing for any other text.
inline std::optional<gk_side> side_from_name(std::string_view name) {
  if (name == "left") return GK_SIDE_LEFT;
  if (name == "right") return GK_SIDE_RIGHT;
  return std::nullopt;
}

}  // namespace gk::csv
