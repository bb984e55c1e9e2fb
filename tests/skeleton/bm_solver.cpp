// SPDX-License-Identifier: Apache-2.0
// Benchmarks of the skeleton solve (both sides) and of the whole per-frame pipeline: decode two raw
// frames with the protocol decoder, convert 36 units' counts, 36 QEKF updates, 2 solves. The
// filters are fusion::Qekf<float>, as the engine (sdk/src/device/device.cpp) runs them, so the
// figure is the engine's per-frame cost; the solver works in double.
#include <benchmark/benchmark.h>

#include <array>
#include <memory>
#include <vector>

#include "calibration/sensor_model.hpp"
#include "fusion/qekf_batch.hpp"
#include "protocol/gk_protocol.h"
#include "sim/sim_stream.hpp"
#include "skeleton/solver.hpp"

namespace {

using namespace gk::skeleton;

// The simulator of every benchmark here: 60 s of the default motion (default sensor errors),
// as fast as it computes.
gk::sim::SimConfig bench_sim_config() {
  gk::sim::SimConfig c;
  c.motion_duration_s = 60.0;
  c.realtime = false;
  return c;
}

struct Inputs {
  std::vector<std::array<SolverInput, 2>> frames;
};

// Ground-truth orientations of both gloves over 10 s of the default motion, 100 Hz. Every frame
// has a new t_ns and every unit is flagged heading_disturbed every third frame, so the heading-
// offset path (SolverState::heading_offset_rad) is part of the figure.
const Inputs &truth_inputs() {
  static const Inputs inputs = [] {
    Inputs in;
    const gk::sim::SimConfig c = bench_sim_config();
    std::array<std::unique_ptr<gk::sim::GloveSim>, 2> sims = {
        std::make_unique<gk::sim::GloveSim>(c, Side::Left),
        std::make_unique<gk::sim::GloveSim>(c, Side::Right)};
    auto frame = std::make_unique<gk::sim::SideFrame>();
    for (int i = 0; i < 1000; ++i) {
      std::array<SolverInput, 2> f;
      for (std::size_t side = 0; side < 2; ++side) {
        sims[side]->truth_at(10.0 + 0.01 * i, *frame);
        for (std::size_t s = 0; s < kSegmentCount; ++s) {
          f[side].q_world_from_imu[s] = frame->units[s].q_world_from_imu;
          f[side].valid[s] = true;
          f[side].heading_disturbed[s] = i % 3 == 0;
          f[side].t_ns = 10'000'000'000 + 10'000'000 * static_cast<std::int64_t>(i);
        }
      }
      in.frames.push_back(f);
    }
    return in;
  }();
  return inputs;
}

void BM_SkeletonSolveBothSides(benchmark::State &state) {
  const Inputs &in = truth_inputs();
  Solver left(Model::build(Side::Left));
  Solver right(Model::build(Side::Right));
  auto out = std::make_unique<std::array<SolveResult, 2>>();
  std::size_t i = 0;
  for (auto _ : state) {
    const auto &f = in.frames[i++ % in.frames.size()];
    left.solve(f[0], (*out)[0]);
    right.solve(f[1], (*out)[1]);
    benchmark::DoNotOptimize((*out)[1].pose.p_body_joint_m[10]);
  }
}
BENCHMARK(BM_SkeletonSolveBothSides);

// The conversion of a factory-fresh glove (nominal datasheet scales), as the benchmarks decode.
gk::calibration::UnitConversion nominal_conversion() {
  gk::calibration::SensorRanges ranges;
  return gk::calibration::UnitConversion::from(gk::calibration::nominal_calibration(ranges));
}

// Decodes one frame's wire bytes and converts its units' counts to SI, as the engine does before
// its filters. Returns false when the bytes held no raw-samples packet.
bool decode_convert(gk_proto_decoder &decoder, const std::vector<std::uint8_t> &bytes,
                    gk_proto_packet &packet, const gk::calibration::UnitConversion &conv,
                    std::array<gk::calibration::UnitSample, kSegmentCount> &samples) {
  const std::uint8_t *p = bytes.data();
  std::size_t left = bytes.size();
  bool got = false;
  while (gk_proto_decoder_next(&decoder, &p, &left, &packet)) {
    if (packet.type != GK_PROTO_PKT_RAW_SAMPLES) continue;
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      const gk_proto_raw_unit &u = packet.body.raw.units[s];
      gk::calibration::RawUnitSample raw;
      for (std::size_t a = 0; a < 3; ++a) {
        raw.accel[a] = u.accel_lsb[a];
        raw.gyro[a] = u.gyro_lsb[a];
        raw.mag[a] = u.mag_lsb[a];
      }
      gk::calibration::convert_unit(raw, conv, samples[s]);
    }
    got = true;
  }
  return got;
}

struct RecordedFrames {
  std::array<std::vector<std::vector<std::uint8_t>>, 2> bytes;  // wire bytes per side and frame
  std::array<std::vector<SolverInput>, 2> fused;                // the filters' output per frame
};

const RecordedFrames &recorded_frames() {
  static const RecordedFrames rec = [] {
    RecordedFrames r;
    const gk::sim::SimConfig c = bench_sim_config();
    std::array<std::unique_ptr<gk::sim::SimGlove>, 2> gloves = {
        std::make_unique<gk::sim::SimGlove>(c, Side::Left),
        std::make_unique<gk::sim::SimGlove>(c, Side::Right)};
    auto frame = std::make_unique<gk::sim::SideFrame>();
    std::vector<std::uint8_t> buf(gk::sim::kMaxFrameBytes);
    const gk::calibration::UnitConversion conv = nominal_conversion();
    gk_proto_decoder decoder;
    auto packet = std::make_unique<gk_proto_packet>();
    auto samples = std::make_unique<std::array<gk::calibration::UnitSample, kSegmentCount>>();
    for (std::size_t side = 0; side < 2; ++side) {
      gk_proto_decoder_init(&decoder);
      std::vector<gk::fusion::Qekf<float>> filters(kSegmentCount);
      for (int i = 0; i < 1000; ++i) {
        const std::size_t n = gloves[side]->encode_next_frame(*frame, buf);
        r.bytes[side].emplace_back(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
        SolverInput in;
        in.t_ns = 10'000'000 * static_cast<std::int64_t>(i);
        if (decode_convert(decoder, r.bytes[side].back(), *packet, conv, *samples)) {
          for (std::size_t s = 0; s < kSegmentCount; ++s) {
            const gk::calibration::UnitSample &si = (*samples)[s];
            const auto o =
                filters[s].update(si.gyro_rad_s.cast<float>(), si.accel_m_s2.cast<float>(),
                                  si.mag_uT.cast<float>(), 0.01f);
            in.q_world_from_imu[s] = o.q_enu_from_imu.cast<double>();
            in.heading_disturbed[s] = (o.status & gk::fusion::kStatusMagDisturbed) != 0;
            in.valid[s] = o.valid;
          }
        }
        r.fused[side].push_back(in);
      }
    }
    return r;
  }();
  return rec;
}

// The frame loop of BM_PipelineFrameNoFilter and BM_PipelineFrame: per iteration the next
// recorded frame of each side decoded and converted, @p orient(side, frame, samples, in) filling
// the solver's orientations, and the two solves. The two benchmarks differ only in @p orient.
template <typename Orient>
void run_frames(benchmark::State &state, Orient orient) {
  const RecordedFrames &rec = recorded_frames();
  const gk::calibration::UnitConversion conv = nominal_conversion();
  std::array<Solver, 2> solvers = {Solver(Model::build(Side::Left)),
                                   Solver(Model::build(Side::Right))};
  auto out = std::make_unique<std::array<SolveResult, 2>>();
  auto decoders = std::make_unique<std::array<gk_proto_decoder, 2>>();
  for (auto &d : *decoders) gk_proto_decoder_init(&d);
  auto packet = std::make_unique<gk_proto_packet>();
  auto samples = std::make_unique<std::array<gk::calibration::UnitSample, kSegmentCount>>();
  SolverInput in;
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i % 1000;
    in.t_ns = 10'000'000 * static_cast<std::int64_t>(i++);  // 100 Hz
    for (std::size_t side = 0; side < 2; ++side) {
      if (!decode_convert((*decoders)[side], rec.bytes[side][k], *packet, conv, *samples)) continue;
      orient(side, k, *samples, in);
      solvers[side].solve(in, (*out)[side]);
    }
    benchmark::DoNotOptimize((*out)[1].pose.p_body_joint_m[10]);
  }
}

// The frame of BM_PipelineFrame without its 36 filter updates: the same wire bytes decoded, the
// same 36 conversions, and the orientations the filters gave for those frames (recorded once, in
// the setup, by one Qekf<float> per unit, which the batch agrees with to float rounding) solved.
// What BM_PipelineFrame costs beyond this is the filters'; this is the part of the frame that does
// not shrink when the filters do (docs/joint-angles.md "Cost of a solve").
void BM_PipelineFrameNoFilter(benchmark::State &state) {
  const RecordedFrames &rec = recorded_frames();
  run_frames(state, [&rec](std::size_t side, std::size_t k,
                           std::array<gk::calibration::UnitSample, kSegmentCount> &samples,
                           SolverInput &in) {
    // The samples a filter would take: kept, so that the conversions are not optimised away.
    benchmark::DoNotOptimize(samples.data());
    benchmark::ClobberMemory();
    const SolverInput &fused = rec.fused[side][k];
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      in.q_world_from_imu[s] = fused.q_world_from_imu[s];
      in.heading_disturbed[s] = fused.heading_disturbed[s];
      in.valid[s] = fused.valid[s];
    }
  });
}
BENCHMARK(BM_PipelineFrameNoFilter);

// The whole frame: BM_PipelineFrameNoFilter's wire bytes decoded and converted, each glove's 18
// filters as one batch update, as the engine runs them (device/unit_filters.hpp,
// fusion/qekf_batch.hpp), and the two solves.
void BM_PipelineFrame(benchmark::State &state) {
  std::array<gk::fusion::QekfBatch, 2> filters = {gk::fusion::QekfBatch(kSegmentCount),
                                                  gk::fusion::QekfBatch(kSegmentCount)};
  std::array<gk::fusion::QekfBatchSample, kSegmentCount> batch_in{};
  std::array<gk::fusion::QekfOutput<float>, kSegmentCount> fused{};
  run_frames(state,
             [&](std::size_t side, std::size_t,
                 std::array<gk::calibration::UnitSample, kSegmentCount> &samples, SolverInput &in) {
               for (std::size_t s = 0; s < kSegmentCount; ++s) {
                 batch_in[s].gyro_rad_s = samples[s].gyro_rad_s.cast<float>();
                 batch_in[s].accel_m_s2 = samples[s].accel_m_s2.cast<float>();
                 batch_in[s].mag_uT = samples[s].mag_uT.cast<float>();
                 batch_in[s].has_mag = true;
               }
               filters[side].update(batch_in.data(), 0.01f, fused.data());
               for (std::size_t s = 0; s < kSegmentCount; ++s) {
                 in.q_world_from_imu[s] = fused[s].q_enu_from_imu.cast<double>();
                 in.heading_disturbed[s] = (fused[s].status & gk::fusion::kStatusMagDisturbed) != 0;
                 in.valid[s] = fused[s].valid;
               }
             });
}
BENCHMARK(BM_PipelineFrame);

// The decode and conversion of BM_PipelineFrameNoFilter alone: two frames of wire bytes to 36
// units' SI samples.
void BM_DecodeConvertFrame(benchmark::State &state) {
  const RecordedFrames &rec = recorded_frames();
  const gk::calibration::UnitConversion conv = nominal_conversion();
  auto decoders = std::make_unique<std::array<gk_proto_decoder, 2>>();
  for (auto &d : *decoders) gk_proto_decoder_init(&d);
  auto packet = std::make_unique<gk_proto_packet>();
  auto samples = std::make_unique<std::array<gk::calibration::UnitSample, kSegmentCount>>();
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ % 1000;
    for (std::size_t side = 0; side < 2; ++side) {
      decode_convert((*decoders)[side], rec.bytes[side][k], *packet, conv, *samples);
      benchmark::DoNotOptimize(samples->data());
      benchmark::ClobberMemory();
    }
  }
}
BENCHMARK(BM_DecodeConvertFrame);

}  // namespace
