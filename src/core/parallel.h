#pragma once
// Thread control and the strip-parallel loop. TBB owns every thread inkpass uses; kernels
// see only [y0, y1) row ranges and never know how many threads run them (the Halide split
// between algorithm and schedule).

#include <functional>

namespace inkpass {

// Limits TBB to `threads` workers for the rest of the process (0 = all cores). Honoured by
// every parallel loop in inkpass, including OpenEXR's decode threads via io's settings.
void set_thread_count(int threads);
// The limit in force: the value given to set_thread_count, or the core count.
int thread_count();
// The value given to set_thread_count (0: none, all cores): for a farm task's CPU request.
int requested_thread_count();

// Rows per task when a caller has no better figure. Design.md: strips of 16-32 rows are
// the CPU schedule that usually wins; re-measure when kernels exist.
inline constexpr int kDefaultRowsPerTask = 32;

// Calls body(y0, y1) on disjoint strips covering [begin, end), in parallel. Strip bounds
// depend only on (begin, end, rows_per_task), never on the thread count, so any kernel
// that is a pure function of its strip gives identical output for any --threads.
void parallel_rows(int begin, int end, int rows_per_task,
                   const std::function<void(int y0, int y1)>& body);

}  // namespace inkpass
