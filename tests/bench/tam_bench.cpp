// Generation time of the default TAM (6 tones, 32..256 px, 100 candidates per step; Praun
// 2001 §4 with the pyramid fitness, src/tam/generate.cpp) on 1 and 2 threads, and of the
// paper's variant without the pyramid, in one run. Reports strokes placed per second.
// Run: build/release/tests/bench/inkpass_tam_bench --benchmark_repetitions=3

#include <benchmark/benchmark.h>

#include "core/parallel.h"
#include "tam/tam.h"

namespace {

void run(benchmark::State& state, const inkpass::tam::TamParams& params) {
  inkpass::set_thread_count(int(state.range(0)));
  size_t strokes = 0;
  for (auto _ : state) {
    const auto tam = inkpass::tam::generate_tam(params);
    strokes += tam.strokes.size();
    benchmark::DoNotOptimize(tam.images.data());
  }
  state.SetItemsProcessed(int64_t(strokes));
  inkpass::set_thread_count(0);
}

void BM_DefaultTam(benchmark::State& state) {
  run(state, {});
}

void BM_DefaultTamWithoutPyramid(benchmark::State& state) {
  inkpass::tam::TamParams params;
  params.pyramid = false;
  run(state, params);
}

void BM_DefaultTamFineFirst(benchmark::State& state) {
  inkpass::tam::TamParams params;
  params.order = inkpass::tam::GenerationOrder::fine_first;
  run(state, params);
}

BENCHMARK(BM_DefaultTam)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_DefaultTamWithoutPyramid)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_DefaultTamFineFirst)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
