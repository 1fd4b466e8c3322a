#include "render/cryptomatte.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace inkpass::render {
namespace {

uint32_t bits_of(float f) {
  return std::bit_cast<uint32_t>(f);
}
uint32_t exponent_of(uint32_t bits) {
  return (bits >> 23) & 255;
}

std::vector<std::pair<float, float>> resolved(const CryptomattePixel& pixel, int max) {
  std::vector<std::pair<float, float>> out(std::size_t(std::max(max, 0)));
  out.resize(std::size_t(pixel.resolve(out.data(), max)));
  return out;
}

TEST(Cryptomatte, HashMatchesPublishedMurmurHash3Values) {
  // Python mmh3's README (pypi.org/project/mmh3): mmh3.hash("foo", signed=False) == 4138058784.
  EXPECT_EQ(cryptomatte_hash("foo"), 4138058784u);
  // Cryptomatte specification, "Metadata" and "Manifest" examples (Psyop/Cryptomatte,
  // specification/cryptomatte_specification): these hashes have ordinary exponents, so the
  // manifest's hex is the hash itself.
  EXPECT_EQ(cryptomatte_hash("bunny"), 0x13851a76u);
  EXPECT_EQ(cryptomatte_hash("default"), 0x42c9679fu);
  EXPECT_EQ(cryptomatte_hash("bunny_porcelain_mat"), 0xb24b26d4u);
  // Psyop/Cryptomatte sample_images/sidecar_manifest/bunny_CryptoObject_manifest.json.
  EXPECT_EQ(cryptomatte_hash("bush"), 0xf763d090u);
  EXPECT_EQ(cryptomatte_hash("flowerA.flowerA_petal1.:1015"), 0x914754e4u);
}

TEST(Cryptomatte, IdMatchesPsyopReferenceFloats) {
  // Psyop/Cryptomatte nuke/cryptomatte_utilities_tests.py, CryptoHashing.mm3hash_float_values,
  // compared there, as here, after rounding to single precision.
  EXPECT_EQ(cryptomatte_id("hello"), static_cast<float>(6.0705627102400005616e-17));
  EXPECT_EQ(cryptomatte_id("cube"), static_cast<float>(-4.08461912519e+15));
  EXPECT_EQ(cryptomatte_id("sphere"), static_cast<float>(2.79018604383e+15));
  EXPECT_EQ(cryptomatte_id("plane"), static_cast<float>(3.66557617593e-11));
  // UTF-8 bytes of "plane" in Bulgarian and of "girl" in German.
  EXPECT_EQ(cryptomatte_id("\xd1\x80\xd0\xb0\xd0\xb2\xd0\xbd\xd0\xb8\xd0\xbd\xd0\xb0"),
            static_cast<float>(-1.3192631212399999468e-25));
  EXPECT_EQ(cryptomatte_id("m\xc3\xa4"
                           "dchen"),
            static_cast<float>(6.2361298211599995797e+25));
}

TEST(Cryptomatte, IdFlipsTheExponentOfPublishedEdgeCases) {
  // Psyop/Cryptomatte sample_images/sidecar_manifest/bunny_CryptoObject_manifest.json: names
  // whose hash has exponent 255 (a NaN), stored with exponent 254.
  const std::pair<const char*, uint32_t> cases[] = {
      {"flowerA.flowerA_petal1.:1065", 0x7f0e5296u},
      {"flowerA.flowerA_petal1.:3086", 0x7f572e64u},
  };
  for (const auto& [name, manifest_bits] : cases) {
    SCOPED_TRACE(name);
    EXPECT_EQ(exponent_of(cryptomatte_hash(name)), 255u);
    EXPECT_EQ(bits_of(cryptomatte_id(name)), manifest_bits);
    EXPECT_EQ(cryptomatte_hash(name) ^ manifest_bits, 1u << 23);
  }
  EXPECT_EQ(cryptomatte_manifest({"flowerA.flowerA_petal1.:1065"}),
            R"({"flowerA.flowerA_petal1.:1065":"7f0e5296"})");
}

TEST(Cryptomatte, HashToFloatAvoidsSpecialValuesForEveryExponent) {
  for (uint32_t sign = 0; sign < 2; ++sign) {
    for (uint32_t exponent = 0; exponent < 256; ++exponent) {
      for (const uint32_t mantissa : {0u, 1u, 0x400000u, 0x7fffffu}) {
        const uint32_t hash = sign << 31 | exponent << 23 | mantissa;
        const float id = cryptomatte_hash_to_float(hash);
        ASSERT_EQ(std::fpclassify(id), FP_NORMAL) << std::hex << hash;
        const bool special = exponent == 0 || exponent == 255;
        ASSERT_EQ(bits_of(id), special ? hash ^ (1u << 23) : hash) << std::hex << hash;
      }
    }
  }
}

TEST(Cryptomatte, IdsOfRandomNamesAreNormalFloats) {
  // 1 to 16 random bytes (most of them not valid UTF-8, which only makes for more variety).
  std::mt19937_64 rng(20240601);
  int flipped = 0;
  for (int i = 0; i < 2'000'000; ++i) {
    const std::array<uint64_t, 2> bytes{rng(), rng()};
    const std::string name(reinterpret_cast<const char*>(bytes.data()), 1 + rng() % 16);
    const uint32_t hash = cryptomatte_hash(name);
    const float id = cryptomatte_id(name);
    ASSERT_EQ(std::fpclassify(id), FP_NORMAL) << i;
    if (bits_of(id) != hash) {
      ASSERT_EQ(bits_of(id), hash ^ (1u << 23)) << i;
      ASSERT_TRUE(exponent_of(hash) == 0 || exponent_of(hash) == 255) << i;
      ++flipped;
    }
  }
  // 2 of 256 exponents are flipped: about 15600 of the names.
  EXPECT_GT(flipped, 14000);
  EXPECT_LT(flipped, 17300);
}

TEST(Cryptomatte, LayerKeyIsSevenHexDigitsOfTheNameHash) {
  // Blender source/blender/blenkernel/intern/cryptomatte_test.cc (meta_data_key,
  // session_from_stamp_data).
  EXPECT_EQ(cryptomatte_layer_key("ViewLayer.CryptoMaterial"), "c7dbf5e");
  EXPECT_EQ(cryptomatte_layer_key("viewlayername.layer1"), "87f095e");
  EXPECT_EQ(cryptomatte_layer_key("viewlayername.layer2"), "c42daa7");
  EXPECT_EQ(
      cryptomatte_layer_key("\xf0\x9d\x96\x9a\xf0\x9d\x96\x93\xf0\x9d\x96\x8e\xf0\x9d\x96\x88"
                            "\xf0\x9d\x96\x94\xf0\x9d\x96\x89\xf0\x9d\x96\x8a.CryptoMaterial"),
      "b990b65");
  // Psyop's layer_hash (nuke/cryptomatte_utilities.py) keys by the converted ID, as the manifest.
  EXPECT_EQ(cryptomatte_layer_key("flowerA.flowerA_petal1.:1065"), "7f0e529");
}

TEST(Cryptomatte, ManifestIsSortedEscapedJson) {
  EXPECT_EQ(cryptomatte_manifest({}), "{}");
  // The specification's example manifest, names sorted and given once.
  EXPECT_EQ(cryptomatte_manifest({"default", "bunny", "bunny"}),
            R"({"bunny":"13851a76","default":"42c9679f"})");
  // Hex digits below are this implementation's hashes (checked against published values above);
  // what is tested is the escaping and the order ('C' < 'a' < 'm' < 's').
  EXPECT_EQ(cryptomatte_manifest({"say \"hi\"", "C:\\obj", "a\nb\tc\x01\x1f/",
                                  "m\xc3\xa4"
                                  "dchen"}),
            "{\"C:\\\\obj\":\"bf7a56f5\","
            "\"a\\u000ab\\u0009c\\u0001\\u001f/\":\"27f1f147\","
            "\"m\xc3\xa4"
            "dchen\":\"6a4e5613\","
            "\"say \\\"hi\\\"\":\"5e1b3b18\"}");
}

TEST(Cryptomatte, MetadataHasTheFourKeysOfTheLayer) {
  const CryptomatteLayers layers;  // CryptoObject
  const std::string key = cryptomatte_layer_key("CryptoObject");
  ASSERT_EQ(key.size(), 7u);
  EXPECT_EQ(key.find_first_not_of("0123456789abcdef"), std::string::npos);
  const std::string prefix = "cryptomatte/" + key + "/";
  const Metadata expected{
      {prefix + "name", std::string("CryptoObject")},
      {prefix + "hash", std::string("MurmurHash3_32")},
      {prefix + "conversion", std::string("uint32_to_float32")},
      {prefix + "manifest", std::string(R"({"bunny":"13851a76","default":"42c9679f"})")},
  };
  EXPECT_EQ(cryptomatte_metadata(layers, {"default", "bunny"}), expected);

  EXPECT_EQ(cryptomatte_metadata({"CryptoMaterial", 4}, {}).begin()->first,
            "cryptomatte/" + cryptomatte_layer_key("CryptoMaterial") + "/conversion");
  EXPECT_THROW(cryptomatte_metadata({"", 6}, {}), std::invalid_argument);
}

TEST(Cryptomatte, PixelMergesSamplesOfTheSameId) {
  const float a = cryptomatte_id("a"), b = cryptomatte_id("b");
  CryptomattePixel pixel;
  pixel.add(a, 0.25f);
  pixel.add(b, 0.25f);
  pixel.add(a, 0.125f);
  pixel.add(a, 0.125f);
  EXPECT_EQ(pixel.size(), 2);
  const std::vector<std::pair<float, float>> expected{{a, 0.5f}, {b, 0.25f}};
  EXPECT_EQ(resolved(pixel, 6), expected);
}

TEST(Cryptomatte, PixelRanksByCoverageDescending) {
  CryptomattePixel pixel;
  pixel.add(3.0f, 0.1f);
  pixel.add(-2.0f, 0.4f);
  pixel.add(1.0f, 0.2f);
  pixel.add(4.0f, 0.3f);
  const std::vector<std::pair<float, float>> expected{
      {-2.0f, 0.4f}, {4.0f, 0.3f}, {1.0f, 0.2f}, {3.0f, 0.1f}};
  EXPECT_EQ(resolved(pixel, 6), expected);
}

TEST(Cryptomatte, PixelBreaksTiesByIdAscending) {
  const std::vector<float> ids{5.0f, -1.0f, 2.0f, -7.0f};
  const std::vector<std::pair<float, float>> expected{
      {-7.0f, 0.25f}, {-1.0f, 0.25f}, {2.0f, 0.25f}, {5.0f, 0.25f}};
  CryptomattePixel forward, backward;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    forward.add(ids[i], 0.25f);
    backward.add(ids[ids.size() - 1 - i], 0.25f);
  }
  EXPECT_EQ(resolved(forward, 6), expected);
  EXPECT_EQ(resolved(backward, 6), expected);
}

TEST(Cryptomatte, PixelPreservesCoverageSums) {
  // 64 samples of weight 1/64 over 5 objects, interleaved: every sum is exact in float.
  const int counts[] = {30, 17, 9, 5, 3};
  const auto id = [](int object) { return cryptomatte_id("object" + std::to_string(object)); };
  CryptomattePixel pixel;
  for (int round = 0; round < counts[0]; ++round)
    for (int object = 0; object < 5; ++object)
      if (round < counts[object]) pixel.add(id(object), 1.0f / 64);
  const auto ranks = resolved(pixel, 6);
  ASSERT_EQ(ranks.size(), 5u);
  float total = 0;
  for (int object = 0; object < 5; ++object) {
    EXPECT_EQ(ranks[std::size_t(object)].first, id(object));
    EXPECT_EQ(ranks[std::size_t(object)].second, float(counts[object]) / 64);
    total += ranks[std::size_t(object)].second;
  }
  EXPECT_EQ(total, 1.0f);
}

TEST(Cryptomatte, PixelKeepsTheLargestWhenMoreIdsThanLevels) {
  CryptomattePixel pixel;
  for (int i = 1; i <= 10; ++i) pixel.add(float(i), float((i * 7) % 10 + 1) / 64);
  // weights by id: 1:8 2:5 3:2 4:9 5:6 6:3 7:10 8:7 9:4 10:1 (in 64ths)
  const std::vector<std::pair<float, float>> expected{{7.0f, 10 / 64.0f}, {4.0f, 9 / 64.0f},
                                                      {1.0f, 8 / 64.0f},  {8.0f, 7 / 64.0f},
                                                      {5.0f, 6 / 64.0f},  {2.0f, 5 / 64.0f}};
  EXPECT_EQ(pixel.size(), 10);
  EXPECT_EQ(resolved(pixel, 6), expected);
  EXPECT_EQ(resolved(pixel, 0).size(), 0u);
}

TEST(Cryptomatte, PixelIgnoresBackgroundAndNonPositiveWeights) {
  CryptomattePixel pixel;
  pixel.add(0.0f, 0.5f);
  pixel.add(1.0f, 0.0f);
  pixel.add(1.0f, -0.25f);
  pixel.add(1.0f, std::numeric_limits<float>::quiet_NaN());
  EXPECT_EQ(pixel.size(), 0);
  EXPECT_TRUE(resolved(pixel, 6).empty());
}

TEST(Cryptomatte, PixelAtCapacityReplacesTheWeakestId) {
  CryptomattePixel pixel;
  const int n = CryptomattePixel::kCapacity;
  for (int i = 0; i < n; ++i) pixel.add(float(i + 1), i < 2 ? 1 / 1024.0f : 1 / 128.0f);
  pixel.add(1000.0f, 1 / 2048.0f);  // lighter than all: dropped
  pixel.add(2000.0f, 1 / 64.0f);    // replaces id 2, the larger of the two lightest
  EXPECT_EQ(pixel.size(), n);
  const auto ranks = resolved(pixel, n);
  ASSERT_EQ(ranks.size(), std::size_t(n));
  EXPECT_EQ(ranks.front(), std::make_pair(2000.0f, 1 / 64.0f));
  EXPECT_EQ(ranks.back(), std::make_pair(1.0f, 1 / 1024.0f));
  for (const auto& [id, coverage] : ranks) {
    EXPECT_NE(id, 2.0f);
    EXPECT_NE(id, 1000.0f);
  }
}

TEST(Cryptomatte, PixelClearStartsAnEmptyPixel) {
  CryptomattePixel pixel;
  pixel.add(1.0f, 0.5f);
  pixel.clear();
  EXPECT_EQ(pixel.size(), 0);
  pixel.add(2.0f, 0.5f);
  const std::vector<std::pair<float, float>> expected{{2.0f, 0.5f}};
  EXPECT_EQ(resolved(pixel, 6), expected);
}

TEST(Cryptomatte, ChannelNamesAreRgbaLayersOfTwoRanks) {
  EXPECT_EQ(cryptomatte_channel_names({}),
            (std::vector<std::string>{"CryptoObject00.R", "CryptoObject00.G", "CryptoObject00.B",
                                      "CryptoObject00.A", "CryptoObject01.R", "CryptoObject01.G",
                                      "CryptoObject01.B", "CryptoObject01.A", "CryptoObject02.R",
                                      "CryptoObject02.G", "CryptoObject02.B", "CryptoObject02.A"}));
  EXPECT_EQ(cryptomatte_channel_names({"CryptoMaterial", 5}).size(), 12u);
  EXPECT_EQ(cryptomatte_channel_names({"CryptoAsset", 1}),
            (std::vector<std::string>{"CryptoAsset00.R", "CryptoAsset00.G", "CryptoAsset00.B",
                                      "CryptoAsset00.A"}));
  const auto many = cryptomatte_channel_names({"C", CryptomattePixel::kCapacity});
  EXPECT_EQ(many.size(), std::size_t(2 * CryptomattePixel::kCapacity));
  EXPECT_EQ(many.back(), "C31.A");
  EXPECT_THROW(cryptomatte_channel_names({"C", 0}), std::invalid_argument);
  EXPECT_THROW(cryptomatte_channel_names({"C", CryptomattePixel::kCapacity + 1}),
               std::invalid_argument);
  EXPECT_THROW(cryptomatte_channel_names({"", 6}), std::invalid_argument);
}

TEST(Cryptomatte, AddChannelsCreatesBackgroundPlanes) {
  Image image(3, 2);
  image.add_channel("R");
  const CryptomatteChannels channels = add_cryptomatte_channels(image, {});
  EXPECT_EQ(channels.levels(), 6);
  std::vector<std::string> expected{"R"};
  for (const auto& name : cryptomatte_channel_names({})) expected.push_back(name);
  EXPECT_EQ(image.channel_names(), expected);
  for (const auto& name : cryptomatte_channel_names({}))
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 3; ++x) EXPECT_EQ(image.plane(name).at(x, y), 0.0f) << name;

  // A second set of the same name is refused before anything is added.
  EXPECT_THROW(add_cryptomatte_channels(image, {"CryptoObject", 8}), std::invalid_argument);
  EXPECT_EQ(image.channel_names(), expected);
  EXPECT_THROW(CryptomatteChannels(image, {"CryptoMaterial", 6}), std::out_of_range);
}

TEST(Cryptomatte, WritePixelLaysOutRanksAsIdCoveragePairs) {
  Image image(2, 2);
  const CryptomatteChannels channels = add_cryptomatte_channels(image, {});
  CryptomattePixel pixel;
  pixel.add(10.0f, 0.5f);
  pixel.add(20.0f, 0.25f);
  pixel.add(30.0f, 0.125f);
  write_cryptomatte_pixel(channels, 1, 0, pixel);
  const auto at = [&](const char* name, int x, int y) { return image.plane(name).at(x, y); };
  EXPECT_EQ(at("CryptoObject00.R", 1, 0), 10.0f);
  EXPECT_EQ(at("CryptoObject00.G", 1, 0), 0.5f);
  EXPECT_EQ(at("CryptoObject00.B", 1, 0), 20.0f);
  EXPECT_EQ(at("CryptoObject00.A", 1, 0), 0.25f);
  EXPECT_EQ(at("CryptoObject01.R", 1, 0), 30.0f);
  EXPECT_EQ(at("CryptoObject01.G", 1, 0), 0.125f);
  for (const char* name : {"CryptoObject01.B", "CryptoObject01.A", "CryptoObject02.R",
                           "CryptoObject02.G", "CryptoObject02.B", "CryptoObject02.A"})
    EXPECT_EQ(at(name, 1, 0), 0.0f) << name;
  for (const auto& name : cryptomatte_channel_names({})) {
    EXPECT_EQ(image.plane(name).at(0, 0), 0.0f) << name;
    EXPECT_EQ(image.plane(name).at(0, 1), 0.0f) << name;
    EXPECT_EQ(image.plane(name).at(1, 1), 0.0f) << name;
  }

  // Rewriting the pixel with fewer IDs clears the ranks it no longer has.
  pixel.clear();
  pixel.add(40.0f, 1.0f);
  write_cryptomatte_pixel(channels, 1, 0, pixel);
  EXPECT_EQ(at("CryptoObject00.R", 1, 0), 40.0f);
  EXPECT_EQ(at("CryptoObject00.G", 1, 0), 1.0f);
  for (const char* name :
       {"CryptoObject00.B", "CryptoObject00.A", "CryptoObject01.R", "CryptoObject01.G"})
    EXPECT_EQ(at(name, 1, 0), 0.0f) << name;
}

// All six ranks of the default three layers, the sixth included: seven ids, the weakest of
// which does not fit.
TEST(Cryptomatte, WritePixelFillsEverySixthRank) {
  Image image(1, 1);
  const CryptomatteChannels channels = add_cryptomatte_channels(image, {});
  CryptomattePixel pixel;
  for (int i = 0; i < 7; ++i) pixel.add(float(10 * (i + 1)), 0.5f / float(1 << i));
  write_cryptomatte_pixel(channels, 0, 0, pixel);
  for (int rank = 0; rank < 6; ++rank) {
    const std::string layer = "CryptoObject0" + std::to_string(rank / 2);
    EXPECT_EQ(image.plane(layer + (rank % 2 ? ".B" : ".R")).at(0, 0), float(10 * (rank + 1)))
        << "rank " << rank;
    EXPECT_EQ(image.plane(layer + (rank % 2 ? ".A" : ".G")).at(0, 0), 0.5f / float(1 << rank))
        << "rank " << rank;
  }
}

TEST(Cryptomatte, WriteRanksMatchesWritePixelWithAStride) {
  // The renderer's tile-buffer path must give the channels write_cryptomatte_pixel gives, for
  // no ID, one ID (the unranked fast path) and several, with an odd level count too.
  for (const int levels : {6, 5}) {
    const CryptomatteLayers layers{"CryptoObject", levels};
    for (const int ids : {0, 1, 4}) {
      CryptomattePixel pixel;
      for (int i = 0; i < ids; ++i) pixel.add(float(10 + i), 0.1f * float(i + 1));
      Image image(1, 1);
      write_cryptomatte_pixel(add_cryptomatte_channels(image, layers), 0, 0, pixel);
      const auto names = cryptomatte_channel_names(layers);
      constexpr std::ptrdiff_t kStride = 3;
      std::vector<float> out(names.size() * kStride, -1.0f);
      write_cryptomatte_ranks(pixel, levels, out.data(), kStride);
      for (size_t c = 0; c < names.size(); ++c)
        EXPECT_EQ(out[c * kStride], image.plane(names[c]).at(0, 0))
            << names[c] << ", " << ids << " IDs, " << levels << " levels";
    }
  }
}

TEST(Cryptomatte, WritePixelKeepsOnlyTheLevelsAsked) {
  Image image(1, 1);
  const CryptomatteChannels channels = add_cryptomatte_channels(image, {"CryptoAsset", 3});
  CryptomattePixel pixel;
  for (int i = 1; i <= 4; ++i) pixel.add(float(i), float(i) / 16);
  write_cryptomatte_pixel(channels, 0, 0, pixel);
  const auto at = [&](const char* name) { return image.plane(name).at(0, 0); };
  EXPECT_EQ(at("CryptoAsset00.R"), 4.0f);
  EXPECT_EQ(at("CryptoAsset00.G"), 0.25f);
  EXPECT_EQ(at("CryptoAsset00.B"), 3.0f);
  EXPECT_EQ(at("CryptoAsset00.A"), 3 / 16.0f);
  EXPECT_EQ(at("CryptoAsset01.R"), 2.0f);
  EXPECT_EQ(at("CryptoAsset01.G"), 0.125f);
  EXPECT_EQ(at("CryptoAsset01.B"), 0.0f);  // the fourth ID is beyond the 3 levels
  EXPECT_EQ(at("CryptoAsset01.A"), 0.0f);
}

}  // namespace
}  // namespace inkpass::render
