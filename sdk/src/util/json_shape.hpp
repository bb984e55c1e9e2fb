// SPDX-License-Identifier: Apache-2.0
// The shape of a JSON text, scanned before any parser sees it: how deep its objects and arrays
// nest and how many keys its largest object has. Every reader of outside JSON (the calibration
// store, the CLI's --body file) bounds both first, so that nothing recursive ever sees a hostile
// depth and no object's linear key search sees a hostile count (docs/security.md).
//
// Brackets and colons count only outside strings; for every prefix of the text that is valid JSON
// this is exactly the parser's view, and the parser stops at the first byte that is not.
#pragma once

#include <cstddef>
#include <string_view>
#include <vector>

namespace gk::util {

struct JsonShape {
  enum class Excess { None, Depth, Keys };
  /// Which bound the text passed first (None: within both).
  Excess excess = Excess::None;
  /// Byte offset of the bracket or colon that passed it (0 when within both).
  std::size_t offset = 0;
  /// Deepest nesting seen (the root object is level 1), up to the scan's end.
  std::size_t depth = 0;
};

/// Scans @p text and stops at the first bracket that would nest deeper than @p max_depth or the
/// first key that would give an object more than @p max_keys keys.
inline JsonShape scan_json_shape(std::string_view text, std::size_t max_depth,
                                 std::size_t max_keys) {
  JsonShape shape;
  std::vector<std::size_t> keys;  // per open level: the key count, or npos for an array
  constexpr std::size_t kArray = static_cast<std::size_t>(-1);
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char ch = text[i];
    if (in_string) {
      if (ch == '\\') {
        ++i;  // the escaped character, a quote included
      } else if (ch == '"') {
        in_string = false;
      }
      continue;
    }
    switch (ch) {
      case '"':
        in_string = true;
        break;
      case '[':
      case '{':
        if (keys.size() == max_depth) {
          shape.excess = JsonShape::Excess::Depth;
          shape.offset = i;
          return shape;
        }
        keys.push_back(ch == '{' ? 0 : kArray);
        if (keys.size() > shape.depth) shape.depth = keys.size();
        break;
      case ']':
      case '}':
        if (!keys.empty()) keys.pop_back();
        break;
      case ':':  // one per key of the innermost object
        if (!keys.empty() && keys.back() != kArray && ++keys.back() > max_keys) {
          shape.excess = JsonShape::Excess::Keys;
          shape.offset = i;
          return shape;
        }
        break;
      default:
        break;
    }
  }
  return shape;
}

}  // namespace gk::util
