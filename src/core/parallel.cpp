#include "core/parallel.h"

#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <memory>
#include <mutex>

namespace inkpass {
namespace {
std::mutex g_control_mutex;
std::unique_ptr<tbb::global_control> g_control;
int g_threads = 0;
}  // namespace

void set_thread_count(int threads) {
  std::lock_guard lock(g_control_mutex);
  g_control.reset();
  g_threads = std::max(threads, 0);
  if (g_threads > 0) {
    g_control = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                      size_t(g_threads));
  }
}

int thread_count() {
  std::lock_guard lock(g_control_mutex);
  if (g_threads > 0) return g_threads;
  return std::max(1, tbb::info::default_concurrency());
}

int requested_thread_count() {
  std::lock_guard lock(g_control_mutex);
  return g_threads;
}

void parallel_rows(int begin, int end, int rows_per_task,
                   const std::function<void(int y0, int y1)>& body) {
  if (end <= begin) return;
  const int grain = std::max(rows_per_task, 1);
  const int strips = (end - begin + grain - 1) / grain;
  // Fixed strips (simple_partitioner on a strip index): the split is the same for any
  // thread count, so per-strip state (scratch rows, RNG streams) is reproducible.
  tbb::parallel_for(
      tbb::blocked_range<int>(0, strips, 1),
      [&](const tbb::blocked_range<int>& r) {
        for (int s = r.begin(); s != r.end(); ++s) {
          const int y0 = begin + s * grain;
          body(y0, std::min(end, y0 + grain));
        }
      },
      tbb::simple_partitioner());
}

}  // namespace inkpass
