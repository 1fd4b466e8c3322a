// OpenEXR reading and writing through OpenEXR's own FrameBuffer API, straight into (and out
// of) planar float slices: design.md measured it 2-3x faster than OIIO's read_image. ZIP
// and ZIPS parts go through the C core and libdeflate instead (exr_chunks.h).

#include <Imath/half.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfChromaticitiesAttribute.h>
#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIO.h>
#include <OpenEXR/ImfInputPart.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfMultiPartInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfPartType.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfTestFile.h>
#include <OpenEXR/ImfTileDescriptionAttribute.h>
#include <OpenEXR/ImfTiledInputPart.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <fstream>
#include <map>
#include <memory>
#include <set>

#include "core/diagnostics.h"
#include "core/parallel.h"
#include "io/exr_chunks.h"
#include "io/formats.h"

namespace inkpass::io::detail {
namespace {

// Header attributes that describe the file's structure, not the image: never metadata.
const std::set<std::string, std::less<>> kStructuralAttributes = {
    "channels", "compression", "dataWindow", "displayWindow", "lineOrder",         "tiles",
    "type",     "name",        "version",    "chunkCount",    "maxSamplesPerPixel"};

PixelType from_exr(Imf::PixelType t) {
  switch (t) {
    case Imf::HALF:
      return PixelType::half;
    case Imf::FLOAT:
      return PixelType::float32;
    case Imf::UINT:
      return PixelType::uint32;
    default:
      return PixelType::float32;
  }
}

Imf::PixelType to_exr(PixelType t) {
  switch (t) {
    case PixelType::half:
      return Imf::HALF;
    case PixelType::float32:
      return Imf::FLOAT;
    case PixelType::uint32:
      return Imf::UINT;
  }
  return Imf::HALF;
}

Imf::Compression to_exr(Compression c) {
  switch (c) {
    case Compression::none:
      return Imf::NO_COMPRESSION;
    case Compression::zip:
      return Imf::ZIP_COMPRESSION;
    case Compression::zips:
      return Imf::ZIPS_COMPRESSION;
    case Compression::piz:
      return Imf::PIZ_COMPRESSION;
    case Compression::dwaa:
      return Imf::DWAA_COMPRESSION;
    case Compression::rle:
      return Imf::RLE_COMPRESSION;
  }
  return Imf::ZIP_COMPRESSION;
}

std::string compression_name(Imf::Compression c) {
  switch (c) {
    case Imf::NO_COMPRESSION:
      return "none";
    case Imf::RLE_COMPRESSION:
      return "rle";
    case Imf::ZIPS_COMPRESSION:
      return "zips";
    case Imf::ZIP_COMPRESSION:
      return "zip";
    case Imf::PIZ_COMPRESSION:
      return "piz";
    case Imf::PXR24_COMPRESSION:
      return "pxr24";
    case Imf::B44_COMPRESSION:
      return "b44";
    case Imf::B44A_COMPRESSION:
      return "b44a";
    case Imf::DWAA_COMPRESSION:
      return "dwaa";
    case Imf::DWAB_COMPRESSION:
      return "dwab";
    default:
      return "unknown";
  }
}

Region to_region(const Imath::Box2i& box, const Imath::Box2i& origin) {
  return {box.min.x - origin.min.x, box.min.y - origin.min.y, box.max.x + 1 - origin.min.x,
          box.max.y + 1 - origin.min.y};
}

// Rows per parallel decode task: a multiple of every scanline block size but DWAB's (zip 16,
// piz/pxr24/b44/dwaa 32), so no block is decoded twice.
constexpr int kDecodeRowsPerTask = 128;

void apply_limits(const ReadLimits& limits) {
  // Process-wide in OpenEXR; every reader here uses the same limits object in practice.
  Imf::Header::setMaxImageSize(limits.max_width, limits.max_height);
  Imf::Header::setMaxTileSize(limits.max_tile_size, limits.max_tile_size);
}

Metadata read_metadata(const Imf::Header& header) {
  Metadata m;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string name = it.name();
    if (kStructuralAttributes.count(name)) continue;
    const Imf::Attribute& a = it.attribute();
    if (auto* s = dynamic_cast<const Imf::StringAttribute*>(&a)) {
      m[name] = s->value();
    } else if (auto* i = dynamic_cast<const Imf::IntAttribute*>(&a)) {
      m[name] = i->value();
    } else if (auto* f = dynamic_cast<const Imf::FloatAttribute*>(&a)) {
      m[name] = f->value();
    } else if (auto* mat = dynamic_cast<const Imf::M44fAttribute*>(&a)) {
      Matrix44 v;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) v[r * 4 + c] = mat->value()[r][c];
      m[name] = v;
    } else if (auto* ch = dynamic_cast<const Imf::ChromaticitiesAttribute*>(&a)) {
      const Imf::Chromaticities& c = ch->value();
      m[name] = Chromaticities{
          {c.red.x, c.red.y, c.green.x, c.green.y, c.blue.x, c.blue.y, c.white.x, c.white.y}};
    }
    // Other attribute types (vectors, boxes, time codes) are not carried.
  }
  return m;
}

void write_metadata(Imf::Header& header, const Metadata& metadata, const std::string& path) {
  for (const auto& entry : metadata) {
    const std::string& name = entry.first;  // a plain reference: lambdas capture it (clang 14)
    const auto& value = entry.second;
    if (kStructuralAttributes.count(name)) {
      throw Failure({Severity::error,
                     "metadata-reserved",
                     "metadata name '" + name + "' is reserved for the file structure",
                     {path},
                     {}},
                    ExitCode::usage);
    }
    try {
      std::visit(
          [&](const auto& v) {
            using T = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<T, std::string>) {
              header.insert(name, Imf::StringAttribute(v));
            } else if constexpr (std::is_same_v<T, int>) {
              header.insert(name, Imf::IntAttribute(v));
            } else if constexpr (std::is_same_v<T, float>) {
              header.insert(name, Imf::FloatAttribute(v));
            } else if constexpr (std::is_same_v<T, Matrix44>) {
              Imath::M44f mat;
              for (int r = 0; r < 4; ++r)
                for (int c = 0; c < 4; ++c) mat[r][c] = v[r * 4 + c];
              header.insert(name, Imf::M44fAttribute(mat));
            } else {
              const auto& xy = v.xy;
              header.insert(name,
                            Imf::ChromaticitiesAttribute(Imf::Chromaticities(
                                {xy[0], xy[1]}, {xy[2], xy[3]}, {xy[4], xy[5]}, {xy[6], xy[7]})));
            }
          },
          value);
    } catch (const std::exception& e) {
      throw Failure({Severity::error,
                     "metadata-type",
                     "metadata '" + name + "' has the wrong type for that attribute: " + e.what(),
                     {path},
                     {}},
                    ExitCode::usage);
    }
  }
}

[[noreturn]] void fail_exr(const std::string& path, const std::string& code,
                           const std::string& message) {
  fail_malformed(path, code, message);
}

// A float slice writing into `target`, whose pixel (0, 0) is file pixel (x, y): OpenEXR
// addresses a slice from the file's pixel (0, 0).
Imf::Slice float_slice(Plane& target, int x, int y) {
  const std::ptrdiff_t xs = sizeof(float), ys = target.stride() * std::ptrdiff_t(sizeof(float));
  char* base =
      reinterpret_cast<char*>(target.data()) - std::ptrdiff_t(x) * xs - std::ptrdiff_t(y) * ys;
  return Imf::Slice(Imf::FLOAT, base, size_t(xs), size_t(ys), 1, 1, 0.0);
}

// OpenEXR's MIP level count: halve the larger side, rounding as the file says, down to 1.
int mip_level_count(int width, int height, bool round_up) {
  int size = std::max(width, height), levels = 1;
  for (; size > 1; ++levels) size = round_up ? (size + 1) / 2 : size / 2;
  return levels;
}

// A MIP level's size: each side halved `level` times, as the file rounds, at least 1.
std::pair<int, int> mip_level_size(int width, int height, int level, bool round_up) {
  for (int m = 0; m < level; ++m) {
    width = std::max(1, round_up ? (width + 1) / 2 : width / 2);
    height = std::max(1, round_up ? (height + 1) / 2 : height / 2);
  }
  return {width, height};
}

struct PartInfo {
  int index = 0;
  std::vector<std::pair<std::string, std::string>> channels;  // (name in file, name in image)
};

// Validates every part header and maps file channels to image channel names. Multi-part
// files are merged: a bare channel name that another part already uses is prefixed with its
// part's name ("diffuse" part, "R" -> "diffuse.R"), as Nuke reads such files.
std::vector<PartInfo> plan_parts(const std::string& path, Imf::MultiPartInputFile& file,
                                 const ReadLimits& limits, ImageHeader* out_header) {
  const int parts = file.parts();
  if (parts < 1) fail_exr(path, "exr-malformed", "the file has no image parts");
  const Imf::Header& first = file.header(0);
  const Imath::Box2i display = first.displayWindow();
  std::vector<PartInfo> plan;
  std::set<std::string> seen;
  for (int p = 0; p < parts; ++p) {
    const Imf::Header& h = file.header(p);
    if (h.hasType() && Imf::isDeepData(h.type())) {
      fail_exr(
          path, "exr-deep",
          "deep EXR images are not supported (part " + std::to_string(p) + " is " + h.type() + ")");
    }
    if (h.displayWindow() != display) {
      fail_exr(path, "exr-malformed",
               "parts have different display windows (part " + std::to_string(p) + ")");
    }
    const Imath::Box2i dw = h.dataWindow();
    if (dw.isEmpty() || int64_t(dw.max.x) - dw.min.x + 1 > limits.max_width ||
        int64_t(dw.max.y) - dw.min.y + 1 > limits.max_height) {
      fail_exr(path, "image-too-large",
               "data window of part " + std::to_string(p) + " is empty or larger than " +
                   std::to_string(limits.max_width) + "x" + std::to_string(limits.max_height));
    }
    PartInfo info{p, {}};
    for (auto c = h.channels().begin(); c != h.channels().end(); ++c) {
      if (c.channel().xSampling != 1 || c.channel().ySampling != 1) {
        fail_exr(path, "exr-subsampled",
                 "channel '" + std::string(c.name()) + "' is subsampled (luminance/chroma EXR)");
      }
      std::string name = c.name();
      if (seen.count(name) && parts > 1 && h.hasName() && name.find('.') == std::string::npos) {
        name = h.name() + "." + name;
      }
      if (!seen.insert(name).second) {
        fail_exr(path, "exr-malformed", "channel '" + name + "' appears in two parts");
      }
      info.channels.emplace_back(c.name(), name);
      if (out_header) out_header->channels.push_back({name, from_exr(c.channel().type)});
    }
    plan.push_back(std::move(info));
  }
  if (out_header) {
    out_header->tiled = first.hasTileDescription();
    if (first.hasTileDescription() && first.tileDescription().mode == Imf::MIPMAP_LEVELS) {
      const Imath::Box2i dw = first.dataWindow();
      out_header->mip_levels =
          mip_level_count(dw.max.x - dw.min.x + 1, dw.max.y - dw.min.y + 1,
                          first.tileDescription().roundingMode == Imf::ROUND_UP);
    }
    out_header->compression = compression_name(first.compression());
    out_header->width = display.max.x - display.min.x + 1;
    out_header->height = display.max.y - display.min.y + 1;
    out_header->data_window = to_region(first.dataWindow(), display);
    out_header->metadata = read_metadata(first);
    if (parts > 1) out_header->metadata["inkpass/parts"] = parts;
  }
  check_limits(path, display.max.x - display.min.x + 1, display.max.y - display.min.y + 1,
               seen.size(), limits);
  return plan;
}

// The channel list as stored: (name\0, int32 type, uint8 linear, 3 reserved, int32 x and y
// sampling) per channel, names in strictly increasing byte order (the format requires it:
// the pixel data follows that order), then a null byte. OpenEXR 3.1 re-sorts the names
// without checking, so one flipped letter gave every later channel another's data.
void check_channel_list(const std::string& path, const std::string& list, size_t max_name) {
  size_t at = 0;
  std::string previous;
  bool first = true;
  for (;;) {
    if (at >= list.size()) fail_exr(path, "exr-malformed", "the channel list is not terminated");
    const size_t end = list.find('\0', at);
    if (end == std::string::npos) fail_exr(path, "exr-malformed", "the channel list is cut short");
    std::string name = list.substr(at, end - at);
    at = end + 1;
    if (name.empty()) break;
    if (name.size() > max_name)
      fail_exr(path, "exr-malformed", "channel name '" + name + "' is too long");
    if (list.size() - at < 16) fail_exr(path, "exr-malformed", "the channel list is cut short");
    int32_t type = 0, x_sampling = 0, y_sampling = 0;
    std::memcpy(&type, list.data() + at, 4);
    std::memcpy(&x_sampling, list.data() + at + 8, 4);
    std::memcpy(&y_sampling, list.data() + at + 12, 4);
    at += 16;
    if (type < 0 || type > 2)
      fail_exr(path, "exr-malformed",
               "channel '" + name + "' has pixel type " + std::to_string(type) +
                   " (0 uint, 1 half, 2 float)");
    if (x_sampling < 1 || y_sampling < 1)
      fail_exr(path, "exr-malformed", "channel '" + name + "' has a sampling below 1");
    if (!first && !(previous < name)) {
      fail_exr(path, "exr-malformed",
               "the channel list is out of order ('" + previous + "' before '" + name +
                   "'): the file is damaged, and its pixels would be read as other channels'");
    }
    previous = std::move(name);
    first = false;
  }
  if (at != list.size()) fail_exr(path, "exr-malformed", "bytes after the end of the channel list");
}

// A preview (uint32 width, height, then RGBA8 pixels) must hold exactly its pixels; a
// string vector (int32 length, bytes, ...) must hold exactly its strings. OpenEXR allocates
// what these say before it reads them.
void check_sized_contents(const std::string& path, const std::string& name, const std::string& type,
                          const std::string& value) {
  auto u32 = [&](size_t at) {
    uint32_t v = 0;
    std::memcpy(&v, value.data() + at, 4);
    return v;
  };
  if (type == "preview") {
    if (value.size() < 8 || uint64_t(u32(0)) * uint64_t(u32(4)) * 4 + 8 != uint64_t(value.size()))
      fail_exr(path, "exr-malformed",
               "preview '" + name + "' does not hold the pixels its size names");
    return;
  }
  size_t at = 0;
  while (at < value.size()) {
    if (value.size() - at < 4 || int32_t(u32(at)) < 0 || u32(at) > value.size() - at - 4)
      fail_exr(path, "exr-malformed",
               "string vector '" + name + "' has a string longer than the attribute");
    at += 4 + u32(at);
  }
}

[[noreturn]] void fail_truncated_header(const std::string& path) {
  fail_exr(path, "exr-truncated", "the file ends inside its header");
}

// Walks the attribute lists of every header (name\0 type\0 int32 size, value) and refuses
// sizes no real file has before OpenEXR allocates them: OpenEXR 3.1 allocates what a header
// declares, so a string attribute claiming 2^31-1 bytes cost 2 GiB and 104 s before it
// failed (issue 18). An attribute can never be larger than the rest of the file. Channel
// lists are checked whole (check_channel_list).
void check_exr_header_sizes(const std::string& path) {
  constexpr int64_t kMaxAttributeBytes = int64_t(64) << 20;  // a preview image is ~8 MiB
  constexpr int kMaxAttributes = 4096;                       // per header
  constexpr int kMaxParts = 4096;
  std::ifstream in(path, std::ios::binary);
  in.seekg(0, std::ios::end);
  const int64_t file_size = int64_t(in.tellg());
  in.seekg(0);
  unsigned char start[8] = {};
  if (!in.read(reinterpret_cast<char*>(start), 8)) fail_exr(path, "exr-truncated", "no header");
  const uint32_t flags = uint32_t(start[5]) << 8 | uint32_t(start[6]) << 16;
  const bool multipart = flags & 0x1000;
  const size_t max_name = (flags & 0x400) ? 255 : 31;
  // A null-terminated name; false at the empty name that ends a header (or the part list).
  auto read_name = [&](std::string& name, const char* what) {
    name.clear();
    for (char c; in.get(c);) {
      if (c == 0) return !name.empty();
      if (name.size() == max_name) {
        fail_exr(path, "exr-malformed",
                 std::string("an attribute ") + what + " is longer than " +
                     std::to_string(max_name) + " characters");
      }
      name += c;
    }
    fail_truncated_header(path);
  };
  auto read_value = [&](int32_t size) {
    std::string value(size_t(size), '\0');
    if (!in.read(value.data(), size)) fail_truncated_header(path);
    return value;
  };
  std::string name, type;
  for (int part = 0; part < kMaxParts; ++part) {
    int attributes = 0;
    while (read_name(name, "name")) {
      if (!read_name(type, "type")) fail_exr(path, "exr-malformed", "an attribute has no type");
      unsigned char size_bytes[4] = {};
      if (!in.read(reinterpret_cast<char*>(size_bytes), 4)) fail_truncated_header(path);
      const int32_t size = int32_t(uint32_t(size_bytes[0]) | uint32_t(size_bytes[1]) << 8 |
                                   uint32_t(size_bytes[2]) << 16 | uint32_t(size_bytes[3]) << 24);
      const int64_t left = file_size - int64_t(in.tellg());
      if (size < 0 || size > left || size > kMaxAttributeBytes) {
        fail_exr(path, "exr-malformed",
                 "attribute '" + name + "' (" + type + ") claims " + std::to_string(size) +
                     " bytes; " +
                     (size > left ? "the file has " + std::to_string(left) + " left"
                                  : std::string("the limit is 64 MiB")));
      }
      // OpenEXR reads a value of a known fixed-size type by its type, not by the size the
      // file declares: a size that disagrees puts every later attribute where OpenEXR does
      // not look (a fuzzed file made it read a string claiming 864 MiB). Refuse those, and
      // check the variable-size types whose contents say how much OpenEXR will allocate.
      static const std::map<std::string, int32_t, std::less<>> kFixedSizes = {
          {"box2i", 16},      {"box2f", 16},   {"chromaticities", 32},
          {"compression", 1}, {"double", 8},   {"envmap", 1},
          {"float", 4},       {"int", 4},      {"keycode", 28},
          {"lineOrder", 1},   {"m33f", 36},    {"m33d", 72},
          {"m44f", 64},       {"m44d", 128},   {"rational", 8},
          {"tiledesc", 9},    {"timecode", 8}, {"v2i", 8},
          {"v2f", 8},         {"v2d", 16},     {"v3i", 12},
          {"v3f", 12},        {"v3d", 24},     {"deepImageState", 1}};
      if (const auto fixed = kFixedSizes.find(type);
          fixed != kFixedSizes.end() && fixed->second != size) {
        fail_exr(path, "exr-malformed",
                 "attribute '" + name + "' (" + type + ") declares " + std::to_string(size) +
                     " bytes; the type has " + std::to_string(fixed->second));
      }
      if (type == "preview" || type == "stringvector") {
        check_sized_contents(path, name, type, read_value(size));
      } else if (type == "chlist") {
        check_channel_list(path, read_value(size), max_name);
      } else {
        in.seekg(size, std::ios::cur);
      }
      if (++attributes > kMaxAttributes) {
        fail_exr(path, "exr-malformed",
                 "a header has more than " + std::to_string(kMaxAttributes) + " attributes");
      }
    }
    if (!multipart) return;
    // In a multi-part file an empty header (a lone null byte) ends the list.
    const int next = in.peek();
    if (next == std::char_traits<char>::eof()) fail_truncated_header(path);
    if (next == 0) return;
  }
  fail_exr(path, "exr-malformed", "more than " + std::to_string(kMaxParts) + " parts");
}

std::unique_ptr<Imf::MultiPartInputFile> open_exr(const std::string& path,
                                                  const ReadLimits& limits) {
  bool tiled = false, deep = false, multipart = false;
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe)
      fail_exr(path, "file-unreadable", "cannot open the file (missing or no permission)");
  }
  if (!Imf::isOpenExrFile(path.c_str(), tiled, deep, multipart)) {
    fail_exr(path, "exr-not-exr", "not an OpenEXR file (bad magic number)");
  }
  if (deep) fail_exr(path, "exr-deep", "deep EXR images are not supported");
  check_exr_header_sizes(path);
  apply_limits(limits);
  try {
    return std::make_unique<Imf::MultiPartInputFile>(path.c_str(), Imf::globalThreadCount(), true);
  } catch (const std::exception& e) {
    // OpenEXR enforces setMaxImageSize/setMaxTileSize while parsing the header and says so
    // in its message; give that case its own code.
    const std::string what = e.what();
    const bool too_large = what.find("exceeds the maximum") != std::string::npos;
    fail_exr(path, too_large ? "image-too-large" : "exr-malformed",
             "cannot read the EXR header: " + what);
  }
}

}  // namespace

bool has_exr_extension(const std::string& path) {
  auto dot = path.rfind('.');
  if (dot == std::string::npos) return false;
  std::string ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == "exr" || ext == "sxr" || ext == "mxr";
}

bool is_exr_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::array<unsigned char, 4> magic{};
  in.read(reinterpret_cast<char*>(magic.data()), 4);
  return in.gcount() == 4 && magic == std::array<unsigned char, 4>{0x76, 0x2f, 0x31, 0x01};
}

ImageHeader read_exr_header(const std::string& path, const ReadLimits& limits) {
  auto file = open_exr(path, limits);
  ImageHeader header;
  header.path = path;
  header.format = "openexr";
  plan_parts(path, *file, limits, &header);
  return header;
}

void check_exr_chunks(const std::string& path, const ReadLimits& limits) {
  auto file = open_exr(path, limits);
  plan_parts(path, *file, limits, nullptr);
  const ExrChunkReader reader(path, limits);
  for (int p = 0; p < file->parts(); ++p)
    if (reader.decodes(p)) reader.check_every_chunk(p);
}

namespace {

// MIP level `options.mip_level` (> 0) of the channels `wanted`: an image of the level's
// size. Every part decoded must be tiled with MIP levels over the same data window.
Image read_exr_level(const std::string& path, Imf::MultiPartInputFile& file,
                     const std::vector<PartInfo>& plan, const ImageHeader& header,
                     const std::vector<std::string>& wanted, const ReadOptions& options) {
  const int level = options.mip_level;
  if (level >= header.mip_levels) {
    fail_exr(path, "exr-mip-level",
             "the file has no MIP level " + std::to_string(level) + " (it has " +
                 std::to_string(header.mip_levels) +
                 (header.mip_levels == 1 ? " level)" : " levels)"));
  }
  const Imf::Header& first = file.header(0);
  const Imath::Box2i dw = first.dataWindow();
  const auto [width, height] =
      mip_level_size(dw.max.x - dw.min.x + 1, dw.max.y - dw.min.y + 1, level,
                     first.tileDescription().roundingMode == Imf::ROUND_UP);
  if (size_t(width) * size_t(height) * wanted.size() * sizeof(float) > options.limits.max_bytes)
    fail_exr(path, "image-too-large",
             "decoding MIP level " + std::to_string(level) + " needs more memory than the limit");
  Image image(width, height);
  image.metadata() = header.metadata;
  for (const auto& w : wanted) image.add_channel(w);
  std::unique_ptr<ExrChunkReader> chunk_reader;
  for (const PartInfo& part_plan : plan) {
    if (std::none_of(part_plan.channels.begin(), part_plan.channels.end(),
                     [&](const auto& c) { return image.has_channel(c.second); }))
      continue;
    const Imf::Header& h = file.header(part_plan.index);
    if (!h.hasTileDescription() || h.tileDescription().mode != Imf::MIPMAP_LEVELS ||
        h.tileDescription().roundingMode != first.tileDescription().roundingMode ||
        h.dataWindow() != dw) {
      fail_exr(path, "exr-mip-level",
               "part " + std::to_string(part_plan.index) +
                   " has no MIP levels like the first part's (same data window and rounding)");
    }
    if (!options.exr_through_openexr_cpp) {
      if (!chunk_reader) chunk_reader = std::make_unique<ExrChunkReader>(path, options.limits);
      if (chunk_reader->decodes(part_plan.index)) {
        chunk_reader->read_part(part_plan.index, part_plan.channels, dw.min.x, dw.min.y, image,
                                level, level);
        continue;
      }
    }
    try {
      Imf::TiledInputPart part(file, part_plan.index);
      Imf::FrameBuffer fb;
      for (const auto& [file_name, image_name] : part_plan.channels) {
        if (!image.has_channel(image_name)) continue;
        fb.insert(file_name, float_slice(image.plane(image_name), dw.min.x, dw.min.y));
      }
      part.setFrameBuffer(fb);
      part.readTiles(0, part.numXTiles(level) - 1, 0, part.numYTiles(level) - 1, level, level);
    } catch (const std::exception& e) {
      fail_exr(path, "exr-truncated",
               std::string("cannot decode the pixels (truncated or corrupt): ") + e.what());
    }
  }
  return image;
}

}  // namespace

Image read_exr(const std::string& path, const ReadOptions& options) {
  auto file = open_exr(path, options.limits);
  ImageHeader header;
  std::vector<PartInfo> plan = plan_parts(path, *file, options.limits, &header);

  // Which channels to decode, in the order asked (or the file's order).
  std::vector<std::string> wanted = options.channels;
  if (wanted.empty())
    for (const auto& c : header.channels) wanted.push_back(c.name);
  for (const auto& w : wanted) {
    const bool present = std::any_of(header.channels.begin(), header.channels.end(),
                                     [&](const ChannelInfo& c) { return c.name == w; });
    if (!present) fail_channel_missing(path, w, header.channels.size());
  }
  if (options.mip_level > 0) return read_exr_level(path, *file, plan, header, wanted, options);
  // The image, plus the widest overscan row span a part decodes into scratch.
  const size_t overscan_width =
      size_t(std::max(0, header.data_window.width() - header.width)) * size_t(header.height);
  const size_t bytes = (size_t(header.width) * size_t(header.height) + overscan_width) *
                       wanted.size() * sizeof(float);
  if (bytes > options.limits.max_bytes) {
    fail_exr(path, "image-too-large",
             "decoding " + std::to_string(wanted.size()) + " channels at " +
                 std::to_string(header.width) + "x" + std::to_string(header.height) + " needs " +
                 std::to_string(bytes >> 20) + " MiB, over the limit of " +
                 std::to_string(options.limits.max_bytes >> 20) + " MiB");
  }

  Image image(header.width, header.height);
  image.metadata() = header.metadata;
  for (const auto& w : wanted) image.add_channel(w);

  const Imath::Box2i display = file->header(0).displayWindow();
  // Parts are decoded through the C core, ZIP and ZIPS with libdeflate (exr_chunks.h), all at
  // once: each part's chunks in parallel, and the parts beside each other (a multi-part AOV
  // file's layers are small parts, one per layer).
  std::unique_ptr<ExrChunkReader> chunk_reader;
  std::vector<const PartInfo*> core_parts;
  for (const PartInfo& part_plan : plan) {
    // A part that holds none of the channels asked for is not decoded (a multi-part AOV
    // file: one part per layer).
    if (std::none_of(part_plan.channels.begin(), part_plan.channels.end(),
                     [&](const auto& c) { return image.has_channel(c.second); }))
      continue;
    if (!options.exr_through_openexr_cpp) {
      if (!chunk_reader) chunk_reader = std::make_unique<ExrChunkReader>(path, options.limits);
      if (chunk_reader->decodes(part_plan.index)) {
        core_parts.push_back(&part_plan);
        continue;
      }
    }
    Imf::InputPart part(*file, part_plan.index);
    const Imath::Box2i dw = part.header().dataWindow();
    const Region data = to_region(dw, display);
    const Region inside = data.intersect(image.region());
    if (inside.empty()) continue;
    const bool contained = inside == data;
    // Data outside the display window (overscan) is decoded into a scratch image and cropped:
    // only the rows inside the display window, so a huge data window around a small image
    // costs no more than its width (a 32768x32768 one is not allocated whole).
    Image scratch;
    if (!contained) scratch = Image(data.width(), inside.height());
    // The rows to decode, in file coordinates.
    const int first_row = contained ? dw.min.y : inside.y0 + display.min.y;
    const int last_row = contained ? dw.max.y : inside.y1 - 1 + display.min.y;

    Imf::FrameBuffer fb;
    int slices = 0;
    for (const auto& [file_name, image_name] : part_plan.channels) {
      if (!image.has_channel(image_name)) continue;
      Plane& target = contained ? image.plane(image_name) : scratch.add_channel(image_name);
      fb.insert(file_name, float_slice(target, contained ? dw.min.x - data.x0 : dw.min.x,
                                       contained ? dw.min.y - data.y0 : first_row));
      ++slices;
    }
    if (slices == 0) continue;
    try {
      part.setFrameBuffer(fb);
      if (!part.isComplete()) {
        fail_exr(path, "exr-truncated", "the file is truncated (some pixel blocks are missing)");
      }
      const int rows = last_row - first_row + 1;
      if (part.header().hasTileDescription() || rows < 2 * kDecodeRowsPerTask ||
          thread_count() < 2) {
        part.readPixels(first_row, last_row);
      } else {
        // OpenEXR's own pool gave no speed-up here (1080p, 13 channels, zip: the same time
        // with 1 or 2 threads), so strips of rows are decoded in parallel by TBB, each through
        // its own file handle (one InputFile serialises its reads).
        parallel_rows(first_row, last_row + 1, kDecodeRowsPerTask, [&](int y0, int y1) {
          Imf::MultiPartInputFile strip_file(path.c_str(), 0, true);
          Imf::InputPart strip(strip_file, part_plan.index);
          strip.setFrameBuffer(fb);
          strip.readPixels(y0, y1 - 1);
        });
      }
    } catch (const Failure&) {
      throw;
    } catch (const std::exception& e) {
      fail_exr(path, "exr-truncated",
               std::string("cannot decode the pixels (truncated or corrupt): ") + e.what());
    }
    if (!contained) {
      for (const auto& [file_name, image_name] : part_plan.channels) {
        if (!image.has_channel(image_name)) continue;
        const Plane& src = scratch.plane(image_name);
        Plane& dst = image.plane(image_name);
        for (int y = inside.y0; y < inside.y1; ++y)
          std::memcpy(dst.row(y) + inside.x0, src.row(y - inside.y0) + (inside.x0 - data.x0),
                      size_t(inside.width()) * sizeof(float));
      }
    }
  }
  // Every part's error is kept and the first part's rethrown, so a file damaged in several
  // parts gives the same message however the decodes were scheduled.
  std::vector<std::exception_ptr> part_errors(core_parts.size());
  tbb::parallel_for(size_t(0), core_parts.size(), [&](size_t i) {
    try {
      chunk_reader->read_part(core_parts[i]->index, core_parts[i]->channels, display.min.x,
                              display.min.y, image);
    } catch (...) {
      part_errors[i] = std::current_exception();
    }
  });
  for (const auto& error : part_errors)
    if (error) std::rethrow_exception(error);
  return image;
}

namespace {
// OpenEXR's output stream over a CheckedFile. OutputFile writes its line-offset table from
// its destructor and swallows any error there; the CheckedFile keeps it for finish().
class CheckedExrStream final : public Imf::OStream {
 public:
  CheckedExrStream(CheckedFile& file, const std::string& name)
      : Imf::OStream(name.c_str()), file_(file) {}
  void write(const char c[], int n) override {
    file_.write_at(c, size_t(n), position_);
    position_ += uint64_t(n);
  }
  uint64_t tellp() override { return position_; }
  void seekp(uint64_t position) override { position_ = position; }

 private:
  CheckedFile& file_;
  uint64_t position_ = 0;
};
}  // namespace

void write_exr(const Image& image, CheckedFile& file, const std::string& final_path,
               const WriteOptions& options) {
  if (image.width() <= 0 || image.height() <= 0 || image.channels().empty()) {
    throw Failure({Severity::error,
                   "write-empty",
                   "cannot write an image with no pixels or channels",
                   {final_path},
                   {}},
                  ExitCode::frame_failed);
  }
  Imf::Header header(image.width(), image.height());
  header.compression() = to_exr(options.compression);
  write_metadata(header, image.metadata(), final_path);
  write_metadata(header, options.metadata, final_path);

  const bool lossy = options.compression == Compression::dwaa;
  // OpenEXR converts pixel types when reading but not when writing: a half or uint file
  // channel needs a half or uint slice. Those are converted a block of rows at a time into
  // scratch; float channels are written straight from their planes.
  struct Source {
    const Channel* channel;
    PixelType type;
    std::vector<uint16_t> halves;
    std::vector<uint32_t> uints;
  };
  std::vector<Source> sources;
  const int width = image.width();
  const size_t block_values = size_t(width) * size_t(kWriteRowsPerBlock);
  for (const Channel& c : image.channels()) {
    auto t = options.channel_types.find(c.name);
    const PixelType type = t != options.channel_types.end() ? t->second : options.default_type;
    // DWA is lossy only for channels it takes for colour (base name R, G, B, Y, RY, BY);
    // everything else it stores losslessly. Data must never be one of those.
    if (lossy && std::find(options.data_channels.begin(), options.data_channels.end(), c.name) !=
                     options.data_channels.end()) {
      const std::string_view base = base_of(c.name);
      if (base == "R" || base == "G" || base == "B" || base == "Y" || base == "RY" ||
          base == "BY") {
        throw Failure({Severity::error,
                       "exr-lossy-data",
                       "data channel '" + c.name + "' would be stored lossily by dwaa",
                       {final_path},
                       "use zip or piz for files with data channels named like colour"},
                      ExitCode::usage);
      }
    }
    header.channels().insert(c.name, Imf::Channel(to_exr(type)));
    sources.push_back(Source{&c, type, {}, {}});
  }

  // The header above has checked the metadata for both paths.
  const bool zip =
      options.compression == Compression::zip || options.compression == Compression::zips;
  if (options.exr_multipart && (!zip || options.exr_zip_through_openexr)) {
    throw Failure({Severity::error,
                   "exr-multipart-compression",
                   std::string("a multi-part EXR is written with zip or zips, not ") +
                       to_string(options.compression),
                   {final_path},
                   "use --compression zip (or zips) with --layout multipart"},
                  ExitCode::usage);
  }
  if (zip && !options.exr_zip_through_openexr) {
    std::vector<ExrOutputPart> parts;
    for (const Source& src : sources) {
      // Multi-part: one part per layer, as Nuke and Arnold write them; the part is named by
      // the layer ("light.R" in "light"), the channels keep their full names, and channels
      // of no layer (R, G, B, A, Z) share the part "rgba".
      std::string layer;
      if (options.exr_multipart) {
        const std::string& name = src.channel->name;
        const size_t dot = name.rfind('.');
        layer = dot == std::string::npos ? "rgba" : name.substr(0, dot);
      }
      auto part = std::find_if(parts.begin(), parts.end(),
                               [&](const ExrOutputPart& p) { return p.name == layer; });
      if (part == parts.end()) part = parts.insert(parts.end(), ExrOutputPart{layer, {}});
      part->channels.push_back({src.channel, src.type});
    }
    write_exr_zip(image, std::move(parts), file, final_path, options);
    return;
  }
  // OpenEXR's path: scratch for the half and uint channels' blocks of rows.
  for (Source& src : sources) {
    if (src.type == PixelType::half) src.halves.resize(block_values);
    if (src.type == PixelType::uint32) src.uints.resize(block_values);
  }

  bool in_callback = false;  // exceptions from on_progress pass through unchanged
  try {
    CheckedExrStream stream(file, final_path);
    Imf::OutputFile out(stream, header, Imf::globalThreadCount());
    for (int y0 = 0; y0 < image.height(); y0 += kWriteRowsPerBlock) {
      const int rows = std::min(kWriteRowsPerBlock, image.height() - y0);
      Imf::FrameBuffer fb;
      for (Source& src : sources) {
        const Plane& plane = src.channel->plane;
        if (src.type == PixelType::float32) {
          fb.insert(
              src.channel->name,
              Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(plane.data())),
                         sizeof(float), plane.stride() * sizeof(float)));
          continue;
        }
        const size_t item = src.type == PixelType::half ? sizeof(uint16_t) : sizeof(uint32_t);
        char* block = src.type == PixelType::half ? reinterpret_cast<char*>(src.halves.data())
                                                  : reinterpret_cast<char*>(src.uints.data());
        for (int r = 0; r < rows; ++r) {
          const float* v = plane.row(y0 + r);
          if (src.type == PixelType::half) {
            uint16_t* h = src.halves.data() + size_t(r) * size_t(width);
            for (int x = 0; x < width; ++x) h[x] = half(v[x]).bits();
          } else {
            uint32_t* u = src.uints.data() + size_t(r) * size_t(width);
            for (int x = 0; x < width; ++x) u[x] = exr_uint_sample(v[x]);
          }
        }
        // Slice base: where absolute row 0 would start, so row y0 lands at the block start.
        const std::ptrdiff_t ystride = std::ptrdiff_t(item) * width;
        fb.insert(src.channel->name,
                  Imf::Slice(src.type == PixelType::half ? Imf::HALF : Imf::UINT,
                             block - std::ptrdiff_t(y0) * ystride, item, size_t(ystride)));
      }
      out.setFrameBuffer(fb);
      out.writePixels(rows);
      if (options.on_progress) {
        in_callback = true;
        options.on_progress(y0 + rows, image.height());
        in_callback = false;
      }
    }
  } catch (const Failure&) {
    throw;
  } catch (const std::exception& e) {
    if (in_callback) throw;
    throw Failure({Severity::error,
                   "write-failed",
                   std::string("cannot write EXR: ") + e.what(),
                   {final_path},
                   {}},
                  ExitCode::frame_failed);
  }
}

}  // namespace inkpass::io::detail
