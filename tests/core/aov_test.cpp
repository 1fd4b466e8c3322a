// The AOV table (core/aov.h) is the one description of the AOVs: what the renderer writes,
// what Read offers and design.md documents all follow it.

#include "core/aov.h"

#include <gtest/gtest.h>

#include <set>
#include <string>
#include <utility>

#include "nodes/all_nodes.h"
#include "render/renderer.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

TEST(AovTable, DesignDocShowsTheTable) {
  const std::string design = test::read_bytes(std::string(INKPASS_SOURCE_DIR) + "/docs/design.md");
  EXPECT_NE(design.find(aov_markdown_table()), std::string::npos)
      << "docs/design.md's AOV table differs from aov_markdown_table(); paste this:\n"
      << aov_markdown_table();
}

TEST(AovTable, NoHitTextsStateTheNoHitValues) {
  for (const AovSpec& spec : kAovTable) {
    EXPECT_EQ(std::stof(spec.no_hit_text), spec.no_hit) << spec.name;
    EXPECT_EQ(aov_description(spec), std::string(spec.meaning) + "; no hit: " + spec.no_hit_text);
    if (spec.port && spec.no_hit != 0) {
      EXPECT_NE(std::string(spec.port_doc).find(spec.no_hit_text), std::string::npos) << spec.name;
    }
  }
  EXPECT_EQ(aov_spec(Aov::depth).no_hit, kNoHitDepth);
  EXPECT_LT(kBackgroundDepth, kNoHitDepth);
}

TEST(AovTable, RendererWritesTheTablesChannels) {
  std::set<Aov> every;
  for (const AovSpec& spec : kAovTable) every.insert(spec.aov);
  std::set<std::string> written;
  for (const auto& c : render::aov_channels(every)) {
    EXPECT_TRUE(written.insert(c.name).second) << c.name << " twice";
  }
  for (const AovSpec& spec : kAovTable)
    for (int c = 0; c < spec.channel_count; ++c)
      EXPECT_TRUE(written.count(spec.channels[size_t(c)].file)) << spec.channels[size_t(c)].file;
  // Every other channel is Cryptomatte's.
  size_t listed = 0;
  for (const AovSpec& spec : kAovTable) listed += size_t(spec.channel_count);
  EXPECT_EQ(written.size(), listed - 1 + 12);
  for (const Aov aov : render::default_aovs()) EXPECT_TRUE(aov_spec(aov).in_default_set);
  EXPECT_EQ(render::parse_aov("uvd"), Aov::uvd);
}

TEST(AovTable, ReadHasOnePortPerAovWithOne) {
  const graph::NodeSpec& read = *nodes::registry().find("Read");
  size_t ports = 0;
  for (const AovSpec& spec : kAovTable) {
    if (!spec.port) continue;
    ASSERT_LT(ports, read.outputs.size());
    EXPECT_EQ(read.outputs[ports].name, spec.port);
    EXPECT_EQ(read.outputs[ports].doc, spec.port_doc);
    ++ports;
  }
  ASSERT_EQ(read.outputs.size(), ports + 1);
  EXPECT_EQ(read.outputs.back().name, "all");
}

// A proxy (graph/proxy.h) averages colour and takes one sample of data, for inkpass's
// channels (also by an earlier inkpass's names) and for other renderers' by their names.
TEST(AovTable, ProxiesAverageColourAndSampleData) {
  const std::pair<const char*, ProxySample> cases[] = {
      {"R", ProxySample::average},
      {"light.G", ProxySample::average},
      {"hull.A", ProxySample::average},
      {"Z", ProxySample::nearest},
      {"N.X", ProxySample::nearest},
      {"Pref.Y", ProxySample::nearest},
      {"CryptoObject01.B", ProxySample::nearest},
      {"UVd.Z", ProxySample::nearest_times_scale},
      {"UVd.dUdx", ProxySample::nearest_times_scale},
      {"ViewLayer.Combined.R", ProxySample::average},
      {"ViewLayer.Depth.Z", ProxySample::nearest},
      {"ViewLayer.CryptoObject00.r", ProxySample::nearest},
      {"ViewLayer.UV.U", ProxySample::nearest}};
  for (const auto& [channel, sample] : cases)
    EXPECT_EQ(proxy_sample_of_channel(channel), sample) << channel;
}

}  // namespace
}  // namespace inkpass
