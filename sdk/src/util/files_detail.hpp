// SPDX-License-Identifier: Apache-2.0
// The platform primitives under util/files.hpp: files_posix.cpp or files_win32.cpp implements
// them; files.cpp builds the buffered writer and write_file() on top. Not for use elsewhere.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string_view>

#include "util/files.hpp"

namespace gk::files::detail {

/// "<path>: <what>" (+ ": <system text>" when @p system_text is not empty).
FileError make_error(FileErrorKind kind, const std::filesystem::path &path, std::string_view what,
                     std::string_view system_text = {});

/// A fresh random suffix of 16 hex digits for a temporary name.
std::string random_suffix();

/// Creates "<target>.tmp-<random>" exclusively (never following a symlink), mode per @p mode;
/// draws another name when one exists. Sets @p handle and @p temp.
std::optional<FileError> create_temp(const std::filesystem::path &target, FileMode mode,
                                     std::intptr_t &handle, std::filesystem::path &temp);
std::optional<FileError> write_all(std::intptr_t handle, const char *data, std::size_t size,
                                   const std::filesystem::path &temp);
/// fsync and close; @p handle is closed (and set to -1) whatever happens.
std::optional<FileError> sync_and_close(std::intptr_t &handle, const std::filesystem::path &temp);
void close_handle(std::intptr_t &handle);
void remove_file(const std::filesystem::path &path);
/// Atomically replaces @p to by @p from (a symlink at @p to is replaced, not followed); with
/// @p no_replace, atomically puts @p from at @p to only if nothing has that name (Exists
/// otherwise). @p from is gone afterwards either way.
std::optional<FileError> rename_onto(const std::filesystem::path &from,
                                     const std::filesystem::path &to, bool no_replace);

}  // namespace gk::files::detail
