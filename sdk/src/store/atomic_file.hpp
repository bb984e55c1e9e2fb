// SPDX-License-Identifier: Apache-2.0
// Crash-safe replacement of a small file (issue 6, "Bad input, nothing lost"): a process killed at
// any instant of a save leaves the file either whole-old or whole-new, and the previous version
// is kept as "<name>.bak". atomic_file.cpp is the POSIX side, atomic_file_win32.cpp the Windows
// port; both create, write, sync and rename the new file through util/files.hpp.
//
// The save sequence, each step reported to the fault hook just after it happened:
//   1 DirectoryReady   the directory exists (missing components created with mode 0700)
//   2 Locked           flock() on the directory, so that two saving processes take turns;
//                      temporary files left by a killed saver are removed
//   3 TempCreated      "<name>.tmp-<16 random hex digits>" created by the one writer of
//                      util/files.hpp (O_EXCL | O_NOFOLLOW, mode 0600) in the same directory,
//                      so the final rename never crosses a file system
//   4 TempPartWritten  the first half of the bytes written
//   5 TempWritten      all bytes written
//   6 TempSynced       fsync() and close(): the bytes are on disk before any name points at them
//   7 BackupPrepared   (only if the file exists) "<name>.bak.tmp-<pid>" is a hard link to the
//                      current file (or, where links are not supported, an fsynced copy)
//   8 BackupInPlace    (only if the file exists) rename() of that onto "<name>.bak"
//   9 MainReplaced     rename() of the temporary file onto the file: the one atomic switch
//  10 DirectorySynced  fsync() of the directory, so the renames survive a power cut
// Before step 9 the file is the old one, from step 9 on the new one; "<name>.bak" is the
// previous ".bak" before step 8 and the old file from step 8 on. Nothing is ever written into an
// existing file, so the old file's bytes never change.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "store/store_error.hpp"

namespace gk::store {

enum class SaveStep : int {
  DirectoryReady = 1,
  Locked = 2,
  TempCreated = 3,
  TempPartWritten = 4,
  TempWritten = 5,
  TempSynced = 6,
  BackupPrepared = 7,
  BackupInPlace = 8,
  MainReplaced = 9,
  DirectorySynced = 10,
};
inline constexpr int kSaveStepCount = 10;

/// Called after each step of write_file_atomically(). For fault-injection tests only (a test
/// program installs a hook that _exit()s at a chosen step); the library installs none and never
/// reads the environment for it. Process-wide; set it before any save starts.
using SaveFaultHook = void (*)(SaveStep step);
void set_save_fault_hook(SaveFaultHook hook);

/// "<path>.bak".
std::filesystem::path backup_path(const std::filesystem::path &path);

/// Creates @p directory and its missing parents with mode 0700 (existing ones are left as they
/// are). Io error (with errno's text and the path) if that fails or a component is not a
/// directory.
std::optional<StoreError> ensure_directory(const std::filesystem::path &directory);

/// Replaces @p path by @p contents with the sequence above. Io error with errno's text and the
/// path of the failing call; on an error the file is unchanged (and the temporary file removed).
std::optional<StoreError> write_file_atomically(const std::filesystem::path &path,
                                                std::string_view contents);

/// Renames @p path onto "<path>.bak" (replacing an older backup) and syncs the directory: the
/// file is gone, its bytes are kept. NotFound if @p path does not exist.
std::optional<StoreError> move_to_backup(const std::filesystem::path &path);

struct ReadFileResult {
  std::optional<std::string> contents;  ///< set on success
  std::optional<StoreError> error;      ///< NotFound, Io, or Corrupt when larger than max_bytes
};

/// Reads a whole regular file through util/files.hpp (opened read-only and without blocking;
/// a FIFO, device or directory is refused with an Io error, larger than @p max_bytes Corrupt).
ReadFileResult read_file(const std::filesystem::path &path, std::size_t max_bytes);

}  // namespace gk::store
