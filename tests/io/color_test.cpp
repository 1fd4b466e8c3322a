// PNG/JPEG through OCIO: 0.18 scene-linear grey is 118/255 in an sRGB PNG, not 46; data is
// never converted; alpha is unpremultiplied on write and premultiplied on read.

#include "io/color.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <vector>

#include "core/diagnostics.h"
#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

std::vector<unsigned char> raw_png_pixels(const std::string& path, int* channels) {
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(path, &config);
  EXPECT_TRUE(in) << OIIO::geterror();
  const auto& spec = in->spec();
  *channels = spec.nchannels;
  std::vector<unsigned char> pixels(size_t(spec.width * spec.height * spec.nchannels));
  in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, pixels.data());
  return pixels;
}

Image flat_rgb(float r, float g, float b, int w = 4, int h = 3) {
  Image image(w, h);
  image.add_channel("R").fill(r);
  image.add_channel("G").fill(g);
  image.add_channel("B").fill(b);
  return image;
}

// The Write node's and the viewer's 8-bit codes come from the display transform's code
// table (color.h) where it has one: it must give exactly what the transform and the
// quantisation give, for every input. Checked on every 251st float from 0 to 2 (the display
// range and past it: 4.3 million, a prime stride so every mantissa position is met), on
// negatives, the extremes, NaN and denormals; a transform that mixes channels has no table.
TEST(ColorIo, DisplayCodeTableEqualsTheTransformForEveryInput) {
  for (const char* view : {"Standard", "Raw"}) {
    const io::ColorTransform t = io::display_transform("sRGB", view);
    const io::DisplayCodes8* codes = t.codes8();
    ASSERT_NE(codes, nullptr) << view;
    std::vector<float> inputs;
    for (uint32_t bits = 0; bits <= 0x40000000u; bits += 251) {
      float f;
      std::memcpy(&f, &bits, sizeof f);
      inputs.push_back(f);
    }
    for (float f : {-0.0f, -1e-30f, -0.5f, -1e30f, 1e30f, 3.0f, 1e-45f,
                    std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
                    std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::min()})
      inputs.push_back(f);
    const int n = int(inputs.size());
    std::vector<float> r = inputs, g = inputs, b = inputs;
    // Channels differ so each is checked at another input than its neighbours.
    std::reverse(g.begin(), g.end());
    std::rotate(b.begin(), b.begin() + n / 3, b.end());
    const std::vector<float> in[3] = {r, g, b};
    t.apply_rows(r.data(), g.data(), b.data(), nullptr, n, 1, n);
    const std::vector<float>* out[3] = {&r, &g, &b};
    size_t wrong = 0;
    for (int c = 0; c < 3; ++c)
      for (int i = 0; i < n; ++i) {
        float f = (*out[c])[size_t(i)];
        f = std::isnan(f) ? 0.0f : std::clamp(f, 0.0f, 1.0f);
        wrong += codes->code(c, in[c][size_t(i)]) != uint8_t(std::nearbyint(f * 255.0f));
      }
    EXPECT_EQ(wrong, 0u) << view;
  }
  EXPECT_EQ(io::colorspace_transform("lin_rec709", "ACES2065-1").codes8(), nullptr);
}

TEST(ColorIo, BundledConfigIsFoundAndNamed) {
  const auto info = io::color_config_info();
  if (std::getenv("OCIO") == nullptr) {
    EXPECT_EQ(info.origin, "bundled");
  }
  EXPECT_EQ(info.default_display, "sRGB");
}

TEST(ColorIo, BundledConfigPassesOciocheck) {
  const std::string config = std::string(INKPASS_SOURCE_DIR) + "/samples/ocio/config.ocio";
  if (std::system("command -v ociocheck > /dev/null") != 0) INKPASS_SKIP_OPTIONAL("no ociocheck");
  EXPECT_EQ(std::system(("ociocheck --iconfig " + config + " > /dev/null 2>&1").c_str()), 0);
}

TEST(ColorIo, MidGreyIs118InAnSrgbPng) {
  test::ScratchDir dir;
  io::write_image(flat_rgb(0.18f, 0.18f, 0.18f), dir.file("grey.png"));
  int nch = 0;
  const auto px = raw_png_pixels(dir.file("grey.png"), &nch);
  ASSERT_EQ(nch, 3);
  EXPECT_EQ(int(px[0]), 118);
  EXPECT_EQ(int(px[1]), 118);
  EXPECT_EQ(int(px[2]), 118);
}

// A one-channel image is a grey PNG through the same display transform as R = G = B, on
// every row of a frame taller than one block of rows.
TEST(ColorIo, OneChannelImageIsAGreyPngThroughTheDisplayTransform) {
  test::ScratchDir dir;
  Image image(7, 150);
  Plane& y = image.add_channel("Y");
  for (int row = 0; row < 150; ++row)
    for (int x = 0; x < 7; ++x) y.at(x, row) = row % 2 ? 0.18f : 1.0f;
  io::write_image(image, dir.file("y.png"));
  int nch = 0;
  const auto px = raw_png_pixels(dir.file("y.png"), &nch);
  ASSERT_EQ(nch, 1);
  for (int row = 0; row < 150; ++row)
    ASSERT_EQ(int(px[size_t(row) * 7 + 3]), row % 2 ? 118 : 255) << "row " << row;
}

TEST(ColorIo, SrgbCurveEndpointsAndLinearToe) {
  test::ScratchDir dir;
  Image image = flat_rgb(0.0f, 1.0f, 0.002f);
  io::write_image(image, dir.file("e.png"));
  int nch = 0;
  const auto px = raw_png_pixels(dir.file("e.png"), &nch);
  EXPECT_EQ(int(px[0]), 0);
  EXPECT_EQ(int(px[1]), 255);
  EXPECT_EQ(int(px[2]), int(std::lround(0.002 * 12.92 * 255)));  // the linear segment
}

TEST(ColorIo, DataIsWrittenAsIs) {
  test::ScratchDir dir;
  Image mask(4, 4);
  mask.add_channel("hull.A").fill(0.18f);
  io::WriteOptions options;
  options.data = true;
  io::write_image(mask, dir.file("mask.png"), options);
  int nch = 0;
  const auto px = raw_png_pixels(dir.file("mask.png"), &nch);
  ASSERT_EQ(nch, 1);
  EXPECT_EQ(int(px[0]), int(std::lround(0.18 * 255)));  // 46: no display transform
}

TEST(ColorIo, AlphaIsUnpremultipliedBeforeTheDisplayTransform) {
  test::ScratchDir dir;
  Image image = flat_rgb(0.09f, 0.09f, 0.09f);  // 0.18 grey at 50% coverage, premultiplied
  image.add_channel("A").fill(0.5f);
  io::write_image(image, dir.file("a.png"));
  int nch = 0;
  const auto px = raw_png_pixels(dir.file("a.png"), &nch);
  ASSERT_EQ(nch, 4);
  EXPECT_EQ(int(px[0]), 118);
  EXPECT_EQ(int(px[3]), 128);
}

// The zlib level changes the file's size, never its pixels; outside 0..9 it is refused and
// no file is left.
TEST(ColorIo, PngCompressionLevelChangesSizeNotPixels) {
  test::ScratchDir dir;
  Image image(256, 128);
  for (const char* name : {"R", "G", "B"}) {
    Plane& p = image.add_channel(name);
    for (int y = 0; y < 128; ++y)
      for (int x = 0; x < 256; ++x) p.at(x, y) = float((x * 7 + y * 3 + name[0]) % 97) / 97.0f;
  }
  std::vector<uintmax_t> sizes;
  std::vector<std::vector<unsigned char>> pixels;
  for (int level : {0, 3, 9}) {
    io::WriteOptions options;
    options.png_compression = level;
    const std::string path = dir.file("level" + std::to_string(level) + ".png");
    io::write_image(image, path, options);
    sizes.push_back(std::filesystem::file_size(path));
    int nch = 0;
    pixels.push_back(raw_png_pixels(path, &nch));
  }
  EXPECT_GE(sizes[0], uintmax_t(256 * 128 * 3));  // stored: at least the raw bytes
  EXPECT_LT(sizes[1], sizes[0]);
  EXPECT_LE(sizes[2], sizes[1]);
  EXPECT_EQ(pixels[1], pixels[0]);
  EXPECT_EQ(pixels[2], pixels[0]);

  io::WriteOptions bad;
  bad.png_compression = 10;
  try {
    io::write_image(image, dir.file("bad.png"), bad);
    ADD_FAILURE() << "level 10 was accepted";
  } catch (const Failure& f) {
    EXPECT_EQ(f.diagnostic().code, "write-png-compression");
    EXPECT_EQ(f.exit_code(), ExitCode::usage);
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("bad.png")));
}

TEST(ColorIo, PngReadsBackLinearAndPremultiplied) {
  test::ScratchDir dir;
  Image image = flat_rgb(0.09f, 0.09f, 0.09f);
  image.add_channel("A").fill(0.5f);
  io::WriteOptions options;
  options.bits = 16;
  io::write_image(image, dir.file("rt.png"), options);
  const Image back = io::read_image(dir.file("rt.png"));
  EXPECT_NEAR(back.plane("R").at(1, 1), 0.09f, 1e-4f);
  EXPECT_NEAR(back.plane("A").at(1, 1), 0.5f, 1e-4f);
}

TEST(ColorIo, JpegDropsAlphaAndKeepsTheTransform) {
  test::ScratchDir dir;
  io::write_image(flat_rgb(0.18f, 0.18f, 0.18f, 16, 16), dir.file("g.jpg"));
  const Image back = io::read_image(dir.file("g.jpg"));
  EXPECT_FALSE(back.has_channel("A"));
  EXPECT_NEAR(back.plane("G").at(8, 8), 0.18f, 0.005f);
}

TEST(ColorIo, UnknownDisplayAndViewListTheChoices) {
  test::ScratchDir dir;
  io::WriteOptions options;
  options.display = "P3";
  try {
    io::write_image(flat_rgb(0.5f, 0.5f, 0.5f), dir.file("x.png"), options);
    FAIL();
  } catch (const Failure& f) {
    EXPECT_EQ(f.diagnostic().code, "color-display");
    EXPECT_NE(f.diagnostic().hint.find("'sRGB'"), std::string::npos) << f.what();
  }
  options.display = "sRGB";
  options.view = "Filmic";
  try {
    io::write_image(flat_rgb(0.5f, 0.5f, 0.5f), dir.file("x.png"), options);
    FAIL();
  } catch (const Failure& f) {
    EXPECT_NE(f.diagnostic().hint.find("'Standard'"), std::string::npos) << f.what();
  }
  EXPECT_TRUE(dir.entries().empty());
}

TEST(ColorIo, RawViewWritesValuesUnconverted) {
  test::ScratchDir dir;
  io::WriteOptions options;
  options.view = "Raw";
  io::write_image(flat_rgb(0.18f, 0.18f, 0.18f), dir.file("raw.png"), options);
  int nch = 0;
  EXPECT_EQ(int(raw_png_pixels(dir.file("raw.png"), &nch)[0]), 46);
}

TEST(ColorIo, ColorspaceTransformRoundTrips) {
  Image image = flat_rgb(0.18f, 0.5f, 2.0f);
  Plane& r = image.plane("R");
  Plane& g = image.plane("G");
  Plane& b = image.plane("B");
  io::colorspace_transform("scene_linear", "sRGB").apply(r, g, b);
  EXPECT_NEAR(r.at(0, 0), 0.4614f, 1e-3f);
  io::to_scene_linear("sRGB").apply(r, g, b);
  EXPECT_NEAR(r.at(0, 0), 0.18f, 1e-5f);
  EXPECT_NEAR(b.at(0, 0), 2.0f, 1e-4f);
  EXPECT_THROW(io::to_scene_linear("ACEScg-nope"), Failure);
}

// The ACES studio config (OCIO's, BSD-3-Clause, tests/data/ocio): scene_linear is ACEScg and
// no colour space is named "sRGB". A file's colour still comes in as what the file says it
// is: an 8-bit sRGB PNG and a Rec.709-primaries EXR each equal the config's own named
// colour space for that encoding, converted to ACEScg; under the bundled config (Rec.709
// scene_linear) the EXR's primaries change nothing, bit for bit.
TEST(ColorIo, FileColourComesFromTheFileUnderTheAcesStudioConfig) {
  struct RestoreConfig {
    ~RestoreConfig() { io::set_color_config_override(""); }
  } restore;
  io::set_color_config_override(std::string(INKPASS_SOURCE_DIR) +
                                "/tests/data/ocio/studio-config-v1.0.0_aces-v1.3_ocio-v2.1.ocio");
  auto expect = [](const std::string& space, float r, float g, float b, const Image& got) {
    Image want = flat_rgb(r, g, b, got.width(), got.height());
    io::to_scene_linear(space).apply(want.plane("R"), want.plane("G"), want.plane("B"));
    for (const char* c : {"R", "G", "B"})
      EXPECT_NEAR(got.plane(c).at(1, 1), want.plane(c).at(1, 1), 2e-4f) << space << " " << c;
  };
  // Rec.709 linear (0.5, 0.1, 0.02) as an EXR says it: chromaticities.
  const io::ColorTransform exr =
      io::file_to_scene_linear("", {"shot.exr", "", Chromaticities{}, true});
  Image linear = flat_rgb(0.5f, 0.1f, 0.02f);
  exr.apply(linear.plane("R"), linear.plane("G"), linear.plane("B"));
  expect("Linear Rec.709 (sRGB)", 0.5f, 0.1f, 0.02f, linear);
  EXPECT_GT(linear.plane("R").at(1, 1) - linear.plane("B").at(1, 1), 0.3f);  // still orange
  // The file's name for its space is used when the config knows it.
  std::string used;
  io::file_to_scene_linear("", {"shot.exr", "ACEScg", Chromaticities{}, true}, &used);
  EXPECT_EQ(used, "the file's colour space 'ACEScg'");
  // An 8-bit sRGB PNG loads (it had failed: "unknown OCIO colour space 'sRGB'").
  test::ScratchDir dir;
  io::set_color_config_override("");
  io::WriteOptions raw;
  raw.data = true;
  io::write_image(flat_rgb(0.8f, 0.4f, 0.2f), dir.file("codes.png"), raw);
  io::set_color_config_override(std::string(INKPASS_SOURCE_DIR) +
                                "/tests/data/ocio/studio-config-v1.0.0_aces-v1.3_ocio-v2.1.ocio");
  const Image png = io::read_image(dir.file("codes.png"));
  expect("sRGB - Texture", std::nearbyint(0.8f * 255) / 255, std::nearbyint(0.4f * 255) / 255,
         std::nearbyint(0.2f * 255) / 255, png);
  // A colour space chosen by name wins; an unknown one is an error that says so.
  used.clear();
  io::file_to_scene_linear("ACEScct", {"shot.exr", "", Chromaticities{}, true}, &used);
  EXPECT_EQ(used, "the colorspace 'ACEScct'");
  EXPECT_THROW(io::file_to_scene_linear("ACEScg-nope", {"shot.exr", "", std::nullopt, true}),
               Failure);

  // A file whose chromaticities make no colour space is refused, naming it.
  Chromaticities flat;
  flat.xy = {0.3f, 0.3f, 0.3f, 0.3f, 0.3f, 0.3f, 0.3127f, 0.329f};  // one point thrice
  try {
    io::file_to_scene_linear("", {"flat.exr", "", flat, true});
    ADD_FAILURE() << "degenerate chromaticities were taken";
  } catch (const Failure& f) {
    EXPECT_EQ(f.diagnostic().code, "exr-chromaticities");
    EXPECT_EQ(f.diagnostic().where.file, "flat.exr");
    EXPECT_EQ(f.exit_code(), ExitCode::malformed_input);
  }
  flat.xy[1] = 0.0f;  // a y of 0
  EXPECT_THROW(io::file_to_scene_linear("", {"flat.exr", "", flat, true}), Failure);

  io::set_color_config_override("");
  const io::ColorTransform bundled =
      io::file_to_scene_linear("", {"shot.exr", "", Chromaticities{}, true});
  EXPECT_TRUE(bundled.is_noop());
}

// A file says what colour management made it: a PNG its config, display and view (the
// defaults resolved), a data PNG nothing of the kind.
TEST(ColorIo, WrittenFilesRecordTheirColourManagement) {
  test::ScratchDir dir;
  io::write_image(flat_rgb(0.18f, 0.18f, 0.18f), dir.file("shown.png"));
  const io::ImageHeader shown = io::read_header(dir.file("shown.png"));
  auto text = [](const io::ImageHeader& h, const std::string& key) {
    auto it = h.metadata.find(key);
    return it == h.metadata.end() ? std::string("(none)") : std::get<std::string>(it->second);
  };
  EXPECT_EQ(text(shown, "inkpass/ocio:display"), "sRGB");
  EXPECT_EQ(text(shown, "inkpass/ocio:view"), "Standard");
  EXPECT_NE(text(shown, "inkpass/ocio:config").find("inkpass-default ("), std::string::npos)
      << text(shown, "inkpass/ocio:config");
  io::WriteOptions raw;
  raw.data = true;
  io::write_image(flat_rgb(0.18f, 0.18f, 0.18f), dir.file("data.png"), raw);
  EXPECT_EQ(text(io::read_header(dir.file("data.png")), "inkpass/ocio:view"), "(none)");
  const Metadata exr = io::scene_linear_record();
  EXPECT_EQ(std::get<std::string>(exr.at("oiio:ColorSpace")), "Linear Rec.709 (sRGB)");
}

}  // namespace
}  // namespace inkpass
