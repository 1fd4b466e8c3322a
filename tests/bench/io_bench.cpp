// EXR decode and encode paths at 1920x1080 with the 13 channels of a typical AOV file
// (beauty RGBA, light RGB, Z, N XYZ, UV), zip: inkpass's OpenEXR FrameBuffer path against
// OIIO's read_image doing the same work, and a plain memory copy of the decoded bytes as
// the bandwidth floor. Run: build/release/tests/bench/inkpass_io_bench

#include <OpenImageIO/imageio.h>
#include <benchmark/benchmark.h>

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

}  // namespace

BENCHMARK_MAIN();
