// SPDX-License-Identifier: Apache-2.0
// util/files.hpp, the one writer and reader (issue 18 items 2 and 5): planted temporary names and
// symlinks are never opened, modes are 0600 for secrets and 0644 & ~umask otherwise, a symlink at
// the target is replaced (its target untouched); FIFOs, devices, directories and sockets are
// refused without blocking, and whole-file reads stop at the caller's cap.
#include "util/files.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <string>

#include "support/scratch_files.hpp"

namespace gk::files {
namespace {

namespace fs = std::filesystem;
using gk::test::finishes_within;
using gk::test::make_fifo;
using gk::test::read_all;
using gk::test::ScratchDir;

mode_t mode_of(const fs::path &p) {
  struct stat st {};
  EXPECT_EQ(::lstat(p.c_str(), &st), 0) << p;
  return st.st_mode & 07777;
}

// Restores the process umask at scope exit.
struct UmaskScope {
  explicit UmaskScope(mode_t m) : old(::umask(m)) {}
  ~UmaskScope() { ::umask(old); }
  mode_t old;
};

int entries(const fs::path &dir) {
  int n = 0;
  for ([[maybe_unused]] const auto &e : fs::directory_iterator(dir)) ++n;
  return n;
}

TEST(FilesWrite, WholeFileWithModes) {
  ScratchDir dir("write_modes");
  UmaskScope umask(022);
  ASSERT_FALSE(write_file(dir / "secret", "s3cr3t", FileMode::Private));
  ASSERT_FALSE(write_file(dir / "shared", "hello", FileMode::Shared));
  EXPECT_EQ(read_all(dir / "secret"), "s3cr3t");
  EXPECT_EQ(mode_of(dir / "secret"), 0600u);
  EXPECT_EQ(mode_of(dir / "shared"), 0644u);
  {
    UmaskScope strict(077);
    ASSERT_FALSE(write_file(dir / "strict", "x", FileMode::Shared));
  }
  EXPECT_EQ(mode_of(dir / "strict"), 0600u) << "Shared respects the umask";
  EXPECT_EQ(entries(dir.path()), 3) << "no temporary file left behind";
}

TEST(FilesWrite, ReplacesWithoutTouchingThePlantedTmpName) {
  // Another user pre-creates "KEY.tmp" (world-writable) in a shared directory, as the old
  // fopen("KEY.tmp", "wb") + chmod writer invited: the key must not end up in that file.
  ScratchDir dir("planted_tmp");
  const fs::path key = dir / "KEY";
  const fs::path planted = dir / "KEY.tmp";
  { std::ofstream(planted) << "attacker"; }
  ::chmod(planted.c_str(), 0666);
  // Owned by another user where we may give it away (the tests run as root in CI's container).
  if (::getuid() == 0) {
    ASSERT_EQ(::chown(planted.c_str(), 65534, 65534), 0);
  }
  ASSERT_FALSE(write_file(key, "secret key", FileMode::Private));
  EXPECT_EQ(read_all(key), "secret key");
  EXPECT_EQ(mode_of(key), 0600u);
  struct stat st {};
  ASSERT_EQ(::stat(key.c_str(), &st), 0);
  EXPECT_EQ(st.st_uid, ::getuid()) << "the key file is ours";
  EXPECT_EQ(read_all(planted), "attacker") << "the planted file was not written";
  EXPECT_EQ(mode_of(planted), 0666u);
}

TEST(FilesWrite, NeverFollowsAPlantedSymlink) {
  ScratchDir dir("planted_link");
  const fs::path victim = dir / "victim";
  { std::ofstream(victim) << "precious"; }
  fs::create_symlink(victim, dir / "OUT.tmp");
  ASSERT_FALSE(write_file(dir / "OUT", "image bytes", FileMode::Shared));
  EXPECT_EQ(read_all(victim), "precious") << "the symlink's target was not written";
  EXPECT_TRUE(fs::is_symlink(dir / "OUT.tmp"));
  EXPECT_EQ(read_all(dir / "OUT"), "image bytes");
}

TEST(FilesWrite, TemporaryNamesAreUnpredictable) {
  ScratchDir dir("names");
  OutputFile a, b;
  ASSERT_FALSE(a.open(dir / "X", FileMode::Shared));
  ASSERT_FALSE(b.open(dir / "X", FileMode::Shared));
  const std::string na = a.temp_path().filename().string();
  const std::string nb = b.temp_path().filename().string();
  EXPECT_EQ(na.rfind("X.tmp-", 0), 0u) << na;
  EXPECT_EQ(na.size(), std::string("X.tmp-").size() + 16) << na;
  EXPECT_NE(na, nb);
}

TEST(FilesWrite, SymlinkAtTheTargetIsReplacedNotFollowed) {
  // rename() replaces the directory entry: the link itself becomes the new regular file, and
  // the file it pointed to keeps its bytes.
  ScratchDir dir("target_link");
  const fs::path elsewhere = dir / "elsewhere";
  { std::ofstream(elsewhere) << "untouched"; }
  fs::create_symlink(elsewhere, dir / "out.csv");
  ASSERT_FALSE(write_file(dir / "out.csv", "new", FileMode::Shared));
  EXPECT_FALSE(fs::is_symlink(dir / "out.csv"));
  EXPECT_EQ(read_all(dir / "out.csv"), "new");
  EXPECT_EQ(read_all(elsewhere), "untouched");
}

// Replace::Never (the signing key): an existing name of any kind stays as it was, the write
// fails with Exists, and no temporary file is left; a free name is written as usual.
TEST(FilesWrite, NeverReplaceLeavesEveryExistingNameAlone) {
  ScratchDir dir("never_replace");
  { std::ofstream(dir / "file") << "old key"; }
  fs::create_directory(dir / "dir");
  fs::create_symlink(dir / "file", dir / "link");
  fs::create_symlink(dir / "nowhere", dir / "dangling");
  for (const char *name : {"file", "dir", "link", "dangling"}) {
    const auto e = write_file(dir / name, "new key", FileMode::Private, Replace::Never);
    ASSERT_TRUE(e.has_value()) << name;
    EXPECT_EQ(e->kind, FileErrorKind::Exists) << name << ": " << e->message;
  }
  EXPECT_EQ(read_all(dir / "file"), "old key");
  EXPECT_TRUE(fs::is_directory(dir / "dir"));
  EXPECT_TRUE(fs::is_symlink(dir / "link"));
  EXPECT_FALSE(fs::exists(dir / "nowhere")) << "a dangling symlink is not followed";
  EXPECT_EQ(entries(dir.path()), 4) << "no temporary file left behind";
  ASSERT_FALSE(write_file(dir / "fresh", "new key", FileMode::Private, Replace::Never));
  EXPECT_EQ(read_all(dir / "fresh"), "new key");
  EXPECT_EQ(mode_of(dir / "fresh"), 0600u);
}

// copy_file(): the store's backup where hard links fail. Same bytes, the mode asked for, no
// temporary left; a FIFO as the source is refused without blocking, the target not created.
TEST(FilesWrite, CopyFileCopiesThroughTheOneWriter) {
  ScratchDir dir("copy");
  std::string big(100000, '\0');
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<char>(i * 7);
  ASSERT_FALSE(write_file(dir / "from", big, FileMode::Shared));
  ASSERT_FALSE(copy_file(dir / "from", dir / "to", FileMode::Private));
  EXPECT_EQ(read_all(dir / "to"), big);
  EXPECT_EQ(mode_of(dir / "to"), 0600u);
  EXPECT_EQ(entries(dir.path()), 2) << "no temporary file left behind";
  const fs::path fifo = make_fifo(dir / "fifo");
  EXPECT_TRUE(finishes_within(fifo, [&] {
    const auto e = copy_file(fifo, dir / "to2", FileMode::Private);
    ASSERT_TRUE(e.has_value());
    EXPECT_EQ(e->kind, FileErrorKind::NotRegular) << e->message;
  }));
  EXPECT_FALSE(fs::exists(dir / "to2"));
}

TEST(FilesWrite, StreamedWriterCommitsOrLeavesNothing) {
  ScratchDir dir("streamed");
  const fs::path out = dir / "take.gkrec";
  { std::ofstream(out) << "old"; }
  {
    OutputFile f;
    ASSERT_FALSE(f.open(out, FileMode::Shared));
    const std::string chunk(100000, 'a');  // past the 64 KiB buffer
    ASSERT_FALSE(f.write(chunk));
    ASSERT_FALSE(f.write("tail"));
    EXPECT_EQ(read_all(out), "old") << "the target is untouched until commit()";
  }  // destroyed without commit()
  EXPECT_EQ(read_all(out), "old");
  EXPECT_EQ(entries(dir.path()), 1) << "the temporary file was removed";
  OutputFile f;
  ASSERT_FALSE(f.open(out, FileMode::Shared));
  for (int i = 0; i < 1000; ++i) ASSERT_FALSE(f.write("0123456789", 10));
  ASSERT_FALSE(f.commit());
  EXPECT_EQ(read_all(out).size(), 10000u);
  EXPECT_EQ(f.bytes_written(), 10000u);
  EXPECT_EQ(entries(dir.path()), 1);
}

TEST(FilesWrite, MissingDirectoryIsAClearError) {
  ScratchDir dir("missing_dir");
  auto e = write_file(dir / "nope" / "x", "x", FileMode::Shared);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->kind, FileErrorKind::NotFound);
  EXPECT_NE(e->message.find("does not exist"), std::string::npos) << e->message;
}

TEST(FilesWrite, ReleaseKeepsThePartWritten) {
  ScratchDir dir("release");
  OutputFile f;
  ASSERT_FALSE(f.open(dir / "r", FileMode::Shared));
  ASSERT_FALSE(f.write("part"));
  const fs::path kept = f.release();
  EXPECT_EQ(read_all(kept), "part");
  EXPECT_FALSE(fs::exists(dir / "r"));
}

// --- reading -----------------------------------------------------------------------------------

TEST(FilesRead, WholeRegularFileWithinTheCap) {
  ScratchDir dir("read");
  ASSERT_FALSE(write_file(dir / "f", std::string(100, 'x'), FileMode::Shared));
  ReadResult exact = read_file(dir / "f", 100);
  ASSERT_TRUE(exact.contents) << exact.error->message;
  EXPECT_EQ(exact.contents->size(), 100u);
  ReadResult over = read_file(dir / "f", 99, "pose CSV");
  ASSERT_TRUE(over.error);
  EXPECT_EQ(over.error->kind, FileErrorKind::TooLarge);
  EXPECT_NE(over.error->message.find("100 bytes, larger than any pose CSV (99 bytes)"),
            std::string::npos)
      << over.error->message;
  ReadResult missing = read_file(dir / "absent", 10);
  ASSERT_TRUE(missing.error);
  EXPECT_EQ(missing.error->kind, FileErrorKind::NotFound);
}

TEST(FilesRead, FifoRefusedWithoutBlocking) {
  ScratchDir dir("fifo");
  const fs::path fifo = make_fifo(dir / "in.fifo");
  ReadResult r;
  ASSERT_TRUE(finishes_within(fifo, [&] { r = read_file(fifo, 1 << 20); }));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, FileErrorKind::NotRegular);
  EXPECT_NE(r.error->message.find("is a FIFO (named pipe), not a regular file"), std::string::npos)
      << r.error->message;
  InputFile in;
  std::optional<FileError> e;
  ASSERT_TRUE(finishes_within(fifo, [&] { e = in.open(fifo); }));
  ASSERT_TRUE(e);
  EXPECT_EQ(e->kind, FileErrorKind::NotRegular);
  EXPECT_EQ(in.stream(), nullptr);
}

TEST(FilesRead, DevicesDirectoriesAndSocketsRefused) {
  ScratchDir dir("special");
  ReadResult zero = read_file("/dev/zero", 1 << 20);
  ASSERT_TRUE(zero.error);
  EXPECT_EQ(zero.error->kind, FileErrorKind::NotRegular);
  EXPECT_NE(zero.error->message.find("/dev/zero: is a character device"), std::string::npos)
      << zero.error->message;
  ReadResult d = read_file(dir.path(), 1 << 20);
  ASSERT_TRUE(d.error);
  EXPECT_EQ(d.error->kind, FileErrorKind::NotRegular);
  EXPECT_NE(d.error->message.find("is a directory"), std::string::npos) << d.error->message;

  const fs::path sock = dir / "s";
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  ASSERT_LT(sock.string().size(), sizeof addr.sun_path);
  std::strncpy(addr.sun_path, sock.c_str(), sizeof addr.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr *>(&addr), sizeof addr), 0);
  ReadResult s = read_file(sock, 1 << 20);
  ::close(fd);
  ASSERT_TRUE(s.error);
  // open() of a socket fails with ENXIO on Linux, before any fstat: an Io error naming it.
  EXPECT_NE(s.error->message.find(sock.string()), std::string::npos) << s.error->message;
}

TEST(FilesRead, StreamedReaderReadsARegularFile) {
  ScratchDir dir("stream_read");
  ASSERT_FALSE(write_file(dir / "f", "abcdef", FileMode::Shared));
  InputFile in;
  ASSERT_FALSE(in.open(dir / "f"));
  EXPECT_EQ(in.size(), 6u);
  char buf[8] = {};
  EXPECT_EQ(std::fread(buf, 1, sizeof buf, in.stream()), 6u);
  EXPECT_STREQ(buf, "abcdef");
  // Reads block again after the O_NONBLOCK open (a regular file never returns EAGAIN anyway;
  // the flag must not be left on the descriptor the stream owns).
  EXPECT_EQ(::fcntl(::fileno(in.stream()), F_GETFL) & O_NONBLOCK, 0);
}

}  // namespace
}  // namespace gk::files
