#pragma once
// Shared test helpers: a scratch folder per test, running the inkpass binary, and
// building small images.

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/image.h"

// Skips a test whose optional package (assimp-testmodels, opencolorio-tools) is absent, with
// `message`; under CI (.ci/run sets INKPASS_REQUIRE_OPTIONAL_TESTS=1, and installs them) the
// same test fails instead, so a skip can never stand in for a pass there.
#define INKPASS_SKIP_OPTIONAL(message)                                        \
  do {                                                                        \
    if (const char* required = std::getenv("INKPASS_REQUIRE_OPTIONAL_TESTS"); \
        required && std::string(required) == "1")                             \
      GTEST_FAIL() << "INKPASS_REQUIRE_OPTIONAL_TESTS=1, but: " << message;   \
    GTEST_SKIP() << message;                                                  \
  } while (false)

namespace inkpass::test {

// True in the ASan + UBSan build (g++ defines __SANITIZE_ADDRESS__, clang has the feature),
// where a few sweeps run smaller: the sanitizers look for memory errors, which a smaller
// case shows as well, and the release build runs them whole.
#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kUnderSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kUnderSanitizer = true;
#else
inline constexpr bool kUnderSanitizer = false;
#endif
#else
inline constexpr bool kUnderSanitizer = false;
#endif

// A fresh empty folder under the system temp dir, removed when the object dies.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  // Names of every entry in the folder (for "no temp litter" checks), sorted.
  std::vector<std::string> entries() const;

 private:
  std::filesystem::path path_;
};

struct CliResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Resource limits of the child process (0: none): real kernel-level faults without hooks in
// the code under test. A file-size limit makes every write past it fail with EFBIG (SIGXFSZ
// is ignored, as a writer that checks its results must see the error).
struct ChildLimits {
  uint64_t file_size_bytes = 0;
};

// Runs the inkpass binary with the given arguments (no shell quoting needed).
CliResult run_inkpass(const std::vector<std::string>& args, const ChildLimits& limits = {});
// The same, sending `signal_number` to the process as soon as `condition` holds (polled every
// millisecond): how tests interrupt a run part-way, as Ctrl-C would.
CliResult run_inkpass_until(const std::vector<std::string>& args,
                            const std::function<bool()>& condition, int signal_number,
                            const ChildLimits& limits = {});

// An image whose channels hold a deterministic, channel-specific gradient.
Image make_gradient_image(int width, int height, const std::vector<std::string>& channels);

// Writes raw bytes to a file.
void write_bytes(const std::string& path, const std::string& bytes);
std::string read_bytes(const std::string& path);

}  // namespace inkpass::test
