#include "io/atomic_file.h"

#include <unistd.h>

#include <array>
#include <atomic>
#include <cstring>
#include <mutex>
#include <system_error>

#include "core/diagnostics.h"

namespace inkpass::io {
namespace fs = std::filesystem;

namespace {
// Temporary paths of live outputs, in fixed slots so a signal handler can read them
// without locks or allocation. Enough for any --parallel-frames a 2-64 core machine uses.
constexpr int kMaxPending = 256;
constexpr size_t kMaxPathBytes = 4096;
enum SlotState : int { kFree = 0, kFilling = 1, kReady = 2 };
struct PendingSlot {
  std::atomic<int> state{kFree};  // the handler reads `path` only in kReady
  char path[kMaxPathBytes];
};
std::array<PendingSlot, kMaxPending> g_pending;

int register_pending(const std::string& path) {
  if (path.size() + 1 > kMaxPathBytes) return -1;
  for (int i = 0; i < kMaxPending; ++i) {
    int expected = kFree;
    if (g_pending[i].state.compare_exchange_strong(expected, kFilling)) {
      std::memcpy(g_pending[i].path, path.c_str(), path.size() + 1);
      g_pending[i].state.store(kReady);
      return i;
    }
  }
  return -1;  // untracked: still removed by the destructor, just not on SIGINT
}

std::atomic<unsigned> g_counter{0};

[[noreturn]] void fail_write(const fs::path& path, const std::string& message) {
  throw Failure({Severity::error, "write-failed", message, {path.string()}, {}},
                ExitCode::frame_failed);
}
}  // namespace

void remove_pending_outputs_signal_safe() noexcept {
  for (auto& slot : g_pending)
    if (slot.state.load() == kReady) ::unlink(slot.path);
}

AtomicOutput::AtomicOutput(fs::path final_path) : final_path_(std::move(final_path)) {
  const fs::path folder = final_path_.has_parent_path() ? final_path_.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    fail_write(final_path_, "cannot write: folder '" + folder.string() + "' does not exist");
  }
  const std::string name = final_path_.filename().string();
  const std::string ext = final_path_.extension().string();
  for (;;) {
    temp_path_ = folder / ("." + name + ".inkpass-" + std::to_string(::getpid()) + "-" +
                           std::to_string(g_counter++) + ".tmp" + ext);
    if (!fs::exists(temp_path_, ec)) break;
  }
  slot_ = register_pending(temp_path_.string());
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(temp_path_, ec);
  }
  if (slot_ >= 0) g_pending[slot_].state.store(kFree);
}

void AtomicOutput::commit() {
  std::error_code ec;
  if (!fs::is_regular_file(temp_path_, ec)) {
    fail_write(final_path_, "internal: the writer produced no file");
  }
  fs::rename(temp_path_, final_path_, ec);
  if (ec) {
    fs::remove(temp_path_, ec);
    fail_write(final_path_, "cannot rename the finished file into place: " + ec.message());
  }
  committed_ = true;
}

}  // namespace inkpass::io
