// inkpass's parallel PNG encoder (io/png_encoder.h) against OIIO's libpng writer: the same
// decoded samples for every layout, the same chunks (less OIIO's zero oFFs), a file about
// as small, and the progress calls that let a write be abandoned.

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <random>

#include "core/diagnostics.h"
#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

// The decoded samples of a PNG, as stored (no colour conversion), through OIIO and libpng.
std::vector<uint16_t> decoded_samples(const std::string& path, int& channels) {
  auto in = OIIO::ImageInput::open(path);
  EXPECT_TRUE(in) << OIIO::geterror();
  if (!in) return {};
  const OIIO::ImageSpec& spec = in->spec();
  channels = spec.nchannels;
  std::vector<uint16_t> samples(size_t(spec.width) * size_t(spec.height) * size_t(channels));
  EXPECT_TRUE(in->read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT16, samples.data()))
      << in->geterror();
  return samples;
}

// Chunk types in file order, IDATs as one entry.
std::vector<std::string> chunk_types(const std::string& path) {
  const std::string bytes = test::read_bytes(path);
  std::vector<std::string> types;
  for (size_t at = 8; at + 8 <= bytes.size();) {
    const auto* p = reinterpret_cast<const unsigned char*>(bytes.data() + at);
    const size_t length = size_t(p[0]) << 24 | size_t(p[1]) << 16 | size_t(p[2]) << 8 | p[3];
    const std::string type = bytes.substr(at + 4, 4);
    if (types.empty() || type != "IDAT" || types.back() != "IDAT") types.push_back(type);
    at += 12 + length;
  }
  return types;
}

// Noisy colour with some alpha, NaN and out-of-range values: every filter gets chosen.
Image test_image(int width, int height, const std::vector<std::string>& channels) {
  Image image = test::make_gradient_image(width, height, channels);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> noise(-0.1f, 1.2f);
  for (Channel& c : image.channels())
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        float& v = c.plane.at(x, y);
        if ((x / 7 + y / 5) % 3 == 0) v = noise(rng);
        // Row 63 is also the row above the second strip: given to the filters twice.
        if (x == width - 1 && y == std::min(height - 1, 63)) v = std::nanf("");
        if (c.name == "A") v = std::clamp(v, 0.0f, 1.0f);
      }
  return image;
}

TEST(PngEncoder, DecodesToOiiosSamplesInEveryLayout) {
  test::ScratchDir dir;
  const std::vector<std::vector<std::string>> layouts = {
      {"Y"}, {"Y", "A"}, {"R", "G", "B"}, {"R", "G", "B", "A"}};
  for (const auto& channels : layouts)
    for (int bits : {8, 16})
      for (bool data : {false, true})
        for (auto [w, h] : {std::pair{1, 1}, {37, 23}, {301, 150}}) {  // 150 rows: 3 strips
          SCOPED_TRACE(std::to_string(channels.size()) + " channels, " + std::to_string(bits) +
                       " bits, data " + std::to_string(data) + ", " + std::to_string(w) + "x" +
                       std::to_string(h));
          Image image = test_image(w, h, channels);
          image.metadata()["comment"] = std::string("made by the test");
          io::WriteOptions options;
          options.bits = bits;
          options.data = data;
          size_t ours_non_finite = 0, theirs_non_finite = 0;
          const std::string ours = dir.file("ours.png"), theirs = dir.file("theirs.png");
          std::filesystem::remove(ours);
          std::filesystem::remove(theirs);
          options.non_finite_pixels = &ours_non_finite;
          io::write_image(image, ours, options);
          options.png_through_oiio = true;
          options.non_finite_pixels = &theirs_non_finite;
          io::write_image(image, theirs, options);

          int channels_ours = 0, channels_theirs = 0;
          EXPECT_EQ(decoded_samples(ours, channels_ours), decoded_samples(theirs, channels_theirs));
          EXPECT_EQ(channels_ours, channels_theirs);
          EXPECT_EQ(ours_non_finite, theirs_non_finite);
          EXPECT_EQ(ours_non_finite, 1u);  // the NaN pixel, counted once
          std::vector<std::string> expected = chunk_types(theirs);
          std::erase(expected, "oFFs");
          EXPECT_EQ(chunk_types(ours), expected);
          EXPECT_EQ(io::read_header(ours).metadata, io::read_header(theirs).metadata);
        }
}

TEST(PngEncoder, AFrameIsAboutAsSmallAsLibpngs) {
  test::ScratchDir dir;
  const Image image = test_image(1280, 720, {"R", "G", "B", "A"});
  for (int level : {1, 3, 6}) {
    io::WriteOptions options;
    options.png_compression = level;
    const std::string ours = dir.file("ours" + std::to_string(level) + ".png");
    const std::string theirs = dir.file("theirs" + std::to_string(level) + ".png");
    io::write_image(image, ours, options);
    options.png_through_oiio = true;
    io::write_image(image, theirs, options);
    const double ratio =
        double(std::filesystem::file_size(ours)) / double(std::filesystem::file_size(theirs));
    EXPECT_LT(ratio, 1.02) << "level " << level;
    EXPECT_GT(ratio, 0.90) << "level " << level;
  }
}

TEST(PngEncoder, AnImageWithNoPixelsIsRefusedNotWrittenAsAnEmptyPng) {
  test::ScratchDir dir;
  Image empty(0, 0);
  for (const char* c : {"R", "G", "B"}) empty.add_channel(c);
  try {
    io::write_image(empty, dir.file("empty.png"));
    ADD_FAILURE() << "a 0x0 PNG was written";
  } catch (const Failure& f) {
    EXPECT_EQ(f.diagnostic().code, "write-empty");
    EXPECT_EQ(f.exit_code(), ExitCode::frame_failed);
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(PngEncoder, AWriteAbandonedFromItsProgressCallLeavesNoFile) {
  test::ScratchDir dir;
  const std::string path = dir.file("abandoned.png");
  io::WriteOptions options;
  int calls = 0;
  options.on_progress = [&](int rows_done, int rows_total) {
    EXPECT_LE(rows_done, rows_total);
    if (++calls == 2) throw std::runtime_error("interrupted");
  };
  EXPECT_THROW(io::write_image(test_image(64, 2000, {"R", "G", "B"}), path, options),
               std::runtime_error);
  EXPECT_EQ(calls, 2);
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));  // no temporary left either
}

}  // namespace
}  // namespace inkpass
