// SPDX-License-Identifier: Apache-2.0
// glovekitd: the handshake, PING, and the REQUESTs, each run on the device through the public C
// API with its gk_result and gk_last_error_message() in the REPLY; shared-state changes are told
// to the other clients as EVENTs (docs/service.md "Requests and events").
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>

#include <fmt/format.h>

#include "service/client.hpp"
#include "service/log.hpp"
#include "service/server.hpp"
#include "service/wire.hpp"

namespace gk::service {

namespace {

const char *side_name(uint32_t side) { return side == GK_SIDE_LEFT ? "left" : "right"; }

const char *kind_name(uint32_t kind) {
  switch (kind) {
    case GK_CALIBRATION_SENSORS:
      return "sensors";
    case GK_CALIBRATION_GYRO_BIAS:
      return "gyro bias";
    case GK_CALIBRATION_POSE:
      return "pose";
    default:
      return "unknown";
  }
}

// The device path argument of save/load/reset: "" means the library's default.
const char *dir_or_null(const char *text) { return text[0] == '\0' ? nullptr : text; }

}  // namespace

void Server::send_refusal_now(int fd, uint32_t reason, const std::string &text) {
  // Best effort on a fresh socket whose send buffer is empty: one small write, never a wait.
  uint8_t bytes[1024];
  size_t n = wire::encode_refused(reason, text, bytes, sizeof bytes);
  if (n > 0) {
    ssize_t sent = ::send(fd, bytes, n, MSG_NOSIGNAL | MSG_DONTWAIT);
    (void)sent;  // a peer that is already gone needs no reason
  }
}

void Server::say_bye(const std::shared_ptr<Client> &client, uint32_t reason,
                     const std::string &text) {
  logf(reason == GK_SVC_BYE_SHUTDOWN ? LogLevel::debug : LogLevel::warning,
       "closing client {} ({}, {}): {}", client->id, client->name, client->peer, text);
  uint8_t bytes[1024];
  size_t n = wire::encode_bye(reason, text, bytes, sizeof bytes);
  bool done;
  {
    std::lock_guard<std::mutex> lock(client->mu);
    client->closing = true;
    if (n > 0) client->queue->push(bytes, n, OutQueue::Kind::control);
    flush_locked(*client);
    done = client->queue->empty() || client->broken;
    if (!done) ::shutdown(client->fd, SHUT_RD);
  }
  if (done) drop_client(client, text);
}

void Server::handle_message(const std::shared_ptr<Client> &client) {
  const gk_svc_message &m = *client->message;
  if (!client->admitted) {
    if (m.type != GK_SVC_MSG_HELLO) {
      refuse(client, GK_SVC_REFUSED_MALFORMED,
             fmt::format("the first message must be HELLO, not {}", gk_svc_type_string(m.type)));
      return;
    }
    handle_hello(client);
    return;
  }
  switch (m.type) {
    case GK_SVC_MSG_REQUEST: {
      auto job = std::make_unique<Job>();
      job->client = client;
      job->client_id = client->id;
      job->request = m.body.request;
      {
        std::lock_guard<std::mutex> lock(jobs_mu_);
        jobs_.push_back(std::move(job));
      }
      jobs_cv_.notify_one();
      return;
    }
    case GK_SVC_MSG_PING: {
      gk_svc_message pong{};
      pong.type = GK_SVC_MSG_PONG;
      pong.body.ping = m.body.ping;
      uint8_t bytes[256];
      size_t n = wire::encode(pong, bytes, sizeof bytes);
      if (n > 0) send_control(*client, bytes, n);
      return;
    }
    case GK_SVC_MSG_HELLO:
      say_bye(client, GK_SVC_BYE_PROTOCOL_ERROR, "a second HELLO on one connection");
      return;
    default:
      say_bye(client, GK_SVC_BYE_PROTOCOL_ERROR,
              fmt::format("unexpected message {}", gk_svc_type_string(m.type)));
      return;
  }
}

void Server::handle_hello(const std::shared_ptr<Client> &client) {
  const gk_svc_hello &hello = client->message->body.hello;
  client->name = hello.client_name;
  // Before `active` (set under the client's lock, which the callback threads take to read it).
  client->minor = std::min<uint8_t>(client->message->minor, GK_SVC_VERSION_MINOR);
  if (client->tcp) {
    // Never the token's bytes in a log or a reply: only whether one came and whether it matched.
    if (!hello.has_token) {
      refuse(client, GK_SVC_REFUSED_TOKEN,
             "no token: clients over TCP need the service user's token (docs/service.md)");
      return;
    }
    if (!have_token_ || !gk_svc_token_equal(hello.token, token_)) {
      refuse(client, GK_SVC_REFUSED_TOKEN,
             "wrong token: not the token of the service's user (copy its token file)");
      return;
    }
  }
  size_t admitted = 0;
  {
    std::lock_guard<std::mutex> lock(clients_mu_);
    admitted = static_cast<size_t>(
        std::count_if(clients_.begin(), clients_.end(), [](auto &c) { return c->admitted; }));
  }
  if (admitted >= options_.max_clients) {
    refuse(
        client, GK_SVC_REFUSED_FULL,
        fmt::format("full: the service already serves {} clients (its --max-clients)", admitted));
    return;
  }

  gk_svc_message welcome_message{};
  welcome_message.type = GK_SVC_MSG_WELCOME;
  gk_svc_welcome &w = welcome_message.body.welcome;
  w.client_id = client->id;
  w.library_version = gk_version();
  w.wants = hello.wants & GK_SVC_WANT_ALL;
  w.sides = 0;
  wire::copy_text(w.service_name, sizeof w.service_name,
                  std::string("glovekitd ") + gk_version_string());
  wire::copy_text(w.device_uri, sizeof w.device_uri, options_.device_uri);
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    gk_svc_side_state &s = w.side[side];
    s.glove_info.side = side;
    if (!gk_device_has_side(device_, side)) continue;
    s.present = 1;
    gk_link_state state = GK_LINK_STATE_CONNECTED;
    gk_device_get_link_state(device_, side, &state);
    s.link_state = static_cast<uint8_t>(state);
    s.glove_info.struct_size = sizeof s.glove_info;
    gk_device_get_glove_info(device_, side, &s.glove_info);
    if ((hello.sides & GK_SVC_SIDE_BIT(side)) != 0) w.sides |= GK_SVC_SIDE_BIT(side);
  }
  // The ring (minor 1): to a local client that asks for it, when the service has one.
  const bool offer_ring = !client->tcp && (hello.caps & GK_SVC_CAP_RING) != 0 && ring_fd_ >= 0;
  if (offer_ring) w.caps |= GK_SVC_CAP_RING;
  std::vector<uint8_t> bytes(wire::kMaxMessage);
  size_t n = wire::encode(welcome_message, bytes.data(), bytes.size());
  if (n == 0) {
    refuse(client, GK_SVC_REFUSED_MALFORMED, "the service could not encode its WELCOME");
    return;
  }
  client->admitted = true;
  active_clients_.fetch_add(1, std::memory_order_relaxed);
  bool ring = false;
  {
    // WELCOME first, then the streams: both under the client's lock, so that no frame of a
    // callback thread can overtake it.
    std::lock_guard<std::mutex> lock(client->mu);
    client->wants = w.wants;
    client->sides = w.sides;
    // Counted before the WELCOME, so that no wake-one can reach an old reader already waiting,
    // and no reader that does not announce its waits (minor < 3) misses a wake.
    const bool old_ring_reader = offer_ring && client->minor < 2;
    const bool silent_ring_reader = offer_ring && client->minor < 3;
    if (old_ring_reader) ring_old_clients_.fetch_add(1, std::memory_order_relaxed);
    if (silent_ring_reader) ring_silent_clients_.fetch_add(1, std::memory_order_relaxed);
    // Minor 3: the client's waiter page, registered with the writer before the WELCOME.
    const int waiters_fd = offer_ring && !silent_ring_reader && client->queue->empty()
                               ? create_waiter_page(*client)
                               : -1;
    if (offer_ring && client->queue->empty() && (silent_ring_reader || waiters_fd >= 0) &&
        send_welcome_with_ring(*client, bytes.data(), n, waiters_fd)) {
      ring = true;
    } else {
      if (old_ring_reader) ring_old_clients_.fetch_sub(1, std::memory_order_relaxed);
      if (silent_ring_reader) ring_silent_clients_.fetch_sub(1, std::memory_order_relaxed);
      drop_waiter_page(*client);
      if (offer_ring) {
        // The socket took nothing: a WELCOME without the ring, the streams over the socket.
        w.caps &= ~GK_SVC_CAP_RING;
        n = wire::encode(welcome_message, bytes.data(), bytes.size());
      }
      client->queue->push(bytes.data(), n, OutQueue::Kind::control);
    }
    if (waiters_fd >= 0) ::close(waiters_fd);  // sent or not: the mapping is the service's part
    client->ring = ring;
    if (ring) ring_clients_.fetch_add(1, std::memory_order_relaxed);
    if (!ring) socket_stream_clients_.fetch_add(1, std::memory_order_relaxed);
    client->active = true;
    flush_locked(*client);
  }
  // "frames, poses, events", or "nothing" for a client that only makes requests.
  std::string wants;
  for (auto [bit, name] :
       {std::pair{GK_SVC_WANT_FRAMES, "frames"}, std::pair{GK_SVC_WANT_POSES, "poses"},
        std::pair{GK_SVC_WANT_EVENTS, "events"}}) {
    if ((w.wants & bit) == 0) continue;
    if (!wants.empty()) wants += ", ";
    wants += name;
  }
  if (wants.empty()) wants = "nothing";
  logf(LogLevel::info, "client {} \"{}\" ({}{}) welcomed{}: {} of {}", client->id, client->name,
       client->tcp ? "tcp " : "", client->peer, ring ? " (shared ring)" : "", wants,
       w.sides == GK_SVC_SIDES_ALL ? "both sides"
       : w.sides == 0              ? "no side"
                                   : side_name(w.sides == GK_SVC_SIDE_BIT(GK_SIDE_LEFT) ? 0 : 1));
  broadcast_event(GK_SVC_EVENT_CLIENT_CONNECTED, client->id, GK_OK, client->name);
}

void Server::request_thread() {
  for (;;) {
    std::unique_ptr<Job> job;
    {
      std::unique_lock<std::mutex> lock(jobs_mu_);
      while (!stopping_ && jobs_.empty()) {
        if (auto_run_kind_.load() == GK_CALIBRATION_NONE) {
          jobs_cv_.wait(lock);
        } else if (jobs_cv_.wait_for(lock, std::chrono::milliseconds(100)) ==
                   std::cv_status::timeout) {
          break;  // look at the AUTO_FINISH run
        }
      }
      if (stopping_) return;
      if (!jobs_.empty()) {
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
    }
    if (job) run_request(*job);
    watch_auto_run();
  }
}

void Server::set_auto_run(uint32_t kind) {
  {
    std::lock_guard<std::mutex> lock(jobs_mu_);
    auto_run_kind_ = kind;
  }
  jobs_cv_.notify_all();  // a request thread asleep without a timeout looks again
}

// An AUTO_FINISH run ends inside the engine (applied, or refused and started over), not through
// a request, so no REPLY tells of it: once no side runs a calibration any more, every client
// (the one that started it too) learns the outcome as CALIBRATION_FINISHED from the service.
void Server::watch_auto_run() {
  const uint32_t kind = auto_run_kind_.load();
  if (kind == GK_CALIBRATION_NONE) return;
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    if (!gk_device_has_side(device_, side)) continue;
    gk_calibration_status status = GK_CALIBRATION_STATUS_INIT;
    if (gk_calibration_get_status(device_, side, &status) != GK_OK ||
        status.kind != GK_CALIBRATION_NONE)
      return;  // still running (or not readable now: look again)
  }
  set_auto_run(GK_CALIBRATION_NONE);
  gk_calibration_report report = GK_CALIBRATION_REPORT_INIT;
  const bool applied = gk_calibration_get_report(device_, &report) == GK_OK && report.ok != 0;
  broadcast_event(GK_SVC_EVENT_CALIBRATION_FINISHED, GK_SVC_CLIENT_ID_SERVICE,
                  applied ? GK_OK : GK_ERROR_CALIBRATION_FAILED,
                  fmt::format("{} calibration {} (finished by itself)", kind_name(kind),
                              applied ? "applied" : "refused"));
}

void Server::run_request(Job &job) {
  const gk_svc_request &q = job.request;
  const gk_svc_request_args &a = q.args;
  auto reply_message = std::make_unique<gk_svc_message>();
  reply_message->type = GK_SVC_MSG_REPLY;
  gk_svc_reply &r = reply_message->body.reply;
  r.request_id = q.request_id;
  r.op = q.op;
  gk_side side = static_cast<gk_side>(a.side);
  gk_result result = GK_OK;
  // The EVENT a successful change makes (kind 0: none), told to the other clients.
  uint32_t event = 0;
  std::string event_text;
  // A path travels as the client wrote it, for the service's machine: a relative one would be
  // taken from glovekitd's working directory (/ under systemd), never where the client meant.
  // The SDK's client makes it absolute first (docs/transports.md); a raw client must too.
  std::string own_error;
  auto relative_path = [&] {
    if (a.text[0] == '\0' || a.text[0] == '/') return false;
    result = GK_ERROR_INVALID_ARGUMENT;
    own_error = fmt::format("{}: '{}' is not an absolute path on the service's machine",
                            gk_svc_op_string(q.op), a.text);
    return true;
  };
  auto payload = [&r](auto &member) {
    member = {};
    member.struct_size = sizeof member;
    r.has_payload = 1;
  };
  switch (q.op) {
    case GK_SVC_OP_GET_GLOVE_INFO:
      payload(r.payload.glove_info);
      result = gk_device_get_glove_info(device_, side, &r.payload.glove_info);
      break;
    case GK_SVC_OP_GET_STATS:
      payload(r.payload.stats);
      result = gk_device_get_stats(device_, side, &r.payload.stats);
      break;
    case GK_SVC_OP_GET_LINK_STATE: {
      gk_link_state state = GK_LINK_STATE_CONNECTED;
      result = gk_device_get_link_state(device_, side, &state);
      r.payload.value = static_cast<uint32_t>(state);
      r.has_payload = 1;
      break;
    }
    case GK_SVC_OP_GET_LATEST_FRAME:
      payload(r.payload.frame);
      result = gk_device_get_latest_frame(device_, side, &r.payload.frame);
      break;
    case GK_SVC_OP_GET_LATEST_POSE:
      payload(r.payload.pose);
      result = gk_device_get_latest_pose(device_, side, &r.payload.pose);
      break;
    case GK_SVC_OP_CALIB_START:
      result = gk_calibration_start(device_, static_cast<gk_calibration_kind>(a.kind), a.flags);
      if (result == GK_OK)
        set_auto_run((a.flags & GK_CALIBRATION_FLAG_AUTO_FINISH) ? uint32_t{a.kind}
                                                                 : uint32_t{GK_CALIBRATION_NONE});
      event = GK_SVC_EVENT_CALIBRATION_STARTED;
      event_text = fmt::format("{} calibration started", kind_name(a.kind));
      break;
    case GK_SVC_OP_CALIB_STATUS:
      payload(r.payload.calibration_status);
      result = gk_calibration_get_status(device_, side, &r.payload.calibration_status);
      break;
    case GK_SVC_OP_CALIB_FINISH:
      payload(r.payload.calibration_report);
      result = gk_calibration_finish(device_, &r.payload.calibration_report);
      if (result == GK_OK || result == GK_ERROR_CALIBRATION_FAILED)
        set_auto_run(GK_CALIBRATION_NONE);
      // Applied or refused, the others learn of it (a refused run starts over).
      if (result == GK_OK || result == GK_ERROR_CALIBRATION_FAILED) {
        event = GK_SVC_EVENT_CALIBRATION_FINISHED;
        event_text = fmt::format("{} calibration {}", kind_name(r.payload.calibration_report.kind),
                                 result == GK_OK ? "applied" : "refused");
      }
      break;
    case GK_SVC_OP_CALIB_CANCEL:
      result = gk_calibration_cancel(device_);
      if (result == GK_OK) set_auto_run(GK_CALIBRATION_NONE);
      event = GK_SVC_EVENT_CALIBRATION_CANCELLED;
      event_text = "calibration cancelled";
      break;
    case GK_SVC_OP_CALIB_REPORT:
      payload(r.payload.calibration_report);
      result = gk_calibration_get_report(device_, &r.payload.calibration_report);
      break;
    case GK_SVC_OP_CALIB_UNIT_DETAIL:
      payload(r.payload.unit_detail);
      result = gk_calibration_get_unit_detail(device_, side, static_cast<gk_segment>(a.segment),
                                              &r.payload.unit_detail);
      break;
    case GK_SVC_OP_CALIB_INFO:
      payload(r.payload.calibration_info);
      result = gk_calibration_get_info(device_, side, &r.payload.calibration_info);
      break;
    case GK_SVC_OP_CALIB_SAVE:
      if (relative_path()) break;
      result = gk_calibration_save(device_, dir_or_null(a.text));
      event = GK_SVC_EVENT_CALIBRATION_SAVED;
      event_text = a.text[0] ? fmt::format("calibration saved to {}", a.text) : "calibration saved";
      break;
    case GK_SVC_OP_CALIB_LOAD:
      if (relative_path()) break;
      result = gk_calibration_load(device_, dir_or_null(a.text));
      event = GK_SVC_EVENT_CALIBRATION_LOADED;
      event_text = "calibration loaded";
      break;
    case GK_SVC_OP_CALIB_RESET:
      if (relative_path()) break;
      result = gk_calibration_reset(device_, dir_or_null(a.text));
      event = GK_SVC_EVENT_CALIBRATION_RESET;
      event_text = "calibration reset to factory";
      break;
    case GK_SVC_OP_RECORD_START:
      if (relative_path()) break;
      result = gk_device_record_start(device_, a.text);
      event = GK_SVC_EVENT_RECORDING_STARTED;
      event_text = a.text;
      break;
    case GK_SVC_OP_RECORD_STOP:
      result = gk_device_record_stop(device_);
      event = GK_SVC_EVENT_RECORDING_STOPPED;
      event_text = "recording stopped";
      break;
    case GK_SVC_OP_SET_BODY_MEASUREMENTS: {
      gk_body_measurements m = a.measurements;
      m.struct_size = sizeof m;
      result = gk_device_set_body_measurements(device_, &m);
      event = GK_SVC_EVENT_SETTING_CHANGED;
      event_text = fmt::format(
          "body measurements: hand {:.3f} x {:.3f} m, forearm {:.3f} m, "
          "upper arm {:.3f} m, shoulders {:.3f} m",
          m.hand_length_m, m.hand_width_m, m.forearm_length_m, m.upper_arm_length_m,
          m.shoulder_width_m);
      break;
    }
    case GK_SVC_OP_GET_BODY_MEASUREMENTS:
      payload(r.payload.measurements);
      result = gk_device_get_body_measurements(device_, &r.payload.measurements);
      break;
    case GK_SVC_OP_SET_HAND_GEOMETRY: {
      gk_hand_geometry g = a.geometry;
      g.struct_size = sizeof g;
      result = gk_device_set_hand_geometry(device_, side, &g);
      event = GK_SVC_EVENT_SETTING_CHANGED;
      event_text = fmt::format("{} hand geometry", side_name(a.side));
      break;
    }
    case GK_SVC_OP_GET_HAND_GEOMETRY:
      payload(r.payload.geometry);
      result = gk_device_get_hand_geometry(device_, side, &r.payload.geometry);
      break;
    case GK_SVC_OP_SET_ANGLE_CONVENTION:
      result =
          gk_device_set_angle_convention(device_, static_cast<gk_angle_convention>(a.convention));
      event = GK_SVC_EVENT_SETTING_CHANGED;
      event_text =
          fmt::format("angle convention {}",
                      a.convention == GK_ANGLE_CONVENTION_ANATOMICAL ? "anatomical" : "forward");
      break;
    case GK_SVC_OP_GET_ANGLE_CONVENTION: {
      gk_angle_convention c = GK_ANGLE_CONVENTION_FORWARD;
      result = gk_device_get_angle_convention(device_, &c);
      r.payload.value = static_cast<uint32_t>(c);
      r.has_payload = 1;
      break;
    }
    case GK_SVC_OP_SET_LIMIT_MODE:
      result = gk_device_set_limit_mode(device_, static_cast<gk_limit_mode>(a.limit_mode));
      event = GK_SVC_EVENT_SETTING_CHANGED;
      event_text =
          fmt::format("limit mode {}", a.limit_mode == GK_LIMIT_MODE_MEASURE ? "measure" : "clamp");
      break;
    case GK_SVC_OP_GET_LIMIT_MODE: {
      gk_limit_mode mode = GK_LIMIT_MODE_CLAMP;
      result = gk_device_get_limit_mode(device_, &mode);
      r.payload.value = static_cast<uint32_t>(mode);
      r.has_payload = 1;
      break;
    }
    case GK_SVC_OP_SET_JOINT_LIMIT:
      result = gk_device_set_joint_limit(device_, static_cast<gk_angle_convention>(a.convention),
                                         a.dof, a.lower_rad, a.upper_rad);
      event = GK_SVC_EVENT_SETTING_CHANGED;
      event_text =
          fmt::format("joint limit of {}: {:.4f}..{:.4f} rad",
                      gk_dof_name_in(static_cast<gk_angle_convention>(a.convention), a.dof),
                      a.lower_rad, a.upper_rad);
      break;
    case GK_SVC_OP_GET_JOINT_LIMIT:
      result =
          gk_device_get_joint_limit(device_, static_cast<gk_angle_convention>(a.convention), a.dof,
                                    &r.payload.limit.lower_rad, &r.payload.limit.upper_rad);
      r.has_payload = 1;
      break;
    case GK_SVC_OP_RECENTER:
      result = gk_device_recenter(device_, a.timeout_ns, &r.payload.heading_change_rad);
      r.has_payload = 1;
      event = GK_SVC_EVENT_RECENTERED;
      event_text = fmt::format("re-centred, heading changed {:.1f} deg",
                               r.payload.heading_change_rad * 57.29577951308232);
      break;
    default:
      // The decoder refuses unknown operations; nothing else reaches here.
      result = GK_ERROR_INVALID_ARGUMENT;
      break;
  }
  r.result = result;
  if (result != GK_OK) {
    wire::copy_text(r.message, sizeof r.message,
                    own_error.empty() ? gk_last_error_message() : own_error.c_str());
    // A failed getter has nothing to give; CALIB_FINISH's report says why it was refused.
    if (!(q.op == GK_SVC_OP_CALIB_FINISH && result == GK_ERROR_CALIBRATION_FAILED))
      r.has_payload = 0;
  }
  logf(result == GK_OK ? LogLevel::debug : LogLevel::info, "client {}: {} -> {}{}{}", job.client_id,
       gk_svc_op_string(q.op), gk_result_string(result), result == GK_OK ? "" : ": ",
       result == GK_OK ? "" : r.message);
  std::vector<uint8_t> bytes(wire::kMaxMessage);
  size_t n = wire::encode(*reply_message, bytes.data(), bytes.size());
  if (auto client = job.client.lock(); client && n > 0) send_control(*client, bytes.data(), n);
  if (event != 0 && (result == GK_OK || event == GK_SVC_EVENT_CALIBRATION_FINISHED))
    broadcast_event(event, job.client_id, result, event_text);
}

}  // namespace gk::service
