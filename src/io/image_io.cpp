#include "io/image_io.h"

#include <OpenEXR/ImfThreading.h>
#include <OpenImageIO/imageio.h>

#include <filesystem>

#include "core/diagnostics.h"
#include "core/parallel.h"
#include "io/atomic_file.h"
#include "io/formats.h"

namespace inkpass::io {

const char* to_string(PixelType type) {
  switch (type) {
    case PixelType::half:
      return "half";
    case PixelType::float32:
      return "float";
    case PixelType::uint32:
      return "uint";
  }
  return "half";
}

const char* to_string(Compression compression) {
  switch (compression) {
    case Compression::none:
      return "none";
    case Compression::zip:
      return "zip";
    case Compression::zips:
      return "zips";
    case Compression::piz:
      return "piz";
    case Compression::dwaa:
      return "dwaa";
    case Compression::rle:
      return "rle";
  }
  return "zip";
}

Compression parse_compression(const std::string& name) {
  for (Compression c : {Compression::none, Compression::zip, Compression::zips, Compression::piz,
                        Compression::dwaa, Compression::rle}) {
    if (name == to_string(c)) return c;
  }
  fail_usage("compression", "unknown EXR compression '" + name + "'",
             "choose one of none, zip, zips, piz, dwaa, rle");
}

void configure_codec_threads() {
  Imf::setGlobalThreadCount(thread_count());
  OIIO::attribute("threads", 1);
  OIIO::attribute("exr_threads", 1);
}

void detail::fail_channel_missing(const std::string& path, const std::string& channel,
                                  size_t channels_in_file) {
  throw Failure({Severity::error,
                 "channel-missing",
                 "the file has no channel '" + channel + "'",
                 {path},
                 "it has " + std::to_string(channels_in_file) +
                     " channels; list them with 'inkpass info " + path + "'"},
                ExitCode::malformed_input);
}

namespace {
void require_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail_malformed(path, "file-missing", "no such file");
  if (std::filesystem::is_directory(path, ec))
    fail_malformed(path, "file-is-folder", "is a folder, not an image");
}
}  // namespace

ImageHeader read_header(const std::string& path, const ReadLimits& limits) {
  require_file(path);
  if (detail::is_exr_file(path)) return detail::read_exr_header(path, limits);
  if (detail::has_exr_extension(path)) {
    fail_malformed(path, "exr-not-exr", "not an OpenEXR file (bad magic number)");
  }
  return detail::read_oiio_header(path, limits);
}

Image read_image(const std::string& path, const ReadOptions& options) {
  require_file(path);
  if (detail::is_exr_file(path)) return detail::read_exr(path, options);
  // A .exr that is not one is corrupt, not "some other format": say so.
  if (detail::has_exr_extension(path)) {
    fail_malformed(path, "exr-not-exr", "not an OpenEXR file (bad magic number)");
  }
  return detail::read_oiio(path, options);
}

void write_image(const Image& image, const std::string& path, const WriteOptions& options) {
  AtomicOutput output(path);
  CheckedFile file(output.temp_path(), path);
  if (detail::has_exr_extension(path)) {
    detail::write_exr(image, file, path, options);
  } else {
    detail::write_oiio(image, file, path, options);
  }
  file.finish();  // every byte on disk, or a Failure: only then the final name
  output.commit();
}

}  // namespace inkpass::io
