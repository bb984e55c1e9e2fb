// SPDX-License-Identifier: Apache-2.0
// The glue between the Client and the service protocol codec (protocol/gk_service_proto.h): the
// messages the client sends, and a decoder that hands each received message to the Client.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "service/client.hpp"
#include "util/service_token.hpp"

namespace gk::service::wire {

/// HELLO: this protocol version, @p name, @p token (TCP) or none, frames + poses + events, the
/// sides of @p glove ("left", "right"; anything else: both), capabilities @p caps (GK_SVC_CAP_*).
std::vector<std::uint8_t> hello(const std::string &name,
                                const std::optional<util::ServiceToken> &token,
                                const std::string &glove, std::uint32_t caps);
/// PING @p nonce at @p t_ns (the client's gk_now_ns()): the keepalive; the service echoes PONG.
std::vector<std::uint8_t> ping(std::uint64_t nonce, std::int64_t t_ns);

/// REQUEST @p request_id: @p operation (a gk_svc_op) with @p args.
std::vector<std::uint8_t> request(std::uint32_t request_id, std::uint16_t operation,
                                  const gk_svc_request_args &args);

/// The greeting's outcome.
enum class Greeting { pending, welcomed };

/// Decodes the byte stream of one connection.
class Reader {
 public:
  Reader();
  ~Reader();
  Reader(const Reader &) = delete;
  Reader &operator=(const Reader &) = delete;
  /// Before WELCOME: feeds @p bytes; welcomed once WELCOME came (filled into @p welcome; the bytes
  /// after it are kept for the first dispatch()). Throws util::Error for REFUSED (its reason as a
  /// gk_result and its text) or BYE.
  Greeting greet(std::span<const std::uint8_t> bytes, Client::Welcome &welcome,
                 const std::string &peer);
  /// After WELCOME: decodes @p bytes (after what greet() kept) and calls @p client's on_* for
  /// each message; answers PING through Client::send(). A refused frame is logged and skipped.
  void dispatch(std::span<const std::uint8_t> bytes, Client &client);

 private:
  void deliver(const gk_svc_message &message, Client &client);
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace gk::service::wire
