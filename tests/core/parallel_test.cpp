#include "core/parallel.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace inkpass {
namespace {

// Every strip the loop ran, sorted; a strip run twice appears twice (a set would hide it).
std::vector<std::pair<int, int>> strips_for(int threads, int begin, int end, int rows) {
  set_thread_count(threads);
  std::mutex m;
  std::vector<std::pair<int, int>> strips;
  parallel_rows(begin, end, rows, [&](int y0, int y1) {
    std::lock_guard lock(m);
    strips.push_back({y0, y1});
  });
  set_thread_count(0);
  std::sort(strips.begin(), strips.end());
  return strips;
}

TEST(ParallelRows, StripsCoverTheRangeOnceAndDoNotDependOnThreads) {
  const auto one = strips_for(1, 3, 1083, 32);
  const auto two = strips_for(2, 3, 1083, 32);
  EXPECT_EQ(one, two);
  int expect = 3;
  for (const auto& [y0, y1] : one) {
    EXPECT_EQ(y0, expect);
    EXPECT_LE(y1 - y0, 32);
    expect = y1;
  }
  EXPECT_EQ(expect, 1083);
}

TEST(ParallelRows, EmptyRangeCallsNothing) {
  std::atomic<int> calls{0};
  parallel_rows(5, 5, 8, [&](int, int) { ++calls; });
  parallel_rows(5, 2, 8, [&](int, int) { ++calls; });
  EXPECT_EQ(calls.load(), 0);
}

TEST(ThreadCount, IsHonoured) {
  set_thread_count(1);
  EXPECT_EQ(thread_count(), 1);
  std::atomic<int> live{0}, peak{0};
  parallel_rows(0, 64, 1, [&](int, int) {
    const int now = ++live;
    int p = peak.load();
    while (now > p && !peak.compare_exchange_weak(p, now)) {
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
    --live;
  });
  EXPECT_EQ(peak.load(), 1);
  set_thread_count(0);
  EXPECT_GE(thread_count(), 1);
}

}  // namespace
}  // namespace inkpass
