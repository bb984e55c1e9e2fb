// SPDX-License-Identifier: Apache-2.0
// The one way GloveKit writes a file and the one way it reads outside data (STYLE.md practice 17,
// issue 18; docs/conventions.md "How GloveKit reads and writes files"). Every writer and reader
// of the SDK and of the samples goes through here; tests/checks/no_raw_writers.cmake fails the
// build's checks on any other fopen(..., "w"), ofstream, open(O_CREAT) or CreateFile for writing.
//
// Writing: the bytes go to a new temporary file next to the target, "<name>.tmp-<16 random hex
// digits>", created with O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC (CREATE_NEW on Windows), so
// that a name another user pre-created (a file or a symlink) is never opened: a fresh name is
// drawn instead. Mode 0600 for secrets (FileMode::Private), 0644 reduced by the umask otherwise.
// Written, fsync()ed, closed, then rename()d onto the target (one atomic switch: a reader sees the
// old file or the whole new one, never a part), then the directory is fsync()ed. rename()
// replaces a symlink at the target by the new file; the symlink's own target is never written.
// A writer destroyed without commit() removes its temporary file.
//
// Reading: the file is opened with O_NONBLOCK (a FIFO never blocks the open), fstat()ed on the
// opened descriptor (no check-then-open race) and refused unless it is a regular file; whole-file
// reads are refused above a cap the caller gives (the largest legal size of its format), and the
// read stops there even if the file grows meanwhile.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace gk::files {

enum class FileErrorKind {
  NotFound,    ///< no such file or directory
  NotRegular,  ///< a FIFO, device, directory or socket where a regular file was expected
  TooLarge,    ///< larger than the caller's cap
  Exists,      ///< the target exists and the write was asked never to replace a file
  Io,          ///< any other failure of the operating system
};

struct FileError {
  FileErrorKind kind = FileErrorKind::Io;
  /// "<path>: <reason>". Never bytes of the file.
  std::string message;
  /// What happened, without the path ("is a FIFO (named pipe), not a regular file"), with the
  /// system's text where there is one.
  std::string reason;
};

/// What a write does when its target exists.
enum class Replace {
  Existing,  ///< the target is replaced (rename): the default
  /// An existing target is never replaced, atomically (no check-then-rename): the temporary
  /// file is put in place with renameat2(RENAME_NOREPLACE) or link() (MoveFileExW without
  /// MOVEFILE_REPLACE_EXISTING on Windows), and the write fails with Exists if a file, a
  /// directory or a symlink (dangling or not) has the name. For files that must never be
  /// overwritten: a signing key.
  Never,
};

/// Access of a file this module creates.
enum class FileMode {
  Private,  ///< 0600 (a secret: the firmware signing key, calibration records)
  Shared,   ///< 0644 reduced by the umask (recordings, exports, reports)
};

// --- reading ---------------------------------------------------------------------------------

struct ReadResult {
  std::optional<std::string> contents;  ///< set on success
  std::optional<FileError> error;       ///< set on failure
};

/// Reads the whole regular file @p path, at most @p max_bytes (TooLarge above that; the message
/// gives the size and the cap, calling the file "@p what" when given, e.g. "firmware image").
ReadResult read_file(const std::filesystem::path &path, std::size_t max_bytes,
                     std::string_view what = {});

/// A regular file opened for streamed reading (recordings): the regular-file check happens at
/// open(); reads go through a buffered stdio stream. The consumer bounds what it holds in memory.
class InputFile {
 public:
  InputFile() = default;
  InputFile(const InputFile &) = delete;
  InputFile &operator=(const InputFile &) = delete;
  InputFile(InputFile &&other) noexcept;
  InputFile &operator=(InputFile &&other) noexcept;
  ~InputFile();

  /// Opens @p path for reading; refuses anything but a regular file, without blocking.
  std::optional<FileError> open(const std::filesystem::path &path);
  /// The read-only stream (nullptr when not open); owned by this object.
  std::FILE *stream() const { return stream_; }
  /// The file's size at open().
  std::uint64_t size() const { return size_; }
  void close();

 private:
  std::FILE *stream_ = nullptr;
  std::uint64_t size_ = 0;
};

// --- writing ---------------------------------------------------------------------------------

/// Replaces @p path by @p contents as described at the top of this file.
std::optional<FileError> write_file(const std::filesystem::path &path, std::string_view contents,
                                    FileMode mode, Replace replace = Replace::Existing);

/// A file written in parts (recordings, exports): the parts go to the temporary file, commit()
/// puts the whole file in place. Until then the target is untouched; destroyed (or discard()ed)
/// without commit(), the temporary file is removed. Writes are buffered (64 KiB).
class OutputFile {
 public:
  OutputFile() = default;
  OutputFile(const OutputFile &) = delete;
  OutputFile &operator=(const OutputFile &) = delete;
  ~OutputFile();

  /// Creates the temporary file for @p target.
  std::optional<FileError> open(const std::filesystem::path &target, FileMode mode);
  bool is_open() const { return handle_ != kNoHandle; }
  std::optional<FileError> write(const void *data, std::size_t size);
  std::optional<FileError> write(std::string_view text) { return write(text.data(), text.size()); }
  /// Hands the buffered bytes to the operating system (no fsync).
  std::optional<FileError> flush();
  /// Flushes, fsync()s and closes the temporary file: its bytes are on disk, no name points at
  /// them yet. (The calibration store prepares its backup between this and install().)
  std::optional<FileError> finish();
  /// finish() if not done, then the rename onto the target. The directory is not synced.
  std::optional<FileError> install(Replace replace = Replace::Existing);
  /// install(), then the directory's fsync.
  std::optional<FileError> commit(Replace replace = Replace::Existing);
  /// Closes and removes the temporary file (the target stays as it was).
  void discard();
  /// Flushes and closes the temporary file and leaves it where it is, under its temporary name
  /// (returned): for a part worth keeping after a failed write (a recording cut by a full disk).
  std::filesystem::path release();

  const std::filesystem::path &target() const { return target_; }
  const std::filesystem::path &temp_path() const { return temp_; }
  std::uint64_t bytes_written() const { return bytes_written_; }

 private:
  static constexpr std::intptr_t kNoHandle = -1;
  std::intptr_t handle_ = kNoHandle;  // a descriptor (POSIX) or a HANDLE (Windows)
  std::filesystem::path target_, temp_;
  std::string buffer_;
  std::uint64_t bytes_written_ = 0;
  bool finished_ = false;
};

/// Copies the regular file @p from into @p to through this module's reader and writer (a new
/// temporary file, fsynced, renamed onto @p to; the directory is not synced): the calibration
/// store's backup where hard links are not supported (FAT, some network file systems).
std::optional<FileError> copy_file(const std::filesystem::path &from,
                                   const std::filesystem::path &to, FileMode mode);

/// fsync() of a directory, so that a rename in it survives a power cut (nothing to do on
/// Windows, whose renames are written through).
std::optional<FileError> sync_directory(const std::filesystem::path &directory);

/// The directory of @p path ("." for a bare name).
std::filesystem::path parent_of(const std::filesystem::path &path);

}  // namespace gk::files
