// SPDX-License-Identifier: Apache-2.0
// The service:// client's keepalive (sdk/src/service/client.cpp, URI keepalive_ms): a service that
// welcomes the client and then hangs, keeping the connection open, is noticed after PINGs go
// unanswered, and the client says so and reconnects; a live service that streams nothing (its
// recording ended) answers the PINGs and keeps its clients.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "protocol/gk_service_proto.h"
#include "service/service_client_harness.hpp"

namespace {

using namespace std::chrono_literals;

struct States {
  std::mutex mutex;
  std::vector<std::pair<gk_link_state, std::string>> seen;
  static void on_link(gk_device *, gk_side, gk_link_state state, const char *message,
                      void *payload) {
    auto *self = static_cast<States *>(payload);
    std::lock_guard lock(self->mutex);
    self->seen.emplace_back(state, message != nullptr ? message : "");
  }
  std::string message_of(gk_link_state state) {
    std::lock_guard lock(mutex);
    for (const auto &[s, m] : seen)
      if (s == state) return m;
    return "";
  }
  bool saw(gk_link_state state) {
    std::lock_guard lock(mutex);
    for (const auto &[s, m] : seen)
      if (s == state) return true;
    return false;
  }
  bool wait_for(gk_link_state state, std::chrono::milliseconds limit) {
    const auto until = std::chrono::steady_clock::now() + limit;
    while (!saw(state) && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(5ms);
    return saw(state);
  }
};

/// A "service" that listens on a Unix socket, welcomes its first client with one left glove and
/// from then on reads (counting the PINGs) but never answers: a hung glovekitd.
class HungService {
 public:
  HungService() {
    char pattern[] = "/tmp/gkhung-XXXXXX";
    dir_ = ::mkdtemp(pattern);
    path_ = dir_ + "/service.sock";
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::memcpy(address.sun_path, path_.c_str(), path_.size() + 1);
    listening_ = fd_ >= 0 &&
                 ::bind(fd_, reinterpret_cast<sockaddr *>(&address), sizeof address) == 0 &&
                 ::listen(fd_, 8) == 0;
    if (listening_) thread_ = std::thread([this] { serve(); });
  }
  ~HungService() {
    stop_ = true;
    ::shutdown(fd_, SHUT_RDWR);
    if (client_ >= 0) ::shutdown(client_, SHUT_RDWR);
    if (thread_.joinable()) thread_.join();
    if (client_ >= 0) ::close(client_);
    ::close(fd_);
    std::filesystem::remove_all(dir_);
  }
  bool listening() const { return listening_; }
  std::string uri(int keepalive_ms) const {
    return "service://?socket=" + path_ +
           "&timeout_ms=500&keepalive_ms=" + std::to_string(keepalive_ms);
  }
  int pings() const { return pings_.load(); }

 private:
  void serve() {
    client_ = ::accept(fd_, nullptr, nullptr);
    if (client_ < 0) return;
    auto decoder = std::make_unique<gk_svc_decoder>();
    gk_svc_decoder_init(decoder.get(), GK_SVC_ROLE_SERVICE);
    auto message = std::make_unique<gk_svc_message>();
    bool welcomed = false;
    uint8_t buffer[4096];
    while (!stop_) {
      ssize_t n = ::recv(client_, buffer, sizeof buffer, 0);
      if (n <= 0) return;
      const uint8_t *p = buffer;
      size_t left = static_cast<size_t>(n);
      gk_svc_error error{};
      while (gk_svc_decoder_next(decoder.get(), &p, &left, message.get(), &error) ==
             GK_SVC_NEXT_MESSAGE) {
        if (message->type == GK_SVC_MSG_PING) ++pings_;
        if (message->type == GK_SVC_MSG_HELLO && !welcomed) {
          welcomed = true;
          send_welcome();
        }
      }
    }
  }
  void send_welcome() {
    auto m = std::make_unique<gk_svc_message>();
    std::memset(m.get(), 0, sizeof *m);
    m->type = GK_SVC_MSG_WELCOME;
    gk_svc_welcome &w = m->body.welcome;
    w.client_id = 1;
    w.library_version = gk_version();
    w.wants = GK_SVC_WANT_ALL;
    w.sides = GK_SVC_SIDES_ALL;
    std::strcpy(w.service_name, "hung test service");
    std::strcpy(w.device_uri, "sim://");
    w.side[0].present = 1;
    w.side[0].link_state = GK_LINK_STATE_STREAMING;
    w.side[0].glove_info.side = GK_SIDE_LEFT;
    w.side[0].glove_info.unit_count = 18;
    std::strcpy(w.side[0].glove_info.serial, "HUNG-L");
    w.side[1].glove_info.side = GK_SIDE_RIGHT;
    std::vector<uint8_t> out(GK_SVC_MAX_FRAME_BYTES);
    size_t len = 0;
    ASSERT_EQ(gk_svc_encode(out.data(), out.size(), &len, m.get()), GK_SVC_OK);
    ASSERT_EQ(::send(client_, out.data(), len, MSG_NOSIGNAL), static_cast<ssize_t>(len));
  }

  std::string dir_, path_;
  int fd_ = -1;
  int client_ = -1;
  bool listening_ = false;
  std::atomic<bool> stop_{false};
  std::atomic<int> pings_{0};
  std::thread thread_;
};

class ServiceKeepalive : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(gk_init(nullptr), GK_OK); }
  void TearDown() override {
    if (device_ != nullptr) gk_device_close(device_);  // before states_ and the services go
    gk_shutdown();
  }
  States states_;  // the link callback's: outlives the device
  gk_device *device_ = nullptr;
};

TEST_F(ServiceKeepalive, AServiceThatHangsIsNoticedAfterUnansweredPings) {
  HungService hung;
  ASSERT_TRUE(hung.listening());
  ASSERT_EQ(gk_device_open(&device_, hung.uri(300).c_str()), GK_OK) << gk_last_error_message();
  States &states = states_;
  ASSERT_EQ(gk_device_set_link_callback(device_, States::on_link, &states), GK_OK);
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  // The connection stays open; only the silence tells. (The wait is a generous upper bound, not
  // the figure: keepalive_ms is 300.)
  ASSERT_TRUE(states.wait_for(GK_LINK_STATE_DISCONNECTED, 10s));
  EXPECT_GE(hung.pings(), 1) << "the client took the service for dead without asking it";
  const std::string why = states.message_of(GK_LINK_STATE_DISCONNECTED);
  EXPECT_NE(why.find("sent nothing for 300 ms"), std::string::npos) << why;
  EXPECT_TRUE(states.wait_for(GK_LINK_STATE_RECONNECTING, 5s));
  gk_link_state state = GK_LINK_STATE_STREAMING;
  ASSERT_EQ(gk_device_get_link_state(device_, GK_SIDE_LEFT, &state), GK_OK);
  EXPECT_NE(state, GK_LINK_STATE_STREAMING);
}

TEST_F(ServiceKeepalive, ALiveServiceWithNothingToStreamKeepsItsClient) {
  gk::test::ServiceProcess service;
  std::string why;
  // Five frames, then the source has ended: the service streams nothing more but lives.
  ASSERT_TRUE(service.start("sim://?side=left&frames=5", false, &why)) << why;
  ASSERT_EQ(gk_device_open(&device_, (service.uri() + "&keepalive_ms=300").c_str()), GK_OK)
      << gk_last_error_message();
  States &states = states_;
  ASSERT_EQ(gk_device_set_link_callback(device_, States::on_link, &states), GK_OK);
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  // Several keepalive periods of silence, each bridged by a PING and its PONG.
  std::this_thread::sleep_for(1500ms);
  EXPECT_FALSE(states.saw(GK_LINK_STATE_DISCONNECTED))
      << states.message_of(GK_LINK_STATE_DISCONNECTED);
  EXPECT_FALSE(states.saw(GK_LINK_STATE_RECONNECTING));
  gk_link_state state = GK_LINK_STATE_STREAMING;  // the source ended: nothing but PONGs came
  ASSERT_EQ(gk_device_get_link_state(device_, GK_SIDE_LEFT, &state), GK_OK);
  EXPECT_EQ(state, GK_LINK_STATE_ENDED);
  gk_glove_info info = GK_GLOVE_INFO_INIT;
  EXPECT_EQ(gk_device_get_glove_info(device_, GK_SIDE_LEFT, &info), GK_OK)
      << gk_last_error_message();
}

}  // namespace
