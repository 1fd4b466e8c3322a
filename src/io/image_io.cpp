#include "io/image_io.h"

#include <OpenEXR/ImfThreading.h>
#include <OpenImageIO/imageio.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>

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

struct FileIdentity {
  dev_t device = 0;
  ino_t inode = 0;
  off_t size = 0;
  timespec modified{}, changed{};
  bool operator==(const FileIdentity& o) const {
    return device == o.device && inode == o.inode && size == o.size &&
           modified.tv_sec == o.modified.tv_sec && modified.tv_nsec == o.modified.tv_nsec &&
           changed.tv_sec == o.changed.tv_sec && changed.tv_nsec == o.changed.tv_nsec;
  }
};

std::optional<FileIdentity> identity_of(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return std::nullopt;
  return FileIdentity{st.st_dev, st.st_ino, st.st_size, st.st_mtim, st.st_ctim};
}

}  // namespace

struct HeaderCache::State {
  struct Entry {
    FileIdentity identity;
    ImageHeader header;
    uint64_t used = 0;
  };
  int settle_seconds;
  size_t capacity;
  std::mutex mutex;
  std::map<std::string, Entry> kept;
  uint64_t clock = 0;

  bool settled(const FileIdentity& id) const {
    const int64_t now = std::chrono::duration_cast<std::chrono::seconds>(
                            std::chrono::system_clock::now().time_since_epoch())
                            .count();
    return now - int64_t(std::max(id.modified.tv_sec, id.changed.tv_sec)) >= settle_seconds;
  }
};

HeaderCache::HeaderCache(int settle_seconds, size_t capacity) : state_(std::make_unique<State>()) {
  state_->settle_seconds = settle_seconds;
  state_->capacity = std::max<size_t>(capacity, 1);
}

HeaderCache::~HeaderCache() = default;

ImageHeader HeaderCache::get(const std::string& path) {
  State& s = *state_;
  const std::optional<FileIdentity> before = identity_of(path);
  const bool keepable = before && s.settled(*before);
  if (keepable) {
    std::lock_guard lock(s.mutex);
    if (auto it = s.kept.find(path); it != s.kept.end() && it->second.identity == *before) {
      it->second.used = ++s.clock;
      return it->second.header;
    }
  }
  ImageHeader header = read_header(path);
  // Kept only when the file is still the one that was looked at before the read.
  if (keepable && identity_of(path) == before) {
    std::lock_guard lock(s.mutex);
    if (s.kept.size() >= s.capacity && !s.kept.count(path))
      s.kept.erase(std::min_element(s.kept.begin(), s.kept.end(), [](const auto& x, const auto& y) {
        return x.second.used < y.second.used;
      }));
    s.kept[path] = State::Entry{*before, header, ++s.clock};
  }
  return header;
}

ImageHeader read_header_kept(const std::string& path) {
  static HeaderCache cache;
  return cache.get(path);
}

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
