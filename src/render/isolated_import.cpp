#include "render/isolated_import.h"

#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <new>
#include <stdexcept>

extern char** environ;

namespace inkpass::render {
namespace {

// The child's message, written once at its end. Length-prefixed binary rather than JSON: a
// diagnostic quotes names from the file, which need not be UTF-8.
//   'O' u64:warning count {diagnostic} bytes...          the work finished
//   'F' u32:exit code diagnostic                         the work threw a Failure
// diagnostic = u32:severity string:code string:message string:file u32:line u32:column
//              string:hint;  string = u64:length bytes
class MessageWriter {
 public:
  void byte(char c) { out_ += c; }
  void number(uint64_t value) { out_.append(reinterpret_cast<const char*>(&value), 8); }
  void text(const std::string& s) {
    number(s.size());
    out_ += s;
  }
  void diagnostic(const Diagnostic& d) {
    number(uint64_t(d.severity));
    text(d.code);
    text(d.message);
    text(d.where.file);
    number(uint64_t(d.where.line));
    number(uint64_t(d.where.column));
    text(d.hint);
  }
  std::string& str() { return out_; }

 private:
  std::string out_;
};

class MessageReader {
 public:
  explicit MessageReader(const std::string& in) : in_(in) {}
  bool ok() const { return ok_; }
  char byte() {
    if (!take(1)) return 0;
    return in_[at_ - 1];
  }
  uint64_t number() {
    uint64_t value = 0;
    if (take(8)) std::memcpy(&value, in_.data() + at_ - 8, 8);
    return value;
  }
  std::string text() {
    const uint64_t n = number();
    if (!take(n)) return {};
    return in_.substr(at_ - n, n);
  }
  Diagnostic diagnostic() {
    Diagnostic d;
    const uint64_t severity = number();
    d.severity = severity <= uint64_t(Severity::error) ? Severity(severity) : Severity::error;
    d.code = text();
    d.message = text();
    d.where.file = text();
    d.where.line = int(number());
    d.where.column = int(number());
    d.hint = text();
    return d;
  }
  std::string rest() {
    const std::string out = ok_ ? in_.substr(at_) : std::string();
    at_ = in_.size();
    return out;
  }

 private:
  bool take(uint64_t n) {
    if (!ok_ || n > in_.size() - at_) return ok_ = false;
    at_ += n;
    return true;
  }
  const std::string& in_;
  size_t at_ = 0;
  bool ok_ = true;
};

bool write_all(int fd, const std::string& bytes) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += size_t(n);
  }
  return true;
}

std::string how_it_died(int status) {
  if (WIFSIGNALED(status)) {
    const int s = WTERMSIG(status);
    const char* name = ::sigabbrev_np(s);
    return std::string("was killed by signal ") + std::to_string(s) + " (SIG" +
           (name ? name : "?") + ": " + ::strsignal(s) + ")";
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 3) return "ran out of memory";
  if (WIFEXITED(status) && WEXITSTATUS(status) == 4) return "threw an unexpected exception";
  return "exited with status " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
         " without a result";
}

}  // namespace

int serve_isolated(const std::function<IsolatedOutput()>& work) {
  // Dies with the parent: a SIGKILLed render leaves no import running. (No check of
  // getppid() against 1: in a container inkpass itself may be process 1. A parent that died
  // before this line leaves a pipe without a reader, and the first write ends the helper.)
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  MessageWriter message;
  try {
    IsolatedOutput output = work();
    message.byte('O');
    message.number(output.warnings.size());
    for (const Diagnostic& d : output.warnings) message.diagnostic(d);
    message.str() += output.bytes;
  } catch (const Failure& failure) {
    message.str().clear();
    message.byte('F');
    message.number(uint64_t(failure.exit_code()));
    message.diagnostic(failure.diagnostic());
  } catch (const std::bad_alloc&) {
    return 3;  // the parent reports it as running out of memory
  } catch (...) {
    return 4;
  }
  return write_all(STDOUT_FILENO, message.str()) ? 0 : 5;
}

std::string helper_executable(const std::string& name) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (const char* dir = std::getenv("INKPASS_HELPER_DIR"); dir && *dir)
    return (fs::path(dir) / name).string();
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && fs::exists(self.parent_path() / name, ec)) return (self.parent_path() / name).string();
  return (fs::path(INKPASS_BUILD_HELPER_DIR) / name).string();
}

IsolatedOutput run_isolated(const std::string& file, const std::string& parser,
                            const std::vector<std::string>& command, double timeout_seconds) {
  using Clock = std::chrono::steady_clock;
  const bool bounded = timeout_seconds > 0 && std::isfinite(timeout_seconds);
  const Clock::time_point deadline =
      bounded ? Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(timeout_seconds))
              : Clock::time_point::max();
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    throw std::runtime_error(std::string("cannot make a pipe: ") + std::strerror(errno));
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  // A fresh program with default signal actions and nothing blocked, whatever this process
  // ignores or blocks (an interrupted import must stop too).
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  sigset_t all, none;
  sigfillset(&all);
  sigemptyset(&none);
  posix_spawnattr_setsigdefault(&attributes, &all);
  posix_spawnattr_setsigmask(&attributes, &none);
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETSIGMASK);
  std::vector<char*> argv;
  for (const std::string& a : command) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t child = 0;
  const int spawned = ::posix_spawn(&child, argv[0], &actions, &attributes, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attributes);
  if (spawned != 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw Failure({Severity::error,
                   "import-helper-missing",
                   "cannot start " + command[0] + ": " + std::strerror(spawned),
                   {file},
                   "inkpass-import-scene belongs beside the inkpass program; set "
                   "INKPASS_HELPER_DIR to the folder that holds it"},
                  ExitCode::frame_failed);
  }
  ::close(fds[1]);
  std::string received;
  char buffer[1 << 16];
  bool timed_out = false;
  for (;;) {
    int wait_ms = -1;
    if (bounded) {
      const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0) {
        timed_out = true;
        break;
      }
      wait_ms = int(std::min<int64_t>(left.count(), 60'000));
    }
    pollfd readable{fds[0], POLLIN, 0};
    const int ready = ::poll(&readable, 1, wait_ms);
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) continue;  // the deadline is checked at the top
    if (ready < 0) break;
    const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    received.append(buffer, size_t(n));
  }
  if (timed_out) ::kill(child, SIGKILL);
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    char seconds[32];
    std::snprintf(seconds, sizeof seconds, "%g", timeout_seconds);
    fail_malformed(file, "scene-import-timeout",
                   parser + " was still importing it after " + seconds +
                       " s, so inkpass stopped the import (its reader can loop forever on a "
                       "damaged file)",
                   "re-export the file from the application that made it; for a file that "
                   "is only big, raise the limit with --import-timeout SECONDS (0: none)");
  }

  const bool finished = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  MessageReader message(received);
  const char kind = finished ? message.byte() : 0;
  if (kind == 'F') {
    const auto exit_code = ExitCode(message.number());
    Diagnostic diagnostic = message.diagnostic();
    if (message.ok()) throw Failure(std::move(diagnostic), exit_code);
  } else if (kind == 'O') {
    IsolatedOutput output;
    const uint64_t count = message.number();
    for (uint64_t i = 0; i < count && message.ok(); ++i)
      output.warnings.push_back(message.diagnostic());
    output.bytes = message.rest();
    if (message.ok()) return output;
  }
  fail_malformed(file, "scene-import-crashed",
                 parser + " " + (finished ? "sent an incomplete result" : how_it_died(status)) +
                     " while importing it; inkpass ran the import in a separate process and is "
                     "unharmed",
                 "the file is malformed, or uses something " + parser +
                     " mishandles: re-export it from the application that made it");
}

}  // namespace inkpass::render
