// SPDX-License-Identifier: Apache-2.0
// gk_bench: every benchmark of the project in one program (docs/benchmarks.md).
#include <benchmark/benchmark.h>

#include <glovekit/glovekit.h>

namespace {

// The C boundary's own cost: a call that crosses it and returns a static string.
void BM_CapiResultString(benchmark::State &state) {
  for (auto _ : state) {
    benchmark::DoNotOptimize(gk_result_string(GK_ERROR_TIMEOUT));
  }
}
BENCHMARK(BM_CapiResultString);

}  // namespace

BENCHMARK_MAIN();
