// Untrusted input: truncated EXRs, random bytes named .exr, headers claiming absurd sizes,
// deep files. Each is a Failure with exit code 3 and a message naming the file, in the
// library and through the CLI (the sanitizer build runs these too).

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <random>

#include "core/diagnostics.h"
#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

std::string write_valid_exr(const test::ScratchDir& dir, const std::string& name,
                            io::Compression compression = io::Compression::zip) {
  io::WriteOptions options;
  options.compression = compression;
  const std::string path = dir.file(name);
  io::write_image(test::make_gradient_image(128, 128, {"R", "G", "B", "A", "Z"}), path, options);
  return path;
}

// Rewrites a box2i attribute (dataWindow / displayWindow) of an EXR header in place.
void patch_box(std::string& bytes, const std::string& attribute, int xmax, int ymax) {
  const std::string key = attribute + std::string(1, '\0') + "box2i" + std::string(1, '\0');
  const auto at = bytes.find(key);
  ASSERT_NE(at, std::string::npos) << attribute;
  const size_t values = at + key.size() + 4;  // skip the attribute size
  std::memcpy(&bytes[values + 8], &xmax, 4);
  std::memcpy(&bytes[values + 12], &ymax, 4);
}

void expect_malformed(const std::string& path, const std::string& code) {
  try {
    io::read_image(path);
    FAIL() << "expected a Failure for " << path;
  } catch (const Failure& f) {
    EXPECT_EQ(f.exit_code(), ExitCode::malformed_input);
    EXPECT_EQ(f.diagnostic().code, code) << f.what();
    EXPECT_EQ(f.diagnostic().where.file, path);
    EXPECT_EQ(std::string(f.what()).find('\n'), std::string::npos) << "one line: " << f.what();
  }
  // Through the CLI: a decode that fails exits 3, names the file, and writes no output.
  const std::string out = path + ".out.exr";
  const auto cli = test::run_inkpass({"convert", path, out});
  EXPECT_EQ(cli.exit_code, 3) << cli.err;
  EXPECT_NE(cli.err.find(path), std::string::npos) << cli.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(BadInput, TruncatedExr) {
  test::ScratchDir dir;
  for (auto compression : {io::Compression::zip, io::Compression::none, io::Compression::piz}) {
    const std::string path = write_valid_exr(dir, "t.exr", compression);
    std::string bytes = test::read_bytes(path);
    test::write_bytes(path, bytes.substr(0, bytes.size() * 2 / 3));
    expect_malformed(path, "exr-truncated");
  }
}

// Offset of the chunk offset table of a single-part scanline EXR: right after the header's
// attribute list ("name\0type\0" int32 size, value; an empty name ends it).
size_t offset_table_start(const std::string& bytes) {
  size_t at = 8;  // magic number and version
  while (bytes.at(at) != '\0') {
    at = bytes.find('\0', at) + 1;  // name
    at = bytes.find('\0', at) + 1;  // type
    int32_t size = 0;
    std::memcpy(&size, &bytes.at(at), 4);
    at += 4 + size_t(size);
  }
  return at + 1;
}

// A single-part scanline file ends where its last chunk ends: bytes after it mean the
// header declares fewer rows than the file holds (a damaged data window), in any
// compression.
TEST(BadInput, ExrWithBytesAfterItsLastChunk) {
  test::ScratchDir dir;
  for (io::Compression compression :
       {io::Compression::zip, io::Compression::rle, io::Compression::none, io::Compression::piz}) {
    const std::string path = write_valid_exr(dir, "tail.exr", compression);
    EXPECT_NO_THROW(io::read_image(path)) << io::to_string(compression);
    test::write_bytes(path, test::read_bytes(path) + std::string(100, '\0'));
    SCOPED_TRACE(io::to_string(compression));
    expect_malformed(path, "exr-malformed");
    std::filesystem::remove(path);
  }
}

TEST(BadInput, ExrWhoseWriterNeverFinished) {
  // OpenEXR writes the chunk offset table last: a writer killed mid-frame leaves it zeroed
  // and the file short.
  test::ScratchDir dir;
  const std::string path = write_valid_exr(dir, "unfinished.exr", io::Compression::none);
  std::string bytes = test::read_bytes(path);
  const size_t table = offset_table_start(bytes);
  std::fill(bytes.begin() + std::ptrdiff_t(table), bytes.begin() + std::ptrdiff_t(table + 128 * 8),
            '\0');
  test::write_bytes(path, bytes.substr(0, bytes.size() * 2 / 3));
  expect_malformed(path, "exr-truncated");
}

TEST(BadInput, ExrCutInsideTheHeader) {
  test::ScratchDir dir;
  const std::string path = write_valid_exr(dir, "h.exr");
  test::write_bytes(path, test::read_bytes(path).substr(0, 60));
  expect_malformed(path, "exr-truncated");
}

TEST(BadInput, RandomBytesNamedExr) {
  test::ScratchDir dir;
  std::mt19937 rng(1234);
  std::string bytes(4096, '\0');
  for (char& c : bytes) c = char(rng() & 0xff);
  const std::string path = dir.file("noise.exr");
  test::write_bytes(path, bytes);
  expect_malformed(path, "exr-not-exr");
}

TEST(BadInput, RandomBytesAfterAValidMagicNumber) {
  test::ScratchDir dir;
  std::mt19937 rng(99);
  std::string bytes = "\x76\x2f\x31\x01\x02\x00\x00\x00";
  for (int i = 0; i < 4096; ++i) bytes += char(rng() & 0xff);
  const std::string path = dir.file("magic.exr");
  test::write_bytes(path, bytes);
  expect_malformed(path, "exr-malformed");
}

TEST(BadInput, HeaderClaimingAHugeImage) {
  test::ScratchDir dir;
  const std::string path = write_valid_exr(dir, "huge.exr");
  std::string bytes = test::read_bytes(path);
  patch_box(bytes, "dataWindow", 99999, 99999);
  patch_box(bytes, "displayWindow", 99999, 99999);
  test::write_bytes(path, bytes);
  expect_malformed(path, "image-too-large");
}

TEST(BadInput, HeaderWithAnInvertedWindow) {
  test::ScratchDir dir;
  const std::string path = write_valid_exr(dir, "inv.exr");
  std::string bytes = test::read_bytes(path);
  patch_box(bytes, "dataWindow", -5, -5);
  test::write_bytes(path, bytes);
  expect_malformed(path, "exr-malformed");
}

TEST(BadInput, DecodedSizeLimit) {
  test::ScratchDir dir;
  const std::string path = write_valid_exr(dir, "big.exr");
  io::ReadOptions options;
  options.limits.max_bytes = 100 * 1024;  // 128x128x5 floats is 320 KiB
  try {
    io::read_image(path, options);
    FAIL();
  } catch (const Failure& f) {
    EXPECT_EQ(f.diagnostic().code, "image-too-large");
  }
}

TEST(BadInput, MissingFileAndFolder) {
  test::ScratchDir dir;
  expect_malformed(dir.file("nothing.exr"), "file-missing");
  EXPECT_THROW(io::read_image(dir.path().string()), Failure);
}

TEST(BadInput, RandomBytesNamedPng) {
  test::ScratchDir dir;
  const std::string path = dir.file("noise.png");
  test::write_bytes(path, std::string(2000, '\x5a'));
  expect_malformed(path, "image-format");
}

TEST(BadInput, FormatsOutsidePngJpegTiffAreRefused) {
  test::ScratchDir dir;
  const std::string path = dir.file("pic.gif");
  test::write_bytes(path, "GIF89a" + std::string(100, '\0'));
  expect_malformed(path, "image-format");
}

TEST(BadInput, PngHeaderWithGarbageAfterIt) {
  test::ScratchDir dir;
  const std::string path = dir.file("garbage.png");
  test::write_bytes(path, "\x89PNG\r\n\x1a\n" + std::string(500, '\x33'));
  expect_malformed(path, "image-unreadable");
}

TEST(BadInput, TruncatedPng) {
  test::ScratchDir dir;
  const std::string path = dir.file("cut.png");
  io::write_image(test::make_gradient_image(64, 64, {"R", "G", "B"}), path);
  const std::string bytes = test::read_bytes(path);
  test::write_bytes(path, bytes.substr(0, bytes.size() / 2));
  EXPECT_THROW(io::read_image(path), Failure);
}

}  // namespace
}  // namespace inkpass

namespace inkpass {
namespace {

// Every single-bit flip in a real header and its offset table (issue 18, "damaged inputs are
// reported, not guessed at"): the read either gives exactly the pixels of the undamaged file
// or is a Failure naming the file, exit 3. Never other pixels without a message, another
// exception, a crash or a hang (the sanitizer build runs this too). Half and float channels,
// so a flipped type changes chunk sizes: before the C core decoded every compression, a
// type flipped from half to uint decoded to garbage with exit 0. A flip of the display
// window reads a differently framed image, which is what such a header says, and a float
// channel retyped as uint (or back) cannot be told from the bytes: those reads are counted
// apart.
// The header attribute that byte `at` belongs to (for failure messages).
std::string attribute_at(const std::string& bytes, size_t at) {
  if (at < 8) return "magic number and version";
  size_t start = 8;
  while (bytes.at(start) != '\0') {
    const size_t name_end = bytes.find('\0', start);
    const size_t type_end = bytes.find('\0', name_end + 1);
    int32_t size = 0;
    std::memcpy(&size, &bytes.at(type_end + 1), 4);
    const size_t end = type_end + 5 + size_t(size);
    if (at < end)
      return bytes.substr(start, name_end - start) + " (byte " + std::to_string(at - start) +
             " of the attribute)";
    start = end;
  }
  return at == start ? "the header's end" : "the offset table";
}

// A channel type changed to another of the same size (float and uint): the chunk sizes are
// those of the undamaged file, and EXR has no checksum to tell. Counted apart.
bool same_size_retype(const io::ImageHeader& a, const io::ImageHeader& b) {
  if (a.channels.size() != b.channels.size()) return false;
  bool retyped = false;
  for (size_t c = 0; c < a.channels.size(); ++c) {
    if (a.channels[c].type == b.channels[c].type) continue;
    if (a.channels[c].type == io::PixelType::half || b.channels[c].type == io::PixelType::half)
      return false;
    retyped = true;
  }
  return retyped;
}

bool same_pixels(const Image& a, const Image& b) {
  if (a.channels().size() != b.channels().size()) return false;
  for (size_t c = 0; c < a.channels().size(); ++c)
    for (int y = 0; y < a.height(); ++y)
      if (std::memcmp(a.channels()[c].plane.row(y), b.channels()[c].plane.row(y),
                      size_t(a.width()) * sizeof(float)) != 0)
        return false;
  return true;
}

TEST(BadInput, EveryOneBitFlipOfAHeaderIsReadAsBeforeOrRefused) {
  for (io::Compression compression :
       {io::Compression::zip, io::Compression::rle, io::Compression::piz}) {
    SCOPED_TRACE(io::to_string(compression));
    test::ScratchDir dir;
    io::WriteOptions options;
    options.compression = compression;
    options.channel_types = {{"Z", io::PixelType::float32}};
    const std::string original = dir.file("original.exr");
    io::write_image(test::make_gradient_image(12, 8, {"R", "G", "B", "A", "Z"}), original, options);
    const Image expected = io::read_image(original);
    const std::string bytes = test::read_bytes(original);
    const size_t end = offset_table_start(bytes) + 8;  // the header and the first offset
    ASSERT_LT(end, bytes.size());
    const std::string path = dir.file("flipped.exr");
    int same = 0, reframed = 0, retyped = 0, refused = 0;
    for (size_t byte = 0; byte < end; ++byte) {
      for (int bit = 0; bit < 8; ++bit) {
        std::string flipped = bytes;
        flipped[byte] = char(flipped[byte] ^ (1 << bit));
        test::write_bytes(path, flipped);
        try {
          const Image image = io::read_image(path);
          if (same_size_retype(io::read_header(original), io::read_header(path))) {
            ++retyped;
          } else if (image.width() != expected.width() || image.height() != expected.height()) {
            EXPECT_LE(image.width() * int64_t(image.height()), int64_t(1) << 24)
                << "byte " << byte << " bit " << bit;
            ++reframed;
          } else if (same_pixels(image, expected)) {
            ++same;
          } else {
            ADD_FAILURE() << "byte " << byte << " bit " << bit << ", in "
                          << attribute_at(bytes, byte)
                          << ": read without an error, to other pixels";
          }
        } catch (const Failure& f) {
          EXPECT_EQ(f.exit_code(), ExitCode::malformed_input)
              << "byte " << byte << ": " << f.what();
          EXPECT_EQ(f.diagnostic().where.file, path) << "byte " << byte << ": " << f.what();
          ++refused;
        } catch (const std::exception& e) {
          ADD_FAILURE() << "byte " << byte << " bit " << bit << ": " << e.what();
        }
      }
    }
    // All outcomes occur: flips in names of optional attributes read the same, flips in the
    // display window reframe, flips in the magic number, versions, types and sizes are
    // refused.
    RecordProperty(std::string(io::to_string(compression)) + "_same", same);
    RecordProperty(std::string(io::to_string(compression)) + "_reframed", reframed);
    RecordProperty(std::string(io::to_string(compression)) + "_retyped", retyped);
    RecordProperty(std::string(io::to_string(compression)) + "_refused", refused);
    EXPECT_GT(same, 0);
    EXPECT_GT(reframed, 0);
    EXPECT_GT(refused, 8 * 8);
  }
}

}  // namespace
}  // namespace inkpass
