// SPDX-License-Identifier: Apache-2.0
// The platform-independent half of util/files.hpp: the buffered writer and write_file() over the
// primitives of files_posix.cpp / files_win32.cpp.
#include "util/files.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <random>
#include <utility>

#include "util/files_detail.hpp"

namespace gk::files {

namespace detail {

FileError make_error(FileErrorKind kind, const std::filesystem::path &path, std::string_view what,
                     std::string_view system_text) {
  std::string reason =
      system_text.empty() ? std::string(what) : fmt::format("{}: {}", what, system_text);
  return FileError{kind, fmt::format("{}: {}", path.string(), reason), reason};
}

std::string random_suffix() {
  // std::random_device reads the system's random source (getrandom, /dev/urandom,
  // BCryptGenRandom): the name cannot be predicted by another user, who could otherwise
  // pre-create it. O_EXCL makes a guessed name harmless anyway (we draw again); unpredictability
  // keeps a planted name from making every save fail.
  static thread_local std::random_device source;
  const std::uint64_t value = (static_cast<std::uint64_t>(source()) << 32) ^ source();
  return fmt::format("{:016x}", value);
}

}  // namespace detail

std::filesystem::path parent_of(const std::filesystem::path &path) {
  std::filesystem::path dir = path.parent_path();
  return dir.empty() ? std::filesystem::path(".") : dir;
}

// --- InputFile ---------------------------------------------------------------------------------

InputFile::InputFile(InputFile &&other) noexcept
    : stream_(std::exchange(other.stream_, nullptr)), size_(other.size_) {}

InputFile &InputFile::operator=(InputFile &&other) noexcept {
  if (this != &other) {
    close();
    stream_ = std::exchange(other.stream_, nullptr);
    size_ = other.size_;
  }
  return *this;
}

InputFile::~InputFile() { close(); }

void InputFile::close() {
  if (stream_ != nullptr) std::fclose(stream_);
  stream_ = nullptr;
  size_ = 0;
}

// --- OutputFile --------------------------------------------------------------------------------

namespace {
constexpr std::size_t kBufferBytes = 64 * 1024;
}

OutputFile::~OutputFile() { discard(); }

std::optional<FileError> OutputFile::open(const std::filesystem::path &target, FileMode mode) {
  discard();
  target_ = target;
  finished_ = false;
  bytes_written_ = 0;
  buffer_.clear();
  buffer_.reserve(kBufferBytes);  // write() then appends without allocating
  return detail::create_temp(target, mode, handle_, temp_);
}

std::optional<FileError> OutputFile::flush() {
  if (buffer_.empty() || !is_open()) return std::nullopt;
  auto e = detail::write_all(handle_, buffer_.data(), buffer_.size(), temp_);
  buffer_.clear();
  return e;
}

std::optional<FileError> OutputFile::write(const void *data, std::size_t size) {
  if (!is_open() || finished_) {
    return detail::make_error(FileErrorKind::Io, target_, "write to a file that is not open");
  }
  const char *bytes = static_cast<const char *>(data);
  bytes_written_ += size;
  if (buffer_.size() + size <= kBufferBytes) {
    buffer_.append(bytes, size);
    return std::nullopt;
  }
  if (auto e = flush()) return e;
  if (size >= kBufferBytes) return detail::write_all(handle_, bytes, size, temp_);
  buffer_.append(bytes, size);
  return std::nullopt;
}

std::optional<FileError> OutputFile::finish() {
  if (finished_) return std::nullopt;
  if (!is_open()) return detail::make_error(FileErrorKind::Io, target_, "file is not open");
  if (auto e = flush()) return e;
  if (auto e = detail::sync_and_close(handle_, temp_)) return e;
  finished_ = true;
  return std::nullopt;
}

std::optional<FileError> OutputFile::install(Replace replace) {
  if (auto e = finish()) return e;
  if (temp_.empty()) return detail::make_error(FileErrorKind::Io, target_, "nothing to install");
  if (auto e = detail::rename_onto(temp_, target_, replace == Replace::Never)) return e;
  temp_.clear();  // the name is the target's now: nothing left to remove
  return std::nullopt;
}

std::optional<FileError> OutputFile::commit(Replace replace) {
  if (auto e = install(replace)) return e;
  if (auto e = sync_directory(parent_of(target_))) {
    e->message += " (the file was written and renamed into place)";
    e->reason += " (the file was written and renamed into place)";
    return e;
  }
  return std::nullopt;
}

void OutputFile::discard() {
  if (handle_ != kNoHandle) detail::close_handle(handle_);
  if (!temp_.empty()) detail::remove_file(temp_);
  temp_.clear();
  buffer_.clear();
  finished_ = false;
}

std::filesystem::path OutputFile::release() {
  if (handle_ != kNoHandle) {
    flush();  // what can still be written; a failure here is the failure being reported
    detail::close_handle(handle_);
  }
  buffer_.clear();
  finished_ = false;
  return std::exchange(temp_, std::filesystem::path());
}

std::optional<FileError> copy_file(const std::filesystem::path &from,
                                   const std::filesystem::path &to, FileMode mode) {
  InputFile in;
  if (auto e = in.open(from)) return e;
  OutputFile out;
  if (auto e = out.open(to, mode)) return e;
  char buffer[16384];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, in.stream())) > 0) {
    if (auto e = out.write(buffer, n)) return e;
  }
  if (std::ferror(in.stream()) != 0) {
    return detail::make_error(FileErrorKind::Io, from, "cannot read the file to copy it");
  }
  return out.install();
}

std::optional<FileError> write_file(const std::filesystem::path &path, std::string_view contents,
                                    FileMode mode, Replace replace) {
  OutputFile out;
  if (auto e = out.open(path, mode)) return e;
  if (auto e = out.write(contents)) return e;
  return out.commit(replace);
}

}  // namespace gk::files
