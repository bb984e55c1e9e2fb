// SPDX-License-Identifier: Apache-2.0
// The service token file (sdk/src/util/service_token.hpp, docs/service-protocol.md "Token"):
// created private with fresh random bytes, read back, and refused with a message that names the
// path and the fix (never the token) when it is not private, not a regular file, or not a token.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "store/paths.hpp"
#include "util/files.hpp"
#include "util/service_token.hpp"

namespace {

namespace fs = std::filesystem;
using gk::util::ServiceToken;

class ServiceTokenFile : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/gk-token-test-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  // Writes @p text as the token file with @p mode.
  fs::path plant(const std::string &text, mode_t mode) {
    const fs::path p = dir_ / "service.token";
    EXPECT_FALSE(gk::files::write_file(p, text, gk::files::FileMode::Private).has_value());
    EXPECT_EQ(::chmod(p.c_str(), mode), 0);
    return p;
  }
  fs::path dir_;
};

mode_t mode_of(const fs::path &p) {
  struct stat st {};
  EXPECT_EQ(::lstat(p.c_str(), &st), 0);
  return st.st_mode & 07777;
}

TEST_F(ServiceTokenFile, CreatedPrivateWithRandomBytesThenReadBack) {
  const fs::path p = dir_ / "config" / "glovekit" / "service.token";
  const auto made = gk::util::load_or_create_service_token(p);
  ASSERT_TRUE(made.token.has_value()) << made.error;
  EXPECT_TRUE(made.created);
  EXPECT_EQ(mode_of(p), 0600u);
  EXPECT_EQ(mode_of(p.parent_path()), 0700u);
  const auto text = gk::files::read_file(p, 1000);
  ASSERT_TRUE(text.contents.has_value());
  EXPECT_EQ(*text.contents, gk::util::service_token_hex(*made.token) + "\n");
  EXPECT_EQ(text.contents->size(), 65u);

  const auto again = gk::util::load_or_create_service_token(p);
  ASSERT_TRUE(again.token.has_value()) << again.error;
  EXPECT_FALSE(again.created);
  EXPECT_EQ(*again.token, *made.token);
  const auto client = gk::util::read_service_token(p);
  ASSERT_TRUE(client.token.has_value()) << client.error;
  EXPECT_EQ(*client.token, *made.token);

  // Another file gets other bytes (32 random bytes: equal only by a broken source).
  const auto other = gk::util::load_or_create_service_token(dir_ / "other.token");
  ASSERT_TRUE(other.token.has_value());
  EXPECT_NE(*other.token, *made.token);
}

TEST_F(ServiceTokenFile, MissingFileTellsTheClientToStartTheService) {
  const auto r = gk::util::read_service_token(dir_ / "service.token");
  EXPECT_FALSE(r.token.has_value());
  EXPECT_NE(r.error.find((dir_ / "service.token").string()), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("glovekitd"), std::string::npos) << r.error;
  EXPECT_FALSE(fs::exists(dir_ / "service.token"));  // the client never creates it
}

TEST_F(ServiceTokenFile, GroupOrWorldAccessIsRefusedWithoutShowingTheToken) {
  const std::string hex(64, 'a');
  for (mode_t mode : {0640, 0604, 0620, 0660, 0644}) {
    const fs::path p = plant(hex + "\n", mode);
    for (auto r : {gk::util::read_service_token(p), gk::util::load_or_create_service_token(p)}) {
      EXPECT_FALSE(r.token.has_value()) << std::oct << mode;
      EXPECT_NE(r.error.find("chmod 600"), std::string::npos) << r.error;
      EXPECT_EQ(r.error.find("aaaa"), std::string::npos) << r.error;
    }
    EXPECT_EQ(mode_of(p), mode);  // left as it was: the service does not overwrite it
  }
}

TEST_F(ServiceTokenFile, NotARegularFileIsRefused) {
  const fs::path fifo = dir_ / "fifo.token";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto r = gk::util::read_service_token(fifo);  // must not block on the FIFO
  EXPECT_FALSE(r.token.has_value());
  EXPECT_NE(r.error.find("not a regular file"), std::string::npos) << r.error;
  r = gk::util::load_or_create_service_token(fifo);
  EXPECT_FALSE(r.token.has_value());

  const fs::path sub = dir_ / "dir.token";
  fs::create_directory(sub);
  r = gk::util::read_service_token(sub);
  EXPECT_FALSE(r.token.has_value());
  EXPECT_NE(r.error.find("not a regular file"), std::string::npos) << r.error;

  const fs::path real = plant(std::string(64, 'b') + "\n", 0600);
  const fs::path link = dir_ / "link.token";
  fs::create_symlink(real, link);
  r = gk::util::load_or_create_service_token(link);
  EXPECT_FALSE(r.token.has_value());
  EXPECT_NE(r.error.find("symbolic link"), std::string::npos) << r.error;
}

TEST_F(ServiceTokenFile, ContentThatIsNotATokenIsRefused) {
  for (const std::string &bad :
       {std::string(63, 'a') + "\n", std::string(65, 'a'), std::string(63, 'a') + "g\n",
        " " + std::string(64, 'a'), std::string(64, 'a') + "\n\n", std::string()}) {
    const fs::path p = plant(bad, 0600);
    const auto r = gk::util::load_or_create_service_token(p);
    EXPECT_FALSE(r.token.has_value()) << bad;
    EXPECT_NE(r.error.find("not a service token"), std::string::npos) << r.error;
    EXPECT_EQ(r.error.find("aaaa"), std::string::npos) << r.error;
  }
  const fs::path big = plant(std::string(4096, 'a'), 0600);
  EXPECT_FALSE(gk::util::read_service_token(big).token.has_value());
}

TEST(ServiceTokenParse, AcceptsEitherCaseAndALineEnd) {
  std::string hex;
  for (int i = 0; i < 32; ++i) hex += "0f";
  auto t = gk::util::parse_service_token(hex);
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ((*t)[0], 0x0F);
  EXPECT_TRUE(gk::util::parse_service_token(hex + "\r\n").has_value());
  for (char &c : hex) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  EXPECT_EQ(gk::util::parse_service_token(hex + "\n"), t);
  std::string lower;
  for (int i = 0; i < 32; ++i) lower += "0f";
  EXPECT_EQ(gk::util::service_token_hex(*t), lower);  // written in lowercase
  ServiceToken all{};
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<std::uint8_t>(i * 8 + 1);
  EXPECT_EQ(gk::util::parse_service_token(gk::util::service_token_hex(all)), all);
}

std::map<std::string, std::string> g_env;
std::optional<std::string> fake_env(const char *name) {
  auto it = g_env.find(name);
  if (it == g_env.end()) return std::nullopt;
  return it->second;
}

TEST(ServiceTokenPath, IsInTheCalibrationStoresConfigDirectory) {
  const std::vector<std::map<std::string, std::string>> cases = {
      {{"GLOVEKIT_CONFIG_DIR", "/cfg"}, {"XDG_CONFIG_HOME", "/x"}, {"HOME", "/h"}},
      {{"GLOVEKIT_CONFIG_DIR", ""}, {"XDG_CONFIG_HOME", "/x"}, {"HOME", "/h"}},
      {{"XDG_CONFIG_HOME", "relative"}, {"HOME", "/h"}},
      {{"HOME", "/home/u"}},
      {},
  };
  for (const auto &env : cases) {
    g_env = env;
    const auto store_dir = gk::store::config_directory(fake_env);
    const auto token = gk::util::default_service_token_path(fake_env);
    ASSERT_EQ(store_dir.directory.has_value(), token.path.has_value());
    if (store_dir.directory) {
      EXPECT_EQ(*token.path, *store_dir.directory / "service.token");
    } else {
      EXPECT_FALSE(token.error.empty());
    }
  }
}

}  // namespace
