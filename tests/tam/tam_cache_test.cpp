// The TAM cache: one generation per parameter set and process, shared across threads, and the
// optional disk cache that later processes read (ignoring files that do not match).

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <thread>

#include "support/test_support.h"
#include "tam/tam.h"

namespace inkpass::tam {
namespace {

TamParams tiny(std::uint64_t seed) {
  TamParams p;
  p.tones = 3;
  p.sizes = {16, 32};
  p.width_px = 1.0;
  p.candidates = 16;
  p.seed = seed;
  return p;
}

bool same_pixels(const Tam& a, const Tam& b) {
  for (int t = 0; t < a.tones(); ++t)
    for (int l = 0; l < a.levels(); ++l)
      for (int y = 0; y < a.size(l); ++y)
        if (std::memcmp(a.images[size_t(t)][size_t(l)].row(y),
                        b.images[size_t(t)][size_t(l)].row(y),
                        sizeof(float) * size_t(a.size(l))) != 0)
          return false;
  return true;
}

TEST(TamCache, OneTamPerParameterSet) {
  clear_tam_memory_cache();
  const auto a = cached_tam(tiny(1));
  const auto b = cached_tam(tiny(1));
  const auto c = cached_tam(tiny(2));
  EXPECT_EQ(a.get(), b.get());
  EXPECT_NE(a.get(), c.get());
  EXPECT_TRUE(same_pixels(*a, generate_tam(tiny(1))));
}

TEST(TamCache, ConcurrentCallersShareOneGeneration) {
  clear_tam_memory_cache();
  std::vector<std::shared_ptr<const Tam>> got(4);
  std::vector<std::thread> threads;
  for (size_t i = 0; i < got.size(); ++i)
    threads.emplace_back([&got, i] { got[i] = cached_tam(tiny(3)); });
  for (auto& t : threads) t.join();
  for (const auto& g : got) EXPECT_EQ(g.get(), got[0].get());
}

TEST(TamCache, DiskCacheIsReadBackAndCheckedAgainstItsParameters) {
  test::ScratchDir dir;
  clear_tam_memory_cache();
  set_tam_disk_cache(dir.path());
  const auto first = cached_tam(tiny(4));
  ASSERT_EQ(dir.entries().size(), 1u);
  const std::string file = dir.file(dir.entries()[0]);
  clear_tam_memory_cache();
  const auto loaded = cached_tam(tiny(4));
  EXPECT_NE(loaded.get(), first.get());  // not the same object: read from the file
  EXPECT_TRUE(same_pixels(*loaded, *first));
  EXPECT_EQ(loaded->strokes.size(), first->strokes.size());
  EXPECT_EQ(loaded->measured_tone, first->measured_tone);

  // A file cut short is ignored (and replaced by a fresh one).
  const std::string bytes = test::read_bytes(file);
  test::write_bytes(file, bytes.substr(0, bytes.size() / 2));
  clear_tam_memory_cache();
  const auto regenerated = cached_tam(tiny(4));
  EXPECT_TRUE(same_pixels(*regenerated, *first));
  EXPECT_EQ(test::read_bytes(file), bytes);

  set_tam_disk_cache({});
  clear_tam_memory_cache();
}

}  // namespace
}  // namespace inkpass::tam
