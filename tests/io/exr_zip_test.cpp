// EXR through OpenEXR's C core, ZIP/ZIPS with libdeflate (io/exr_chunks.h), against
// OpenEXR's C++ API: decoded pixels bit for bit on a corpus of every compression written
// here with the C++ API and on files from oiiotool; files inkpass writes read back
// identically by OpenEXR and oiiotool; damaged chunks refused.

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfMultiPartOutputFile.h>
#include <OpenEXR/ImfOutputPart.h>
#include <OpenEXR/ImfPartType.h>
#include <OpenEXR/ImfTiledOutputPart.h>
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <random>

#include "core/diagnostics.h"
#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

// Render-like content that deflates (smooth ramps) with every 13th sample random bits:
// NaNs, infinities, denormals and halves of every exponent reach the decoder too.
uint32_t sample_bits(Imf::PixelType type, int x, int y, int channel, std::mt19937& rng) {
  const bool noise = (x * 7 + y * 3 + channel) % 13 == 0;
  const float smooth = 0.01f * float(channel + 1) + 0.003f * float(x) - 0.002f * float(y);
  if (type == Imf::UINT) return noise ? uint32_t(rng()) : uint32_t(x + 3 * y + channel);
  if (type == Imf::HALF) return noise ? rng() & 0xffffu : half(smooth).bits();
  uint32_t bits = 0;
  std::memcpy(&bits, &smooth, 4);
  return noise ? uint32_t(rng()) : bits;
}

struct CorpusFile {
  Imf::Compression compression = Imf::ZIP_COMPRESSION;
  Imath::Box2i display{{0, 0}, {36, 22}};
  Imath::Box2i data{{0, 0}, {36, 22}};
  bool tiled = false;
  Imf::LevelMode levels = Imf::ONE_LEVEL;
  Imf::LineOrder order = Imf::INCREASING_Y;
  int parts = 1;  // a second part is PIZ, with its own channel names
};

const std::vector<std::pair<std::string, Imf::PixelType>> kCorpusChannels = {
    {"A", Imf::HALF}, {"B", Imf::HALF},  {"G", Imf::HALF},
    {"R", Imf::HALF}, {"Z", Imf::FLOAT}, {"id", Imf::UINT}};

// Writes `spec` with OpenEXR's C++ API, every channel of every part filled by sample_bits.
void write_corpus_file(const std::string& path, const CorpusFile& spec) {
  std::vector<Imf::Header> headers;
  for (int p = 0; p < spec.parts; ++p) {
    Imf::Header h(spec.display, spec.data);
    h.compression() = p == 0 ? spec.compression : Imf::PIZ_COMPRESSION;
    h.lineOrder() = spec.order;
    for (const auto& [name, type] : kCorpusChannels)
      h.channels().insert(p == 0 ? name : "extra." + name, Imf::Channel(type));
    if (spec.tiled) {
      h.setTileDescription(Imf::TileDescription(16, 8, spec.levels));
      h.setType(Imf::TILEDIMAGE);
    } else {
      h.setType(Imf::SCANLINEIMAGE);
    }
    h.setName("part" + std::to_string(p));
    headers.push_back(h);
  }
  Imf::MultiPartOutputFile file(path.c_str(), headers.data(), int(headers.size()));
  const int w = spec.data.max.x - spec.data.min.x + 1, h = spec.data.max.y - spec.data.min.y + 1;
  std::mt19937 rng(7);
  for (int p = 0; p < spec.parts; ++p) {
    std::vector<std::vector<uint32_t>> planes;
    Imf::FrameBuffer fb;
    int c = 0;
    for (const auto& [name, type] : kCorpusChannels) {
      std::vector<uint32_t>& plane = planes.emplace_back(size_t(w) * size_t(h));
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) plane[size_t(y) * w + x] = sample_bits(type, x, y, c, rng);
      if (type == Imf::HALF) {  // halves packed two bytes apart: reuse the buffer's front
        auto* halves = reinterpret_cast<uint16_t*>(plane.data());
        for (size_t i = 0; i < plane.size(); ++i) halves[i] = uint16_t(plane[i]);
      }
      const size_t item = type == Imf::HALF ? 2 : 4;
      char* base = reinterpret_cast<char*>(plane.data()) -
                   (std::ptrdiff_t(spec.data.min.x) + std::ptrdiff_t(spec.data.min.y) * w) *
                       std::ptrdiff_t(item);
      fb.insert(p == 0 ? name : "extra." + name, Imf::Slice(type, base, item, item * size_t(w)));
      ++c;
    }
    if (spec.tiled) {
      Imf::TiledOutputPart part(file, p);
      part.setFrameBuffer(fb);
      for (int ly = 0; ly < part.numYLevels(); ++ly)  // MIPMAP: every level gets level 0's data
        for (int lx = 0; lx < part.numXLevels(); ++lx)
          if (spec.levels != Imf::MIPMAP_LEVELS || lx == ly)
            part.writeTiles(0, part.numXTiles(lx) - 1, 0, part.numYTiles(ly) - 1, lx, ly);
    } else {
      Imf::OutputPart part(file, p);
      part.setFrameBuffer(fb);
      part.writePixels(h);
    }
  }
}

// The two decoders give the same image bit for bit (NaN payloads included).
void expect_same_decode(const std::string& path, const std::vector<std::string>& channels = {}) {
  io::ReadOptions fast, reference;
  fast.channels = reference.channels = channels;
  reference.exr_through_openexr_cpp = true;
  const Image a = io::read_image(path, fast);
  const Image b = io::read_image(path, reference);
  ASSERT_EQ(a.width(), b.width());
  ASSERT_EQ(a.height(), b.height());
  ASSERT_EQ(a.channels().size(), b.channels().size());
  for (size_t c = 0; c < a.channels().size(); ++c) {
    const Channel& ca = a.channels()[c];
    const Channel& cb = b.channels()[c];
    ASSERT_EQ(ca.name, cb.name);
    for (int y = 0; y < a.height(); ++y) {
      ASSERT_EQ(std::memcmp(ca.plane.row(y), cb.plane.row(y), size_t(a.width()) * sizeof(float)), 0)
          << path << ": channel " << ca.name << " row " << y;
    }
  }
}

TEST(ExrZip, DecodesEveryCorpusFileInEveryCompressionBitForBitAsOpenExr) {
  test::ScratchDir dir;
  std::vector<CorpusFile> corpus;
  for (Imf::Compression c :
       {Imf::ZIP_COMPRESSION, Imf::ZIPS_COMPRESSION, Imf::NO_COMPRESSION, Imf::RLE_COMPRESSION,
        Imf::PIZ_COMPRESSION, Imf::PXR24_COMPRESSION, Imf::B44_COMPRESSION, Imf::B44A_COMPRESSION,
        Imf::DWAA_COMPRESSION, Imf::DWAB_COMPRESSION}) {
    CorpusFile f;
    f.compression = c;
    corpus.push_back(f);  // 37x23: partial last chunk
    f.display = f.data = {{0, 0}, {0, 0}};
    corpus.push_back(f);  // one pixel
    f.display = {{0, 0}, {129, 69}};
    f.data = {{5, 3}, {100, 60}};
    corpus.push_back(f);  // data window inside the display window
    f.data = {{-9, -17}, {140, 80}};
    corpus.push_back(f);  // overscan on every side
    f.display = {{-20, 10}, {60, 50}};
    f.data = {{-25, 7}, {30, 55}};
    corpus.push_back(f);  // display window not at the origin, overlapping the data window
    f.display = {{0, 0}, {40, 30}};
    f.data = {{0, 0}, {40, 30}};
    f.order = Imf::DECREASING_Y;
    corpus.push_back(f);
    f.order = Imf::INCREASING_Y;
    f.tiled = true;
    corpus.push_back(f);  // tiles 16x8, partial at the right and bottom
    f.data = {{-3, -5}, {50, 33}};
    corpus.push_back(f);  // tiled overscan
    f.levels = Imf::MIPMAP_LEVELS;
    corpus.push_back(f);  // mip-mapped: level 0 is read
    f = {};
    f.compression = c;
    f.parts = 2;
    corpus.push_back(f);  // a ZIP part beside a PIZ part
  }
  int n = 0;
  for (const CorpusFile& spec : corpus) {
    const std::string path = dir.file("corpus" + std::to_string(n++) + ".exr");
    write_corpus_file(path, spec);
    SCOPED_TRACE(path);
    expect_same_decode(path);
    expect_same_decode(path, {"Z", "R"});  // a subset, in another order
  }
}

TEST(ExrZip, DecodesTheRenderersFilesAsOpenExr) {
  for (const char* name : {"golden/render/still_life.exr", "comp/still_life_128x96.exr",
                           "golden/render/still_life_cryptomatte_ranks.exr"}) {
    const std::string path = std::string(INKPASS_SOURCE_DIR) + "/tests/data/" + name;
    ASSERT_EQ(io::read_header(path).compression, "zip") << path;
    expect_same_decode(path);
  }
}

bool have_oiiotool() {
  return std::system("oiiotool --version >/dev/null 2>&1") == 0;
}

TEST(ExrZip, DecodesOiiotoolsFilesAsOpenExr) {
  if (!have_oiiotool()) GTEST_SKIP() << "oiiotool is not installed (openimageio-tools)";
  test::ScratchDir dir;
  const std::string source = dir.file("source.exr");
  io::write_image(test::make_gradient_image(67, 45, {"R", "G", "B", "A", "Z"}), source);
  for (const std::string args : {"-d half --compression zip", "-d float --compression zips",
                                 "-d half --tile 32 16 --compression zip"}) {
    const std::string out = dir.file("oiio.exr");
    const std::string command = "oiiotool " + source + " " + args + " -o " + out;
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
    SCOPED_TRACE(command);
    expect_same_decode(out);
  }
}

// An image whose channels hold every file type's edge cases.
Image image_for_writing(int width, int height) {
  Image image = test::make_gradient_image(width, height, {"R", "G", "B", "A", "Z", "id", "N.X"});
  std::mt19937 rng(3);
  for (Channel& c : image.channels())
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x)
        if ((x + y) % 11 == 0) {
          const uint32_t bits = rng();
          float v;
          std::memcpy(&v, &bits, 4);
          c.plane.at(x, y) = v;  // any float, NaN and infinities included
        }
  return image;
}

// Reads every channel as float with OpenEXR's C++ API, nothing of inkpass in between.
std::vector<std::vector<float>> read_with_openexr(const std::string& path,
                                                  std::vector<std::string>& names) {
  Imf::InputFile in(path.c_str());
  const Imath::Box2i dw = in.header().dataWindow();
  const int w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;
  std::vector<std::vector<float>> planes;
  Imf::FrameBuffer fb;
  names.clear();
  for (auto c = in.header().channels().begin(); c != in.header().channels().end(); ++c) {
    names.push_back(c.name());
    std::vector<float>& p = planes.emplace_back(size_t(w) * size_t(h));
    fb.insert(c.name(),
              Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(p.data()), 4, 4 * size_t(w)));
  }
  in.setFrameBuffer(fb);
  in.readPixels(dw.min.y, dw.max.y);
  return planes;
}

TEST(ExrZip, WritesFilesOpenExrAndOiiotoolReadAsItsOwn) {
  test::ScratchDir dir;
  for (auto compression : {io::Compression::zip, io::Compression::zips}) {
    for (auto [w, h] : {std::pair{1, 1}, {37, 23}, {700, 150}}) {
      SCOPED_TRACE(std::string(io::to_string(compression)) + " " + std::to_string(w) + "x" +
                   std::to_string(h));
      Image image = image_for_writing(w, h);
      image.metadata()["comment"] = std::string("written by the test");
      image.metadata()["frame"] = 12;
      image.metadata()["exposure"] = 1.5f;
      Matrix44 m{};
      for (int i = 0; i < 16; ++i) m[size_t(i)] = float(i) * 0.5f;
      image.metadata()["worldToCamera"] = m;
      io::WriteOptions options;
      options.compression = compression;
      options.channel_types = {{"Z", io::PixelType::float32}, {"id", io::PixelType::uint32}};
      const std::string ours = dir.file("ours.exr"), theirs = dir.file("theirs.exr");
      std::filesystem::remove(ours);
      std::filesystem::remove(theirs);
      io::write_image(image, ours, options);
      options.exr_zip_through_openexr = true;
      io::write_image(image, theirs, options);

      std::vector<std::string> names_ours, names_theirs;
      const auto a = read_with_openexr(ours, names_ours);
      const auto b = read_with_openexr(theirs, names_theirs);
      ASSERT_EQ(names_ours, names_theirs);
      for (size_t c = 0; c < a.size(); ++c)
        EXPECT_EQ(std::memcmp(a[c].data(), b[c].data(), a[c].size() * sizeof(float)), 0)
            << names_ours[c];
      const io::ImageHeader ha = io::read_header(ours), hb = io::read_header(theirs);
      EXPECT_EQ(ha.channels, hb.channels);
      EXPECT_EQ(ha.compression, io::to_string(compression));
      EXPECT_EQ(ha.metadata, hb.metadata);

      if (have_oiiotool()) {  // idiff: 0 means every pixel of every channel is equal
        const std::string command = "idiff -q -fail 0 -warn 0 " + ours + " " + theirs;
        EXPECT_EQ(std::system(command.c_str()), 0) << command;
      }
    }
  }
}

// A multi-part file (one part per layer) holds the same image; a read of some channels
// decodes only their parts: damage in a part not asked for goes unseen.
TEST(ExrZip, MultipartFilesDecodeOnlyThePartsAsked) {
  test::ScratchDir dir;
  const Image image =
      image_for_writing(53, 41);  // R G B A Z id N.X: parts "rgba" (6 channels) and "N"
  io::WriteOptions options;
  options.exr_multipart = true;
  const std::string path = dir.file("multi.exr");
  io::write_image(image, path, options);
  EXPECT_EQ(std::get<int>(io::read_header(path).metadata.at("inkpass/parts")), 2);
  expect_same_decode(path);

  // The "N" part is written last: damage its chunks (the end of the file, before nothing).
  std::string bytes = test::read_bytes(path);
  for (size_t i = bytes.size() - 200; i < bytes.size(); ++i) bytes[i] = char(bytes[i] ^ 0x33);
  test::write_bytes(path, bytes);
  io::ReadOptions rgba;
  rgba.channels = {"R", "G", "B", "A"};
  const Image read = io::read_image(path, rgba);
  EXPECT_EQ(read.plane("G").at(7, 9), half(image.plane("G").at(7, 9)));
  EXPECT_THROW(io::read_image(path), Failure);  // all channels: the damaged part too

  options.compression = io::Compression::piz;
  try {
    io::write_image(image, dir.file("piz.exr"), options);
    ADD_FAILURE() << "a multi-part PIZ file was written";
  } catch (const Failure& f) {
    EXPECT_EQ(f.diagnostic().code, "exr-multipart-compression");
    EXPECT_EQ(f.exit_code(), ExitCode::usage);
  }
}

TEST(ExrZip, DamagedChunksAreRefusedAsBefore) {
  test::ScratchDir dir;
  const std::string path = dir.file("damaged.exr");
  io::write_image(test::make_gradient_image(64, 64, {"R", "G", "B"}), path);
  const std::string bytes = test::read_bytes(path);
  // Overwrite 64 bytes in the middle of the chunk data: the zlib stream no longer inflates
  // to the chunk's size (or its checksum fails).
  for (const size_t at : {bytes.size() / 2, bytes.size() - 80}) {
    std::string damaged = bytes;
    for (size_t i = 0; i < 64; ++i) damaged[at + i] = char(0x5a ^ damaged[at + i]);
    test::write_bytes(path, damaged);
    for (bool through_openexr : {false, true}) {
      io::ReadOptions options;
      options.exr_through_openexr_cpp = through_openexr;
      try {
        io::read_image(path, options);
        ADD_FAILURE() << "a damaged chunk was read (offset " << at << ")";
      } catch (const Failure& f) {
        EXPECT_EQ(f.exit_code(), ExitCode::malformed_input);
        EXPECT_EQ(f.diagnostic().code, "exr-truncated") << f.what();
        EXPECT_EQ(f.diagnostic().where.file, path);
      }
    }
  }
}

}  // namespace
}  // namespace inkpass
