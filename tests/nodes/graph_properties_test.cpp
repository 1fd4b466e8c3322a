// Whole graphs through the engine (load_graph_text, compile, execute with a Cache), on tiny
// float EXRs written into a scratch folder: identities every compositor must keep, and the
// engine's promises (the same bits for any thread count, fused or not, SIMD switch).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "core/parallel.h"
#include "core/simd.h"
#include "io/image_io.h"
#include "nodes/kernels.h"
#include "nodes/node_test_support.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

constexpr int kWidth = 53, kHeight = 41;  // odd sizes: partial vectors, a partial strip

std::string graph_text(const std::string& nodes) {
  return R"({ "format": "inkpass-graph", "version": 1, "nodes": {)" + nodes + "} }";
}

// A Write of node `id` into out.exr (float, so nothing is lost), the sink every graph needs.
std::string write_of(const std::string& id) {
  return R"("write": { "type": "Write", "inputs": { "image": ")" + id +
         R"(" }, "params": { "path": "out.exr", "type": "float" } })";
}

std::string read_of(const std::string& id, const std::string& file) {
  return "\"" + id + R"(": { "type": "Read", "params": { "path": ")" + file + "\" } }";
}

class CompGraph : public testing::Test {
 protected:
  // Writes `image` as `name` into the scratch folder and returns it.
  const Image& input(const std::string& name, Image image) {
    test::write_float_exr(image, dir_.file(name));
    inputs_.push_back(std::move(image));
    return inputs_.back();
  }
  std::shared_ptr<const Image> run(const std::string& nodes, const std::string& output_node,
                                   const graph::CompileOptions& options = {},
                                   size_t* fused_steps = nullptr) {
    graph::Cache cache;
    return test::run_graph(graph_text(nodes), dir_.file("graph.jsonc"), output_node, cache, options,
                           fused_steps);
  }
  test::ScratchDir dir_;
  std::deque<Image> inputs_;
};

const std::vector<std::string> kRgbaZ = {"R", "G", "B", "A", "Z"};

TEST_F(CompGraph, OverWithTransparentForegroundIsIdentityOnBackground) {
  const Image& bg = input("bg.exr", test::random_image(kWidth, kHeight, kRgbaZ, -1, 2, 1));
  Image clear(kWidth, kHeight);  // premultiplied alpha 0: colour 0 too
  for (const char* c : {"R", "G", "B", "A"}) clear.add_channel(c);
  input("fg.exr", std::move(clear));
  auto out = run(read_of("bg", "bg.exr") + "," + read_of("fg", "fg.exr") + R"(,
      "over": { "type": "Over", "inputs": { "fg": "fg.beauty", "bg": "bg.all" } }, )" +
                     write_of("over"),
                 "over");
  EXPECT_EQ(test::first_bit_difference(*out, bg), "");
}

TEST_F(CompGraph, MultiplyByConstantOneIsIdentity) {
  const Image& a = input("a.exr", test::random_image(kWidth, kHeight, kRgbaZ, -1, 2, 2));
  auto out = run(read_of("a", "a.exr") + R"(,
      "one": { "type": "Constant", "params": { "color": 1 } },
      "multiply": { "type": "Multiply", "inputs": { "a": "a.all", "b": "one" } }, )" +
                     write_of("multiply"),
                 "multiply");
  EXPECT_EQ(test::first_bit_difference(*out, a), "");
}

TEST_F(CompGraph, ScreenWithZeroIsIdentity) {
  const Image& a = input("a.exr", test::random_image(kWidth, kHeight, kRgbaZ, -1, 2, 3));
  auto out = run(read_of("a", "a.exr") + R"(,
      "zero": { "type": "Constant", "params": { "color": [0, 0, 0, 0] } },
      "screen": { "type": "Screen", "inputs": { "a": "a.all", "b": "zero" } }, )" +
                     write_of("screen"),
                 "screen");
  EXPECT_EQ(test::first_bit_difference(*out, a), "");
}

TEST_F(CompGraph, GradeWithDefaultsIsIdentity) {
  const Image& a = input("a.exr", test::random_image(kWidth, kHeight, kRgbaZ, -1, 2, 4));
  auto out = run(read_of("a", "a.exr") + R"(,
      "grade": { "type": "Grade", "inputs": { "image": "a.all" } }, )" +
                     write_of("grade"),
                 "grade");
  EXPECT_EQ(test::first_bit_difference(*out, a), "");
}

// Each merge node's formula, pinned on constants where the identities above cannot tell
// formulas apart (Screen as a + b, or Over ignoring the foreground's alpha, passed them):
// Screen a + b - ab, Multiply ab, Add a + b, Over fg + bg (1 - fg.A), Mix a (1 - t) + b t.
std::string constant(const std::string& id, const std::string& rgba) {
  return "\"" + id + R"(": { "type": "Constant", "params": { "color": )" + rgba +
         R"(, "size": [19, 7] } })";
}

TEST_F(CompGraph, EveryMergeNodeComputesItsFormula) {
  struct Case {
    std::string type, inputs, params;
    float expected_rgb, expected_a;
  };
  const std::vector<Case> cases = {
      {"Screen", R"("a": "half", "b": "half")", "{}", 0.75f, 0.75f},
      {"Multiply", R"("a": "half", "b": "fg")", "{}", 0.1f, 0.2f},
      {"Add", R"("a": "quarter", "b": "half")", "{}", 0.75f, 0.75f},
      {"Over", R"("fg": "fg", "bg": "half")", "{}", 0.2f + 0.5f * 0.6f, 0.4f + 0.5f * 0.6f},
      {"Mix", R"("a": "quarter", "b": "half")", R"({ "mix": 0.25 })", 0.3125f, 0.3125f},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.type);
    const std::string nodes = constant("half", "[0.5, 0.5, 0.5, 0.5]") + "," +
                              constant("quarter", "[0.25, 0.25, 0.25, 0.25]") + "," +
                              // premultiplied: colour 0.2 at alpha 0.4
                              constant("fg", "[0.2, 0.2, 0.2, 0.4]") + R"(,
        "merge": { "type": ")" +
                              c.type + R"(", "inputs": { )" + c.inputs + R"( }, "params": )" +
                              c.params + " }, " + write_of("merge");
    auto out = run(nodes, "merge");
    for (const char* channel : {"R", "G", "B", "A"})
      EXPECT_FLOAT_EQ(out->plane(channel).at(11, 3),
                      std::string(channel) == "A" ? c.expected_a : c.expected_rgb)
          << channel;
  }
}

std::string mix_graph(double mix) {
  return read_of("a", "a.exr") + "," + read_of("b", "b.exr") + R"(,
      "mix": { "type": "Mix", "inputs": { "a": "a.beauty", "b": "b.beauty" },
               "params": { "mix": )" +
         std::to_string(mix) + " } }, " + write_of("mix");
}

TEST_F(CompGraph, MixZeroGivesA) {
  const Image& a =
      input("a.exr", test::random_image(kWidth, kHeight, {"R", "G", "B", "A"}, -1, 2, 5));
  input("b.exr", test::random_image(kWidth, kHeight, {"R", "G", "B", "A"}, -1, 2, 6));
  EXPECT_EQ(test::first_bit_difference(*run(mix_graph(0.0), "mix"), a), "");
}

// Mix 1 gives b bit for bit (the lerp a (1 - t) + b t; a + (b - a) t would not: a = 0.7,
// b = 0.01 gives 0.00999999046), so IDs or data blended at mix 1 stay what they were.
TEST_F(CompGraph, MixOneGivesBExactly) {
  input("a.exr", test::random_image(kWidth, kHeight, {"R", "G", "B", "A"}, -1, 2, 7));
  const Image& b =
      input("b.exr", test::random_image(kWidth, kHeight, {"R", "G", "B", "A"}, -1, 2, 8));
  EXPECT_EQ(test::first_bit_difference(*run(mix_graph(1.0), "mix"), b), "");
}

// A graph with both stencils (strip ROIs of whole images) and a merge, at a size with
// several 32-row strips.
std::string stencil_graph() {
  return read_of("fg", "fg.exr") + "," + read_of("bg", "bg.exr") + R"(,
      "blur": { "type": "Blur", "inputs": { "image": "fg.beauty" }, "params": { "sigma_px": 2.5 } },
      "dilate": { "type": "Dilate", "inputs": { "image": "blur" }, "params": { "radius_px": 2 } },
      "over": { "type": "Over", "inputs": { "fg": "dilate", "bg": "bg.beauty" } }, )" +
         write_of("over");
}

struct RestoreThreads {
  ~RestoreThreads() { set_thread_count(0); }
};

TEST_F(CompGraph, OneAndTwoThreadsGiveTheSameBits) {
  RestoreThreads restore;
  input("fg.exr", test::random_image(203, 150, {"R", "G", "B", "A"}, 0, 1, 9));
  input("bg.exr", test::random_image(203, 150, {"R", "G", "B", "A"}, 0, 1, 10));
  set_thread_count(1);
  auto one = run(stencil_graph(), "over");
  set_thread_count(2);
  auto two = run(stencil_graph(), "over");
  EXPECT_EQ(test::first_bit_difference(*two, *one), "");
  // The graph did something: the output is not the background.
  EXPECT_NE(test::first_bit_difference(*one, inputs_.back()), "");
}

// A chain of five pixel nodes (fused into one row pass) and the same graph unfused.
TEST_F(CompGraph, FusedAndUnfusedGiveTheSameBits) {
  input("a.exr", test::random_image(kWidth, 70, {"R", "G", "B", "A"}, 0, 2, 11));
  input("b.exr", test::random_image(kWidth, 70, {"R", "G", "B", "A"}, 0, 1, 12));
  const std::string nodes = read_of("a", "a.exr") + "," + read_of("b", "b.exr") + R"(,
      "grade": { "type": "Grade", "inputs": { "image": "a.beauty" },
                 "params": { "gain": [1.2, 0.9, 1.1], "gamma": 1.7, "lift": 0.02 } },
      "paper": { "type": "Constant", "params": { "color": [0.9, 0.85, 0.7, 1] } },
      "multiply": { "type": "Multiply", "inputs": { "a": "grade", "b": "paper" } },
      "mix": { "type": "Mix", "inputs": { "a": "multiply", "b": "b.beauty" }, "params": { "mix": 0.3 } },
      "screen": { "type": "Screen", "inputs": { "a": "mix", "b": "b.beauty" } },
      "over": { "type": "Over", "inputs": { "fg": "screen", "bg": "b.beauty" } }, )" +
                            write_of("over");
  size_t fused_steps = 0, unfused_steps = 0;
  auto fused = run(nodes, "over", {}, &fused_steps);
  graph::CompileOptions unfused_options;
  unfused_options.fuse = false;
  auto unfused = run(nodes, "over", unfused_options, &unfused_steps);
  EXPECT_GE(fused_steps, 1u);
  EXPECT_EQ(unfused_steps, 0u);
  EXPECT_EQ(test::first_bit_difference(*fused, *unfused), "");
}

struct RestoreSimd {
  bool was = simd_enabled();
  ~RestoreSimd() { set_simd_enabled(was); }
};

// The reference and SIMD versions of Grade with gamma differ in the last bits; with SIMD off
// the engine's output is the reference's, bit for bit, and with SIMD on the SIMD kernel's.
TEST_F(CompGraph, SimdSwitchSelectsTheKernelThroughTheEngine) {
  RestoreSimd restore;
  const Image& a = input("a.exr", test::random_image(kWidth, kHeight, {"R"}, 0, 4, 13));
  const std::string nodes = read_of("a", "a.exr") + R"(,
      "grade": { "type": "Grade", "inputs": { "image": "a.all" }, "params": { "gamma": 2.2 } }, )" +
                            write_of("grade");
  Image reference(kWidth, kHeight), simd(kWidth, kHeight);
  Plane& r = reference.add_channel("R");
  Plane& s = simd.add_channel("R");
  const nodes::kernels::GradeChannel g{1.0f, 0.0f, 1.0f / 2.2f};
  for (int y = 0; y < kHeight; ++y) {
    nodes::kernels::grade_row_reference(a.plane("R").row(y), g, r.row(y), kWidth);
    nodes::kernels::grade_row_simd(a.plane("R").row(y), g, s.row(y), kWidth);
  }
  ASSERT_NE(test::first_bit_difference(simd, reference), "") << "cannot tell them apart";
  set_simd_enabled(false);
  EXPECT_EQ(test::first_bit_difference(*run(nodes, "grade"), reference), "");
  set_simd_enabled(true);
  EXPECT_EQ(test::first_bit_difference(*run(nodes, "grade"), simd), "");
}

// INKPASS_SIMD=off in the environment of `inkpass comp` (read once at start) does the same.
TEST_F(CompGraph, InkpassSimdOffEnvironmentSelectsTheReference) {
  const Image& a = input("a.exr", test::random_image(kWidth, kHeight, {"R"}, 0, 4, 14));
  test::write_bytes(dir_.file("graph.jsonc"), graph_text(read_of("a", "a.exr") + R"(,
      "grade": { "type": "Grade", "inputs": { "image": "a.all" }, "params": { "gamma": 2.2 } }, )" +
                                                         write_of("grade")));
  Image reference(kWidth, kHeight);
  Plane& r = reference.add_channel("R");
  const nodes::kernels::GradeChannel g{1.0f, 0.0f, 1.0f / 2.2f};
  for (int y = 0; y < kHeight; ++y)
    nodes::kernels::grade_row_reference(a.plane("R").row(y), g, r.row(y), kWidth);

  ::setenv("INKPASS_SIMD", "off", 1);
  const test::CliResult off = test::run_inkpass({"comp", dir_.file("graph.jsonc")});
  ::unsetenv("INKPASS_SIMD");
  ASSERT_EQ(off.exit_code, 0) << off.err;
  const Image off_image = io::read_image(dir_.file("out.exr"));
  EXPECT_EQ(test::first_bit_difference(off_image, reference), "");

  const test::CliResult on = test::run_inkpass({"comp", dir_.file("graph.jsonc")});
  ASSERT_EQ(on.exit_code, 0) << on.err;
  EXPECT_NE(test::first_bit_difference(io::read_image(dir_.file("out.exr")), reference), "");
}

}  // namespace

}  // namespace inkpass
