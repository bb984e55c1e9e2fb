// SPDX-License-Identifier: Apache-2.0
// Crash-safe file replacement on Windows: the same ten steps as atomic_file.cpp (see
// store/atomic_file.hpp) with Win32 calls. Compiled instead of atomic_file.cpp on Windows.
//
// What differs from POSIX, and why it keeps the guarantees:
// - The lock: a directory cannot be locked on Windows, so savers take turns on an exclusive
//   LockFileEx() of one lock file in the directory, ".glovekit.lock" (the calibration store only
//   reads "calibration-*.json", so the extra file is never taken for a record).
// - The sync of step 6 is FlushFileBuffers(); steps 8 and 9 are MoveFileExW() with
//   MOVEFILE_REPLACE_EXISTING (one atomic rename on NTFS, like rename()) and
//   MOVEFILE_WRITE_THROUGH, which returns only when the rename is on disk. Windows has no
//   directory sync: step 10 is reached once both renames were written through.
// - A file open elsewhere without FILE_SHARE_DELETE cannot be replaced: that save fails with an
//   Io error and leaves the file as it was. read_file() shares delete access so that our own
//   readers never block a save.
#include "store/atomic_file.hpp"

#if !defined(_WIN32)
#error "store/atomic_file_win32.cpp is the Windows port; POSIX builds compile atomic_file.cpp"
#endif

#include <windows.h>

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "util/files.hpp"
#include "util/win32_error.hpp"

namespace gk::store {

namespace {

std::atomic<SaveFaultHook> g_fault_hook{nullptr};

void reached(SaveStep step) {
  if (SaveFaultHook hook = g_fault_hook.load(std::memory_order_acquire)) hook(step);
}

StoreError io_error(const std::filesystem::path &path, std::string_view what, DWORD err) {
  return StoreError{StoreErrorCode::Io,
                    fmt::format("{}: {}: {}", path.string(), what, util::win32_error_text(err))};
}

bool is_not_found(DWORD err) { return err == ERROR_FILE_NOT_FOUND || err == ERROR_PATH_NOT_FOUND; }

// Closes a handle on every path out of a function.
class Handle {
 public:
  explicit Handle(HANDLE h = INVALID_HANDLE_VALUE) : h_(h) {}
  Handle(Handle &&other) noexcept : h_(std::exchange(other.h_, INVALID_HANDLE_VALUE)) {}
  Handle(const Handle &) = delete;
  Handle &operator=(const Handle &) = delete;
  ~Handle() { reset(); }
  HANDLE get() const { return h_; }
  bool ok() const { return h_ != INVALID_HANDLE_VALUE; }
  // Returns CloseHandle()'s result.
  bool reset() {
    bool closed = true;
    if (h_ != INVALID_HANDLE_VALUE) closed = ::CloseHandle(h_) != 0;
    h_ = INVALID_HANDLE_VALUE;
    return closed;
  }

 private:
  HANDLE h_;
};

StoreError store_error(const files::FileError &e) {
  return StoreError{e.kind == files::FileErrorKind::NotFound   ? StoreErrorCode::NotFound
                    : e.kind == files::FileErrorKind::TooLarge ? StoreErrorCode::Corrupt
                                                               : StoreErrorCode::Io,
                    e.message};
}

std::filesystem::path parent_of(const std::filesystem::path &path) {
  std::filesystem::path dir = path.parent_path();
  return dir.empty() ? std::filesystem::path(".") : dir;
}

// "<dir>\.glovekit.lock", held exclusively until the returned handle closes; an invalid handle
// when the file system refuses the lock file or the lock (then savers are not serialised, and
// stale temporary files are left alone since another saver may own them).
Handle lock_directory(const std::filesystem::path &dir) {
  // files-check: allow (a lock file: created empty, never written)
  Handle lock(::CreateFileW((dir / ".glovekit.lock").c_str(), GENERIC_READ | GENERIC_WRITE,
                            FILE_SHARE_READ | FILE_SHARE_WRITE | FILE_SHARE_DELETE, nullptr,
                            OPEN_ALWAYS, FILE_ATTRIBUTE_NORMAL, nullptr));
  if (!lock.ok()) return lock;
  OVERLAPPED at_zero{};
  if (::LockFileEx(lock.get(), LOCKFILE_EXCLUSIVE_LOCK, 0, 1, 0, &at_zero) == 0) lock.reset();
  return lock;
}

// Removes "<name>.tmp-*" and "<name>.bak.tmp-*" left behind by a saver killed mid-way. Only
// called under the directory lock, when no other saver can be using them.
void remove_stale_temporaries(const std::filesystem::path &dir, const std::wstring &name) {
  const std::wstring prefixes[2] = {name + L".tmp-", name + L".bak.tmp-"};
  std::error_code ec;
  std::vector<std::filesystem::path> stale;
  for (const auto &entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::wstring file = entry.path().filename().wstring();
    for (const std::wstring &p : prefixes) {
      if (file.starts_with(p)) stale.push_back(entry.path());
    }
  }
  for (const std::filesystem::path &s : stale) ::DeleteFileW(s.c_str());
}

bool move_replacing(const std::filesystem::path &from, const std::filesystem::path &to) {
  return ::MoveFileExW(from.c_str(), to.c_str(),
                       MOVEFILE_REPLACE_EXISTING | MOVEFILE_WRITE_THROUGH) != 0;
}

}  // namespace

void set_save_fault_hook(SaveFaultHook hook) {
  g_fault_hook.store(hook, std::memory_order_release);
}

std::filesystem::path backup_path(const std::filesystem::path &path) {
  std::filesystem::path b = path;
  b += ".bak";
  return b;
}

std::optional<StoreError> ensure_directory(const std::filesystem::path &directory) {
  if (directory.empty()) {
    return StoreError{StoreErrorCode::Io, "empty configuration directory path"};
  }
  std::filesystem::path prefix;
  for (const std::filesystem::path &part : directory) {
    prefix /= part;
    if (part == prefix.root_name() || part == prefix.root_directory()) continue;
    // The new directory inherits its parent's access list: the per-user %APPDATA% is private
    // already, as the POSIX port's mode 0700 makes ~/.config/glovekit.
    if (::CreateDirectoryW(prefix.c_str(), nullptr) != 0) continue;
    const DWORD err = ::GetLastError();
    const DWORD attributes = ::GetFileAttributesW(prefix.c_str());
    if (attributes != INVALID_FILE_ATTRIBUTES) {
      if ((attributes & FILE_ATTRIBUTE_DIRECTORY) != 0) continue;
      return StoreError{StoreErrorCode::Io,
                        fmt::format("{}: exists and is not a directory", prefix.string())};
    }
    return io_error(prefix, "cannot create the directory", err);
  }
  return std::nullopt;
}

std::optional<StoreError> write_file_atomically(const std::filesystem::path &path,
                                                std::string_view contents) {
  const std::filesystem::path dir = parent_of(path);
  const std::wstring name = path.filename().wstring();
  if (auto e = ensure_directory(dir)) return e;
  reached(SaveStep::DirectoryReady);

  // Released when `lock` closes, after the last rename.
  Handle lock = lock_directory(dir);
  if (lock.ok()) remove_stale_temporaries(dir, name);
  reached(SaveStep::Locked);

  // The one writer (util/files.hpp): "<name>.tmp-<random>", CREATE_NEW.
  files::OutputFile tmp;
  if (auto e = tmp.open(path, files::FileMode::Private)) return store_error(*e);
  reached(SaveStep::TempCreated);

  const std::size_t half = contents.size() / 2;
  if (auto e = tmp.write(contents.substr(0, half))) return store_error(*e);
  if (auto e = tmp.flush()) return store_error(*e);
  reached(SaveStep::TempPartWritten);
  if (auto e = tmp.write(contents.substr(half))) return store_error(*e);
  if (auto e = tmp.flush()) return store_error(*e);
  reached(SaveStep::TempWritten);
  // FlushFileBuffers() and close: the bytes are on disk before any name points at them.
  if (auto e = tmp.finish()) return store_error(*e);
  reached(SaveStep::TempSynced);

  const std::wstring pid = std::to_wstring(::GetCurrentProcessId());
  DWORD err = 0;
  const DWORD attributes = ::GetFileAttributesW(path.c_str());
  const DWORD inspect_err = attributes == INVALID_FILE_ATTRIBUTES ? ::GetLastError() : 0;
  if (attributes != INVALID_FILE_ATTRIBUTES) {
    if ((attributes & (FILE_ATTRIBUTE_DIRECTORY | FILE_ATTRIBUTE_DEVICE)) != 0) {
      return StoreError{
          StoreErrorCode::Io,
          fmt::format("{}: exists and is not a regular file; not replacing it", path.string())};
    }
    const std::filesystem::path bak = backup_path(path);
    const std::filesystem::path bak_tmp = dir / (name + L".bak.tmp-" + pid);
    if (::CreateHardLinkW(bak_tmp.c_str(), path.c_str(), nullptr) == 0) {
      const DWORD link_err = ::GetLastError();
      if (link_err != ERROR_NOT_SUPPORTED && link_err != ERROR_INVALID_FUNCTION &&
          link_err != ERROR_NOT_SAME_DEVICE && link_err != ERROR_TOO_MANY_LINKS) {
        return io_error(bak_tmp, "cannot link the backup", link_err);
      }
      // No hard links here (FAT, some network file systems): an fsynced copy instead.
      if (auto e = files::copy_file(path, bak_tmp, files::FileMode::Private)) {
        return store_error(*e);
      }
    }
    reached(SaveStep::BackupPrepared);
    if (!move_replacing(bak_tmp, bak)) {
      err = ::GetLastError();
      ::DeleteFileW(bak_tmp.c_str());
      return io_error(bak, "cannot rename the backup into place", err);
    }
    // Already gone after the rename; left only if a saver was killed between two steps.
    ::DeleteFileW(bak_tmp.c_str());
    reached(SaveStep::BackupInPlace);
  } else if (!is_not_found(inspect_err)) {
    return io_error(path, "cannot inspect the current file", inspect_err);
  }

  // MoveFileExW(MOVEFILE_REPLACE_EXISTING | MOVEFILE_WRITE_THROUGH), as for the backup.
  if (auto e = tmp.install()) return store_error(*e);
  reached(SaveStep::MainReplaced);
  // MOVEFILE_WRITE_THROUGH returned after the renames reached the disk: nothing is left to sync.
  reached(SaveStep::DirectorySynced);
  return std::nullopt;
}

std::optional<StoreError> move_to_backup(const std::filesystem::path &path) {
  const std::filesystem::path dir = parent_of(path);
  const DWORD dir_attributes = ::GetFileAttributesW(dir.c_str());
  if (dir_attributes == INVALID_FILE_ATTRIBUTES) {
    const DWORD err = ::GetLastError();
    if (is_not_found(err)) {
      return StoreError{StoreErrorCode::NotFound,
                        fmt::format("{}: no such file (nothing to reset)", path.string())};
    }
    return io_error(dir, "cannot open the directory", err);
  }
  Handle lock = lock_directory(dir);
  const std::filesystem::path bak = backup_path(path);
  if (!move_replacing(path, bak)) {
    const DWORD err = ::GetLastError();
    if (is_not_found(err)) {
      return StoreError{StoreErrorCode::NotFound,
                        fmt::format("{}: no such file (nothing to reset)", path.string())};
    }
    return io_error(path, fmt::format("cannot rename to {}", bak.string()), err);
  }
  return std::nullopt;
}

ReadFileResult read_file(const std::filesystem::path &path, std::size_t max_bytes) {
  // The one reader (util/files.hpp): shares delete access, so our readers never block a save.
  ReadFileResult result;
  files::ReadResult file = files::read_file(path, max_bytes, "calibration file");
  if (file.error) {
    result.error = store_error(*file.error);
    return result;
  }
  result.contents = std::move(file.contents);
  return result;
}

}  // namespace gk::store
