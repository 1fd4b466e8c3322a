// The farm without a cluster (issue 16): chunks and frame specs, the task scripts (run by
// bash with a stand-in scontrol, so the retry logic is exercised), scontrol's records,
// per-frame status from files, records and logs, the manifest, and the command line.
// FarmSlurm.ShotOnASingleNodeCluster (tests/farm/slurm_test.sh) runs it on a real Slurm.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/diagnostics.h"
#include "farm/shot.h"
#include "farm/status.h"
#include "io/frames.h"
#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass::farm {
namespace {

namespace fs = std::filesystem;
using test::run_inkpass;

TEST(FarmChunks, ConsecutiveRunsOfTheChunkSize) {
  const std::vector<int> frames = io::parse_frame_spec("1-10");
  const auto chunks = chunk_frames(frames, 4);
  ASSERT_EQ(chunks.size(), 3u);
  EXPECT_EQ(chunks[0], (std::vector<int>{1, 2, 3, 4}));
  EXPECT_EQ(chunks[2], (std::vector<int>{9, 10}));
  EXPECT_EQ(chunk_frames(frames, 100).size(), 1u);
}

TEST(FarmChunks, FrameSpecsReadBackAsTheirFrames) {
  EXPECT_EQ(format_frame_spec({1, 2, 3, 4}), "1-4");
  EXPECT_EQ(format_frame_spec({1, 3, 5, 7}), "1-7x2");
  EXPECT_EQ(format_frame_spec({7}), "7");
  EXPECT_EQ(format_frame_spec({1, 2, 3, 7, 9, 20}), "1-3,7-9x2,20");
  EXPECT_EQ(format_frame_spec({5, 4}), "5,4");
  EXPECT_EQ(format_frame_spec({-3, -2, -1}), "-3--1");
  for (const char* spec : {"1-240", "1001-1100x2", "1,5,9", "10-1", "1-10y3", "-5-5", "3,3,4"}) {
    const std::vector<int> frames = io::parse_frame_spec(spec);
    EXPECT_EQ(io::parse_frame_spec(format_frame_spec(frames)), frames) << spec;
  }
}

Shot sample_shot(const std::string& farm_dir, const std::string& work_dir) {
  Shot shot;
  shot.name = "sq010_sh020";
  shot.farm_dir = farm_dir;
  shot.work_dir = work_dir;
  shot.inkpass = "/opt/inkpass/bin/inkpass";
  shot.frames = io::parse_frame_spec("1-10");
  shot.chunk = 4;
  shot.threads = 8;
  shot.retries = 2;
  shot.sbatch_args = {"--partition=comp", "--account=show"};
  shot.render.enabled = shot.comp.enabled = shot.verify.enabled = true;
  shot.render.args = {"scene.gltf", "-o", "renders/s.####.exr", "--size", "1920x1080"};
  shot.render.memory_bytes = (size_t(600) << 20) + 1;
  shot.render.memory_basis = "a test";
  shot.render.time_limit_minutes = 45;
  shot.comp.args = {"graph.jsonc", "--set", "ink.color=[0, 0, 0]"};
  for (int f : shot.frames) {
    shot.render.files[f] = {io::expand_frame_pattern("renders/s.####.exr", f)};
    shot.comp.files[f] = {io::expand_frame_pattern("comp/s.####.png", f)};
  }
  return shot;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(FarmScript, AskSlurmForWhatTheShotNeeds) {
  const Shot shot = sample_shot("/farm/sq010", "/shows/sq010");
  const std::string render = task_script(shot, Step::render);
  for (const char* line :
       {"#SBATCH --job-name=sq010_sh020:render\n", "#SBATCH --array=0-2\n",
        "#SBATCH --chdir=/shows/sq010\n", "#SBATCH --output=/farm/sq010/logs/render.%a.log\n",
        "#SBATCH --open-mode=append\n", "#SBATCH --cpus-per-task=8\n", "#SBATCH --mem=601M\n",
        "#SBATCH --time=45\n", "#SBATCH --requeue\n", "#SBATCH --partition=comp\n",
        "#SBATCH --account=show\n", "chunks=(1-4 5-8 9-10)\n",
        "/opt/inkpass/bin/inkpass render scene.gltf -o 'renders/s.####.exr' --size 1920x1080 "
        "--frames \"$frames\" --skip-existing --threads 8\n",
        "scontrol requeue \"$task\""})
    EXPECT_TRUE(contains(render, line)) << line << " not in\n" << render;
  EXPECT_FALSE(contains(render, "--kill-on-invalid-dep")) << "render depends on nothing";
  const std::string comp = task_script(shot, Step::comp);
  EXPECT_TRUE(contains(comp,
                       "--set 'ink.color=[0, 0, 0]' --frames \"$frames\" --skip-existing "
                       "--skip-bad-frames --threads 8\n"))
      << comp;
  EXPECT_TRUE(contains(comp, "#SBATCH --kill-on-invalid-dep=yes\n"));
  EXPECT_FALSE(contains(comp, "--mem=")) << "no request without an estimate";
  const std::string verify = task_script(shot, Step::verify);
  EXPECT_TRUE(contains(verify, "exec /opt/inkpass/bin/inkpass farm verify /farm/sq010\n"));
  EXPECT_FALSE(contains(verify, "--array"));
}

TEST(FarmScript, SbatchLinesChainTheSteps) {
  Shot shot = sample_shot("/farm/sq010", "/shows/sq010");
  shot.render.job_id = "41";
  shot.comp.job_id = "42";
  EXPECT_EQ(sbatch_command(shot, Step::render),
            (std::vector<std::string>{"sbatch", "--parsable", "/farm/sq010/render.sbatch"}));
  EXPECT_EQ(sbatch_command(shot, Step::comp),
            (std::vector<std::string>{"sbatch", "--parsable", "--dependency=aftercorr:41",
                                      "/farm/sq010/comp.sbatch"}));
  EXPECT_EQ(sbatch_command(shot, Step::verify),
            (std::vector<std::string>{"sbatch", "--parsable", "--dependency=afterany:42",
                                      "/farm/sq010/verify.sbatch"}));
  shot.render.enabled = false;  // comp only: nothing to wait for
  EXPECT_EQ(sbatch_command(shot, Step::comp).size(), 3u);
}

// The task script under bash, as Slurm would start it, with a stand-in inkpass that exits
// with a chosen code and a stand-in scontrol that records its arguments and ends the
// script, as a requeue ends a running task.
struct ScriptRun {
  int exit_code;
  std::string log, scontrol;
};
ScriptRun run_task(const test::ScratchDir& dir, int restart_count, int inkpass_exit) {
  Shot shot = sample_shot(dir.file("farm"), dir.path().string());
  shot.inkpass = dir.file("fake-inkpass");
  std::ofstream(shot.inkpass) << "#!/bin/sh\necho \"fake inkpass $*\"\nexit " << inkpass_exit
                              << "\n";
  fs::create_directories(dir.file("bin"));
  std::ofstream(dir.file("bin/scontrol"))
      << "#!/bin/sh\necho \"$*\" >> '" << dir.file("scontrol.txt") << "'\nkill $PPID\n";
  std::ofstream(dir.file("bin/hostname")) << "#!/bin/sh\necho node7\n";
  for (const char* f : {"fake-inkpass", "bin/scontrol", "bin/hostname"})
    fs::permissions(dir.file(f), fs::perms::owner_all);
  std::ofstream(dir.file("task.sh")) << task_script(shot, Step::render);
  fs::remove(dir.file("log.txt"));
  fs::remove(dir.file("scontrol.txt"));
  const std::string command =
      "cd '" + dir.path().string() + "' && PATH='" + dir.file("bin") +
      "':$PATH SLURM_ARRAY_JOB_ID=41 SLURM_ARRAY_TASK_ID=1 SLURM_RESTART_COUNT=" +
      std::to_string(restart_count) + " bash task.sh > log.txt 2>&1";
  const int status = std::system(command.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status),
          test::read_bytes(dir.file("log.txt")), test::read_bytes(dir.file("scontrol.txt"))};
}

TEST(FarmScript, AFailedTaskRequeuesItselfUntilItsRetriesAreSpent) {
  test::ScratchDir dir;
  const ScriptRun ok = run_task(dir, 0, 0);
  EXPECT_EQ(ok.exit_code, 0) << ok.log;
  EXPECT_TRUE(contains(ok.log,
                       "inkpass-farm: render frames 5-8, task 41_1, attempt 1 of 3, on "
                       "node7"))
      << ok.log;
  EXPECT_TRUE(contains(ok.log,
                       "fake inkpass render scene.gltf -o renders/s.####.exr --size "
                       "1920x1080 --frames 5-8 --skip-existing --threads 8"))
      << ok.log;
  EXPECT_TRUE(contains(ok.log, "inkpass-farm: done frames 5-8")) << ok.log;
  EXPECT_EQ(ok.scontrol, "");

  const ScriptRun killed = run_task(dir, 1, 137);
  EXPECT_TRUE(contains(killed.log,
                       "inkpass-farm: failed frames 5-8 (killed by signal 9); "
                       "requeued for attempt 3"))
      << killed.log;
  EXPECT_EQ(killed.scontrol, "requeue 41_1\n") << "the task, not the whole array";

  const ScriptRun spent = run_task(dir, 2, 1);
  EXPECT_EQ(spent.exit_code, 1);
  EXPECT_EQ(spent.scontrol, "");
  EXPECT_TRUE(contains(spent.log, "inkpass-farm: failed frames 5-8 (exit 1) after 3 attempts"))
      << spent.log;
}

// Lines as Slurm 22.05's `scontrol -o show job` prints them (fields trimmed).
const char* kScontrol =
    "JobId=45 ArrayJobId=41 ArrayTaskId=0 JobName=s:render JobState=COMPLETED Reason=None "
    "Restarts=0 ExitCode=0:0\n"
    "JobId=46 ArrayJobId=41 ArrayTaskId=1 JobName=s:render JobState=FAILED "
    "Reason=NonZeroExitCode Restarts=2 ExitCode=3:0\n"
    "JobId=41 ArrayJobId=41 ArrayTaskId=2-5%2 JobName=s:render JobState=PENDING "
    "Reason=JobArrayTaskLimit Restarts=0 ExitCode=0:0\n";

TEST(FarmStatus, ScontrolRecordsByTask) {
  const auto tasks = parse_scontrol_jobs(kScontrol);
  ASSERT_EQ(tasks.size(), 6u);
  EXPECT_EQ(tasks.at(0).state, "COMPLETED");
  EXPECT_EQ(tasks.at(1).state, "FAILED");
  EXPECT_EQ(tasks.at(1).exit_code, "3:0");
  EXPECT_EQ(tasks.at(1).restarts, 2);
  EXPECT_EQ(tasks.at(5).reason, "JobArrayTaskLimit");
  const auto single = parse_scontrol_jobs("JobId=50 JobName=s:verify JobState=RUNNING Reason=None");
  ASSERT_EQ(single.size(), 1u);
  EXPECT_EQ(single.at(0).state, "RUNNING");
  EXPECT_TRUE(parse_scontrol_jobs("slurm_load_jobs error: Invalid job id specified\n").empty());
}

TEST(FarmStatus, EveryFrameFromTheFilesTheRecordsAndTheLogs) {
  test::ScratchDir dir;
  Shot shot = sample_shot(dir.file("farm"), dir.path().string());
  shot.frames = io::parse_frame_spec("1-12");
  for (int f : shot.frames) {
    shot.render.files[f] = {io::expand_frame_pattern("s.####.exr", f)};
    shot.comp.files[f] = {io::expand_frame_pattern("s.####.png", f)};
  }
  // Chunk 0 (1-4) fully done; chunk 1 (5-8) rendered, frame 7's comp failed; chunk 2 (9-12)
  // render running with 9 made.
  for (int f : {1, 2, 3, 4, 5, 6, 7, 8, 9})
    std::ofstream(dir.file(io::expand_frame_pattern("s.####.exr", f))) << "x";
  for (int f : {1, 2, 3, 4, 5, 6, 8})
    std::ofstream(dir.file(io::expand_frame_pattern("s.####.png", f))) << "x";
  fs::create_directories(dir.file("farm/logs"));
  std::ofstream(log_path(shot, Step::comp, 1))
      << "inkpass-farm: comp frames 5-8, task 42_1, attempt 1 of 2, on n1\n"
      << "inkpass: g.jsonc:2:4: error[file-missing]: node 'a' (Read): frame 7: old reason\n"
      << "inkpass-farm: comp frames 5-8, task 42_1, attempt 2 of 2, on n1\n"
      << "inkpass: g.jsonc:2:4: error[file-missing]: node 'a' (Read): frame 7: a.0007.exr "
         "does not exist\n"
      << "inkpass: error[frame-failed]: frame 7 failed\n"
      << "inkpass-farm: failed frames 5-8 (exit 1) after 2 attempts\n";
  std::map<Step, std::map<int, TaskRecord>> tasks;
  tasks[Step::render][0] = {"COMPLETED", "None", "0:0", 0};
  tasks[Step::render][1] = {"COMPLETED", "None", "0:0", 0};
  tasks[Step::render][2] = {"RUNNING", "None", "0:0", 1};
  tasks[Step::comp][0] = {"COMPLETED", "None", "0:0", 0};
  tasks[Step::comp][1] = {"FAILED", "NonZeroExitCode", "1:0", 1};
  tasks[Step::comp][2] = {"PENDING", "Dependency", "0:0", 0};
  const auto frames = shot_status(shot, tasks);
  ASSERT_EQ(frames.size(), 12u);
  EXPECT_EQ(format_status(shot, frames),
            "shot 'sq010_sh020': 12 frames, 7 done, 3 running, 1 pending, 1 failed\n"
            "  frames 1-6,8: done\n"
            "  frame 7: failed: comp task 1: FAILED, exit 1:0, after 2 attempts: inkpass: "
            "g.jsonc:2:4: error[file-missing]: node 'a' (Read): frame 7: a.0007.exr does not "
            "exist\n"
            "  frame 9: pending: comp task 2 (Dependency)\n"
            "  frames 10-12: running: render task 2, attempt 2\n");

  // A render that failed for good: its comp task was cancelled; a purged record is a
  // failure, not a frame that waits forever; out of memory is said as such.
  tasks[Step::render][2] = {"FAILED", "JobLaunchFailure", "0:9", 0};
  tasks[Step::comp][2] = {"CANCELLED", "DependencyNeverSatisfied", "0:0", 0};
  std::ofstream(log_path(shot, Step::render, 2))
      << "inkpass-farm: render frames 9-12, task 41_2, attempt 1 of 3, on n1\n"
      << "slurmstepd-n1: error: StepId=47.batch exceeded memory limit (639361024 > "
         "104857600), being killed\n";
  shot.render.memory_bytes = size_t(100) << 20;
  auto later = shot_status(shot, tasks);
  EXPECT_EQ(later[8].state, FrameState::failed);
  EXPECT_EQ(later[8].detail, "comp task 2: its render task failed") << "frame 9 was rendered";
  EXPECT_EQ(later[9].state, FrameState::failed);
  EXPECT_EQ(later[9].detail,
            "render task 2: out of memory (the task asked for --mem 100M): FAILED, exit 0:9: "
            "slurmstepd-n1: error: StepId=47.batch exceeded memory limit (639361024 > "
            "104857600), being killed");
  tasks[Step::render].erase(2);
  later = shot_status(shot, tasks);
  EXPECT_EQ(later[11].state, FrameState::failed);
  EXPECT_EQ(later[11].detail, "render task 2: not on disk, and Slurm no longer knows the task");
}

TEST(FarmManifest, ReadsBackWhatWasWritten) {
  test::ScratchDir dir;
  Shot shot = sample_shot(dir.file("farm"), dir.path().string());
  shot.render.job_id = "41";
  fs::create_directories(shot.farm_dir);
  write_manifest(shot);
  const Shot back = read_manifest(shot.farm_dir);
  EXPECT_EQ(back.name, shot.name);
  EXPECT_EQ(back.frames, shot.frames);
  EXPECT_EQ(back.chunk, 4);
  EXPECT_EQ(back.sbatch_args, shot.sbatch_args);
  EXPECT_EQ(back.render.args, shot.render.args);
  EXPECT_EQ(back.render.files, shot.render.files);
  EXPECT_EQ(back.render.memory_bytes, shot.render.memory_bytes);
  EXPECT_EQ(back.render.job_id, "41");
  EXPECT_EQ(task_script(back, Step::comp), task_script(shot, Step::comp));

  std::ofstream(manifest_path(shot.farm_dir)) << R"({"format": "inkpass-farm-shot", "version": 1})";
  try {
    read_manifest(shot.farm_dir);
    FAIL() << "a manifest without its fields was read";
  } catch (const Failure& f) {
    EXPECT_EQ(f.exit_code(), ExitCode::malformed_input);
    EXPECT_TRUE(contains(f.what(), manifest_path(shot.farm_dir))) << f.what();
    EXPECT_TRUE(contains(f.what(), "error[farm-manifest]: malformed manifest")) << f.what();
  }
}

TEST(FarmCli, SubmitRefusesWhatItCannotRunAndWritesNothing) {
  test::ScratchDir dir;
  const std::string farm = dir.file("farm");
  auto none = run_inkpass({"farm", "submit", "--dir", farm, "--frames", "1-4"});
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_TRUE(contains(none.err, "farm submit needs --render, --comp or both")) << none.err;
  auto frames = run_inkpass({"farm", "submit", "--dir", farm, "--frames", "1-4", "--render",
                             "s.gltf -o r.####.exr --frames 1-2"});
  EXPECT_EQ(frames.exit_code, 2);
  EXPECT_TRUE(contains(frames.err, "--render holds --frames, which each task sets itself"))
      << frames.err;
  auto output = run_inkpass(
      {"farm", "submit", "--dir", farm, "--frames", "1-4", "--render", "s.gltf --size 64x64"});
  EXPECT_EQ(output.exit_code, 2);
  EXPECT_TRUE(contains(output.err, "needs a scene and -o PATTERN")) << output.err;
  auto quote =
      run_inkpass({"farm", "submit", "--dir", farm, "--frames", "1-4", "--render", "'s.gltf -o x"});
  EXPECT_EQ(quote.exit_code, 2);
  EXPECT_TRUE(contains(quote.err, "is not a command line")) << quote.err;
  EXPECT_FALSE(fs::exists(farm));
}

TEST(FarmCli, DryRunPrintsTheScriptsAndTheSbatchLines) {
  test::ScratchDir dir;
  const std::string farm = dir.file("farm");
  const std::string scene = std::string(INKPASS_SOURCE_DIR) + "/samples/scenes/still_life.gltf";
  auto r = run_inkpass({"farm", "submit", "--dir", farm, "--frames", "1-24", "--chunk", "6",
                        "--threads", "2", "--render",
                        scene + " -o r.####.exr --size 96x96 --turntable 360", "--dry-run"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "# " + farm + "/render.sbatch\n#!/bin/bash\n")) << r.out;
  EXPECT_TRUE(contains(r.out, "#SBATCH --array=0-3\n")) << r.out;
  EXPECT_TRUE(contains(r.out, "--turntable 360 --turntable-frames 1-24 --frames \"$frames\""))
      << "the orbit spans the shot: " << r.out;
  EXPECT_TRUE(contains(r.out, "render_job=$(sbatch --parsable " + farm + "/render.sbatch)\n"));
  EXPECT_TRUE(contains(r.out, "verify_job=$(sbatch --parsable --dependency=afterany:$render_job " +
                                  farm + "/verify.sbatch)\n"))
      << r.out;
  EXPECT_FALSE(fs::exists(farm)) << "a dry run writes nothing";
}

TEST(FarmCli, VerifyNamesTheFramesThatAreNotWhole) {
  test::ScratchDir dir;
  Shot shot = sample_shot(dir.file("farm"), dir.path().string());
  shot.render.enabled = false;
  shot.frames = {1, 2, 3};
  for (int f : shot.frames) shot.comp.files[f] = {io::expand_frame_pattern("c.####.exr", f)};
  fs::create_directories(shot.farm_dir);
  write_manifest(shot);
  io::write_image(test::make_gradient_image(8, 8, {"R", "G", "B", "A"}), dir.file("c.0001.exr"));
  std::ofstream(dir.file("c.0002.exr")) << "not an EXR";
  auto r = run_inkpass({"farm", "verify", shot.farm_dir});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.out, "frame 2: '" + dir.file("c.0002.exr") + "' does not decode"))
      << r.out;
  EXPECT_TRUE(contains(r.out, "frame 3: '" + dir.file("c.0003.exr") + "' is missing")) << r.out;
  EXPECT_TRUE(contains(r.out, "verify: 1 of 3 frames whole; not whole: 2-3\n")) << r.out;

  auto missing = run_inkpass({"farm", "status", dir.file("nowhere")});
  EXPECT_EQ(missing.exit_code, 3);
  EXPECT_TRUE(contains(missing.err, dir.file("nowhere") + "/shot.json")) << missing.err;
}

}  // namespace
}  // namespace inkpass::farm
