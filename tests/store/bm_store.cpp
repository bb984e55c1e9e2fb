// SPDX-License-Identifier: Apache-2.0
// Benchmarks of the calibration store: encoding and strict decoding of a full record (18 units
// and the pose calibration), and a whole load from disk. A save is dominated by fsync and so by
// the disk, not by our code; it is measured too, as information.
#include <benchmark/benchmark.h>

#include "store/calibration_store.hpp"
#include "store/test_records.hpp"

namespace {

using gk::store::CalibrationRecord;

CalibrationRecord full_record() {
  CalibrationRecord r = gk::store::test::make_record(2);  // even seed: with pose
  const CalibrationRecord other = gk::store::test::make_record(3);
  for (int i = 0; i < gk::skeleton::kSegmentCount; ++i) {
    if (!r.units[i]) r.units[i] = other.units[i] ? other.units[i] : r.units[(i + 1) % 18];
  }
  return r;
}

void BM_StoreEncodeJson(benchmark::State &state) {
  const CalibrationRecord r = full_record();
  std::size_t bytes = 0;
  for (auto _ : state) {
    const std::string text = gk::store::encode_calibration_json(r);
    bytes = text.size();
    benchmark::DoNotOptimize(text.data());
  }
  state.counters["file_bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_StoreEncodeJson);

void BM_StoreDecodeJson(benchmark::State &state) {
  const std::string text = gk::store::encode_calibration_json(full_record());
  for (auto _ : state) {
    const gk::store::DecodeResult d = gk::store::decode_calibration_json(text, "bench.json");
    if (!d.ok()) state.SkipWithError(d.error->message.c_str());
    benchmark::DoNotOptimize(d.record->hardware_id);
  }
}
BENCHMARK(BM_StoreDecodeJson);

void BM_StoreLoad(benchmark::State &state) {
  const gk::store::test::ScratchDir dir;
  const gk::store::CalibrationStore store(dir.path());
  const CalibrationRecord r = full_record();
  if (auto e = store.save(r)) state.SkipWithError(e->message.c_str());
  for (auto _ : state) {
    const gk::store::LoadResult l = store.load(r.serial, r.side);
    if (!l.ok()) state.SkipWithError(l.error->message.c_str());
    benchmark::DoNotOptimize(l.record->hardware_id);
  }
}
BENCHMARK(BM_StoreLoad);

void BM_StoreSave(benchmark::State &state) {
  const gk::store::test::ScratchDir dir;
  const gk::store::CalibrationStore store(dir.path());
  const CalibrationRecord r = full_record();
  for (auto _ : state) {
    if (auto e = store.save(r)) state.SkipWithError(e->message.c_str());
  }
}
BENCHMARK(BM_StoreSave)->Unit(benchmark::kMillisecond)->Iterations(20);

}  // namespace
