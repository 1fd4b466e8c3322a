#pragma once
// Atomic output: write to a temporary file in the destination's folder, then rename it
// into place (rename(2) is atomic within a file system). A crash or an error leaves no
// file under the final name and, through the destructor and the interrupt cleanup, no
// temporary litter, so `--skip-existing` can trust any file it finds.

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

namespace inkpass::io {

class AtomicOutput {
 public:
  // Picks a hidden temporary name beside `final_path` that keeps its extension (writers
  // choose the format by extension): "out/.shot.0001.exr.inkpass-HOST-123-7.tmp.exr".
  // Throws Failure (frame_failed) when the folder does not exist.
  explicit AtomicOutput(std::filesystem::path final_path);
  ~AtomicOutput();  // removes the temporary file unless commit() succeeded
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  const std::filesystem::path& temp_path() const { return temp_path_; }
  const std::filesystem::path& final_path() const { return final_path_; }

  // Renames the finished temporary file to the final name. Throws Failure on error (the
  // temporary file is then removed).
  void commit();

 private:
  std::filesystem::path final_path_;
  std::filesystem::path temp_path_;
  bool committed_ = false;
  int slot_ = -1;  // index in the interrupt-cleanup table, -1 if untracked
};

// Temporaries that a killed run (kill -9, a node that lost power) left in `folder`: those of
// this host whose process is gone, and any not modified for kStaleTemporaryAge (another
// host's, or a reused process id). Removed once per folder per process: AtomicOutput does it
// before its first write there, and `comp --skip-existing` for folders it only skips in.
// An empty path is the working folder. Returns how many were removed.
inline constexpr std::chrono::hours kStaleTemporaryAge{1};
int remove_stale_temporaries(const std::filesystem::path& folder);

// True when `a` and `b` name one file: the same path, or links (hard or symbolic) to it.
bool same_file(const std::filesystem::path& a, const std::filesystem::path& b);
// Throws Failure (usage, "write-over-input") when `output` is one of `inputs`: no command
// replaces a file it reads (issue 18: `convert a.exr a.exr`, `diff A B -o A`).
void refuse_writing_over_inputs(const std::string& output, const std::vector<std::string>& inputs);

// Makes the folders above `path` that do not exist yet, as Nuke's and Blender's writers
// do (the Write node, `inkpass render`). AtomicOutput itself never makes folders: `convert`
// and `diff -o` write where oiiotool would. Throws Failure (usage, "write-failed") naming
// the folder it could not make.
void make_parent_folders(const std::filesystem::path& path);

// Removes every temporary file of a live AtomicOutput. Async-signal-safe: the interrupt
// handler calls it before the process exits.
void remove_pending_outputs_signal_safe() noexcept;

}  // namespace inkpass::io
