// SPDX-License-Identifier: Apache-2.0
// What the three CSV readers (imu_csv.hpp, pose_csv, raw_imu_csv) share: lines, fields and
// numbers of untrusted text (docs/formats.md "CSV text"). Header-only, plain C++20 without project
// dependencies, like imu_csv.hpp which uses it.
//
// Messages of these helpers never quote the text (a file read may be a symlink to any file):
// they give the line, the field's column and the kind of problem.
#pragma once

#include <array>
#include <charconv>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <system_error>

namespace gk::csv {

/// Longest line read, bytes without the line end. A row of these formats is under 400 bytes; a
/// longer line is not one of their rows (e.g. a binary file, or one without line ends).
inline constexpr std::size_t kMaxLineBytes = 4096;

inline std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

/// The lines of a text, each without its LF or CR LF (both may be mixed in one file). A line is
/// refused (Error(source, line, what) is thrown; Error is the reader's exception type) when it is
/// longer than kMaxLineBytes, holds a NUL or another control character than tab, or a CR that
/// does not end it: such a text is not CSV of ours, and the message says where, not what.
template <typename Error>
class Lines {
 public:
  Lines(std::string_view text, const std::string &source) : text_(text), source_(source) {}

  /// The next line, or false at the end of the text.
  bool next(std::string_view &line) {
    if (pos_ >= text_.size()) return false;
    ++number_;
    const std::size_t end = text_.find('\n', pos_);
    const std::size_t stop = end == std::string_view::npos ? text_.size() : end;
    line = text_.substr(pos_, stop - pos_);
    pos_ = end == std::string_view::npos ? text_.size() : end + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.size() > kMaxLineBytes) {
      throw Error(source_, number_,
                  "line longer than " + std::to_string(kMaxLineBytes) +
                      " bytes (not a row of this format)");
    }
    for (std::size_t i = 0; i < line.size(); ++i) {
      const auto byte = static_cast<unsigned char>(line[i]);
      if (byte == '\r') {
        throw Error(source_, number_,
                    "a carriage return (CR) at byte " + std::to_string(i + 1) +
                        " of the line that does not end it: lines end with LF or CR LF");
      }
      if (byte == 0) {
        throw Error(source_, number_,
                    "a NUL byte at byte " + std::to_string(i + 1) + " of the line (not text)");
      }
      if (byte < 0x20 && byte != '\t') {
        throw Error(
            source_, number_,
            "a control character at byte " + std::to_string(i + 1) + " of the line (not text)");
      }
    }
    return true;
  }
  /// The 1-based number of the line next() returned last (0 before the first).
  std::size_t number() const { return number_; }

 private:
  std::string_view text_;
  const std::string &source_;
  std::size_t pos_ = 0;
  std::size_t number_ = 0;
};

/// Splits a line at commas into trimmed fields; returns the field count (fields beyond N are
/// counted, not stored), so that a caller can say "expected N fields, found M".
template <std::size_t N>
std::size_t split_fields(std::string_view line, std::array<std::string_view, N> &fields) {
  std::size_t n = 0;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    const std::string_view f =
        trim(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start));
    if (n < N) fields[n] = f;
    ++n;
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return n;
}

/// Parses a decimal number: an optional sign, digits with an optional fraction (`12`, `1.5`,
/// `.5`, `5.`), an optional exponent (`e-3`, `E+07`); spaces and tabs around it are ignored.
/// Refused (the return value says why, for "column C (name): <why>"; empty when accepted): an
/// empty field, NaN and infinity in any spelling (`nan`, `-inf`, `Infinity`), hexadecimal
/// (`0x1p3`), anything else that is not of that form (`1_000`, `1,5` is two fields), and a
/// magnitude beyond the largest double (about 1.8e308). A magnitude below the smallest double
/// (`1e-400`) reads as 0 with its sign, as in IEEE 754 arithmetic and strtod: no quantity of these
/// formats is distinguishable from 0 at that size.
inline std::string parse_decimal(std::string_view field, double &out) {
  field = trim(field);
  if (field.empty()) return "empty field, expected a number";
  std::string_view s = field;
  const bool negative = s.front() == '-';
  if (s.front() == '+' || s.front() == '-') s.remove_prefix(1);
  const auto starts_with_nocase = [&](std::string_view word) {
    if (s.size() < word.size()) return false;
    for (std::size_t i = 0; i < word.size(); ++i) {
      char ch = s[i];
      if (ch >= 'A' && ch <= 'Z') ch = static_cast<char>(ch - 'A' + 'a');
      if (ch != word[i]) return false;
    }
    return true;
  };
  if (starts_with_nocase("nan") || starts_with_nocase("inf")) {
    return "NaN or infinity, expected a finite number";
  }
  if (starts_with_nocase("0x")) return "a hexadecimal number, expected a decimal number";
  // The form, and the decimal exponent of the first significant digit (to tell an overflow from
  // an underflow: from_chars reports both as out of range and leaves @p out unset).
  std::size_t i = 0;
  std::int64_t leading_digits = 0;  // digits before the point
  std::int64_t first_nonzero = -1;  // index of the first non-zero digit among all digits
  std::int64_t digit_index = 0;
  bool any_digit = false;
  for (; i < s.size() && s[i] >= '0' && s[i] <= '9'; ++i, ++digit_index) {
    if (s[i] != '0' && first_nonzero < 0) first_nonzero = digit_index;
    any_digit = true;
    ++leading_digits;
  }
  if (i < s.size() && s[i] == '.') {
    ++i;
    for (; i < s.size() && s[i] >= '0' && s[i] <= '9'; ++i, ++digit_index) {
      if (s[i] != '0' && first_nonzero < 0) first_nonzero = digit_index;
      any_digit = true;
    }
  }
  if (!any_digit) return "not a decimal number";
  std::int64_t exponent = 0;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    bool exponent_negative = false;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) exponent_negative = s[i++] == '-';
    const std::size_t exponent_start = i;
    for (; i < s.size() && s[i] >= '0' && s[i] <= '9'; ++i) {
      // Saturates: any exponent beyond a billion over- or underflows all the same.
      if (exponent < 1'000'000'000) exponent = exponent * 10 + (s[i] - '0');
    }
    if (i == exponent_start) return "not a decimal number (an exponent without digits)";
    if (exponent_negative) exponent = -exponent;
  }
  if (i != s.size()) return "not a decimal number";
  // from_chars takes no leading '+'; its "-" is part of the text we checked.
  const std::string_view number = field.front() == '+' ? field.substr(1) : field;
  double value = 0.0;
  const auto [end, ec] = std::from_chars(number.data(), number.data() + number.size(), value);
  if (ec == std::errc::result_out_of_range) {
    // Decimal exponent of the first significant digit: below 0 the number is tiny.
    const std::int64_t magnitude = leading_digits - 1 - first_nonzero + exponent;
    if (magnitude >= 0) return "beyond the range of a double (about 1.8e308)";
    out = negative ? -0.0 : 0.0;
    return {};
  }
  if (ec != std::errc() || end != number.data() + number.size()) return "not a decimal number";
  out = value;
  return {};
}

}  // namespace gk::csv
