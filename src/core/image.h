#pragma once
// Planar float32 images: one Plane per channel, rows 64-byte aligned and padded to a
// whole number of 16-float vectors, so SIMD kernels never need a scalar tail on reads.
// Channels are named as OpenEXR and Nuke name them: "layer.channel" ("N.X", "light.R"),
// or a bare name ("R", "Z", "A") for the unnamed layer.

#include <cstddef>
#include <deque>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/metadata.h"
#include "core/region.h"

namespace inkpass {

// Floats per row are rounded up to this (64 bytes: one AVX-512 vector, one cache line).
inline constexpr int kRowAlignFloats = 16;

// Frees a plane's block: large ones that came from mmap go back to the recycling pool (below)
// or are unmapped, small ones are freed.
struct PlaneMemory {
  size_t mapped_bytes = 0;  // > 0: the block came from mmap and is that long
  bool borrowed = false;    // a view (Plane::view): the block belongs to another plane
  void operator()(float* p) const;
};

class Plane {
 public:
  Plane() = default;
  // Zero-filled. Throws std::bad_alloc (or std::length_error on absurd sizes).
  Plane(int width, int height);
  // Contents unspecified (a recycled block keeps its old pixels): only for planes that are
  // written whole before anything reads them. Saves the zero fill of a recycled block.
  static Plane uninitialized(int width, int height);
  // The pixels [x0, x0 + width) x [y0, y0 + height) of `parent`, not copied: the view reads
  // (and through a non-const plane, writes) the parent's memory, which must outlive it. x0
  // must be a multiple of kRowAlignFloats, so the view's rows stay SIMD-aligned and reading
  // up to the next multiple of 16 stays inside the parent's padded row. Copying a view makes
  // an ordinary plane.
  static Plane view(const Plane& parent, int x0, int y0, int width, int height);
  Plane(const Plane& other);
  Plane& operator=(const Plane& other);
  Plane(Plane&&) noexcept = default;
  Plane& operator=(Plane&&) noexcept = default;

  int width() const { return width_; }
  int height() const { return height_; }
  // Distance between rows, in floats (>= width, a multiple of kRowAlignFloats).
  std::ptrdiff_t stride() const { return stride_; }
  bool empty() const { return data_ == nullptr; }

  float* row(int y) { return data_.get() + std::ptrdiff_t(y) * stride_; }
  const float* row(int y) const { return data_.get() + std::ptrdiff_t(y) * stride_; }
  float& at(int x, int y) { return row(y)[x]; }
  float at(int x, int y) const { return row(y)[x]; }
  float* data() { return data_.get(); }
  const float* data() const { return data_.get(); }

  void fill(float value);

 private:
  Plane(int width, int height, bool zero);

  int width_ = 0;
  int height_ = 0;
  std::ptrdiff_t stride_ = 0;
  std::unique_ptr<float[], PlaneMemory> data_;
};

// "light.R" -> "light"; "Z" -> "". A channel name's layer is everything before the last dot.
std::string_view layer_of(std::string_view channel_name);
// "light.R" -> "R"; "Z" -> "Z".
std::string_view base_of(std::string_view channel_name);

// Large plane blocks (1 MiB and more) are mmap'd; when such a plane is freed its block is
// kept, up to this many bytes in all, and handed to the next plane of the same block size,
// already faulted in: a compositor re-running a graph allocates the same planes every time,
// and fresh pages cost more to fault in than the kernels take to fill them (performance.md).
// The oldest kept blocks are unmapped first. 0 switches recycling off (and unmaps what is
// kept). Thread-safe.
inline constexpr size_t kDefaultPlaneRecyclingBytes = size_t(512) << 20;
void set_plane_recycling_limit(size_t bytes);
// Bytes held by kept blocks (not by live planes).
size_t recycled_plane_bytes();

struct Channel {
  std::string name;
  Plane plane;
};

// An image has a display window, the frame [0, width) x [0, height), and a data window, the
// pixels its planes hold, in the display window's coordinates (as OpenEXR's two windows; the
// data window may be smaller, as for a region the engine was asked for, or larger, for
// overscan). Plane coordinates are relative to the data window: plane.at(x, y) is the pixel
// at display (data_window().x0 + x, data_window().y0 + y).
class Image {
 public:
  Image() = default;
  Image(int width, int height)
      : width_(width), height_(height), data_(Region::of_size(width, height)) {}
  Image(int width, int height, Region data_window)
      : width_(width), height_(height), data_(data_window) {}

  int width() const { return width_; }
  int height() const { return height_; }
  Region region() const { return Region::of_size(width_, height_); }
  const Region& data_window() const { return data_; }

  // Adds a zero-filled channel; throws std::invalid_argument if the name exists.
  // References to planes stay valid as channels are added.
  Plane& add_channel(std::string name);
  // The same with Plane::uninitialized: for channels written whole before they are read.
  Plane& add_uninitialized_channel(std::string name);
  bool has_channel(std::string_view name) const { return find(name) != nullptr; }
  Plane* find(std::string_view name);
  const Plane* find(std::string_view name) const;
  // Throws std::out_of_range naming the channel when it is absent.
  Plane& plane(std::string_view name);
  const Plane& plane(std::string_view name) const;

  std::deque<Channel>& channels() { return channels_; }
  const std::deque<Channel>& channels() const { return channels_; }
  std::vector<std::string> channel_names() const;
  // Distinct layers in first-seen order ("" is the unnamed layer).
  std::vector<std::string> layers() const;
  std::vector<std::string> channels_in_layer(std::string_view layer) const;

  Metadata& metadata() { return metadata_; }
  const Metadata& metadata() const { return metadata_; }

 private:
  Plane& add_plane(std::string name, bool zero);

  int width_ = 0;
  int height_ = 0;
  Region data_;
  std::deque<Channel> channels_;  // a deque: add_channel never moves existing planes
  Metadata metadata_;
};

}  // namespace inkpass
