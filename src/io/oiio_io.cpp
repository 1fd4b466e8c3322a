// PNG, JPEG and TIFF through OIIO, with colour through OCIO: colour channels are
// unpremultiplied and put through the display transform on write (0.18 scene-linear grey is
// 118/255 in an sRGB PNG), linearised and premultiplied on read. Data never is converted.

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <vector>

#include "core/diagnostics.h"
#include "core/parallel.h"
#include "core/text.h"
#include "io/color.h"
#include "io/formats.h"
#include "io/png_encoder.h"

namespace inkpass::io::detail {
namespace {

[[noreturn]] void fail_read(const std::string& path, const std::string& message) {
  fail_malformed(path, "image-unreadable", message);
}

// OIIO has readers for dozens of formats, each a parser of untrusted bytes. inkpass reads
// only PNG, JPEG and TIFF through it, picked by magic number, not by name; and for a scene's
// textures also BMP (magic "BM") and TGA, which has no magic number: a ".tga" name and a
// header whose colour-map flag, image type and pixel depth are ones TGA defines.
const char* format_from_magic(const unsigned char* magic, size_t n, bool texture_formats,
                              const std::string& name) {
  if (n >= 8 && std::memcmp(magic, "\x89PNG\r\n\x1a\n", 8) == 0) return "png";
  if (n >= 3 && magic[0] == 0xff && magic[1] == 0xd8 && magic[2] == 0xff) return "jpeg";
  if (n >= 4 && (std::memcmp(magic, "II*\0", 4) == 0 || std::memcmp(magic, "MM\0*", 4) == 0))
    return "tiff";
  if (!texture_formats) return nullptr;
  if (n >= 2 && magic[0] == 'B' && magic[1] == 'M') return "bmp";
  const std::string extension = to_lower(std::filesystem::path(name).extension().string());
  const bool colour_map_flag = n >= 18 && magic[1] <= 1;
  const int type = n >= 18 ? magic[2] : -1, depth = n >= 18 ? magic[16] : -1;
  const bool tga_type =
      type == 1 || type == 2 || type == 3 || type == 9 || type == 10 || type == 11;
  const bool tga_depth = depth == 8 || depth == 15 || depth == 16 || depth == 24 || depth == 32;
  if (extension == ".tga" && colour_map_flag && tga_type && tga_depth) return "targa";
  return nullptr;
}

const char* sniff_format(const std::string& path, bool texture_formats) {
  unsigned char magic[18] = {};
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(magic), sizeof(magic));
  return format_from_magic(magic, size_t(in.gcount()), texture_formats, path);
}

// `memory`: the bytes to decode instead of the file `path` (then only a name for messages).
std::unique_ptr<OIIO::ImageInput> open_input(const std::string& path, const ReadLimits& limits,
                                             OIIO::Filesystem::IOMemReader* memory = nullptr,
                                             bool texture_formats = false) {
  const char* format = memory ? format_from_magic(memory->buffer().data(), memory->buffer().size(),
                                                  texture_formats, {})
                              : sniff_format(path, texture_formats);
  if (!format) {
    const std::string formats =
        texture_formats ? "PNG, JPEG, TIFF, BMP or TGA" : "PNG, JPEG or TIFF";
    fail_malformed(
        path, "image-format",
        memory ? "not a " + formats + " image (recognised by content)"
               : "not an OpenEXR, " + formats + " file (formats are recognised by content)");
  }
  OIIO::ImageSpec config;
  // Raw (unassociated) values: OIIO would otherwise premultiply in the encoded space;
  // inkpass premultiplies after linearising, where it is correct.
  config.attribute("oiio:UnassociatedAlpha", 1);
  config.attribute("limits:imagesize_MB", int(limits.max_bytes >> 20));
  auto in = OIIO::ImageInput::create(format, false, &config);
  OIIO::ImageSpec opened;
  // OIIO 2.4's create() does not hand its proxy argument to the reader: set it here.
  if (!in || (memory && !in->set_ioproxy(memory)) || !in->open(path, opened, config)) {
    std::string err = in ? in->geterror() : OIIO::geterror();
    fail_read(path, "cannot read the image: " + (err.empty() ? std::string("unknown error") : err));
  }
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.deep) fail_malformed(path, "image-deep", "deep images are not supported");
  if (spec.depth > 1) fail_malformed(path, "image-volume", "volume images are not supported");
  check_limits(path, spec.full_width > 0 ? spec.full_width : spec.width,
               spec.full_height > 0 ? spec.full_height : spec.height, size_t(spec.nchannels),
               limits);
  check_limits(path, spec.width, spec.height, size_t(spec.nchannels), limits);
  return in;
}

ImageHeader header_from_spec(const std::string& path, const OIIO::ImageInput& in) {
  const OIIO::ImageSpec& spec = in.spec();
  ImageHeader h;
  h.path = path;
  h.format = in.format_name();
  h.width = spec.width;
  h.height = spec.height;
  h.data_window = Region::of_size(spec.width, spec.height);
  h.tiled = spec.tile_width > 0;
  const PixelType type = spec.format.basetype == OIIO::TypeDesc::FLOAT  ? PixelType::float32
                         : spec.format.basetype == OIIO::TypeDesc::HALF ? PixelType::half
                                                                        : PixelType::uint32;
  for (int c = 0; c < spec.nchannels; ++c) h.channels.push_back({spec.channel_name(c), type});
  for (const auto& p : spec.extra_attribs) {
    if (p.type() == OIIO::TypeString) h.metadata[p.name().string()] = p.get_string();
  }
  return h;
}

// MIP levels of a subimage (a TIFF texture's, an EXR part's), leaving `in` on level 0 of
// it.
int count_mip_levels(OIIO::ImageInput& in, int subimage = 0) {
  int levels = 1;
  while (levels < 64 && in.seek_subimage(subimage, levels)) ++levels;
  in.seek_subimage(subimage, 0);
  (void)in.geterror();  // the failed seek's message, not an error of the file
  return levels;
}

bool is_colour_name(const std::string& name) {
  return name == "R" || name == "G" || name == "B" || name == "Y";
}

}  // namespace

void check_limits(const std::string& path, int width, int height, size_t channels,
                  const ReadLimits& limits) {
  if (width <= 0 || height <= 0) {
    fail_malformed(path, "image-malformed",
                   "the header gives an empty image (" + std::to_string(width) + "x" +
                       std::to_string(height) + ")");
  }
  if (width > limits.max_width || height > limits.max_height) {
    fail_malformed(path, "image-too-large",
                   "the header claims " + std::to_string(width) + "x" + std::to_string(height) +
                       " pixels, over the limit of " + std::to_string(limits.max_width) + "x" +
                       std::to_string(limits.max_height));
  }
  if (channels == 0 || channels > size_t(limits.max_channels)) {
    fail_malformed(path, "image-channels",
                   "the header gives " + std::to_string(channels) + " channels (limit " +
                       std::to_string(limits.max_channels) + ")");
  }
}

ImageHeader read_oiio_header(const std::string& path, const ReadLimits& limits) {
  auto in = open_input(path, limits);
  ImageHeader header = header_from_spec(path, *in);
  header.mip_levels = count_mip_levels(*in);
  return header;
}

namespace {

// The header's metadata on the image, and only the channels asked for (all when none are).
Image pick_channels(Image all, const ImageHeader& header, const std::string& path,
                    const ReadOptions& options) {
  all.metadata() = header.metadata;
  if (options.channels.empty()) return all;
  Image picked(all.width(), all.height());
  picked.metadata() = all.metadata();
  for (const auto& name : options.channels) {
    Plane* src = all.find(name);
    if (!src) fail_channel_missing(path, name, all.channels().size());
    picked.add_channel(name) = std::move(*src);  // `all` is discarded: move, do not copy
  }
  return picked;
}

Image decode_oiio(const std::string& path, std::unique_ptr<OIIO::ImageInput> in,
                  const ReadOptions& options) {
  if (options.mip_level > 0) {
    if (!in->seek_subimage(0, options.mip_level)) {
      const int levels = count_mip_levels(*in);
      fail_malformed(path, "image-mip-level",
                     "the file has no MIP level " + std::to_string(options.mip_level) +
                         " (it has " + std::to_string(levels) +
                         (levels == 1 ? " level)" : " levels)"));
    }
    check_limits(path, in->spec().width, in->spec().height, size_t(in->spec().nchannels),
                 options.limits);
  }
  const OIIO::ImageSpec spec = in->spec();
  ImageHeader header = header_from_spec(path, *in);
  const int nch = spec.nchannels;
  const size_t bytes = size_t(spec.width) * size_t(spec.height) * size_t(nch) * sizeof(float);
  if (bytes > options.limits.max_bytes) {
    fail_malformed(path, "image-too-large",
                   "decoding needs " + std::to_string(bytes >> 20) + " MiB, over the limit");
  }
  std::vector<float> pixels(size_t(spec.width) * size_t(spec.height) * size_t(nch));
  if (!in->read_image(0, options.mip_level, 0, nch, OIIO::TypeDesc::FLOAT, pixels.data())) {
    fail_read(path, "cannot decode the pixels (truncated or corrupt): " + in->geterror());
  }
  in->close();

  Image all(spec.width, spec.height);
  for (int c = 0; c < nch; ++c) {
    Plane& p = all.add_channel(spec.channel_name(c));
    for (int y = 0; y < spec.height; ++y) {
      const float* src = pixels.data() + size_t(y) * size_t(spec.width) * size_t(nch) + size_t(c);
      float* dst = p.row(y);
      for (int x = 0; x < spec.width; ++x) dst[x] = src[size_t(x) * size_t(nch)];
    }
  }
  pixels = {};

  // Linearise the colour channels, then premultiply by alpha (the graph's convention).
  if (options.stored_values) return pick_channels(std::move(all), header, path, options);

  FileColour file{path, spec.get_string_attribute("oiio:ColorSpace"), std::nullopt,
                  spec.format.basetype == OIIO::TypeDesc::FLOAT ||
                      spec.format.basetype == OIIO::TypeDesc::HALF};
  const ColorTransform to_linear = file_to_scene_linear(options.input_colorspace, file);
  Plane* r = all.find("R");
  Plane* g = all.find("G");
  Plane* b = all.find("B");
  Plane* y = all.find("Y");
  Plane* a = all.find("A");
  if (r && g && b) {
    to_linear.apply(*r, *g, *b);
  } else if (y) {
    Plane g2 = *y, b2 = *y;
    to_linear.apply(*y, g2, b2);
  }
  if (a) {
    for (Channel& ch : all.channels()) {
      if (!is_colour_name(ch.name)) continue;
      for (int row = 0; row < all.height(); ++row) {
        float* v = ch.plane.row(row);
        const float* alpha = a->row(row);
        for (int x = 0; x < all.width(); ++x) v[x] *= alpha[x];
      }
    }
  }
  return pick_channels(std::move(all), header, path, options);
}

}  // namespace

Image read_oiio(const std::string& path, const ReadOptions& options) {
  return decode_oiio(path, open_input(path, options.limits, nullptr, options.texture_formats),
                     options);
}

namespace {
// OIIO's output proxy over a CheckedFile: every write "succeeds" towards the encoder (libjpeg
// would exit(1) on a failed one), and the first error waits in the CheckedFile for finish().
class CheckedFileProxy final : public OIIO::Filesystem::IOProxy {
 public:
  CheckedFileProxy(CheckedFile& file, const std::string& name)
      : IOProxy(name, IOProxy::Write), file_(file) {}
  const char* proxytype() const override { return "inkpass-checked-file"; }
  size_t write(const void* buf, size_t size) override {
    file_.write_at(buf, size, uint64_t(m_pos));
    m_pos += int64_t(size);
    return size;
  }
  size_t pwrite(const void* buf, size_t size, int64_t offset) override {
    file_.write_at(buf, size, uint64_t(offset));
    return size;
  }
  size_t read(void* buf, size_t size) override {
    const size_t n = file_.read_at(buf, size, uint64_t(m_pos));
    m_pos += int64_t(n);
    return n;
  }
  size_t pread(void* buf, size_t size, int64_t offset) override {
    return file_.read_at(buf, size, uint64_t(offset));
  }
  size_t size() const override { return size_t(file_.size()); }
  void close() override { m_mode = IOProxy::Closed; }

 private:
  CheckedFile& file_;
};
}  // namespace

void write_oiio(const Image& image, CheckedFile& file, const std::string& final_path,
                const WriteOptions& options) {
  auto fail = [&](const std::string& code, const std::string& message, ExitCode exit) {
    throw Failure({Severity::error, code, message, {final_path}, {}}, exit);
  };
  // Which planes go to the file, in file order.
  std::vector<const Plane*> planes;
  std::vector<std::string> names;
  const Plane* alpha = image.find("A");
  if (image.find("R") && image.find("G") && image.find("B")) {
    for (const char* n : {"R", "G", "B"}) {
      planes.push_back(image.find(n));
      names.emplace_back(n);
    }
  } else if (image.channels().size() == 1) {
    // One channel of any name is the grey picture: a lone A (a layer such as hull.A) is a
    // mask to look at, not the coverage of nothing.
    planes.push_back(&image.channels()[0].plane);
    names.emplace_back("Y");
    alpha = nullptr;
  } else if (image.channels().size() == 2 && alpha) {
    const Channel& grey =
        image.channels()[0].name == "A" ? image.channels()[1] : image.channels()[0];
    planes.push_back(&grey.plane);
    names.emplace_back("Y");
  } else {
    fail("write-channels",
         "a PNG/JPEG/TIFF needs channels R,G,B (and optionally A) or a single channel; this image "
         "has " +
             std::to_string(image.channels().size()),
         ExitCode::usage);
  }
  std::unique_ptr<OIIO::ImageOutput> out = OIIO::ImageOutput::create(final_path);
  if (!out)
    fail("write-format", "no writer for this file type: " + OIIO::geterror(), ExitCode::usage);
  const std::string format = out->format_name();
  const bool is_jpeg = format == "jpeg";
  const bool keep_alpha = alpha && !is_jpeg && out->supports("alpha");
  if (keep_alpha) {
    planes.push_back(alpha);
    names.emplace_back("A");
  }
  const bool is_png = format == "png";
  const int bits = is_jpeg ? 8 : options.bits;
  if (bits != 8 && bits != 16) fail("write-bits", "bits must be 8 or 16", ExitCode::usage);
  if (options.png_compression < 0 || options.png_compression > 9)
    fail("write-png-compression", "PNG compression must be 0..9", ExitCode::usage);
  if (options.jpeg_quality < 1 || options.jpeg_quality > 100)
    fail("write-jpeg-quality", "JPEG quality must be 1..100", ExitCode::usage);

  const int w = image.width(), h = image.height();
  if (w <= 0 || h <= 0)  // a PNG, JPEG or TIFF holds at least one pixel
    fail("write-empty", "cannot write an image with no pixels", ExitCode::frame_failed);
  const int nch = int(planes.size());
  OIIO::ImageSpec spec(w, h, nch, bits == 16 ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8);
  spec.channelnames = names;
  spec.alpha_channel = keep_alpha ? nch - 1 : -1;
  // We unpremultiply ourselves (before the display transform, where it is correct).
  spec.attribute("oiio:UnassociatedAlpha", 1);
  if (is_jpeg) spec.attribute("CompressionQuality", options.jpeg_quality);
  if (is_png) spec.attribute("png:compressionLevel", options.png_compression);
  // OIIO 2.4 writes the Exif directory of a TIFF through an output proxy with a broken
  // directory chain (the file cannot be read back); the Exif tags it would write are
  // ColorSpace and the date, which the 8/16-bit sRGB default already implies.
  if (format == "tiff") spec.attribute("tiff:write_exif", 0);
  for (const auto& [name, value] : image.metadata())
    if (auto* s = std::get_if<std::string>(&value)) spec.attribute(name, *s);
  for (const auto& [name, value] : options.metadata)
    if (auto* s = std::get_if<std::string>(&value)) spec.attribute(name, *s);
  if (!options.data) spec.attribute("oiio:ColorSpace", "sRGB");

  ColorTransform display;
  if (!options.data) display = display_transform(options.display, options.view);
  // The config, display and view the pixels went through.
  const Metadata record = options.data ? Metadata{} : display_record(options.display, options.view);
  for (const auto& [name, value] : record) spec.attribute(name, std::get<std::string>(value));
  const bool colour_rgb = !options.data && names[0] == "R";
  const float max_code = bits == 16 ? 65535.0f : 255.0f;

  std::atomic<size_t> non_finite{0};
  // Copy, unpremultiply, display transform and quantise rows [y0, y1) into `samples`,
  // interleaved; thread-safe for disjoint rows (the OCIO processor is). `again`: rows given
  // a second time (to the PNG filters), not counted twice.
  // 8-bit colour through the display transform's exact code table (color.h), when it has
  // one: the same codes as the transform and the quantisation below, at a table lookup each.
  const DisplayCodes8* codes = !options.data && bits == 8 ? display.codes8() : nullptr;
  auto quantize_rows = [&](int y0, int y1, void* samples, bool again) {
    const int rows = y1 - y0;
    if (options.non_finite_pixels && !again) {
      size_t count = 0;
      for (int r = 0; r < rows; ++r)
        for (int x = 0; x < w; ++x) {
          bool finite = true;
          for (int c = 0; c < nch; ++c)
            finite = finite && std::isfinite(planes[size_t(c)]->row(y0 + r)[x]);
          count += !finite;
        }
      non_finite += count;
    }
    if (codes) {
      const int colour_channels = colour_rgb ? 3 : 1;
      auto* codes_out = static_cast<uint8_t*>(samples);
      for (int r = 0; r < rows; ++r) {
        const float* av = keep_alpha ? alpha->row(y0 + r) : nullptr;
        for (int c = 0; c < nch; ++c) {
          const float* v = planes[size_t(c)]->row(y0 + r);
          uint8_t* o = codes_out + size_t(r) * size_t(w) * size_t(nch) + size_t(c);
          if (c >= colour_channels) {
            for (int x = 0; x < w; ++x) o[size_t(x) * size_t(nch)] = code8(v[x]);
          } else {
            // A grey image's one channel goes through the transform as R = G = B; the
            // channels do not mix, so its code is the red channel's.
            const int channel = colour_rgb ? c : 0;
            for (int x = 0; x < w; ++x) {
              const float f = av && av[x] > 0.0f ? v[x] / av[x] : v[x];
              o[size_t(x) * size_t(nch)] = codes->code(channel, f);
            }
          }
        }
      }
      return;
    }
    // Scratch planes: the colour path modifies values. A grey image goes through the
    // display transform as R = G = B (two more planes).
    Image scratch(w, rows);
    std::vector<Plane*> work;
    for (int c = 0; c < nch; ++c) work.push_back(&scratch.add_uninitialized_channel(names[c]));
    for (int c = 0; c < nch; ++c)
      for (int r = 0; r < rows; ++r)
        std::copy_n(planes[size_t(c)]->row(y0 + r), w, work[size_t(c)]->row(r));
    if (!options.data) {
      const int colour_channels = colour_rgb ? 3 : 1;
      // Only a file that keeps alpha stores unassociated colour; without it (JPEG) the
      // premultiplied colour is the picture over black, as Nuke writes it.
      if (keep_alpha) {
        const Plane& a = *alpha;
        for (int c = 0; c < colour_channels; ++c)
          for (int r = 0; r < rows; ++r) {
            float* v = work[size_t(c)]->row(r);
            const float* av = a.row(y0 + r);
            for (int x = 0; x < w; ++x)
              if (av[x] > 0.0f) v[x] /= av[x];
          }
      }
      if (colour_rgb) {
        display.apply_rows(work[0]->row(0), work[1]->row(0), work[2]->row(0), nullptr, w, rows,
                           work[0]->stride());
      } else {
        Plane& grey_g = scratch.add_uninitialized_channel("grey.G");
        Plane& grey_b = scratch.add_uninitialized_channel("grey.B");
        for (int r = 0; r < rows; ++r) {
          std::copy_n(work[0]->row(r), w, grey_g.row(r));
          std::copy_n(work[0]->row(r), w, grey_b.row(r));
        }
        display.apply_rows(work[0]->row(0), grey_g.row(0), grey_b.row(0), nullptr, w, rows,
                           work[0]->stride());
      }
    }
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < nch; ++c) {
        const float* v = work[size_t(c)]->row(r);
        for (int x = 0; x < w; ++x) {
          float f = v[x];
          f = std::isnan(f) ? 0.0f : std::clamp(f, 0.0f, 1.0f);
          const float code = std::nearbyint(f * max_code);
          const size_t i = (size_t(r) * size_t(w) + size_t(x)) * size_t(nch) + size_t(c);
          if (bits == 16)
            static_cast<uint16_t*>(samples)[i] = uint16_t(code);
          else
            static_cast<uint8_t*>(samples)[i] = uint8_t(code);
        }
      }
  };

  if (is_png && !options.png_through_oiio) {
    // inkpass's own encoder (png_encoder.h): filters and deflate in parallel strips. The
    // same chunks OIIO writes, but its zero oFFs.
    PngLayout layout;
    layout.width = w;
    layout.height = h;
    layout.channels = nch;
    layout.bits = bits;
    layout.srgb = !options.data;
    layout.zlib_level = options.png_compression;
    std::map<std::string, std::string, std::less<>> text;
    for (const Metadata* m : {&image.metadata(), &options.metadata, &record})
      for (const auto& [name, value] : *m)
        if (auto* str = std::get_if<std::string>(&value)) text[name] = *str;
    if (!options.data) text["oiio:ColorSpace"] = "sRGB";
    layout.text.assign(text.begin(), text.end());
    encode_png(layout, quantize_rows, file, final_path, options.on_progress);
    if (options.non_finite_pixels) *options.non_finite_pixels = non_finite;
    return;
  }

  CheckedFileProxy proxy(file, final_path);
  if (!out->supports("ioproxy") || !out->set_ioproxy(&proxy))
    fail("write-format", "this OIIO cannot write the format through a checked file",
         ExitCode::usage);
  // The name only tells the writer what it writes; the bytes go through the proxy.
  if (!out->open(file.path().string(), spec))
    fail("write-failed", "cannot open for writing: " + out->geterror(), ExitCode::frame_failed);
  const int block = kWriteRowsPerBlock;
  std::vector<uint16_t> buf16;
  std::vector<uint8_t> buf8;
  const size_t block_values = size_t(w) * size_t(block) * size_t(nch);
  if (bits == 16)
    buf16.resize(block_values);
  else
    buf8.resize(block_values);
  for (int y0 = 0; y0 < h; y0 += block) {
    const int rows = std::min(block, h - y0);
    // Strips of 8 rows in parallel; only the encoder is serial.
    parallel_rows(y0, y0 + rows, 8, [&](int r0, int r1) {
      const size_t at = size_t(r0 - y0) * size_t(w) * size_t(nch);
      quantize_rows(r0, r1, bits == 16 ? static_cast<void*>(buf16.data() + at) : buf8.data() + at,
                    false);
    });
    const void* data = bits == 16 ? static_cast<const void*>(buf16.data()) : buf8.data();
    if (!out->write_scanlines(y0, y0 + rows, 0, spec.format, data)) {
      std::string err = out->geterror();
      out->close();
      fail("write-failed", "cannot write: " + err, ExitCode::frame_failed);
    }
    if (options.on_progress) {
      try {
        options.on_progress(y0 + rows, h);
      } catch (...) {
        out->close();
        throw;
      }
    }
  }
  if (options.non_finite_pixels) *options.non_finite_pixels = non_finite;
  if (!out->close())
    fail("write-failed", "cannot finish the file: " + out->geterror(), ExitCode::frame_failed);
}

}  // namespace inkpass::io::detail

namespace inkpass::io {

Image read_image_from_memory(const void* data, size_t size, const std::string& name_for_errors,
                             const ReadOptions& options) {
  OIIO::Filesystem::IOMemReader memory(data, size);  // outlives the reader that uses it
  return detail::decode_oiio(
      name_for_errors,
      detail::open_input(name_for_errors, options.limits, &memory, options.texture_formats),
      options);
}

namespace {
std::unique_ptr<OIIO::ImageInput> open_as_idiff_does(const std::string& path,
                                                     const ReadLimits& limits) {
  OIIO::ImageSpec config;
  config.attribute("limits:imagesize_MB", int(limits.max_bytes >> 20));
  auto in = OIIO::ImageInput::open(path, &config);
  if (!in) detail::fail_read(path, "cannot read the image: " + OIIO::geterror());
  return in;
}
}  // namespace

IdiffReader::IdiffReader(const std::string& path, const ReadLimits& limits)
    : path_(path), limits_(limits) {
  read_header(path, limits);  // inkpass's checks of the header, before OIIO decodes anything
  if (detail::is_exr_file(path)) detail::check_exr_chunks(path, limits);
  auto in = open_as_idiff_does(path, limits);
  for (int s = 0; s < 1024 && in->seek_subimage(s, 0); ++s)
    mip_levels_.push_back(detail::count_mip_levels(*in, s));
  (void)in->geterror();  // the failed seeks' messages
  if (mip_levels_.empty()) detail::fail_read(path, "the file has no image");
}

StoredImage IdiffReader::read(int subimage, int mip_level) const {
  auto in = open_as_idiff_does(path_, limits_);
  if (!in->seek_subimage(subimage, mip_level))
    detail::fail_read(path_, "cannot read subimage " + std::to_string(subimage) + " MIP level " +
                                 std::to_string(mip_level) + ": " + in->geterror());
  const OIIO::ImageSpec spec = in->spec();
  detail::check_limits(path_, spec.width, spec.height, size_t(spec.nchannels), limits_);
  const size_t values = size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels);
  if (values * sizeof(float) > limits_.max_bytes)
    fail_malformed(path_, "image-too-large",
                   "decoding needs " + std::to_string((values * sizeof(float)) >> 20) +
                       " MiB, over the limit");
  std::vector<float> pixels(values);
  if (!in->read_image(subimage, mip_level, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, pixels.data()))
    detail::fail_read(path_, "cannot decode the pixels (truncated or corrupt): " + in->geterror());
  StoredImage out{Image(spec.width, spec.height), spec.x, spec.y};
  for (int c = 0; c < spec.nchannels; ++c) {
    Plane& p = out.pixels.add_channel(spec.channel_name(c));
    for (int y = 0; y < spec.height; ++y)
      for (int x = 0; x < spec.width; ++x)
        p.at(x, y) = pixels[(size_t(y) * size_t(spec.width) + size_t(x)) * size_t(spec.nchannels) +
                            size_t(c)];
  }
  return out;
}

}  // namespace inkpass::io
