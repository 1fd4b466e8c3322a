// Sizes as --memory-limit (and the farm's memory request) reads and prints them.
#include "core/byte_size.h"

#include <gtest/gtest.h>
#include <unistd.h>

namespace inkpass {
namespace {

TEST(ByteSize, EverySpellingOfAUnitIsAPowerOf1024) {
  const size_t gib = size_t(1) << 30;
  EXPECT_EQ(parse_byte_size("4G"), 4 * gib);
  EXPECT_EQ(parse_byte_size("4096M"), 4 * gib);
  EXPECT_EQ(parse_byte_size("4.5GiB"), 4 * gib + gib / 2);
  EXPECT_EQ(parse_byte_size("7g"), 7 * gib);
  EXPECT_EQ(parse_byte_size("2t"), 2048 * gib);
  EXPECT_EQ(parse_byte_size("12kib"), 12 * 1024u);
  EXPECT_EQ(parse_byte_size("4294967296"), 4 * gib);
  EXPECT_EQ(parse_byte_size("100B"), 100u);
  EXPECT_EQ(parse_byte_size("0"), 0u);
}

TEST(ByteSize, AnythingElseIsNotASize) {
  for (const char* bad : {"", "6X", "-1G", "G", "nan", "inf", "1e30G", "4GB", "4 G", "4GiBs"})
    EXPECT_EQ(parse_byte_size(bad), std::nullopt) << bad;
}

TEST(ByteSize, DescribedInTheLargestUnitBelowTheValue) {
  EXPECT_EQ(describe_bytes(100), "100 B");
  EXPECT_EQ(describe_bytes(12 * 1024), "12 KiB");
  EXPECT_EQ(describe_bytes(512u << 20), "512 MiB");
  EXPECT_EQ(describe_bytes((size_t(9) << 30) / 2), "4.5 GiB");
  EXPECT_EQ(describe_bytes(size_t(3) << 40), "3.0 TiB");
}

TEST(ByteSize, TheMemoryAvailableIsAtMostThePhysicalMemory) {
  const size_t available = memory_available_to_process();
  EXPECT_GT(available, size_t(64) << 20);
  EXPECT_LE(available, size_t(sysconf(_SC_PHYS_PAGES)) * size_t(sysconf(_SC_PAGESIZE)));
}

}  // namespace
}  // namespace inkpass
