// EXR round trips: every channel type and compression, many layers, metadata, data windows,
// tiled files, reading a channel subset.

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfTiledOutputFile.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <tuple>

#include "core/diagnostics.h"
#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

using io::Compression;
using io::PixelType;

const std::vector<std::string> kAovChannels = {
    "R", "G",   "B",   "A",   "albedo.R", "albedo.G", "albedo.B", "light.R", "light.G", "light.B",
    "Z", "N.X", "N.Y", "N.Z", "P.X",      "P.Y",      "P.Z",      "UV.U",    "UV.V",    "hull.A"};

// Largest error a value in [0, 4) can pick up through a file channel of `type`.
float tolerance(PixelType type) {
  return type == PixelType::half ? 4.0f * 0.000977f : 0.0f;  // half: 10-bit mantissa
}

class ExrRoundTrip : public ::testing::TestWithParam<std::tuple<PixelType, Compression>> {};

TEST_P(ExrRoundTrip, ValuesChannelsAndHeaderSurvive) {
  const auto [type, compression] = GetParam();
  test::ScratchDir dir;
  Image image = test::make_gradient_image(37, 23, kAovChannels);  // odd sizes: partial blocks
  if (type == PixelType::uint32) {
    for (auto& c : image.channels())
      for (int y = 0; y < image.height(); ++y)
        for (int x = 0; x < image.width(); ++x) c.plane.at(x, y) = float(x * 31 + y * 7);
  }
  const std::string path = dir.file("aovs.exr");
  io::WriteOptions options;
  options.default_type = type;
  options.compression = compression;
  io::write_image(image, path, options);

  const io::ImageHeader header = io::read_header(path);
  EXPECT_EQ(header.format, "openexr");
  EXPECT_EQ(header.width, 37);
  EXPECT_EQ(header.height, 23);
  EXPECT_EQ(header.compression, io::to_string(compression));
  ASSERT_EQ(header.channels.size(), kAovChannels.size());
  for (const auto& c : header.channels) EXPECT_EQ(c.type, type) << c.name;

  const Image back = io::read_image(path);
  ASSERT_EQ(back.channels().size(), kAovChannels.size());
  // DWAA is lossy only on the channels it takes for colour or luminance (base name R, G, B,
  // Y; so N.Y too: callers must list data channels, see DwaaRefuses...); all others must
  // come back exactly as the file type stores them.
  const bool lossy = compression == Compression::dwaa;
  for (const auto& name : kAovChannels) {
    const Plane& a = image.plane(name);
    const Plane& b = back.plane(name);
    const std::string_view base = base_of(name);
    const bool colour = base == "R" || base == "G" || base == "B" || base == "Y";
    const float tol = lossy && colour ? 0.02f : tolerance(type);
    for (int y = 0; y < image.height(); ++y)
      for (int x = 0; x < image.width(); ++x)
        ASSERT_NEAR(a.at(x, y), b.at(x, y), tol) << name << " at " << x << "," << y;
  }
}

INSTANTIATE_TEST_SUITE_P(
    TypesAndCompressions, ExrRoundTrip,
    ::testing::Combine(::testing::Values(PixelType::half, PixelType::float32, PixelType::uint32),
                       ::testing::Values(Compression::none, Compression::zip, Compression::zips,
                                         Compression::piz, Compression::rle, Compression::dwaa)),
    [](const auto& param_info) {
      return std::string(io::to_string(std::get<0>(param_info.param))) + "_" +
             io::to_string(std::get<1>(param_info.param));
    });

TEST(ExrIo, PerChannelTypesAreHonoured) {
  test::ScratchDir dir;
  Image image = test::make_gradient_image(8, 8, {"R", "G", "B", "Z"});
  image.plane("Z").at(3, 3) = 1e10f;  // the no-hit depth: not representable in half
  io::WriteOptions options;
  options.channel_types = {{"Z", PixelType::float32}};
  io::write_image(image, dir.file("t.exr"), options);
  const auto header = io::read_header(dir.file("t.exr"));
  for (const auto& c : header.channels)
    EXPECT_EQ(c.type, c.name == "Z" ? PixelType::float32 : PixelType::half) << c.name;
  EXPECT_EQ(io::read_image(dir.file("t.exr")).plane("Z").at(3, 3), 1e10f);
}

TEST(ExrIo, LayersAreGroupedByPrefix) {
  test::ScratchDir dir;
  io::write_image(test::make_gradient_image(4, 4, kAovChannels), dir.file("l.exr"));
  const Image back = io::read_image(dir.file("l.exr"));
  const auto layers = back.layers();
  for (const char* layer : {"", "albedo", "light", "N", "P", "UV", "hull"})
    EXPECT_NE(std::find(layers.begin(), layers.end(), layer), layers.end()) << layer;
  EXPECT_EQ(back.channels_in_layer("N"), (std::vector<std::string>{"N.X", "N.Y", "N.Z"}));
}

TEST(ExrIo, ReadsOnlyTheChannelsAsked) {
  test::ScratchDir dir;
  const Image image = test::make_gradient_image(16, 9, kAovChannels);
  io::write_image(image, dir.file("s.exr"));
  io::ReadOptions options;
  options.channels = {"N.Z", "Z"};
  const Image back = io::read_image(dir.file("s.exr"), options);
  EXPECT_EQ(back.channel_names(), (std::vector<std::string>{"N.Z", "Z"}));
  EXPECT_NEAR(back.plane("Z").at(5, 5), image.plane("Z").at(5, 5), 0.004f);

  options.channels = {"N.W"};
  try {
    io::read_image(dir.file("s.exr"), options);
    FAIL() << "expected a Failure";
  } catch (const Failure& f) {
    EXPECT_EQ(f.diagnostic().code, "channel-missing");
    EXPECT_EQ(f.exit_code(), ExitCode::malformed_input);
    EXPECT_NE(std::string(f.what()).find("'N.W'"), std::string::npos) << f.what();
  }
}

TEST(ExrIo, MetadataRoundTrips) {
  test::ScratchDir dir;
  Image image = test::make_gradient_image(4, 4, {"R", "G", "B"});
  Matrix44 m{};
  for (int i = 0; i < 16; ++i) m[size_t(i)] = float(i) * 0.5f;
  io::WriteOptions options;
  options.metadata = {{"worldToCamera", m},
                      {"chromaticities", Chromaticities{}},
                      {"owner", std::string("inkpass tests")},
                      {"inkpass/Z", std::string("camera-space planar depth; no hit: 1e10")},
                      {"inkpass/spp", 4},
                      {"framesPerSecond_f", 24.0f}};
  io::write_image(image, dir.file("m.exr"), options);
  const Image back = io::read_image(dir.file("m.exr"));
  const Metadata& md = back.metadata();
  EXPECT_EQ(std::get<Matrix44>(md.at("worldToCamera")), m);
  EXPECT_EQ(std::get<Chromaticities>(md.at("chromaticities")), Chromaticities{});
  EXPECT_EQ(std::get<std::string>(md.at("owner")), "inkpass tests");
  EXPECT_EQ(std::get<std::string>(md.at("inkpass/Z")), "camera-space planar depth; no hit: 1e10");
  EXPECT_EQ(std::get<int>(md.at("inkpass/spp")), 4);
  EXPECT_EQ(std::get<float>(md.at("framesPerSecond_f")), 24.0f);
}

TEST(ExrIo, ReservedMetadataNamesAreRefused) {
  test::ScratchDir dir;
  io::WriteOptions options;
  options.metadata = {{"dataWindow", std::string("nope")}};
  EXPECT_THROW(io::write_image(test::make_gradient_image(2, 2, {"R"}), dir.file("r.exr"), options),
               Failure);
  EXPECT_TRUE(dir.entries().empty());
}

TEST(ExrIo, DwaaRefusesDataChannelsNamedLikeColour) {
  test::ScratchDir dir;
  io::WriteOptions options;
  options.compression = Compression::dwaa;
  options.data_channels = {"CryptoObject00.R"};
  try {
    io::write_image(test::make_gradient_image(4, 4, {"R", "CryptoObject00.R"}), dir.file("c.exr"),
                    options);
    FAIL() << "expected a Failure";
  } catch (const Failure& f) {
    EXPECT_EQ(f.diagnostic().code, "exr-lossy-data");
  }
  EXPECT_TRUE(dir.entries().empty());
}

// Files written by other tools: tiled, with a data window smaller than and one larger than
// the display window (overscan), written straight with OpenEXR.
void write_raw_exr(const std::string& path, Imath::Box2i display, Imath::Box2i data, bool tiled) {
  Imf::Header header(display, data);
  header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
  const int w = data.max.x - data.min.x + 1, h = data.max.y - data.min.y + 1;
  std::vector<float> values(size_t(w) * size_t(h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      values[size_t(y * w + x)] = float((data.min.x + x) * 1000 + data.min.y + y);
  Imf::FrameBuffer fb;
  char* base = reinterpret_cast<char*>(values.data()) -
               (std::ptrdiff_t(data.min.x) + std::ptrdiff_t(data.min.y) * w) * 4;
  fb.insert("Y", Imf::Slice(Imf::FLOAT, base, 4, size_t(w) * 4));
  if (tiled) {
    header.setTileDescription(Imf::TileDescription(16, 16, Imf::ONE_LEVEL));
    Imf::TiledOutputFile out(path.c_str(), header);
    out.setFrameBuffer(fb);
    out.writeTiles(0, out.numXTiles() - 1, 0, out.numYTiles() - 1);
  } else {
    Imf::OutputFile out(path.c_str(), header);
    out.setFrameBuffer(fb);
    out.writePixels(h);
  }
}

float expected_raw(int x, int y) {
  return float(x * 1000 + y);
}

TEST(ExrIo, ReadsTiledFiles) {
  test::ScratchDir dir;
  write_raw_exr(dir.file("tiled.exr"), {{0, 0}, {40, 30}}, {{0, 0}, {40, 30}}, true);
  EXPECT_TRUE(io::read_header(dir.file("tiled.exr")).tiled);
  const Image back = io::read_image(dir.file("tiled.exr"));
  ASSERT_EQ(back.width(), 41);
  EXPECT_EQ(back.plane("Y").at(40, 30), expected_raw(40, 30));
  EXPECT_EQ(back.plane("Y").at(17, 3), expected_raw(17, 3));
}

TEST(ExrIo, DataWindowInsideDisplayIsPlacedAndPaddedWithZero) {
  test::ScratchDir dir;
  write_raw_exr(dir.file("crop.exr"), {{0, 0}, {19, 9}}, {{5, 2}, {9, 6}}, false);
  const io::ImageHeader h = io::read_header(dir.file("crop.exr"));
  EXPECT_EQ(h.data_window, (Region{5, 2, 10, 7}));
  const Image back = io::read_image(dir.file("crop.exr"));
  ASSERT_EQ(back.width(), 20);
  ASSERT_EQ(back.height(), 10);
  EXPECT_EQ(back.plane("Y").at(5, 2), expected_raw(5, 2));
  EXPECT_EQ(back.plane("Y").at(9, 6), expected_raw(9, 6));
  EXPECT_EQ(back.plane("Y").at(4, 2), 0.0f);
  EXPECT_EQ(back.plane("Y").at(0, 0), 0.0f);
}

TEST(ExrIo, OverscanIsCroppedToTheDisplayWindow) {
  test::ScratchDir dir;
  write_raw_exr(dir.file("over.exr"), {{0, 0}, {15, 7}}, {{-4, -2}, {19, 9}}, false);
  const Image back = io::read_image(dir.file("over.exr"));
  ASSERT_EQ(back.width(), 16);
  ASSERT_EQ(back.height(), 8);
  EXPECT_EQ(back.plane("Y").at(0, 0), expected_raw(0, 0));
  EXPECT_EQ(back.plane("Y").at(15, 7), expected_raw(15, 7));
}

// The viewer's compiles keep headers (io::HeaderCache): a file that is not the one read must
// never answer from memory. Settle 0 keeps even a file written a moment ago.
TEST(HeaderCache, AFileThatIsNotTheOneReadIsReadAgain) {
  test::ScratchDir dir;
  const std::string path = dir.file("aovs.exr");
  io::HeaderCache cache(0);
  io::write_image(test::make_gradient_image(8, 8, {"R", "G", "B"}), path);
  EXPECT_EQ(cache.get(path).channels.size(), 3u);
  EXPECT_EQ(cache.get(path).channels.size(), 3u);
  // Replaced as the renderer writes (a new file renamed over it).
  io::write_image(test::make_gradient_image(8, 8, {"R", "G", "B", "A"}), path);
  EXPECT_EQ(cache.get(path).channels.size(), 4u);
  // Rewritten in place, another size.
  io::write_image(test::make_gradient_image(16, 12, {"R", "G", "B", "A"}), dir.file("big.exr"));
  test::write_bytes(path, test::read_bytes(dir.file("big.exr")));
  EXPECT_EQ(cache.get(path).width, 16);
  // Gone: the error of a missing file, not the header it had.
  std::filesystem::remove(path);
  try {
    cache.get(path);
    ADD_FAILURE() << "a deleted file's header came from memory";
  } catch (const Failure& f) {
    EXPECT_EQ(f.diagnostic().code, "file-missing");
  }
}

// An in-place rewrite of the same size within the file system's timestamp tick would leave
// device, inode, size and both times as they were (the kernel here has finer times, so
// this machine cannot show that case): by default a just-written file is read every time.
TEST(HeaderCache, AJustRewrittenFileOfTheSameSizeIsReadAgain) {
  test::ScratchDir dir;
  const std::string path = dir.file("aovs.exr");
  io::write_image(test::make_gradient_image(8, 8, {"R", "G", "B", "A"}), path);
  io::HeaderCache cache;
  ASSERT_EQ(cache.get(path).channels.size(), 4u);
  // Channel R renamed S in the header's channel list (still in order), the same bytes
  // otherwise.
  std::string bytes = test::read_bytes(path);
  const size_t list = bytes.find("chlist");
  ASSERT_NE(list, std::string::npos);
  const size_t r = bytes.find(std::string("R\0", 2), list + 7 + 4);
  ASSERT_NE(r, std::string::npos);
  bytes[r] = 'S';
  test::write_bytes(path, bytes);
  const io::ImageHeader again = cache.get(path);
  EXPECT_TRUE(std::any_of(again.channels.begin(), again.channels.end(),
                          [](const auto& c) { return c.name == "S"; }));
}

}  // namespace
}  // namespace inkpass
