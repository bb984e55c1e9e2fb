// SPDX-License-Identifier: Apache-2.0
// Device URIs: scheme://path?key=value&key=value (DESIGN.md "Names").
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace gk::device {

struct Uri {
  std::string scheme;  ///< "sim", "replay", "serial", "hid"
  std::string path;    ///< after "://", before "?", percent-decoded
  std::vector<std::pair<std::string, std::string>> query;

  /// Value of a query key, if present.
  std::optional<std::string> get(const std::string &key) const;
};

/// Parses @p text; on failure returns nullopt and sets @p error to a message naming the problem.
std::optional<Uri> parse_uri(const std::string &text, std::string &error);

/// Checks that every query key of @p uri is in @p allowed; sets @p error naming the first other.
bool check_keys(const Uri &uri, const std::vector<std::string> &allowed, std::string &error);

/// Reads an integer query value in [lo, hi]; absent keys give @p fallback.
bool get_int(const Uri &uri, const std::string &key, long long lo, long long hi, long long fallback,
             long long &out, std::string &error);

/// Reads a boolean query value ("0"/"1"/"true"/"false").
bool get_bool(const Uri &uri, const std::string &key, bool fallback, bool &out, std::string &error);

}  // namespace gk::device
