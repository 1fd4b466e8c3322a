#include "golden/golden.h"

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

void check_golden(const std::string& produced, const std::string& name,
                  const std::vector<ChannelGroup>& groups) {
  const fs::path golden = fs::path(INKPASS_SOURCE_DIR) / "tests" / "data" / "golden" / name;
  if (const char* update = std::getenv("UPDATE_GOLDENS"); update && std::string(update) == "1") {
    fs::create_directories(golden.parent_path());
    fs::copy_file(produced, golden, fs::copy_options::overwrite_existing);
    const fs::path preview =
        fs::path(INKPASS_BINARY).parent_path() / ("golden-" + golden.stem().string() + ".png");
    run_inkpass({"convert", golden.string(), preview.string()});
    std::ofstream report(fs::path(INKPASS_BINARY).parent_path() / "golden-report.html",
                         std::ios::app);
    report << "<h3>" << name << "</h3><p>updated from " << produced << "</p><img src=\""
           << preview.filename().string() << "\">\n";
    GTEST_SKIP() << "UPDATE_GOLDENS=1: rewrote " << golden;
  }
  ASSERT_TRUE(fs::exists(golden)) << "no golden " << golden << "; make it with UPDATE_GOLDENS=1";
  for (const auto& g : groups) {
    std::vector<std::string> args = {"diff", produced, golden.string(), "--channels",
                                     join(g.channels)};
    args.insert(args.end(), g.thresholds.begin(), g.thresholds.end());
    const CliResult r = run_inkpass(args);
    EXPECT_LE(r.exit_code, 1) << name << " [" << join(g.channels) << "] (" << g.why << ")\n"
                              << r.out << r.err;
  }
}

}  // namespace inkpass::test
