// SPDX-License-Identifier: Apache-2.0
// util/files.hpp on Windows: CreateFileW(CREATE_NEW) / FlushFileBuffers / MoveFileExW.
// files_posix.cpp is the POSIX side. What differs, and why it keeps the guarantees:
// - CREATE_NEW fails on any existing name, a symbolic link included (it is not followed), as
//   O_CREAT | O_EXCL | O_NOFOLLOW does. The file's access list is inherited from its directory;
//   FileMode::Private adds nothing there (per-user directories such as %APPDATA% are private).
// - The rename is MoveFileExW(MOVEFILE_REPLACE_EXISTING | MOVEFILE_WRITE_THROUGH), atomic on NTFS
//   and on disk when it returns: there is no directory to sync.
// - A read opens with OPEN_EXISTING and is refused unless GetFileType() says FILE_TYPE_DISK
//   (pipes, consoles, devices); a directory cannot be opened without FILE_FLAG_BACKUP_SEMANTICS,
//   so its refusal is told from its attributes.
#include "util/files.hpp"

#if !defined(_WIN32)
#error "util/files_win32.cpp is the Windows port; POSIX builds compile files_posix.cpp"
#endif

#include <fcntl.h>
#include <io.h>
#include <windows.h>

#include <fmt/format.h>

#include <algorithm>

#include "util/files_detail.hpp"
#include "util/win32_error.hpp"

namespace gk::files {

namespace {

bool is_not_found(DWORD err) { return err == ERROR_FILE_NOT_FOUND || err == ERROR_PATH_NOT_FOUND; }

FileError win32_error(const std::filesystem::path &path, std::string_view what, DWORD err) {
  return detail::make_error(is_not_found(err) ? FileErrorKind::NotFound : FileErrorKind::Io, path,
                            what, util::win32_error_text(err));
}

HANDLE as_handle(std::intptr_t h) { return reinterpret_cast<HANDLE>(h); }

HANDLE open_regular(const std::filesystem::path &path, std::uint64_t &size,
                    std::optional<FileError> &err) {
  // Shares delete access: our readers never block a writer's rename onto the file.
  HANDLE h = ::CreateFileW(path.c_str(), GENERIC_READ,
                           FILE_SHARE_READ | FILE_SHARE_WRITE | FILE_SHARE_DELETE, nullptr,
                           OPEN_EXISTING, FILE_ATTRIBUTE_NORMAL, nullptr);
  if (h == INVALID_HANDLE_VALUE) {
    const DWORD e = ::GetLastError();
    const DWORD attributes = ::GetFileAttributesW(path.c_str());
    if (is_not_found(e)) {
      err = detail::make_error(FileErrorKind::NotFound, path, "no such file");
    } else if (attributes != INVALID_FILE_ATTRIBUTES &&
               (attributes & FILE_ATTRIBUTE_DIRECTORY) != 0) {
      err =
          detail::make_error(FileErrorKind::NotRegular, path, "is a directory, not a regular file");
    } else {
      err = win32_error(path, "cannot open", e);
    }
    return INVALID_HANDLE_VALUE;
  }
  if (::GetFileType(h) != FILE_TYPE_DISK) {
    err = detail::make_error(FileErrorKind::NotRegular, path,
                             "is a pipe or device, not a regular file");
    ::CloseHandle(h);
    return INVALID_HANDLE_VALUE;
  }
  LARGE_INTEGER li{};
  if (::GetFileSizeEx(h, &li) == 0) {
    err = win32_error(path, "cannot stat", ::GetLastError());
    ::CloseHandle(h);
    return INVALID_HANDLE_VALUE;
  }
  size = static_cast<std::uint64_t>(li.QuadPart);
  return h;
}

}  // namespace

namespace detail {

std::optional<FileError> create_temp(const std::filesystem::path &target, FileMode /*mode*/,
                                     std::intptr_t &handle, std::filesystem::path &temp) {
  const std::wstring name = target.filename().wstring();
  if (name.empty()) return make_error(FileErrorKind::Io, target, "is not a file name");
  const std::filesystem::path dir = parent_of(target);
  for (int attempt = 0; attempt < 16; ++attempt) {
    std::filesystem::path candidate =
        dir / (name + L".tmp-" + std::filesystem::path(random_suffix()).wstring());
    HANDLE h = ::CreateFileW(candidate.c_str(), GENERIC_WRITE, 0, nullptr, CREATE_NEW,
                             FILE_ATTRIBUTE_NORMAL, nullptr);
    if (h != INVALID_HANDLE_VALUE) {
      handle = reinterpret_cast<std::intptr_t>(h);
      temp = std::move(candidate);
      return std::nullopt;
    }
    const DWORD err = ::GetLastError();
    if (err == ERROR_FILE_EXISTS || err == ERROR_ALREADY_EXISTS) continue;
    if (err == ERROR_PATH_NOT_FOUND) {
      return make_error(
          FileErrorKind::NotFound, target,
          fmt::format("cannot create the file: the directory '{}' does not exist", dir.string()));
    }
    return win32_error(candidate, "cannot create the temporary file", err);
  }
  return make_error(FileErrorKind::Io, target,
                    "cannot create a temporary file: 16 random names were all taken");
}

std::optional<FileError> write_all(std::intptr_t handle, const char *data, std::size_t size,
                                   const std::filesystem::path &temp) {
  while (size > 0) {
    const auto chunk = static_cast<DWORD>(std::min<std::size_t>(size, 1u << 20));
    DWORD written = 0;
    if (::WriteFile(as_handle(handle), data, chunk, &written, nullptr) == 0) {
      return win32_error(temp, "cannot write", ::GetLastError());
    }
    data += written;
    size -= written;
  }
  return std::nullopt;
}

std::optional<FileError> sync_and_close(std::intptr_t &handle, const std::filesystem::path &temp) {
  HANDLE h = as_handle(handle);
  handle = -1;
  if (::FlushFileBuffers(h) == 0) {
    const DWORD err = ::GetLastError();
    ::CloseHandle(h);
    return win32_error(temp, "cannot sync", err);
  }
  if (::CloseHandle(h) == 0) return win32_error(temp, "cannot close", ::GetLastError());
  return std::nullopt;
}

void close_handle(std::intptr_t &handle) {
  if (handle != -1) ::CloseHandle(as_handle(handle));
  handle = -1;
}

void remove_file(const std::filesystem::path &path) { ::DeleteFileW(path.c_str()); }

std::optional<FileError> rename_onto(const std::filesystem::path &from,
                                     const std::filesystem::path &to, bool no_replace) {
  const DWORD flags =
      no_replace ? MOVEFILE_WRITE_THROUGH : (MOVEFILE_REPLACE_EXISTING | MOVEFILE_WRITE_THROUGH);
  if (::MoveFileExW(from.c_str(), to.c_str(), flags) == 0) {
    const DWORD err = ::GetLastError();
    ::DeleteFileW(from.c_str());
    if (no_replace && (err == ERROR_ALREADY_EXISTS || err == ERROR_FILE_EXISTS)) {
      return make_error(FileErrorKind::Exists, to, "exists, and is never replaced");
    }
    return win32_error(to, "cannot rename the temporary file into place", err);
  }
  return std::nullopt;
}

}  // namespace detail

std::optional<FileError> sync_directory(const std::filesystem::path & /*directory*/) {
  return std::nullopt;  // MOVEFILE_WRITE_THROUGH: the rename is on disk already
}

ReadResult read_file(const std::filesystem::path &path, std::size_t max_bytes,
                     std::string_view what) {
  ReadResult result;
  std::uint64_t size = 0;
  HANDLE h = open_regular(path, size, result.error);
  if (h == INVALID_HANDLE_VALUE) return result;
  const std::string_view label = what.empty() ? std::string_view("accepted file") : what;
  if (size > max_bytes) {
    result.error = detail::make_error(
        FileErrorKind::TooLarge, path,
        fmt::format("{} bytes, larger than any {} ({} bytes)", size, label, max_bytes));
    ::CloseHandle(h);
    return result;
  }
  std::string contents;
  contents.resize(static_cast<std::size_t>(size));
  std::size_t got = 0;
  while (true) {
    if (got == contents.size()) {
      if (contents.size() > max_bytes) break;
      contents.resize(std::min(max_bytes, contents.size() + 65535) + 1);
    }
    const auto chunk = static_cast<DWORD>(std::min<std::size_t>(contents.size() - got, 1u << 20));
    DWORD n = 0;
    if (::ReadFile(h, contents.data() + got, chunk, &n, nullptr) == 0) {
      result.error = win32_error(path, "cannot read", ::GetLastError());
      ::CloseHandle(h);
      return result;
    }
    if (n == 0) break;
    got += n;
  }
  ::CloseHandle(h);
  contents.resize(got);
  if (contents.size() > max_bytes) {
    result.error =
        detail::make_error(FileErrorKind::TooLarge, path,
                           fmt::format("larger than any {} ({} bytes)", label, max_bytes));
    return result;
  }
  result.contents = std::move(contents);
  return result;
}

std::optional<FileError> InputFile::open(const std::filesystem::path &path) {
  close();
  std::optional<FileError> err;
  std::uint64_t size = 0;
  HANDLE h = open_regular(path, size, err);
  if (h == INVALID_HANDLE_VALUE) return err;
  const int fd = ::_open_osfhandle(reinterpret_cast<std::intptr_t>(h), _O_RDONLY | _O_BINARY);
  if (fd < 0) {
    ::CloseHandle(h);
    return detail::make_error(FileErrorKind::Io, path, "cannot open");
  }
  std::FILE *stream = ::_fdopen(fd, "rb");
  if (stream == nullptr) {
    ::_close(fd);
    return detail::make_error(FileErrorKind::Io, path, "cannot open");
  }
  stream_ = stream;
  size_ = size;
  return std::nullopt;
}

}  // namespace gk::files
