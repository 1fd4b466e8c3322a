// The import process (issue 18): what the work makes reaches the parent whole, its Failure
// comes back as it was thrown, and its death is an error naming the file and the parser,
// never the death of the test process; one that never ends is stopped at its deadline. Then
// the cases that needed it: a PLY that makes Assimp 5.2 free a pointer it never allocated,
// and one that makes its reader loop forever (found by fuzz_scene).

#include "render/isolated_import.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "render/scene_loader.h"
#include "support/test_support.h"

namespace inkpass::render {
namespace {

const std::string kCrashingPly =
    std::string(INKPASS_SOURCE_DIR) + "/tests/data/scenes/assimp_bad_free.ply";
const std::string kLoopingPly =
    std::string(INKPASS_SOURCE_DIR) + "/tests/data/scenes/assimp_endless_loop.ply";

IsolatedOutput run_fixture(const std::string& mode, double timeout_seconds = 0) {
  return run_isolated("scene.ply", "TheParser", {INKPASS_ISOLATED_FIXTURE, mode}, timeout_seconds);
}

Failure failure_of(const std::string& mode, double timeout_seconds = 0) {
  try {
    run_fixture(mode, timeout_seconds);
  } catch (const Failure& failure) {
    return failure;
  }
  ADD_FAILURE() << mode << " did not fail";
  return Failure({}, ExitCode::ok);
}

TEST(IsolatedImport, BytesAndWarningsArriveWhole) {
  std::string bytes(8 << 20, '\0');
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = char(i * 2654435761u >> 13);
  const IsolatedOutput output = run_fixture("bytes");
  EXPECT_TRUE(output.bytes == bytes) << output.bytes.size() << " bytes";
  ASSERT_EQ(output.warnings.size(), 2u);
  EXPECT_EQ(output.warnings[1].format(),
            "a.glb:4:2: warning[scene-index]: mesh '\xff\\u0001' drops 3\n  hint: a hint");
  EXPECT_EQ(output.warnings[1].severity, Severity::warning);
}

TEST(IsolatedImport, TheHelpersFailureIsThrownAsItWas) {
  const Failure failure = failure_of("failure");
  EXPECT_EQ(failure.exit_code(), ExitCode::usage);
  EXPECT_EQ(failure.diagnostic().code, "graph-cycle");
  EXPECT_EQ(failure.diagnostic().message, "a loop");
  EXPECT_EQ(failure.diagnostic().where.file, "x.jsonc");
  EXPECT_EQ(failure.diagnostic().where.line, 7);
  EXPECT_EQ(failure.diagnostic().where.column, 3);
  EXPECT_EQ(failure.diagnostic().hint, "cut it");
}

TEST(IsolatedImport, ACrashIsAnErrorNamingTheFileAndTheParser) {
  const Failure failure = failure_of("abort");
  EXPECT_EQ(failure.exit_code(), ExitCode::malformed_input);
  EXPECT_EQ(failure.diagnostic().code, "scene-import-crashed");
  EXPECT_EQ(failure.diagnostic().where.file, "scene.ply");
  EXPECT_NE(failure.diagnostic().message.find("TheParser was killed by signal 6 (SIGABRT"),
            std::string::npos)
      << failure.what();
  EXPECT_EQ(run_fixture("ok").bytes, "ok");
}

TEST(IsolatedImport, RunningOutOfMemoryAndCutMessagesAreSaid) {
  Failure failure = failure_of("bad_alloc");
  EXPECT_EQ(failure.diagnostic().code, "scene-import-crashed");
  EXPECT_NE(failure.diagnostic().message.find("TheParser ran out of memory"), std::string::npos)
      << failure.what();
  failure = failure_of("incomplete");
  EXPECT_NE(failure.diagnostic().message.find("TheParser sent an incomplete result"),
            std::string::npos)
      << failure.what();
}

TEST(IsolatedImport, AHelperThatNeverEndsIsStoppedAtItsDeadline) {
  const Failure failure = failure_of("hang", 0.3);
  EXPECT_EQ(failure.exit_code(), ExitCode::malformed_input);
  EXPECT_EQ(failure.diagnostic().code, "scene-import-timeout");
  EXPECT_EQ(failure.diagnostic().where.file, "scene.ply");
  EXPECT_NE(failure.diagnostic().message.find("TheParser was still importing it after 0.3 s"),
            std::string::npos)
      << failure.what();
  EXPECT_NE(failure.diagnostic().hint.find("--import-timeout"), std::string::npos);
  // A deadline far away does not cut a helper that ends.
  EXPECT_EQ(run_fixture("ok", 60).bytes, "ok");
}

TEST(IsolatedImport, AMissingHelperIsSaid) {
  try {
    run_isolated("scene.ply", "TheParser", {"/nonexistent/inkpass-import-scene"}, 0);
    FAIL() << "started";
  } catch (const Failure& failure) {
    EXPECT_EQ(failure.diagnostic().code, "import-helper-missing");
    EXPECT_NE(failure.diagnostic().message.find("/nonexistent/inkpass-import-scene"),
              std::string::npos);
  }
}

TEST(IsolatedImport, AssimpCrashingOnAPlyIsAMalformedScene) {
  try {
    SceneFile::load(kCrashingPly);
    FAIL() << "loaded";
  } catch (const Failure& failure) {
    EXPECT_EQ(failure.exit_code(), ExitCode::malformed_input);
    EXPECT_EQ(failure.diagnostic().code, "scene-import-crashed") << failure.what();
    EXPECT_EQ(failure.diagnostic().where.file, kCrashingPly);
  }
}

TEST(IsolatedImport, RenderOfACrashingSceneExitsThreeWithoutOutput) {
  test::ScratchDir dir;
  const test::CliResult result =
      test::run_inkpass({"render", kCrashingPly, "-o", dir.file("out.exr"), "--size", "16x16"});
  EXPECT_EQ(result.exit_code, 3) << result.err;
  EXPECT_NE(result.err.find("error[scene-import-crashed]: Assimp "), std::string::npos)
      << result.err;
  EXPECT_TRUE(dir.entries().empty());
}

TEST(IsolatedImport, AssimpLoopingOnAPlyIsStoppedAsATimeout) {
  LoadOptions options;
  options.import_timeout_seconds = 1;
  try {
    SceneFile::load(kLoopingPly, options);
    FAIL() << "loaded";
  } catch (const Failure& failure) {
    EXPECT_EQ(failure.exit_code(), ExitCode::malformed_input);
    EXPECT_EQ(failure.diagnostic().code, "scene-import-timeout") << failure.what();
    EXPECT_EQ(failure.diagnostic().where.file, kLoopingPly);
  }
}

TEST(IsolatedImport, RenderOfAHungImportExitsThreeWithoutOutput) {
  test::ScratchDir dir;
  const test::CliResult result =
      test::run_inkpass({"render", kLoopingPly, "-o", dir.file("out.exr"), "--size", "16x16",
                         "--import-timeout", "1"});
  EXPECT_EQ(result.exit_code, 3) << result.err;
  EXPECT_NE(result.err.find("error[scene-import-timeout]: Assimp was still importing it after 1 s"),
            std::string::npos)
      << result.err;
  EXPECT_TRUE(dir.entries().empty());
}

}  // namespace
}  // namespace inkpass::render
