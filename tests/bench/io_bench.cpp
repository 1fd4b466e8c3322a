// EXR decode and encode paths at 1920x1080 with the 13 channels of a typical AOV file
// (beauty RGBA, light RGB, Z, N XYZ, UV), zip: inkpass's OpenEXR FrameBuffer path against
// OIIO's read_image doing the same work, and a plain memory copy of the decoded bytes as
// the bandwidth floor; and the renderer's 36-channel AOV file through libdeflate and through
// OpenEXR's zlib (below). Run: build/release/tests/bench/inkpass_io_bench

#include <OpenImageIO/imageio.h>
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <vector>

#include "core/parallel.h"
#include "io/image_io.h"

namespace {

const std::vector<std::string> kChannels = {
    "R", "G", "B", "A", "light.R", "light.G", "light.B", "Z", "N.X", "N.Y", "N.Z", "UV.U", "UV.V"};
constexpr int kWidth = 1920, kHeight = 1080;

std::string sample_path(inkpass::io::Compression compression) {
  const std::string path =
      (std::filesystem::temp_directory_path() /
       (std::string("inkpass-bench-") + inkpass::io::to_string(compression) + ".exr"))
          .string();
  if (std::filesystem::exists(path)) return path;
  inkpass::Image image(kWidth, kHeight);
  for (size_t c = 0; c < kChannels.size(); ++c) {
    inkpass::Plane& p = image.add_channel(kChannels[c]);
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x)  // smooth, render-like content (compresses as renders do)
        p.at(x, y) = float(c + 1) * 0.05f + 0.4f * float(x) / kWidth + 0.3f * float(y) / kHeight;
  }
  inkpass::io::WriteOptions options;
  options.compression = compression;
  options.channel_types = {{"Z", inkpass::io::PixelType::float32},
                           {"UV.U", inkpass::io::PixelType::float32},
                           {"UV.V", inkpass::io::PixelType::float32}};
  inkpass::io::write_image(image, path, options);
  return path;
}

void set_threads(benchmark::State& state) {
  inkpass::set_thread_count(int(state.range(0)));
}

void BM_ReadExr_Inkpass(benchmark::State& state) {
  set_threads(state);
  const std::string path = sample_path(inkpass::io::Compression::zip);
  for (auto _ : state) benchmark::DoNotOptimize(inkpass::io::read_image(path));
  state.SetItemsProcessed(state.iterations() * kWidth * kHeight);
}

// OIIO's read_image into interleaved float: with a fresh buffer per frame (as a reader that
// returns an image must allocate one), or with one buffer reused (its best case).
void read_with_oiio(benchmark::State& state, bool reuse_buffer) {
  set_threads(state);
  OIIO::attribute("threads", int(state.range(0)));  // after configure_codec_threads
  OIIO::attribute("exr_threads", int(state.range(0)));
  const std::string path = sample_path(inkpass::io::Compression::zip);
  const size_t values = size_t(kWidth) * kHeight * kChannels.size();
  std::vector<float> reused(reuse_buffer ? values : 0);
  for (auto _ : state) {
    std::vector<float> fresh(reuse_buffer ? 0 : values);
    float* pixels = reuse_buffer ? reused.data() : fresh.data();
    auto in = OIIO::ImageInput::open(path);
    in->read_image(0, 0, 0, int(kChannels.size()), OIIO::TypeDesc::FLOAT, pixels);
    benchmark::DoNotOptimize(pixels);
  }
  state.SetItemsProcessed(state.iterations() * kWidth * kHeight);
}

void BM_ReadExr_OiioReadImage(benchmark::State& state) {
  read_with_oiio(state, false);
}
void BM_ReadExr_OiioReadImageReusedBuffer(benchmark::State& state) {
  read_with_oiio(state, true);
}

void BM_WriteExr_Inkpass(benchmark::State& state) {
  set_threads(state);
  const auto compression = inkpass::io::Compression(state.range(1));
  const inkpass::Image image = inkpass::io::read_image(sample_path(inkpass::io::Compression::zip));
  const std::string out =
      (std::filesystem::temp_directory_path() / "inkpass-bench-out.exr").string();
  inkpass::io::WriteOptions options;
  options.compression = compression;
  for (auto _ : state) inkpass::io::write_image(image, out, options);
  state.SetLabel(inkpass::io::to_string(compression));
  state.SetItemsProcessed(state.iterations() * kWidth * kHeight);
}

// The renderer's own AOV file (36 channels, zip): `inkpass render samples/scenes/
// still_life.gltf -o F --size 1920x1080 --spp 1 --frames 1`, named by INKPASS_BENCH_AOV_EXR.
// Decoded and encoded by libdeflate through the C core (arg 1 = 0) or by OpenEXR's zlib
// path (1), on 1 or 2 threads (arg 0).
const char* aov_path(benchmark::State& state) {
  const char* path = std::getenv("INKPASS_BENCH_AOV_EXR");
  if (path == nullptr || !std::filesystem::exists(path))
    state.SkipWithError("set INKPASS_BENCH_AOV_EXR to a 1080p file from inkpass render");
  return path;
}

const char* codec_label(benchmark::State& state) {
  return state.range(1) ? "OpenEXR C++ API" : "C core, libdeflate for zip";
}

void BM_ReadAovExr(benchmark::State& state) {
  const char* path = aov_path(state);
  if (path == nullptr) return;
  set_threads(state);
  inkpass::io::ReadOptions options;
  options.exr_through_openexr_cpp = state.range(1) != 0;
  for (auto _ : state) benchmark::DoNotOptimize(inkpass::io::read_image(path, options));
  state.SetLabel(codec_label(state));
  state.SetBytesProcessed(state.iterations() * int64_t(std::filesystem::file_size(path)));
}

void BM_WriteAovExr(benchmark::State& state) {
  const char* path = aov_path(state);
  if (path == nullptr) return;
  set_threads(state);
  const inkpass::Image image = inkpass::io::read_image(path);
  inkpass::io::WriteOptions options;
  for (const auto& c : inkpass::io::read_header(path).channels)
    options.channel_types[c.name] = c.type;  // the renderer's half and float channels
  options.exr_zip_through_openexr = state.range(1) != 0;
  const std::string out =
      (std::filesystem::temp_directory_path() / "inkpass-bench-aov-out.exr").string();
  for (auto _ : state) inkpass::io::write_image(image, out, options);
  state.SetLabel(std::string(codec_label(state)) + ", " +
                 std::to_string(std::filesystem::file_size(out) >> 10) + " KiB");
  state.SetItemsProcessed(state.iterations() * image.width() * image.height());
}

// PNG of the render's beauty (RGBA, 8 bits, through the display transform, level 3): the
// parallel encoder (arg 1 = 0) against OIIO's libpng writer (1).
void BM_WritePng(benchmark::State& state) {
  const char* path = aov_path(state);
  if (path == nullptr) return;
  set_threads(state);
  inkpass::io::ReadOptions read;
  read.channels = {"R", "G", "B", "A"};
  const inkpass::Image image = inkpass::io::read_image(path, read);
  inkpass::io::WriteOptions options;
  options.png_through_oiio = state.range(1) != 0;
  const std::string out = (std::filesystem::temp_directory_path() / "inkpass-bench.png").string();
  for (auto _ : state) inkpass::io::write_image(image, out, options);
  state.SetLabel(std::string(state.range(1) ? "OIIO libpng" : "parallel strips") + ", " +
                 std::to_string(std::filesystem::file_size(out) >> 10) + " KiB");
  state.SetItemsProcessed(state.iterations() * image.width() * image.height());
}

// The floor of a read: the file's bytes from the page cache, then one pass over the decoded
// float planes (the copy out of the decoder's buffers every path makes).
void BM_AovFloor(benchmark::State& state) {
  const char* path = aov_path(state);
  if (path == nullptr) return;
  const auto header = inkpass::io::read_header(path);
  const size_t decoded = size_t(header.width) * size_t(header.height) * header.channels.size() * 4;
  std::vector<char> file(std::filesystem::file_size(path)), a(decoded, 1), b(decoded);
  for (auto _ : state) {
    std::FILE* f = std::fopen(path, "rb");
    benchmark::DoNotOptimize(std::fread(file.data(), 1, file.size(), f));
    std::fclose(f);
    std::memcpy(b.data(), a.data(), decoded);
    benchmark::DoNotOptimize(b.data());
  }
}

// The floor: copying the decoded float planes once (read + write of every byte).
void BM_MemcpyDecodedSize(benchmark::State& state) {
  const size_t bytes = size_t(kWidth) * kHeight * kChannels.size() * sizeof(float);
  std::vector<char> a(bytes, 1), b(bytes);
  for (auto _ : state) {
    std::memcpy(b.data(), a.data(), bytes);
    benchmark::DoNotOptimize(b.data());
  }
  state.SetBytesProcessed(state.iterations() * int64_t(bytes));
}

BENCHMARK(BM_ReadExr_Inkpass)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReadExr_OiioReadImage)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReadExr_OiioReadImageReusedBuffer)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_WriteExr_Inkpass)
    ->Args({2, int(inkpass::io::Compression::zip)})
    ->Args({2, int(inkpass::io::Compression::zips)})
    ->Args({2, int(inkpass::io::Compression::piz)})
    ->Args({2, int(inkpass::io::Compression::none)})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_MemcpyDecodedSize)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadAovExr)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_WriteAovExr)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_WritePng)->ArgsProduct({{1, 2}, {0, 1}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_AovFloor)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
