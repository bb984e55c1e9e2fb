// SPDX-License-Identifier: Apache-2.0
// Writes the seed corpora of tests/fuzz/*/corpus from the real encoders: the simulator recording
// a short .gkrec through the C API, GkrecWriter, update::pack() and write_dfuse_file() with a
// test key, encode_blob() and gk_calib_blob_write(), gk_hid_reports_pack() of the protocol
// corpus, the pose CSV writer. Deterministic but for the simulator's recording (its host times).
//   gk_fuzz_make_corpus SOURCE_DIR    (SOURCE_DIR: the repository root)
// Run it from a dev build after a format changes, then commit what changed.
#include <glovekit/glovekit.h>
#include <sodium.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "common/pose_csv.hpp"
#include "common/raw_imu_csv.hpp"
#include "protocol/gk_calib_blob.h"
#include "protocol/gk_hid_report.h"
#include "protocol/gk_service_proto.h"
#include "protocol/gk_service_proto_ring.h"
#include "protocol/service_test_util.hpp"
#include "store/calibration_blob.hpp"
#include "store/test_records.hpp"
#include "transport/gkrec.hpp"
#include "update/dfuse.hpp"
#include "update/gkfw.hpp"

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

namespace {

fs::path g_root;

void put(const std::string &target, const std::string &name, const Bytes &bytes) {
  const fs::path dir = g_root / "tests/fuzz" / target / "corpus";
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char *>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out) {
    std::fprintf(stderr, "cannot write %s\n", (dir / name).c_str());
    std::exit(1);
  }
}
void put(const std::string &target, const std::string &name, const std::string &text) {
  put(target, name, Bytes(text.begin(), text.end()));
}
Bytes read(const fs::path &p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void check(gk_result r, const char *what) {
  if (r != GK_OK) {
    std::fprintf(stderr, "%s: %s\n", what, gk_last_error_message());
    std::exit(1);
  }
}

// ---- .gkrec ------------------------------------------------------------------------------

void gkrec_from_sim(const std::string &uri, const std::string &name, int frames) {
  const fs::path path = fs::temp_directory_path() / ("gk-make-corpus-" + name);
  gk_device *device = nullptr;
  check(gk_device_open(&device, uri.c_str()), "gk_device_open");
  check(gk_device_record_start(device, path.c_str()), "gk_device_record_start");
  check(gk_device_start(device), "gk_device_start");
  gk_frame frame;
  std::uint64_t index = 0;
  for (int i = 0; i < frames; ++i) {
    check(gk_device_wait_frame(device, GK_SIDE_RIGHT, index, 2'000'000'000, &frame),
          "gk_device_wait_frame");
    index = frame.index;
  }
  check(gk_device_stop(device), "gk_device_stop");
  check(gk_device_record_stop(device), "gk_device_record_stop");
  check(gk_device_close(device), "gk_device_close");
  put("gkrec", name, read(path));
  fs::remove(path);
}

void gkrec_written(const std::string &name, const gk::transport::GkrecHeader &header,
                   const std::vector<std::pair<std::uint8_t, Bytes>> &records) {
  const fs::path path = fs::temp_directory_path() / ("gk-make-corpus-" + name);
  gk::transport::GkrecWriter w;
  std::string error;
  if (!w.open(path.string(), header, error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    std::exit(1);
  }
  std::int64_t t = header.start_host_ns;
  for (const auto &[link, bytes] : records) w.write(link, t += 10'000'000, bytes);
  if (!w.close()) std::exit(1);
  put("gkrec", name, read(path));
  fs::remove(path);
}

void make_gkrec() {
  gkrec_from_sim("sim://?side=right&seed=3", "sim_right_3_frames.gkrec", 3);
  gkrec_from_sim("sim://?side=both&mode=compact", "sim_both_compact.gkrec", 3);
  gk::transport::GkrecHeader h;
  h.start_host_ns = 1'700'000'000'000'000'000;
  h.links = {{"serial:///dev/rfcomm0", {0x02, 0x01, 0x00}}, {"hid://1209:0001/GK-L-1", {}}};
  gkrec_written("two_links_small.gkrec", h,
                {{0, {0x00, 0x05, 0x01, 0x02, 0x03}}, {1, {0x11}}, {0, Bytes(300, 0x5A)}});
  h.links.resize(1);
  gkrec_written("one_link_no_records.gkrec", h, {});
}

// ---- .gkfw, key files, versions, DfuSe layouts ----------------------------------------------

gk::update::SecretKey test_key() {
  gk::update::init_crypto();
  unsigned char seed[crypto_sign_ed25519_SEEDBYTES];
  for (std::size_t i = 0; i < sizeof seed; ++i) seed[i] = static_cast<unsigned char>(0xA0 + i);
  gk::update::PublicKey pub{};
  gk::update::SecretKey secret{};
  crypto_sign_ed25519_seed_keypair(pub.data(), secret.data(), seed);
  return secret;
}

void make_gkfw() {
  namespace up = gk::update;
  const up::SecretKey key = test_key();
  Bytes payload(1024);
  for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(i * 7);
  std::uint32_t v = 0;
  up::parse_version("0.3.1", v);
  put("gkfw", "image_1k.gkfw", up::pack(payload, v, 0x00020001, up::kImageAreaStart, key));
  put("gkfw", "image_4_bytes_high.gkfw",
      up::pack(Bytes{1, 2, 3, 4}, v, 0x00020001, up::kImageAreaEnd - 4, key));
  Bytes altered = up::pack(payload, v, 0x00020001, up::kImageAreaStart, key);
  altered[128 + 10] ^= 1;  // payload no longer matches its hash
  put("gkfw", "image_altered_payload.gkfw", altered);
  up::PublicKey pub{};
  std::memcpy(pub.data(), key.data() + 32, pub.size());
  put("gkfw", "public_key.txt", up::format_public_key(pub));
  put("gkfw", "secret_key.txt", up::format_secret_key(key));
  put("gkfw", "version.txt", std::string("1023.1023.4095"));
  // What the STM32F405 system bootloader reports, and a multi-region layout.
  put("gkfw", "layout_f405.txt",
      std::string("@Internal Flash  /0x08000000/04*016Kg,01*064Kg,07*128Kg"));
  put("gkfw", "layout_regions.txt",
      std::string("@Option Bytes  /0x1FFFC000/01*016 e/0x1FFEC000/01*016 e,02*512 a"));
}

// ---- calibration blob ----------------------------------------------------------------------

void make_calib_blob() {
  namespace st = gk::store;
  for (std::uint64_t seed : {1, 2, 7}) {
    st::BlobError e;
    const auto blob = st::encode_blob(st::test::make_record(seed), e);
    if (!blob) {
      std::fprintf(stderr, "encode_blob: %s\n", e.message.c_str());
      std::exit(1);
    }
    put("calib_blob", "record_seed_" + std::to_string(seed) + ".blob", *blob);
  }
  st::CalibrationRecord r = st::test::make_record(4, "GK2-000117", gk::skeleton::Side::Right);
  for (std::size_t i = 2; i < r.units.size(); ++i) r.units[i].reset();
  r.pose.reset();
  st::BlobError e;
  put("calib_blob", "two_units_no_pose.blob", *st::encode_blob(r, e));
  // The C writer (the QEMU image's own calibration): one unit, identity corrections.
  gk_calib_blob_unit unit{};
  unit.gyro_range = 3;
  unit.accel_range = 3;
  for (auto &a : unit.mag_asa) a = 128;
  for (gk_calib_blob_correction *c : {&unit.accel, &unit.gyro, &unit.mag}) {
    c->correction[0] = c->correction[4] = c->correction[8] = 1.0f;
  }
  unit.accepted = 1;
  const gk_calib_blob_unit *units[GK_CALIB_BLOB_MAX_UNITS] = {};
  units[0] = &unit;
  const gk_calib_blob_identity id = {1, "GK-QEMU-0001", 1766534400, "0.6.0", "0.6.0", 0x00020001};
  Bytes out(4096);
  const std::size_t n = gk_calib_blob_write(out.data(), out.size(), &id, units);
  if (n == 0) std::exit(1);
  out.resize(n);
  put("calib_blob", "c_writer_one_unit.blob", out);
}

// ---- HID reports ---------------------------------------------------------------------------

// The fuzz input layout of fuzz_hid.cpp: a read-buffer byte, then (size, report) pairs.
Bytes hid_input(std::uint8_t buffer, const std::vector<Bytes> &reports) {
  Bytes in{buffer};
  for (const Bytes &r : reports) {
    in.push_back(static_cast<std::uint8_t>(r.size()));
    in.insert(in.end(), r.begin(), r.end());
  }
  return in;
}

std::vector<Bytes> packed(const Bytes &stream) {
  Bytes all(GK_HID_REPORTS_FOR_BYTES(stream.size()) * GK_HID_REPORT_BYTES);
  std::size_t count = 0;
  gk_hid_reports_pack(all.data(), all.size() / GK_HID_REPORT_BYTES, &count, stream.data(),
                      stream.size());
  std::vector<Bytes> out;
  for (std::size_t i = 0; i < count; ++i) {
    out.emplace_back(all.begin() + static_cast<long>(i * GK_HID_REPORT_BYTES),
                     all.begin() + static_cast<long>((i + 1) * GK_HID_REPORT_BYTES));
  }
  return out;
}

void make_hid() {
  const fs::path proto = g_root / "tests/protocol/fuzz_corpus";
  for (const char *name :
       {"mixed_stream", "type_DEVICE_INFO", "type_RAW_SAMPLES", "truncated_then_good"}) {
    put("hid", std::string(name) + ".reports", hid_input(64, packed(read(proto / name))));
  }
  std::vector<Bytes> reports = packed(read(proto / "mixed_stream"));
  if (reports.size() > 3) {
    reports[1].push_back(0);  // 65 bytes: a report ID in front?
    reports[2][0] = 64;       // length byte above 63
    reports[3].resize(10);    // short report whose length byte counts past its end
  }
  reports.insert(reports.begin(), Bytes{});      // an empty read
  reports.insert(reports.begin(), Bytes{0x00});  // an empty report
  put("hid", "refused_reports.reports", hid_input(7, reports));
}

// ---- service protocol ----------------------------------------------------------------------

// The fuzz input layout of fuzz_service.cpp: a receiver/chunk byte, then the bytes.
void put_service(const std::string &name, std::uint8_t head, const Bytes &bytes) {
  Bytes in{head};
  in.insert(in.end(), bytes.begin(), bytes.end());
  put("service", name, in);
}

Bytes service_wire(const gk_svc_message &m) {
  Bytes out(GK_SVC_MAX_FRAME_BYTES);
  std::size_t n = 0;
  if (gk_svc_encode(out.data(), out.size(), &n, &m) != GK_SVC_OK) {
    std::fprintf(stderr, "service corpus: cannot encode %s\n", gk_svc_type_string(m.type));
    std::exit(1);
  }
  out.resize(n);
  return out;
}

void make_service() {
  std::mt19937_64 rng(22);
  auto m = std::make_unique<gk_svc_message>();
  auto reset = [&](gk_svc_type t) {
    std::memset(m.get(), 0, sizeof *m);
    m->type = t;
  };
  Bytes to_service, to_client;
  // Client to service: HELLO, every REQUEST, PING.
  reset(GK_SVC_MSG_HELLO);
  m->body.hello.wants = GK_SVC_WANT_ALL;
  m->body.hello.sides = GK_SVC_SIDES_ALL;
  m->body.hello.has_token = 1;
  for (auto &b : m->body.hello.token) b = static_cast<std::uint8_t>(rng());
  std::strcpy(m->body.hello.client_name, "glovekit stream");
  const Bytes hello = service_wire(*m);
  put_service("hello.packet", 0x00, gk::service_test::packet_of(*m));
  to_service.insert(to_service.end(), hello.begin(), hello.end());
  for (std::uint16_t op = 1; op <= GK_SVC_OP_LAST; ++op) {
    reset(GK_SVC_MSG_REQUEST);
    m->body.request.request_id = op;
    m->body.request.op = op;
    m->body.request.args.side = 1;
    m->body.request.args.segment = 5;
    m->body.request.args.kind = GK_CALIBRATION_POSE;
    m->body.request.args.dof = 3;
    m->body.request.args.lower_rad = -1.0f;
    m->body.request.args.upper_rad = 1.0f;
    m->body.request.args.timeout_ns = 3000000000;
    std::strcpy(m->body.request.args.text, "/tmp/take-1.gkrec");
    m->body.request.args.measurements = GK_BODY_MEASUREMENTS_INIT;
    const Bytes w = service_wire(*m);
    to_service.insert(to_service.end(), w.begin(), w.end());
    if (op == GK_SVC_OP_SET_HAND_GEOMETRY) {
      put_service("request_geometry.packet", 0x02, gk::service_test::packet_of(*m));
    }
  }
  reset(GK_SVC_MSG_PING);
  m->body.ping = {7, 123456789};
  const Bytes ping = service_wire(*m);
  to_service.insert(to_service.end(), ping.begin(), ping.end());
  put_service("to_service.stream", 0x00, to_service);

  // Service to client: WELCOME, FRAME, POSE, LINK_STATE, GAP, EVENT, REPLYs, PONG, BYE.
  reset(GK_SVC_MSG_WELCOME);
  m->body.welcome.client_id = 1;
  m->body.welcome.wants = GK_SVC_WANT_ALL;
  m->body.welcome.sides = GK_SVC_SIDES_ALL;
  std::strcpy(m->body.welcome.service_name, "glovekitd 0.11.0");
  std::strcpy(m->body.welcome.device_uri, "sim://");
  for (int s = 0; s < 2; ++s) {
    m->body.welcome.side[s].present = 1;
    m->body.welcome.side[s].link_state = GK_LINK_STATE_STREAMING;
    m->body.welcome.side[s].glove_info.side = static_cast<gk_side>(s);
    std::strcpy(m->body.welcome.side[s].glove_info.serial, s == 0 ? "GK-L-0001" : "GK-R-0001");
    m->body.welcome.side[s].glove_info.unit_count = 18;
  }
  Bytes w = service_wire(*m);
  put_service("welcome.packet", 0x01, gk::service_test::packet_of(*m));
  to_client.insert(to_client.end(), w.begin(), w.end());
  reset(GK_SVC_MSG_FRAME);
  m->body.frame = gk::service_test::tricky_frame(rng);
  w = service_wire(*m);
  put_service("frame.packet", 0x05, gk::service_test::packet_of(*m));
  to_client.insert(to_client.end(), w.begin(), w.end());
  reset(GK_SVC_MSG_POSE);
  m->body.pose = gk::service_test::tricky_pose(rng);
  w = service_wire(*m);
  put_service("pose.packet", 0x09, gk::service_test::packet_of(*m));
  to_client.insert(to_client.end(), w.begin(), w.end());
  reset(GK_SVC_MSG_LINK_STATE);
  m->body.link_state = {1, GK_LINK_STATE_DISCONNECTED, "serial: device removed", 0};
  w = service_wire(*m);
  to_client.insert(to_client.end(), w.begin(), w.end());
  reset(GK_SVC_MSG_GAP);
  m->body.gap = {0, GK_SVC_STREAM_FRAMES, 40, 40};
  w = service_wire(*m);
  to_client.insert(to_client.end(), w.begin(), w.end());
  reset(GK_SVC_MSG_EVENT);
  m->body.event.kind = GK_SVC_EVENT_CALIBRATION_SAVED;
  m->body.event.client_id = 2;
  std::strcpy(m->body.event.text, "calibration saved by glovekit-viewer");
  w = service_wire(*m);
  to_client.insert(to_client.end(), w.begin(), w.end());
  reset(GK_SVC_MSG_REPLY);
  m->body.reply.request_id = 8;
  m->body.reply.op = GK_SVC_OP_CALIB_FINISH;
  m->body.reply.result = GK_ERROR_CALIBRATION_FAILED;
  std::strcpy(m->body.reply.message, "left index_distal: moved");
  m->body.reply.has_payload = 1;
  m->body.reply.payload.calibration_report.kind = GK_CALIBRATION_POSE;
  std::strcpy(m->body.reply.payload.calibration_report.units[0][8].reason, "moved 4.1 deg/s");
  w = service_wire(*m);
  put_service("reply_report.packet", 0x01, gk::service_test::packet_of(*m));
  to_client.insert(to_client.end(), w.begin(), w.end());
  reset(GK_SVC_MSG_REPLY);
  m->body.reply.request_id = 12;
  m->body.reply.op = GK_SVC_OP_CALIB_INFO;
  m->body.reply.has_payload = 1;
  std::strcpy(m->body.reply.payload.calibration_info.path, "/home/u/.config/glovekit/c.json");
  w = service_wire(*m);
  to_client.insert(to_client.end(), w.begin(), w.end());
  reset(GK_SVC_MSG_PONG);
  m->body.ping = {7, 123456789};
  w = service_wire(*m);
  to_client.insert(to_client.end(), w.begin(), w.end());
  reset(GK_SVC_MSG_BYE);
  m->body.bye.reason = GK_SVC_BYE_SHUTDOWN;
  std::strcpy(m->body.bye.text, "glovekitd stops");
  w = service_wire(*m);
  to_client.insert(to_client.end(), w.begin(), w.end());
  put_service("to_client.stream", 0x01, to_client);

  // Refusals among good frames: a bad CRC, a frame of the wrong direction, a future major, a
  // foreign-major REFUSED, bytes before the first delimiter.
  Bytes mixed{0x13, 0x37};
  mixed.insert(mixed.end(), ping.begin(), ping.end());
  Bytes p = gk::service_test::packet_of(*m);  // the BYE
  const Bytes bad_crc = gk::service_test::frame_reference(p, true);
  mixed.insert(mixed.end(), bad_crc.begin(), bad_crc.end());
  p[0] = 2;
  const Bytes future = gk::service_test::frame_reference(p);
  mixed.insert(mixed.end(), future.begin(), future.end());
  const Bytes refused = gk::service_test::frame_reference(
      {0x02, 0x05, GK_SVC_MSG_REFUSED, 0x07, 0x03, 0x00, 'n', 'o', 0x00, 0xEE});
  mixed.insert(mixed.end(), refused.begin(), refused.end());
  mixed.insert(mixed.end(), hello.begin(), hello.end());
  put_service("refusals.stream", 0x01, mixed);
}

// ---- URIs ----------------------------------------------------------------------------------

void make_uri() {
  const char *uris[] = {
      "sim://?seed=3&motion=default&rate=100&side=both&realtime=0&mode=compact",
      "replay:///home/user/take%201.gkrec?realtime=0&calibration=store",
      "serial:///dev/rfcomm0?baud=115200&side=right",
      "hid://1209:0001/GK-R-0001",
      "hid://",
      "hid://1209:0001/a%20serial%2Fwith%25",
      "feed://?side=left&rate=50",
  };
  int i = 0;
  for (const char *u : uris) put("uri", "uri_" + std::to_string(i++) + ".txt", std::string(u));
}

// ---- CSV -----------------------------------------------------------------------------------

void make_csv() {
  namespace pc = gk::pose_csv;
  std::string pose = std::string(pc::kHeader) + "\n";
  for (int f = 0; f < 3; ++f) {
    for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      pc::SidePose p;
      p.t_s = 0.01 * f;
      p.side = side;
      for (std::size_t j = 0; j < GK_JOINT_COUNT; j += 1 + static_cast<std::size_t>(f)) {
        p.joints[j].present = true;
        p.joints[j].p_body_m = {0.01 * static_cast<double>(j), -0.02, 0.003 * f};
        const double a = 0.1 * static_cast<double>(j);
        p.joints[j].q_body_from_joint = {std::cos(a), std::sin(a), 0, 0};
      }
      pc::append_rows(pose, p);
    }
  }
  put("csv", "pose.csv", pose);

  std::string raw = std::string(gk::raw_imu_csv::kHeader) + "\n";
  for (int f = 0; f < 2; ++f) {
    for (const char *side : {"left", "right"}) {
      for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
        char row[256];
        std::snprintf(row, sizeof row,
                      "%.6f,%s,%s,0.001,-0.002,0.003,0.1,0.2,9.80665,20.5,-3.25,40\n", 0.01 * f,
                      side, gk_segment_name(static_cast<gk_segment>(u)));
        raw += row;
      }
    }
  }
  put("csv", "raw_imu.csv", raw);

  put("csv", "broad_imu.csv",
      std::string("t_s,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,"
                  "mag_x_uT,mag_y_uT,mag_z_uT,ref_qw,ref_qx,ref_qy,ref_qz,movement\n"
                  "0.0,0.01,0.02,0.03,0.1,0.2,9.8,20,-3,40,1,0,0,0,0\n"
                  "0.01,0.01,0.02,0.03,0.1,0.2,9.8,20,-3,40,nan,nan,nan,nan,1\n"
                  "0.02,-inf,0.02,0.03,0.1,0.2,9.8,20,-3,40,1,0,0,0,1\n"));
  put("csv", "broad_imu_minimal.csv",
      std::string("acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,t_s,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s\n"
                  "0.1,0.2,9.8,0,0,0,0\n"));
}

}  // namespace

// The fuzz input layout of fuzz_service_ring.cpp: the head's start (u64), how far the writer
// went (x 256 bytes), reserve past head (x 8), then the data from the reader's position: here two
// records a real writer wrote (a FRAME and a POSE), then zeros.
void make_service_ring() {
  constexpr std::uint32_t kData = GK_SVC_RING_MIN_DATA;
  std::vector<std::uint8_t> mem(gk_svc_ring_size(kData));
  gk_svc_ring_writer w{};
  gk_svc_ring_init(&w, mem.data(), mem.size(), kData);
  gk_frame f = GK_FRAME_INIT;
  f.side = GK_SIDE_RIGHT;
  f.index = 42;
  Bytes wire(GK_SVC_MAX_FRAME_BYTES);
  std::size_t n = 0;
  gk_svc_encode_frame(wire.data(), wire.size(), &n, &f);
  gk_svc_ring_write(&w, 1, GK_SVC_STREAM_FRAMES, 42, wire.data(), n);
  gk_hand_pose pose = GK_HAND_POSE_INIT;
  pose.side = GK_SIDE_RIGHT;
  pose.index = 42;
  gk_svc_encode_pose(wire.data(), wire.size(), &n, &pose);
  gk_svc_ring_write(&w, 1, GK_SVC_STREAM_POSES, 42, wire.data(), n);
  Bytes in(8, 0);
  in.push_back(static_cast<std::uint8_t>((w.head + 255) / 256));
  in.push_back(0);
  const std::uint8_t *data = mem.data() + GK_SVC_RING_HEADER_BYTES;
  in.insert(in.end(), data, data + w.head + 64);
  put("service_ring", "frame_and_pose.ring", in);
  in[9] = 200;  // a write in flight beyond them
  put("service_ring", "in_flight.ring", in);
  in[9] = 0;
  const std::uint64_t near_end = kData - 100;  // the records wrap past the end of the data
  for (int i = 0; i < 8; ++i)
    in[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(near_end >> (8 * i));
  put("service_ring", "wrapped.ring", in);
}

int main(int argc, char **argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s SOURCE_DIR\n", argv[0]);
    return 2;
  }
  g_root = argv[1];
  check(gk_init(nullptr), "gk_init");
  make_gkrec();
  make_gkfw();
  make_calib_blob();
  make_hid();
  make_uri();
  make_csv();
  make_service();
  make_service_ring();
  gk_shutdown();
  return 0;
}
