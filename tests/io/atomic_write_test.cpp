// Atomic writes: a write that fails half way leaves neither the final file nor a temporary.

#include <gtest/gtest.h>

#include <stdexcept>

#include "core/diagnostics.h"
#include "io/atomic_file.h"
#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

struct InjectedFault : std::runtime_error {
  InjectedFault() : std::runtime_error("injected fault") {}
};

class AtomicWrite : public ::testing::TestWithParam<std::string> {};

TEST_P(AtomicWrite, FailureHalfWayLeavesNothing) {
  test::ScratchDir dir;
  const std::string path = dir.file("frame.0001." + GetParam());
  const Image image = test::make_gradient_image(64, 300, {"R", "G", "B", "A"});
  io::WriteOptions options;
  int calls = 0;
  options.on_progress = [&](int rows_done, int rows_total) {
    ++calls;
    if (rows_done * 2 >= rows_total) throw InjectedFault();
  };
  EXPECT_THROW(io::write_image(image, path, options), InjectedFault);
  EXPECT_GE(calls, 2) << "the fault should come after some rows were written";
  EXPECT_EQ(dir.entries(), std::vector<std::string>{}) << "no final file and no temp litter";
}

TEST_P(AtomicWrite, FailureKeepsThePreviousFileIntact) {
  test::ScratchDir dir;
  const std::string path = dir.file("keep." + GetParam());
  io::write_image(test::make_gradient_image(16, 16, {"R", "G", "B"}), path);
  const std::string before = test::read_bytes(path);
  io::WriteOptions options;
  options.on_progress = [](int, int) { throw InjectedFault(); };
  EXPECT_THROW(io::write_image(test::make_gradient_image(64, 200, {"R", "G", "B"}), path, options),
               InjectedFault);
  EXPECT_EQ(test::read_bytes(path), before);
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"keep." + GetParam()});
}

TEST_P(AtomicWrite, SuccessLeavesOnlyTheFinalFile) {
  test::ScratchDir dir;
  io::write_image(test::make_gradient_image(16, 16, {"R", "G", "B"}), dir.file("ok." + GetParam()));
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"ok." + GetParam()});
}

INSTANTIATE_TEST_SUITE_P(Formats, AtomicWrite, ::testing::Values("exr", "png", "tif", "jpg"));

TEST(AtomicOutput, TemporaryIsHiddenBesideTheTargetAndKeepsTheExtension) {
  test::ScratchDir dir;
  io::AtomicOutput out(dir.path() / "shot.0001.exr");
  EXPECT_EQ(out.temp_path().parent_path(), dir.path());
  EXPECT_EQ(out.temp_path().extension(), ".exr");
  EXPECT_EQ(out.temp_path().filename().string().front(), '.');
}

TEST(AtomicOutput, MissingFolderIsAClearError) {
  test::ScratchDir dir;
  try {
    io::write_image(test::make_gradient_image(2, 2, {"R"}), dir.file("no/such/folder/x.exr"));
    FAIL();
  } catch (const Failure& f) {
    EXPECT_EQ(f.diagnostic().code, "write-failed");
    EXPECT_NE(std::string(f.what()).find("does not exist"), std::string::npos) << f.what();
  }
}

TEST(AtomicOutput, WriterErrorLeavesNothing) {
  test::ScratchDir dir;
  // Five channels cannot go into a PNG: the writer refuses before any pixel.
  EXPECT_THROW(io::write_image(test::make_gradient_image(4, 4, {"a", "b", "c", "d", "e"}),
                               dir.file("five.png")),
               Failure);
  EXPECT_TRUE(dir.entries().empty());
}

TEST(AtomicOutput, SignalCleanupRemovesLiveTemporaries) {
  test::ScratchDir dir;
  io::AtomicOutput out(dir.path() / "x.exr");
  test::write_bytes(out.temp_path().string(), "partial");
  io::remove_pending_outputs_signal_safe();
  EXPECT_TRUE(dir.entries().empty());
}

}  // namespace
}  // namespace inkpass
