#include "render/isolated_import.h"

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <new>
#include <stdexcept>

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

[[noreturn]] void run_child(int fd, pid_t parent, const std::function<IsolatedOutput()>& work) {
  // Dies with the parent (a SIGKILLed render leaves no import running), and takes the default
  // action on the signals the parent handles: its handler removes the parent's pending
  // outputs, which is the parent's own business.
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(1);
  for (const int s : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) std::signal(s, SIG_DFL);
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
    ::_exit(3);  // the parent reports it as running out of memory
  } catch (...) {
    ::_exit(4);
  }
  // _exit: none of the parent's atexit handlers or static destructors run twice.
  ::_exit(write_all(fd, message.str()) ? 0 : 5);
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

IsolatedOutput run_isolated(const std::string& file, const std::string& parser,
                            const std::function<IsolatedOutput()>& work) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    throw std::runtime_error(std::string("cannot make a pipe: ") + std::strerror(errno));
  }
  const pid_t parent = ::getpid();
  const pid_t child = ::fork();
  if (child < 0) {
    const int error = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw std::runtime_error(std::string("cannot start the import process: ") +
                             std::strerror(error));
  }
  if (child == 0) {
    ::close(fds[0]);
    run_child(fds[1], parent, work);
  }
  ::close(fds[1]);
  std::string received;
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    received.append(buffer, size_t(n));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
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
