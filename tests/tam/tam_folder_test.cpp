// The TAM folder reader (tam/folder.h) against manifests nobody should trust: every count,
// index, size and file name is checked before anything is allocated or read.

#include <gtest/gtest.h>

#include <fstream>

#include "core/diagnostics.h"
#include "io/image_io.h"
#include "support/test_support.h"
#include "tam/folder.h"

namespace inkpass {
namespace {

class TamFolder : public ::testing::Test {
 protected:
  test::ScratchDir dir;
  void SetUp() override {
    io::WriteOptions data;
    data.data = true;
    for (int size : {8, 16})
      for (const std::string name : {"t0", "t1", "th"})
        io::write_image(test::make_gradient_image(size, size, {"Y"}),
                        dir.file(name + "_" + std::to_string(size) + ".png"), data);
  }
  static std::string image(int tone, int level, const std::string& file = {}) {
    const int size = level == 0 ? 8 : 16;
    return R"({"tone": )" + std::to_string(tone) + R"(, "level": )" + std::to_string(level) +
           R"(, "size": )" + std::to_string(size) + R"(, "file": ")" +
           (file.empty() ? "t" + std::to_string(tone) + "_" + std::to_string(size) + ".png"
                         : file) +
           R"(", "measured_tone": 0.5})";
  }
  std::string error_of(const std::string& manifest) {
    std::ofstream(dir.file("tam.json")) << manifest;
    try {
      tam::read_tam_folder(dir.path());
    } catch (const Failure& f) {
      EXPECT_EQ(f.exit_code(), ExitCode::malformed_input) << f.what();
      return f.what();
    }
    return "no error";
  }
};

TEST_F(TamFolder, ReadsAValidFolder) {
  std::ofstream(dir.file("tam.json"))
      << R"({"images": [)" << image(0, 0) << "," << image(0, 1) << "," << image(1, 0) << ","
      << image(1, 1) << R"(], "threshold_maps": [{"level": 1, "file": "th_16.png"},
                             {"level": 0, "file": "th_8.png"}]})";
  const tam::Tam tam = tam::read_tam_folder(dir.path());
  EXPECT_EQ(tam.tones(), 2);
  ASSERT_EQ(tam.levels(), 2);
  EXPECT_EQ(tam.size(1), 16);
  ASSERT_EQ(tam.threshold.size(), 2u);
  EXPECT_EQ(tam.threshold[1].width(), 16) << "threshold maps by level, not file order";
}

TEST_F(TamFolder, RefusesWhatNoTamFolderHolds) {
  const std::string both = image(0, 0) + "," + image(1, 0);
  const std::pair<std::string, std::string> cases[] = {
      {R"({"images": [{"tone": 2147483647, "level": 0, "size": 8, "file": "t0_8.png",
           "measured_tone": 0}]})",
       "\"tone\" must be an integer from 0 to 1024"},
      {R"({"images": [)" + both + "," + image(1, 0) + "]}", "listed twice"},
      {R"({"images": [)" + image(0, 0, "../t0_8.png") + "," + image(1, 0) + "]}",
       "not a file name inside the TAM folder"},
      {R"({"images": [)" + image(0, 0, "/etc/passwd") + "," + image(1, 0) + "]}",
       "not a file name inside the TAM folder"},
      {R"({"images": [)" + both + R"(], "threshold_maps": [{"level": 3, "file": "th_8.png"}]})",
       "\"level\" must be an integer from 0 to 0"},
      {R"({"images": [)" + both + "," + image(0, 1) + "]}", "misses the image"},
      {R"({"images": [)" + image(0, 0) + "]}", "tones must be 2..64"},
      {R"({"images": [)" + image(0, 0, "t0_16.png") + "," + image(1, 0) + "]}",
       "over the limit of 8x8"},
  };
  for (const auto& [manifest, message] : cases)
    EXPECT_NE(error_of(manifest).find(message), std::string::npos)
        << manifest << "\n-> " << error_of(manifest);
}

}  // namespace
}  // namespace inkpass
