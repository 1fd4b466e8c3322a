#include "core/image.h"

#include <sys/mman.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <new>
#include <stdexcept>
#include <utility>
#include <vector>

namespace inkpass {

namespace {
// Planes of a megabyte or more (a 512x512 float plane) are mapped straight from the kernel:
// fresh anonymous pages are already zero, so no memset, and with transparent huge pages
// (Debian's default mode is "madvise") a 1080p plane faults in 4 times instead of 2025.
// Measured on a 13-channel 1080p EXR read: memset and page faults were half the read time.
constexpr size_t kMapThreshold = size_t(1) << 20;
constexpr size_t kHugePage = size_t(2) << 20;

// Freed mapped blocks kept for reuse (set_plane_recycling_limit), oldest first.
class BlockPool {
 public:
  void* take(size_t bytes) {
    std::lock_guard lock(mutex_);
    for (size_t i = blocks_.size(); i-- > 0;)
      if (blocks_[i].first == bytes) {
        void* p = blocks_[i].second;
        blocks_.erase(blocks_.begin() + std::ptrdiff_t(i));
        held_ -= bytes;
        return p;
      }
    return nullptr;
  }

  void give(void* p, size_t bytes) {
    std::lock_guard lock(mutex_);
    if (bytes > limit_) {
      ::munmap(p, bytes);
      return;
    }
    blocks_.emplace_back(bytes, p);
    held_ += bytes;
    trim();
  }

  void set_limit(size_t bytes) {
    std::lock_guard lock(mutex_);
    limit_ = bytes;
    trim();
  }

  size_t held() const {
    std::lock_guard lock(mutex_);
    return held_;
  }

 private:
  void trim() {
    size_t drop = 0;
    while (held_ > limit_) {
      ::munmap(blocks_[drop].second, blocks_[drop].first);
      held_ -= blocks_[drop].first;
      ++drop;
    }
    blocks_.erase(blocks_.begin(), blocks_.begin() + std::ptrdiff_t(drop));
  }

  mutable std::mutex mutex_;
  std::vector<std::pair<size_t, void*>> blocks_;
  size_t held_ = 0;
  size_t limit_ = kDefaultPlaneRecyclingBytes;
};

// Never destroyed: planes in static objects are freed after every function-local static.
BlockPool& block_pool() {
  static auto* pool = new BlockPool;
  return *pool;
}
}  // namespace

void set_plane_recycling_limit(size_t bytes) {
  block_pool().set_limit(bytes);
}

size_t recycled_plane_bytes() {
  return block_pool().held();
}

void PlaneMemory::operator()(float* p) const {
  if (borrowed) return;
  if (mapped_bytes > 0) {
    block_pool().give(p, mapped_bytes);
  } else {
    std::free(p);
  }
}

Plane Plane::uninitialized(int width, int height) {
  Plane plane(width, height, false);
  // Row padding stays zero, as in a zero-filled plane: SIMD kernels read it.
  if (plane.stride_ > width)
    for (int y = 0; y < height; ++y)
      std::memset(plane.row(y) + width, 0, size_t(plane.stride_ - width) * sizeof(float));
  return plane;
}

Plane::Plane(int width, int height) : Plane(width, height, true) {}

Plane::Plane(int width, int height, bool zero) : width_(width), height_(height) {
  if (width < 0 || height < 0) throw std::length_error("negative plane size");
  stride_ = std::max<std::ptrdiff_t>(
      (std::ptrdiff_t(width) + kRowAlignFloats - 1) / kRowAlignFloats * kRowAlignFloats,
      kRowAlignFloats);
  // Always allocate at least one row, so row(0) of an empty plane is still valid memory.
  const size_t bytes = size_t(stride_) * size_t(std::max(height, 1)) * sizeof(float);
  if (bytes >= kMapThreshold) {
    const size_t mapped = (bytes + kHugePage - 1) / kHugePage * kHugePage;
    if (void* kept = block_pool().take(mapped)) {
      if (zero) std::memset(kept, 0, bytes);
      data_ = std::unique_ptr<float[], PlaneMemory>(static_cast<float*>(kept), PlaneMemory{mapped});
      return;
    }
    void* p = ::mmap(nullptr, mapped, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    ::madvise(p, mapped, MADV_HUGEPAGE);  // a hint: failure only costs speed
    data_ = std::unique_ptr<float[], PlaneMemory>(static_cast<float*>(p), PlaneMemory{mapped});
    return;
  }
  void* p = std::aligned_alloc(64, bytes);  // bytes is a multiple of 64 by construction
  if (!p) throw std::bad_alloc();
  if (zero) std::memset(p, 0, bytes);
  data_.reset(static_cast<float*>(p));
}

Plane Plane::view(const Plane& parent, int x0, int y0, int width, int height) {
  if (x0 % kRowAlignFloats != 0 || x0 < 0 || y0 < 0 || width < 0 || height < 0 ||
      x0 + width > parent.width_ || y0 + height > parent.height_)
    throw std::logic_error("plane view outside its parent or not aligned");
  Plane plane;
  plane.width_ = width;
  plane.height_ = height;
  plane.stride_ = parent.stride_;
  float* first = const_cast<float*>(parent.data_.get()) + std::ptrdiff_t(y0) * parent.stride_ + x0;
  plane.data_ = std::unique_ptr<float[], PlaneMemory>(first, PlaneMemory{0, true});
  return plane;
}

Plane::Plane(const Plane& other) : Plane() {
  *this = other;
}

Plane& Plane::operator=(const Plane& other) {
  if (this == &other) return *this;
  if (other.empty()) {
    *this = Plane();
    return *this;
  }
  Plane copy = uninitialized(other.width_, other.height_);
  if (!other.data_.get_deleter().borrowed) {
    std::memcpy(copy.data_.get(), other.data_.get(),
                size_t(other.stride_) * size_t(other.height_) * sizeof(float));
  } else {  // a view into a wider plane: its row padding is the parent's pixels, not zeros
    for (int y = 0; y < other.height_; ++y)
      std::memcpy(copy.row(y), other.row(y), size_t(other.width_) * sizeof(float));
  }
  *this = std::move(copy);
  return *this;
}

void Plane::fill(float value) {
  for (int y = 0; y < height_; ++y) std::fill_n(row(y), width_, value);
}

std::string_view layer_of(std::string_view channel_name) {
  const auto dot = channel_name.rfind('.');
  return dot == std::string_view::npos ? std::string_view{} : channel_name.substr(0, dot);
}

std::string_view base_of(std::string_view channel_name) {
  const auto dot = channel_name.rfind('.');
  return dot == std::string_view::npos ? channel_name : channel_name.substr(dot + 1);
}

Plane& Image::add_channel(std::string name) {
  return add_plane(std::move(name), true);
}

Plane& Image::add_uninitialized_channel(std::string name) {
  return add_plane(std::move(name), false);
}

Plane& Image::add_plane(std::string name, bool zero) {
  if (has_channel(name)) throw std::invalid_argument("channel '" + name + "' already exists");
  const int w = data_.width(), h = data_.height();
  channels_.push_back({std::move(name), zero ? Plane(w, h) : Plane::uninitialized(w, h)});
  return channels_.back().plane;
}

Plane* Image::find(std::string_view name) {
  for (auto& c : channels_)
    if (c.name == name) return &c.plane;
  return nullptr;
}

const Plane* Image::find(std::string_view name) const {
  return const_cast<Image*>(this)->find(name);
}

Plane& Image::plane(std::string_view name) {
  if (Plane* p = find(name)) return *p;
  throw std::out_of_range("image has no channel '" + std::string(name) + "'");
}

const Plane& Image::plane(std::string_view name) const {
  return const_cast<Image*>(this)->plane(name);
}

std::vector<std::string> Image::channel_names() const {
  std::vector<std::string> names;
  names.reserve(channels_.size());
  for (const auto& c : channels_) names.push_back(c.name);
  return names;
}

std::vector<std::string> Image::layers() const {
  std::vector<std::string> result;
  for (const auto& c : channels_) {
    const std::string layer(layer_of(c.name));
    if (std::find(result.begin(), result.end(), layer) == result.end()) result.push_back(layer);
  }
  return result;
}

std::vector<std::string> Image::channels_in_layer(std::string_view layer) const {
  std::vector<std::string> result;
  for (const auto& c : channels_)
    if (layer_of(c.name) == layer) result.push_back(c.name);
  return result;
}

}  // namespace inkpass
