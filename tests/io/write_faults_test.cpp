// Writes that fail in the kernel, not in a test hook (issue 18, "a frame that says Saved must
// be whole"): a file-size limit (EFBIG on every write past it), a real full disk on a small
// tmpfs, and processes killed with SIGKILL part-way. Each leaves no file under a final name
// that is not complete, says which file and frame failed, and leaves no temporary behind.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "io/atomic_file.h"
#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass {
namespace {
namespace fs = std::filesystem;
using test::run_inkpass;

bool is_temporary(const std::string& name) {
  return name.find(".inkpass-") != std::string::npos;
}

// A gradient with noise, so that no format compresses it below the file-size limits here.
Image noisy_image(int size, uint32_t seed) {
  Image image = test::make_gradient_image(size, size, {"R", "G", "B", "A"});
  std::mt19937 noise{seed};
  for (auto& c : image.channels())
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x)
        c.plane.at(x, y) += std::uniform_real_distribution(0.0f, 1.0f)(noise);
  return image;
}

// A 12-frame graph of noisy `size` x `size` frames, written as PNG without compression
// (every frame the same byte count) into `out_folder`.
void write_batch(const test::ScratchDir& dir, int size, const std::string& out_folder) {
  fs::create_directories(dir.path() / "in");
  for (int f = 1; f <= 12; ++f) {
    const Image image = noisy_image(size, uint32_t(f));
    char name[32];
    std::snprintf(name, sizeof name, "in/shot.%04d.exr", f);
    io::write_image(image, dir.file(name));
  }
  std::ofstream(dir.file("g.jsonc"))
      << R"({"format": "inkpass-graph", "version": 1, "frames": "1-12", "nodes": {
    "r": {"type": "Read", "params": {"path": "in/shot.####.exr"}},
    "out": {"type": "Write", "inputs": {"image": "r"},
            "params": {"path": ")"
      << out_folder << R"(/comp.####.png", "png_compression": 0}}}})";
}

std::string frame_file(const fs::path& folder, int frame) {
  char name[32];
  std::snprintf(name, sizeof name, "comp.%04d.png", frame);
  return (folder / name).string();
}

// The batch run undisturbed into ref/: the bytes every faulted or killed run must end with.
void write_reference(const test::ScratchDir& dir) {
  ASSERT_EQ(run_inkpass(
                {"comp", dir.file("g.jsonc"), "--set", "out.path=" + dir.file("ref/comp.####.png")})
                .exit_code,
            0);
}

// Every frame of the batch in `folder` is the reference's, and no temporary is left there.
void expect_whole_batch(const test::ScratchDir& dir, const std::string& folder) {
  for (int f = 1; f <= 12; ++f)
    EXPECT_EQ(test::read_bytes(frame_file(dir.path() / folder, f)),
              test::read_bytes(frame_file(dir.path() / "ref", f)))
        << f;
  for (const auto& e : fs::directory_iterator(dir.path() / folder))
    EXPECT_FALSE(is_temporary(e.path().filename().string())) << e.path();
}

class FileSizeLimit : public ::testing::TestWithParam<std::string> {};

TEST_P(FileSizeLimit, ConvertFailsNamingTheFileAndLeavesNothing) {
  test::ScratchDir dir;
  io::write_image(noisy_image(128, 1), dir.file("in.exr"));
  const std::string out = dir.file("out." + GetParam());
  auto r = run_inkpass({"convert", dir.file("in.exr"), out}, {.file_size_bytes = 4096});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find(out + ": error[write-failed]"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("File too large"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("Saved:"), std::string::npos) << r.out;
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"in.exr"}) << "no output, no temporary";
}

INSTANTIATE_TEST_SUITE_P(Formats, FileSizeLimit, ::testing::Values("exr", "png", "jpg", "tif"));

TEST(FileSizeLimit, BatchFailsAtTheFirstFrameAndSkipBadFramesGoesOn) {
  test::ScratchDir dir;
  write_batch(dir, 160, "out");
  fs::create_directories(dir.path() / "out");
  auto r = run_inkpass({"comp", dir.file("g.jsonc")}, {.file_size_bytes = 8192});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("error[frame-failed]: frame 1 failed"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::is_empty(dir.path() / "out"));
  // JPEG used to exit(1) inside libjpeg here; every format now reports and goes on.
  auto go_on = run_inkpass({"comp", dir.file("g.jsonc"), "--skip-bad-frames", "--set",
                            "out.path=" + dir.file("out/comp.####.jpg")},
                           {.file_size_bytes = 8192});
  EXPECT_EQ(go_on.exit_code, 1) << go_on.err;
  EXPECT_NE(go_on.err.find("12 of 12 frames failed"), std::string::npos) << go_on.err;
  EXPECT_TRUE(fs::is_empty(dir.path() / "out"));
}

// A tmpfs of its own, mounted for the test (root only; skipped elsewhere with the reason).
class SmallDisk {
 public:
  SmallDisk(const fs::path& folder, size_t bytes) : folder_(folder) {
    fs::create_directories(folder);
    const std::string options = "size=" + std::to_string(bytes);
    if (::mount("tmpfs", folder.c_str(), "tmpfs", 0, options.c_str()) == 0) {
      mounted_ = true;
    } else {
      error_ = std::strerror(errno);
    }
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(folder_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return mounted_; }
  const std::string& error() const { return error_; }
  bool grow(size_t bytes) {
    const std::string options = "size=" + std::to_string(bytes);
    return ::mount("tmpfs", folder_.c_str(), "tmpfs", MS_REMOUNT, options.c_str()) == 0;
  }

 private:
  fs::path folder_;
  bool mounted_ = false;
  std::string error_;
};

TEST(FullDisk, SavedFramesAreWholeAndSkipExistingCompletesTheBatch) {
  test::ScratchDir dir;
  write_batch(dir, 160, "disk");  // 160x160 RGBA, stored: ~100 KB a frame
  write_reference(dir);
  SmallDisk disk(dir.path() / "disk", 512 << 10);
  if (!disk.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here (needs root): " << disk.error();

  auto full = run_inkpass({"comp", dir.file("g.jsonc")});
  EXPECT_EQ(full.exit_code, 1) << full.err;
  EXPECT_NE(full.err.find("No space left on device"), std::string::npos) << full.err;
  int saved = 0;
  for (int f = 1; f <= 12; ++f) {
    const std::string file = frame_file(dir.path() / "disk", f);
    const bool said_saved = full.out.find("Saved: '" + file + "'") != std::string::npos;
    EXPECT_EQ(fs::exists(file), said_saved) << "frame " << f << ": a file exists iff it was Saved";
    if (!fs::exists(file)) continue;
    ++saved;
    EXPECT_EQ(test::read_bytes(file), test::read_bytes(frame_file(dir.path() / "ref", f)))
        << "frame " << f << " is not whole";
  }
  EXPECT_GE(saved, 1);
  EXPECT_LT(saved, 12);
  for (const auto& e : fs::directory_iterator(dir.path() / "disk"))
    EXPECT_FALSE(is_temporary(e.path().filename().string())) << e.path();

  ASSERT_TRUE(disk.grow(4 << 20));
  auto resumed = run_inkpass({"comp", dir.file("g.jsonc"), "--skip-existing"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  expect_whole_batch(dir, "disk");
}

// A child process that starts an atomic write into `folder` and is killed with SIGKILL
// before it can finish or clean up, as a farm node that loses power leaves it.
void leave_killed_temporary(const fs::path& folder) {
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    io::AtomicOutput out(folder / "frame.0001.exr");
    std::ofstream(out.temp_path()) << "half a frame";
    ::raise(SIGKILL);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
}

TEST(StaleTemporaries, RemovesThoseOfDeadProcessesAndOldOnesOnly) {
  test::ScratchDir dir;
  leave_killed_temporary(dir.path());
  ASSERT_EQ(dir.entries().size(), 1u);
  const fs::path other_host_fresh = dir.path() / ".a.exr.inkpass-farm07-4242-0.tmp.exr";
  const fs::path other_host_old = dir.path() / ".b.exr.inkpass-farm07-4242-1.tmp.exr";
  const fs::path unrelated = dir.path() / ".notes.tmp.exr";
  const fs::path frame = dir.path() / "c.exr";
  for (const auto& p : {other_host_fresh, other_host_old, unrelated, frame})
    std::ofstream(p) << "x";
  fs::last_write_time(other_host_old, fs::file_time_type::clock::now() - std::chrono::hours(2));
  // The first write into a folder clears it; its own temporary is live and stays.
  io::AtomicOutput live(dir.path() / "d.exr");
  std::ofstream(live.temp_path()) << "in progress";
  EXPECT_EQ(io::remove_stale_temporaries(dir.path()), 0) << "once per folder and process";
  std::vector<std::string> expected = {other_host_fresh.filename().string(),
                                       unrelated.filename().string(), "c.exr",
                                       live.temp_path().filename().string()};
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(dir.entries(), expected);
}

// SIGKILL at pseudo-random moments of a batch, three times, then the same command with
// --skip-existing: the same bytes as an uninterrupted run and no temporary left anywhere.
TEST(KilledBatch, ResumeGivesTheBytesOfAnUninterruptedRun) {
  test::ScratchDir dir;
  write_batch(dir, 512, "out");
  write_reference(dir);
  std::mt19937 random(18);
  for (int attempt = 0; attempt < 3; ++attempt) {
    const auto start = std::chrono::steady_clock::now();
    const auto after = std::chrono::milliseconds(std::uniform_int_distribution(200, 900)(random));
    auto killed = test::run_inkpass_until(
        {"comp", dir.file("g.jsonc"), "--skip-existing", "--threads", "1"},
        [&] { return std::chrono::steady_clock::now() - start > after; }, SIGKILL);
    EXPECT_TRUE(killed.exit_code == 128 + SIGKILL || killed.exit_code == 0) << killed.err;
    if (!fs::exists(dir.path() / "out")) continue;
    for (int f = 1; f <= 12; ++f) {
      const std::string file = frame_file(dir.path() / "out", f);
      if (!fs::exists(file)) continue;
      EXPECT_EQ(test::read_bytes(file), test::read_bytes(frame_file(dir.path() / "ref", f)))
          << "attempt " << attempt << ", frame " << f;
    }
  }
  fs::create_directories(dir.path() / "out");
  leave_killed_temporary(dir.path() / "out");
  auto resumed = run_inkpass({"comp", dir.file("g.jsonc"), "--skip-existing"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  expect_whole_batch(dir, "out");
}

}  // namespace
}  // namespace inkpass
