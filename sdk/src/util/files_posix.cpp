// SPDX-License-Identifier: Apache-2.0
// util/files.hpp on POSIX (Linux, macOS): open/fstat/fsync/rename. files_win32.cpp is the port.
#include "util/files.hpp"

#if !defined(__unix__) && !defined(__APPLE__)
#error "util/files_posix.cpp is POSIX only; Windows builds compile files_win32.cpp"
#endif

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>  // renameat2, RENAME_NOREPLACE (glibc 2.28+)
#include <system_error>

#include "util/files_detail.hpp"

namespace gk::files {

namespace {

std::string errno_text(int err) { return std::error_code(err, std::generic_category()).message(); }

FileError errno_error(const std::filesystem::path &path, std::string_view what, int err) {
  const FileErrorKind kind =
      err == ENOENT || err == ENOTDIR ? FileErrorKind::NotFound : FileErrorKind::Io;
  return detail::make_error(kind, path, what, errno_text(err));
}

// What a non-regular file is, for the refusal.
std::string_view kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

// Opens @p path read-only without blocking (a FIFO with no writer would block a plain open
// forever), checks the opened descriptor is a regular file, then makes reads blocking again.
int open_regular(const std::filesystem::path &path, struct stat &st,
                 std::optional<FileError> &err) {
  int fd = -1;
  do {
    fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) {
    const int e = errno;
    err = e == ENOENT ? detail::make_error(FileErrorKind::NotFound, path, "no such file")
                      : errno_error(path, "cannot open", e);
    return -1;
  }
  if (::fstat(fd, &st) != 0) {
    err = errno_error(path, "cannot stat", errno);
    ::close(fd);
    return -1;
  }
  if (!S_ISREG(st.st_mode)) {
    const std::string_view kind = kind_of(st.st_mode);
    err = detail::make_error(FileErrorKind::NotRegular, path,
                             kind == "not a regular file"
                                 ? std::string(kind)
                                 : fmt::format("is {}, not a regular file", kind));
    ::close(fd);
    return -1;
  }
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags < 0 || ::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK) != 0) {
    err = errno_error(path, "cannot set blocking reads", errno);
    ::close(fd);
    return -1;
  }
  return fd;
}

bool fsync_retry(int fd, int &err) {
  while (::fsync(fd) != 0) {
    if (errno == EINTR) continue;
    err = errno;
    return false;
  }
  return true;
}

}  // namespace

namespace detail {

std::optional<FileError> create_temp(const std::filesystem::path &target, FileMode mode,
                                     std::intptr_t &handle, std::filesystem::path &temp) {
  // 0644 reduced by the umask, like any new file of the user; 0600 exactly for secrets (the
  // umask can only remove bits).
  const mode_t bits = mode == FileMode::Private ? 0600 : 0644;
  const std::string name = target.filename().string();
  if (name.empty()) return make_error(FileErrorKind::Io, target, "is not a file name");
  const std::filesystem::path dir = parent_of(target);
  // 16 random hex digits: a clash is only possible on purpose; O_EXCL then refuses it and we
  // draw again. O_NOFOLLOW: a symlink planted under the name is not followed (with O_EXCL it
  // already fails with EEXIST; O_NOFOLLOW states the intent).
  for (int attempt = 0; attempt < 16; ++attempt) {
    std::filesystem::path candidate = dir / (name + ".tmp-" + random_suffix());
    int fd = -1;
    do {
      fd = ::open(candidate.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, bits);
    } while (fd < 0 && errno == EINTR);
    if (fd >= 0) {
      handle = fd;
      temp = std::move(candidate);
      return std::nullopt;
    }
    if (errno != EEXIST) {
      const int err = errno;
      if (err == ENOENT) {
        return make_error(
            FileErrorKind::NotFound, target,
            fmt::format("cannot create the file: the directory '{}' does not exist", dir.string()));
      }
      return errno_error(candidate, "cannot create the temporary file", err);
    }
  }
  return make_error(FileErrorKind::Io, target,
                    "cannot create a temporary file: 16 random names were all taken");
}

std::optional<FileError> write_all(std::intptr_t handle, const char *data, std::size_t size,
                                   const std::filesystem::path &temp) {
  const int fd = static_cast<int>(handle);
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno_error(temp, "cannot write", errno);
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return std::nullopt;
}

std::optional<FileError> sync_and_close(std::intptr_t &handle, const std::filesystem::path &temp) {
  const int fd = static_cast<int>(handle);
  handle = -1;
  int err = 0;
  if (!fsync_retry(fd, err)) {
    ::close(fd);
    return errno_error(temp, "cannot sync", err);
  }
  // A failed close after writing can mean lost data (NFS reports write errors here).
  if (::close(fd) != 0) return errno_error(temp, "cannot close", errno);
  return std::nullopt;
}

void close_handle(std::intptr_t &handle) {
  if (handle >= 0) ::close(static_cast<int>(handle));
  handle = -1;
}

void remove_file(const std::filesystem::path &path) { ::unlink(path.c_str()); }

std::optional<FileError> rename_onto(const std::filesystem::path &from,
                                     const std::filesystem::path &to, bool no_replace) {
  if (no_replace) {
    const auto exists = [&] {
      ::unlink(from.c_str());
      return make_error(FileErrorKind::Exists, to, "exists, and is never replaced");
    };
#if defined(__linux__)
    // One atomic call where the file system supports it (ext4, xfs, btrfs, tmpfs).
    if (::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) == 0) {
      return std::nullopt;
    }
    if (errno == EEXIST) return exists();
    if (errno != EINVAL && errno != ENOSYS) {
      const int err = errno;
      ::unlink(from.c_str());
      return errno_error(to, "cannot rename the temporary file into place", err);
    }
#endif
    // link() fails with EEXIST when the name exists, whatever it is (a dangling symlink too):
    // create-if-absent, atomic on every POSIX file system with hard links.
    if (::link(from.c_str(), to.c_str()) != 0) {
      const int err = errno;
      if (err == EEXIST) return exists();
      ::unlink(from.c_str());
      return errno_error(to, "cannot link the temporary file into place", err);
    }
    ::unlink(from.c_str());
    return std::nullopt;
  }
  if (::rename(from.c_str(), to.c_str()) != 0) {
    const int err = errno;
    ::unlink(from.c_str());
    return errno_error(to, "cannot rename the temporary file into place", err);
  }
  return std::nullopt;
}

}  // namespace detail

std::optional<FileError> sync_directory(const std::filesystem::path &directory) {
  const int fd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return errno_error(directory, "cannot open the directory to sync it", errno);
  int err = 0;
  const bool ok = fsync_retry(fd, err);
  ::close(fd);
  // Some file systems cannot sync a directory (EINVAL): the rename is done, only its
  // durability across a power cut is the file system's.
  if (!ok && err != EINVAL) return errno_error(directory, "cannot sync the directory", err);
  return std::nullopt;
}

ReadResult read_file(const std::filesystem::path &path, std::size_t max_bytes,
                     std::string_view what) {
  ReadResult result;
  struct stat st {};
  const int fd = open_regular(path, st, result.error);
  if (fd < 0) return result;
  const std::string_view label = what.empty() ? std::string_view("accepted file") : what;
  const auto too_large = [&](std::uint64_t size) {
    return detail::make_error(
        FileErrorKind::TooLarge, path,
        size > max_bytes
            ? fmt::format("{} bytes, larger than any {} ({} bytes)", size, label, max_bytes)
            : fmt::format("larger than any {} ({} bytes)", label, max_bytes));
  };
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes) {
    result.error = too_large(static_cast<std::uint64_t>(st.st_size));
    ::close(fd);
    return result;
  }
  std::string contents;
  contents.resize(static_cast<std::size_t>(st.st_size));
  std::size_t got = 0;
  while (true) {
    if (got == contents.size()) {
      // The file may have grown since fstat(); read on, up to one byte past the cap.
      if (contents.size() > max_bytes) break;
      contents.resize(std::min(max_bytes, contents.size() + 65535) + 1);
    }
    const ssize_t n = ::read(fd, contents.data() + got, contents.size() - got);
    if (n < 0) {
      if (errno == EINTR) continue;
      result.error = errno_error(path, "cannot read", errno);
      ::close(fd);
      return result;
    }
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  ::close(fd);
  contents.resize(got);
  if (contents.size() > max_bytes) {
    result.error = too_large(0);
    return result;
  }
  result.contents = std::move(contents);
  return result;
}

std::optional<FileError> InputFile::open(const std::filesystem::path &path) {
  close();
  std::optional<FileError> err;
  struct stat st {};
  const int fd = open_regular(path, st, err);
  if (fd < 0) return err;
  std::FILE *stream = ::fdopen(fd, "rb");
  if (stream == nullptr) {
    const int e = errno;
    ::close(fd);
    return errno_error(path, "cannot open", e);
  }
  stream_ = stream;
  size_ = static_cast<std::uint64_t>(st.st_size);
  return std::nullopt;
}

}  // namespace gk::files
