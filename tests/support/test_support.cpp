#include "support/test_support.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <stdexcept>

namespace inkpass::test {
namespace fs = std::filesystem;

ScratchDir::ScratchDir() {
  static std::atomic<int> counter{0};
  std::random_device rd;
  path_ = fs::temp_directory_path() / ("inkpass-test-" + std::to_string(::getpid()) + "-" +
                                       std::to_string(counter++) + "-" + std::to_string(rd()));
  fs::create_directories(path_);
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

std::vector<std::string> ScratchDir::entries() const {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(path_)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

namespace {
std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
}  // namespace

CliResult run_inkpass(const std::vector<std::string>& args, const ChildLimits& limits) {
  return run_inkpass_until(args, {}, 0, limits);
}

CliResult run_inkpass_until(const std::vector<std::string>& args,
                            const std::function<bool()>& condition, int signal_number,
                            const ChildLimits& limits) {
  ScratchDir io;
  const std::string out_path = io.file("stdout"), err_path = io.file("stderr");
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    const int out_fd = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err_fd = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int null_fd = ::open("/dev/null", O_RDONLY);
    ::dup2(out_fd, 1);
    ::dup2(err_fd, 2);
    ::dup2(null_fd, 0);
    if (limits.file_size_bytes > 0) {
      ::signal(SIGXFSZ, SIG_IGN);  // kept across exec: writes fail with EFBIG instead
      const rlimit limit{rlim_t(limits.file_size_bytes), rlim_t(limits.file_size_bytes)};
      ::setrlimit(RLIMIT_FSIZE, &limit);
    }
    std::vector<char*> argv;
    std::string binary = INKPASS_BINARY;
    argv.push_back(binary.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(binary.c_str(), argv.data());
    ::_exit(127);
  }
  int status = 0;
  if (condition) {
    // Poll (up to 60 s) until the condition holds or the process ends, then signal it.
    for (int i = 0; i < 60000; ++i) {
      if (::waitpid(pid, &status, WNOHANG) == pid) break;
      if (condition()) {
        ::kill(pid, signal_number);
        break;
      }
      ::usleep(1000);
    }
  }
  ::waitpid(pid, &status, 0);

  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = slurp(out_path);
  r.err = slurp(err_path);
  return r;
}

Image make_gradient_image(int width, int height, const std::vector<std::string>& channels) {
  Image image(width, height);
  for (size_t c = 0; c < channels.size(); ++c) {
    Plane& p = image.add_channel(channels[c]);
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x)
        p.at(x, y) =
            float(c + 1) * 0.1f + float(x) / float(width) * 0.5f + float(y) / float(height) * 0.25f;
  }
  return image;
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

std::string read_bytes(const std::string& path) {
  return slurp(path);
}

}  // namespace inkpass::test
