#pragma once
// A shot on a Slurm farm: its frames cut into chunks, one array task per chunk for each step
// (render, comp), the sbatch scripts that run them, and the manifest `farm status` and
// `farm verify` read back. Each task runs an ordinary inkpass command line over its chunk
// (`inkpass render ... --frames 9-12 --skip-existing`), so a task that is re-run, requeued
// or run by hand does the same thing and skips the frames that are done (docs/farm.md).

#include <cstddef>
#include <map>
#include <string>
#include <vector>

namespace inkpass::farm {

enum class Step { render, comp, verify };
const char* step_name(Step step);

// One step's command and what its tasks ask Slurm for.
struct StepPlan {
  bool enabled = false;
  // The words after "inkpass render" / "inkpass comp", without --frames (the task adds its
  // chunk's), as the user gave them.
  std::vector<std::string> args;
  // The files each frame writes, relative to the work folder or absolute.
  std::map<int, std::vector<std::string>> files;
  size_t memory_bytes = 0;   // --mem of each task
  std::string memory_basis;  // how memory_bytes was estimated, for the script and the user
  int time_limit_minutes = 0;
  std::string job_id;  // after submission
};

struct Shot {
  std::string name;      // job names are NAME:render, NAME:comp, NAME:verify
  std::string farm_dir;  // absolute: the scripts, the logs and shot.json
  std::string work_dir;  // absolute: every task's working folder (--chdir)
  std::string inkpass;   // absolute path of the inkpass binary the tasks run
  std::vector<int> frames;
  int chunk = 1;                         // frames per task
  int threads = 1;                       // --cpus-per-task, and each task's --threads
  int retries = 0;                       // a failed task is requeued this many times
  std::vector<std::string> sbatch_args;  // --sbatch-arg: partition, account, QOS...
  StepPlan render, comp, verify;

  const StepPlan& step(Step s) const;
  StepPlan& step(Step s);
  // The step whose outputs are the shot's result: comp when it runs, else render.
  Step final_step() const { return comp.enabled ? Step::comp : Step::render; }
};

// Consecutive runs of `chunk` frames, in order; the last may be shorter.
std::vector<std::vector<int>> chunk_frames(const std::vector<int>& frames, int chunk);
// The shortest frame spec that io::parse_frame_spec reads back as `frames`: "1-4", "1-9x2",
// "7", or a comma list of such runs.
std::string format_frame_spec(const std::vector<int>& frames);

// The folder of one task's log, and the log of task `index` of a step (one file per task; a
// requeued task appends its next attempt).
std::string log_path(const Shot& shot, Step step, int index);

// The sbatch script of a step: #SBATCH lines, then the task's command for its chunk
// (chosen by SLURM_ARRAY_TASK_ID), the retry by `scontrol requeue`, and log lines that
// `farm status` reads ("inkpass-farm: ...").
std::string task_script(const Shot& shot, Step step);
std::string script_path(const Shot& shot, Step step);
// A --mem value: whole MiB, rounded up ("601M").
std::string mem_request(size_t bytes);

// The sbatch command line that submits a step's script: --parsable, and the dependency
// (comp task i after render task i succeeded: aftercorr; verify after every comp task).
std::vector<std::string> sbatch_command(const Shot& shot, Step step);

// shot.json in the farm folder: the shot as submitted, with its job ids. Read throws
// Failure (malformed_input) naming the file and the problem.
void write_manifest(const Shot& shot);
Shot read_manifest(const std::string& farm_dir);
std::string manifest_path(const std::string& farm_dir);

}  // namespace inkpass::farm
