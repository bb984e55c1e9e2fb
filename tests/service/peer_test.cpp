// SPDX-License-Identifier: Apache-2.0
// The check that decides who a local glovekitd serves (samples/service/sockets.cpp,
// peer_is_user): the kernel's record of the connecting process (SO_PEERCRED), never a claim of
// the peer; what cannot be read is refused, not taken for root.
#include <fcntl.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <string>

#include "service/sockets.hpp"

namespace gk::service {
namespace {

constexpr unsigned kNobody = 65534;

TEST(PeerIsUser, TheKernelsUidOfTheConnectingProcessDecides) {
  int fds[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, fds), 0);
  const unsigned me = static_cast<unsigned>(::geteuid());
  unsigned peer = 12345;
  EXPECT_TRUE(peer_is_user(fds[0], me, &peer));
  EXPECT_EQ(peer, me);
  peer = 12345;
  EXPECT_FALSE(peer_is_user(fds[0], me + 1, &peer));  // a service of another user refuses us
  EXPECT_EQ(peer, me);
  ::close(fds[0]);
  ::close(fds[1]);
}

TEST(PeerIsUser, CredentialsThatCannotBeReadAreRefused) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);  // not a socket: getsockopt fails
  unsigned peer = 777;
  EXPECT_FALSE(peer_is_user(fds[0], static_cast<unsigned>(::geteuid()), &peer));
  EXPECT_FALSE(peer_is_user(fds[0], 0, &peer));  // in particular not taken for root
  EXPECT_EQ(peer, 777u);                         // and no uid is made up
  ::close(fds[0]);
  ::close(fds[1]);
  EXPECT_FALSE(peer_is_user(-1, 0, &peer));
}

TEST(PeerIsUser, AProcessOfAnotherUserIsRefusedEvenWhenItReachesTheSocket) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to run a client as another user";
  char pattern[] = "/tmp/gkpeer-XXXXXX";
  const std::string dir = ::mkdtemp(pattern);
  const std::string path = dir + "/s.sock";
  const int listener = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(listener, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::memcpy(address.sun_path, path.c_str(), path.size() + 1);
  ASSERT_EQ(::bind(listener, reinterpret_cast<sockaddr *>(&address), sizeof address), 0);
  ASSERT_EQ(::listen(listener, 1), 0);
  // Open to everyone, as a careless or hostile set-up could leave it: only the check remains.
  ASSERT_EQ(::chmod(dir.c_str(), 0755), 0);
  ASSERT_EQ(::chmod(path.c_str(), 0777), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (::setgroups(0, nullptr) != 0 || ::setresgid(kNobody, kNobody, kNobody) != 0 ||
        ::setresuid(kNobody, kNobody, kNobody) != 0)
      ::_exit(2);
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    if (::connect(fd, reinterpret_cast<sockaddr *>(&address), sizeof address) != 0) ::_exit(3);
    char byte = 0;
    (void)::read(fd, &byte, 1);  // until the parent has looked
    ::_exit(0);
  }
  const int fd = ::accept(listener, nullptr, nullptr);
  ASSERT_GE(fd, 0);
  unsigned peer = 0;
  EXPECT_FALSE(peer_is_user(fd, 0, &peer));
  EXPECT_EQ(peer, kNobody);
  ::close(fd);
  int status = 0;
  ::waitpid(child, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  ::close(listener);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace gk::service
