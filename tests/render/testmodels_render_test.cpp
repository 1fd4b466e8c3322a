// Real input nobody here wrote: every glTF 2, OBJ and PLY model of Debian's assimp-testmodels
// that the loader accepts must render, with every value of every AOV finite. (Which ones the
// loader refuses, and why, is scene_loader_test's business.)

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/aov.h"
#include "core/diagnostics.h"
#include "render/camera.h"
#include "render/embree_scene.h"
#include "render/renderer.h"
#include "render/scene_loader.h"
#include "support/test_support.h"

namespace inkpass::render {
namespace {
namespace fs = std::filesystem;

TEST(TestModelsRender, EveryLoadableModelRendersFiniteAovs) {
  const fs::path root = "/usr/share/assimp/models";
  if (!fs::exists(root)) INKPASS_SKIP_OPTIONAL("assimp-testmodels is not installed");
  int rendered = 0, refused = 0;
  for (const char* folder : {"glTF2", "OBJ", "PLY"}) {
    for (const auto& entry : fs::recursive_directory_iterator(root / folder)) {
      std::string ext = entry.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(),
                     [](unsigned char c) { return std::tolower(c); });
      if (ext != ".gltf" && ext != ".glb" && ext != ".obj" && ext != ".ply") continue;
      const std::string path = entry.path().string();
      SceneFile file;
      try {
        file = SceneFile::load(path);
      } catch (const Failure& f) {
        EXPECT_EQ(f.exit_code(), ExitCode::malformed_input) << f.what();
        ++refused;
        continue;
      }
      SCOPED_TRACE(path);
      const Scene scene = file.evaluate(0);
      ASSERT_FALSE(scene.meshes.empty());
      const RayScene rays(scene, {});
      RenderSettings settings;
      settings.width = 24;
      settings.height = 18;
      settings.samples_per_pixel = 2;
      const Camera camera = choose_camera(scene, 24.0f / 18.0f, {});
      const Image image = render_frame(rays, camera, settings);
      for (const auto& c : image.channels())
        for (int y = 0; y < image.height(); ++y)
          for (int x = 0; x < image.width(); ++x)
            ASSERT_TRUE(std::isfinite(c.plane.at(x, y))) << c.name << " at " << x << "," << y;
      // The camera framed the model: some pixels are covered, at a depth that is a hit, and
      // lit (all-zero AOVs are finite too).
      int covered = 0;
      float brightest = 0;
      for (int y = 0; y < image.height(); ++y)
        for (int x = 0; x < image.width(); ++x)
          if (image.plane("A").at(x, y) > 0 && image.plane("Z").at(x, y) < kNoHitDepth) {
            ++covered;
            brightest = std::max(brightest, image.plane("light.R").at(x, y));
          }
      // number_formats.obj's one face is degenerate: (0,0,0), (1,2,3) and (-1,-2,-3) lie on
      // one line, so nothing can be hit.
      if (entry.path().filename() != "number_formats.obj") {
        EXPECT_GT(covered, 0) << "the framed model covers no pixel";
      }
      if (covered > 0) {
        EXPECT_GT(brightest, 0.0f) << "no covered pixel is lit";
      }
      ++rendered;
    }
  }
  EXPECT_GT(rendered, 40) << "refused " << refused;
  std::cout << "rendered " << rendered << " models, the loader refused " << refused << "\n";
}

}  // namespace
}  // namespace inkpass::render
