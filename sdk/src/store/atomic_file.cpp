// SPDX-License-Identifier: Apache-2.0
#include "store/atomic_file.hpp"

#if !defined(__unix__) && !defined(__APPLE__)
#error "store/atomic_file.cpp is POSIX only; a Windows port needs ReplaceFileW + FlushFileBuffers"
#endif

#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <system_error>
#include <vector>

#include "util/files.hpp"

namespace gk::store {

namespace {

std::atomic<SaveFaultHook> g_fault_hook{nullptr};

void reached(SaveStep step) {
  if (SaveFaultHook hook = g_fault_hook.load(std::memory_order_acquire)) hook(step);
}

std::string errno_text(int err) { return std::error_code(err, std::generic_category()).message(); }

StoreError io_error(const std::filesystem::path &path, std::string_view what, int err) {
  return StoreError{StoreErrorCode::Io,
                    fmt::format("{}: {}: {}", path.string(), what, errno_text(err))};
}

// Closes a descriptor on every path out of a function.
class Fd {
 public:
  explicit Fd(int fd = -1) : fd_(fd) {}
  Fd(const Fd &) = delete;
  Fd &operator=(const Fd &) = delete;
  ~Fd() { reset(); }
  int get() const { return fd_; }
  bool ok() const { return fd_ >= 0; }
  // Returns close()'s result; a failed close after writing can mean lost data.
  int reset() {
    int rc = 0;
    if (fd_ >= 0) rc = ::close(fd_);
    fd_ = -1;
    return rc;
  }

 private:
  int fd_;
};

std::filesystem::path parent_of(const std::filesystem::path &path) {
  std::filesystem::path dir = path.parent_path();
  return dir.empty() ? std::filesystem::path(".") : dir;
}

// Takes the directory lock; false only when the file system has no flock() (then savers are not
// serialised, and stale temporary files are left alone since another saver may own them).
bool lock_directory(int dir_fd) {
  while (::flock(dir_fd, LOCK_EX) != 0) {
    if (errno == EINTR) continue;
    return false;
  }
  return true;
}

// Removes "<name>.tmp-*" and "<name>.bak.tmp-*" left behind by a saver killed mid-way. Only
// called under the directory lock, when no other saver can be using them.
void remove_stale_temporaries(const std::filesystem::path &dir, const std::string &name) {
  const std::string prefixes[2] = {name + ".tmp-", name + ".bak.tmp-"};
  DIR *d = ::opendir(dir.c_str());
  if (d == nullptr) return;
  std::vector<std::string> stale;
  while (const dirent *e = ::readdir(d)) {
    const std::string_view entry(e->d_name);
    for (const std::string &p : prefixes) {
      if (entry.starts_with(p)) stale.emplace_back(entry);
    }
  }
  ::closedir(d);
  for (const std::string &s : stale) ::unlink((dir / s).c_str());
}

StoreError store_error(const files::FileError &e) {
  return StoreError{e.kind == files::FileErrorKind::NotFound   ? StoreErrorCode::NotFound
                    : e.kind == files::FileErrorKind::TooLarge ? StoreErrorCode::Corrupt
                                                               : StoreErrorCode::Io,
                    e.message};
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
    if (::mkdir(prefix.c_str(), 0700) == 0) continue;
    const int err = errno;
    struct stat st {};
    if (::stat(prefix.c_str(), &st) == 0) {
      if (S_ISDIR(st.st_mode)) continue;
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
  const std::string name = path.filename().string();
  if (auto e = ensure_directory(dir)) return e;
  reached(SaveStep::DirectoryReady);

  Fd dir_fd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (!dir_fd.ok()) return io_error(dir, "cannot open the directory", errno);
  // The lock is released when dir_fd closes, after the directory sync.
  if (lock_directory(dir_fd.get())) remove_stale_temporaries(dir, name);
  reached(SaveStep::Locked);

  // The one writer (util/files.hpp): "<name>.tmp-<random>", O_EXCL | O_NOFOLLOW, mode 0600.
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
  // fsync() and close(): the bytes are on disk before any name points at them.
  if (auto e = tmp.finish()) return store_error(*e);
  reached(SaveStep::TempSynced);

  const std::string pid = std::to_string(::getpid());
  int err = 0;
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    struct stat target {};
    if (::stat(path.c_str(), &target) != 0 || !S_ISREG(target.st_mode)) {
      return StoreError{
          StoreErrorCode::Io,
          fmt::format("{}: exists and is not a regular file; not replacing it", path.string())};
    }
    const std::filesystem::path bak = backup_path(path);
    std::filesystem::path bak_tmp = dir / (name + ".bak.tmp-" + pid);
    if (::link(path.c_str(), bak_tmp.c_str()) != 0) {
      const int link_err = errno;
      if (link_err != EPERM && link_err != EXDEV && link_err != EMLINK && link_err != ENOTSUP &&
          link_err != ENOSYS) {
        return io_error(bak_tmp, "cannot link the backup", link_err);
      }
      // No hard links here (FAT, some network file systems): an fsynced copy instead.
      if (auto e = files::copy_file(path, bak_tmp, files::FileMode::Private)) {
        return store_error(*e);
      }
    }
    reached(SaveStep::BackupPrepared);
    if (::rename(bak_tmp.c_str(), bak.c_str()) != 0) {
      err = errno;
      ::unlink(bak_tmp.c_str());
      return io_error(bak, "cannot rename the backup into place", err);
    }
    // rename() does nothing when both names are links to one file (a save killed right after
    // step 8 leaves the backup and the file as one inode); the backup then already holds the
    // current bytes, and the extra name goes.
    ::unlink(bak_tmp.c_str());
    reached(SaveStep::BackupInPlace);
  } else if (errno != ENOENT) {
    return io_error(path, "cannot inspect the current file", errno);
  }

  if (auto e = tmp.install()) return store_error(*e);
  reached(SaveStep::MainReplaced);
  if (auto e = files::sync_directory(dir)) {
    // The new file is in place and whole; only its durability across a power cut is in doubt.
    e->message += " (the file was replaced)";
    return store_error(*e);
  }
  reached(SaveStep::DirectorySynced);
  return std::nullopt;
}

std::optional<StoreError> move_to_backup(const std::filesystem::path &path) {
  const std::filesystem::path dir = parent_of(path);
  Fd dir_fd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (!dir_fd.ok()) {
    if (errno == ENOENT) {
      return StoreError{StoreErrorCode::NotFound,
                        fmt::format("{}: no such file (nothing to reset)", path.string())};
    }
    return io_error(dir, "cannot open the directory", errno);
  }
  lock_directory(dir_fd.get());
  const std::filesystem::path bak = backup_path(path);
  if (::rename(path.c_str(), bak.c_str()) != 0) {
    if (errno == ENOENT) {
      return StoreError{StoreErrorCode::NotFound,
                        fmt::format("{}: no such file (nothing to reset)", path.string())};
    }
    return io_error(path, fmt::format("cannot rename to {}", bak.string()), errno);
  }
  if (auto e = files::sync_directory(dir)) {
    e->message += " (the file was moved)";
    return store_error(*e);
  }
  return std::nullopt;
}

ReadFileResult read_file(const std::filesystem::path &path, std::size_t max_bytes) {
  // The one reader (util/files.hpp): opened without blocking and checked on the descriptor, so a
  // FIFO as calibration file is refused at once instead of blocking every open of the glove.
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
