#include "golden/golden.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "support/test_support.h"

namespace inkpass::test {
namespace fs = std::filesystem;

namespace {
std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ",") + s;
  return out;
}
}  // namespace

namespace {

// The 8-bit code values of every channel of a PNG, interleaved, with its size and channels.
struct CodeValues {
  int width = 0, height = 0, channels = 0;
  std::vector<std::string> names;
  std::vector<uint8_t> values;
};

CodeValues read_code_values(const std::string& path) {
  CodeValues cv;
  auto in = OIIO::ImageInput::open(path);
  if (!in) {
    ADD_FAILURE() << "cannot read " << path << ": " << OIIO::geterror();
    return cv;
  }
  const OIIO::ImageSpec& spec = in->spec();
  cv.width = spec.width;
  cv.height = spec.height;
  cv.channels = spec.nchannels;
  cv.names = spec.channelnames;
  cv.values.resize(size_t(cv.width) * size_t(cv.height) * size_t(cv.channels));
  if (!in->read_image(0, 0, 0, cv.channels, OIIO::TypeDesc::UINT8, cv.values.data()))
    ADD_FAILURE() << "cannot decode " << path << ": " << in->geterror();
  return cv;
}

}  // namespace

void check_golden(const std::string& produced, const std::string& name,
                  const std::vector<ChannelGroup>& groups) {
  const fs::path golden = fs::path(INKPASS_SOURCE_DIR) / "tests" / "data" / "golden" / name;
  // Never rewrite a reference here: a failing (or new) case leaves its output as a candidate
  // that scripts/update-goldens.sh shows and, when a person runs it, blesses.
  const fs::path candidate = fs::path(INKPASS_GOLDEN_CANDIDATES) / name;
  auto keep_candidate = [&] {
    fs::create_directories(candidate.parent_path());
    fs::copy_file(produced, candidate, fs::copy_options::overwrite_existing);
  };
  if (!fs::exists(golden)) {
    keep_candidate();
    FAIL() << "no golden " << golden << "; scripts/update-goldens.sh makes it from " << candidate;
  }
  bool failed = false;
  if (golden.extension() == ".png") {
    // Display images are compared as a person sees them: 8-bit code values, alpha included
    // (in linear light after the display decode, 1 code value of slack at the top became 12
    // near black, and ink lifted from 39 to 43 or blacks lifted to 12 passed). SIMD targets
    // may round a band edge or an anti-aliased pixel one level apart: at most 1 code value,
    // on at most kOffByOnePercent of the values.
    constexpr double kOffByOnePercent = 0.1;
    const CodeValues a = read_code_values(produced), b = read_code_values(golden.string());
    if (a.width != b.width || a.height != b.height || a.names != b.names) {
      ADD_FAILURE() << name << ": " << a.width << "x" << a.height << " " << join(a.names)
                    << " against the golden's " << b.width << "x" << b.height << " "
                    << join(b.names);
      failed = true;
    } else {
      int64_t off_by_one = 0;
      for (size_t i = 0; i < a.values.size(); ++i) {
        const int d = std::abs(int(a.values[i]) - int(b.values[i]));
        if (d == 1) ++off_by_one;
        if (d > 1 && !failed) {
          const size_t pixel = i / size_t(a.channels);
          ADD_FAILURE() << name << ": channel " << a.names[i % size_t(a.channels)] << " at ("
                        << pixel % size_t(a.width) << ", " << pixel / size_t(a.width)
                        << ") is code value " << int(a.values[i]) << ", the golden's "
                        << int(b.values[i]);
          failed = true;
        }
      }
      const double percent =
          100.0 * double(off_by_one) / double(std::max<size_t>(1, a.values.size()));
      if (percent > kOffByOnePercent) {
        ADD_FAILURE() << name << ": " << off_by_one << " values (" << percent
                      << "%) are one code value off the golden; at most " << kOffByOnePercent
                      << "% may be";
        failed = true;
      }
    }
  } else {
    for (const auto& g : groups) {
      std::vector<std::string> args = {"diff", produced, golden.string(), "--channels",
                                       join(g.channels)};
      args.insert(args.end(), g.thresholds.begin(), g.thresholds.end());
      const CliResult r = run_inkpass(args);
      if (r.exit_code > 1) {
        ADD_FAILURE() << name << " [" << join(g.channels) << "] (" << g.why << ")\n"
                      << r.out << r.err;
        failed = true;
      }
    }
  }
  if (failed) keep_candidate();
}

}  // namespace inkpass::test
