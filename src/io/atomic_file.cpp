#include "io/atomic_file.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <optional>
#include <set>
#include <string_view>
#include <system_error>
#include <vector>

#include "core/diagnostics.h"
#include "io/checked_file.h"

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

}  // namespace

void remove_pending_outputs_signal_safe() noexcept {
  for (auto& slot : g_pending)
    if (slot.state.load() == kReady) ::unlink(slot.path);
}

namespace {
constexpr std::string_view kTempMarker = ".inkpass-";
constexpr std::string_view kTempSuffix = ".tmp";

// This machine's name as it goes into temporary names: no '/', and no '-', which separates
// the fields.
const std::string& host_tag() {
  static const std::string tag = [] {
    char name[256] = {};
    if (::gethostname(name, sizeof name - 1) != 0 || name[0] == 0) return std::string("host");
    std::string t(name);
    for (char& c : t)
      if (c == '/' || c == '-' || c == '.') c = '_';
    return t;
  }();
  return tag;
}

struct TempName {
  std::string host;  // empty: written before temporaries carried the host
  long pid = 0;
};

// Parses ".NAME.inkpass-HOST-PID-N.tmp.EXT" (and the older ".NAME.inkpass-PID-N.tmp.EXT").
std::optional<TempName> parse_temp_name(const std::string& file) {
  if (file.empty() || file[0] != '.') return std::nullopt;
  const size_t marker = file.rfind(kTempMarker);
  if (marker == std::string::npos) return std::nullopt;
  const size_t fields_begin = marker + kTempMarker.size();
  const size_t suffix = file.find(kTempSuffix, fields_begin);
  if (suffix == std::string::npos) return std::nullopt;
  std::vector<std::string> fields;
  std::string field;
  for (size_t i = fields_begin; i < suffix; ++i) {
    if (file[i] == '-') {
      fields.push_back(field);
      field.clear();
    } else {
      field += file[i];
    }
  }
  fields.push_back(field);
  if (fields.size() != 2 && fields.size() != 3) return std::nullopt;
  auto is_number = [](const std::string& t) {
    return !t.empty() && t.size() < 10 &&
           std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  const std::string& pid = fields[fields.size() - 2];
  if (!is_number(pid) || !is_number(fields.back())) return std::nullopt;
  TempName name;
  if (fields.size() == 3) name.host = fields[0];
  name.pid = std::stol(pid);
  return name;
}

bool process_is_alive(long pid) {
  return pid > 0 && (::kill(pid_t(pid), 0) == 0 || errno == EPERM);
}

std::mutex g_cleaned_mutex;
std::set<std::string> g_cleaned_folders;
}  // namespace

int remove_stale_temporaries(const fs::path& folder_or_empty) {
  const fs::path folder = folder_or_empty.empty() ? fs::path(".") : folder_or_empty;
  std::error_code ec;
  const fs::path key = fs::weakly_canonical(folder, ec);
  {
    std::lock_guard lock(g_cleaned_mutex);
    if (!g_cleaned_folders.insert((ec ? folder : key).string()).second) return 0;
  }
  int removed = 0;
  const auto now = fs::file_time_type::clock::now();
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string file = it->path().filename().string();
    const std::optional<TempName> name = parse_temp_name(file);
    if (!name) continue;
    std::error_code stat_ec;
    if (!it->is_regular_file(stat_ec)) continue;
    const bool ours = name->host == host_tag();
    bool stale = ours && name->pid != long(::getpid()) && !process_is_alive(name->pid);
    if (!stale) {
      const auto modified = it->last_write_time(stat_ec);
      stale = !stat_ec && now - modified > kStaleTemporaryAge;
    }
    if (stale && fs::remove(it->path(), stat_ec)) ++removed;
  }
  return removed;
}

bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  return a == b || fs::equivalent(a, b, ec);
}

void refuse_writing_over_inputs(const std::string& output, const std::vector<std::string>& inputs) {
  for (const auto& input : inputs) {
    if (!same_file(output, input)) continue;
    throw Failure({Severity::error,
                   "write-over-input",
                   "the output '" + output + "' is the input '" + input + "'",
                   {output},
                   "write to another file; the input is read while the output is written"},
                  ExitCode::usage);
  }
}

void make_parent_folders(const fs::path& path) {
  const fs::path folder = path.parent_path();
  std::error_code ec;
  if (folder.empty() || fs::is_directory(folder, ec)) return;
  fs::create_directories(folder, ec);
  if (ec)
    throw Failure({Severity::error,
                   "write-failed",
                   "cannot create folder '" + folder.string() + "': " + ec.message(),
                   {path.string()},
                   {}},
                  ExitCode::usage);
}

AtomicOutput::AtomicOutput(fs::path final_path) : final_path_(std::move(final_path)) {
  const fs::path folder = final_path_.has_parent_path() ? final_path_.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    fail_write(final_path_, "cannot write: folder '" + folder.string() + "' does not exist");
  }
  remove_stale_temporaries(folder);
  const std::string name = final_path_.filename().string();
  const std::string ext = final_path_.extension().string();
  for (;;) {
    temp_path_ = folder / ("." + name + std::string(kTempMarker) + host_tag() + "-" +
                           std::to_string(::getpid()) + "-" + std::to_string(g_counter++) +
                           std::string(kTempSuffix) + ext);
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
