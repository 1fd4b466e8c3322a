#include "farm/shot.h"

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/diagnostics.h"
#include "core/shell_words.h"
#include "io/checked_file.h"
#include "io/frames.h"

namespace inkpass::farm {

const char* step_name(Step step) {
  switch (step) {
    case Step::render:
      return "render";
    case Step::comp:
      return "comp";
    case Step::verify:
      return "verify";
  }
  return "?";
}

const StepPlan& Shot::step(Step s) const {
  return s == Step::render ? render : s == Step::comp ? comp : verify;
}
StepPlan& Shot::step(Step s) {
  return s == Step::render ? render : s == Step::comp ? comp : verify;
}

std::vector<std::vector<int>> chunk_frames(const std::vector<int>& frames, int chunk) {
  std::vector<std::vector<int>> chunks;
  const size_t size = size_t(std::max(1, chunk));
  for (size_t i = 0; i < frames.size(); i += size)
    chunks.emplace_back(frames.begin() + long(i),
                        frames.begin() + long(std::min(frames.size(), i + size)));
  return chunks;
}

std::string format_frame_spec(const std::vector<int>& frames) {
  std::string spec;
  for (size_t i = 0; i < frames.size();) {
    // The longest run with one positive step from frames[i].
    size_t end = i + 1;
    const long step = end < frames.size() ? long(frames[end]) - frames[i] : 0;
    if (step > 0)
      while (end < frames.size() && long(frames[end]) - frames[end - 1] == step) ++end;
    if (!spec.empty()) spec += ",";
    spec += std::to_string(frames[i]);
    if (end - i >= 2 && step > 0) {
      spec += "-" + std::to_string(frames[end - 1]);
      if (step > 1) spec += "x" + std::to_string(step);
    } else {
      end = i + 1;
    }
    i = end;
  }
  return spec;
}

std::string log_path(const Shot& shot, Step step, int index) {
  return shot.farm_dir + "/logs/" + step_name(step) +
         (step == Step::verify ? std::string() : "." + std::to_string(index)) + ".log";
}

std::string mem_request(size_t bytes) {
  return std::to_string((bytes + (size_t(1) << 20) - 1) >> 20) + "M";
}

std::string script_path(const Shot& shot, Step step) {
  return shot.farm_dir + "/" + step_name(step) + ".sbatch";
}

namespace {

std::string quoted_command(const std::vector<std::string>& words) {
  std::string line;
  for (const auto& w : words) line += (line.empty() ? "" : " ") + shell_quote(w);
  return line;
}

nlohmann::json files_json(const std::map<int, std::vector<std::string>>& files) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [frame, names] : files) j[std::to_string(frame)] = names;
  return j;
}

}  // namespace

std::string task_script(const Shot& shot, Step step) {
  const StepPlan& plan = shot.step(step);
  const auto chunks = chunk_frames(shot.frames, shot.chunk);
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# inkpass farm: shot '" << shot.name << "', " << step_name(step) << ", written by "
    << "'inkpass farm submit' (docs/farm.md).\n";
  if (step != Step::verify) {
    s << "# " << chunks.size() << " tasks of up to " << shot.chunk
      << " frames; memory: " << plan.memory_basis << ".\n";
  }
  s << "#SBATCH --job-name=" << shell_quote(shot.name + ":" + step_name(step)) << "\n";
  if (step != Step::verify) s << "#SBATCH --array=0-" << chunks.size() - 1 << "\n";
  s << "#SBATCH --chdir=" << shell_quote(shot.work_dir) << "\n"
    << "#SBATCH --output="
    << shell_quote(step == Step::verify ? log_path(shot, step, 0)
                                        : shot.farm_dir + "/logs/" + step_name(step) + ".%a.log")
    << "\n"
    << "#SBATCH --open-mode=append\n"
    << "#SBATCH --cpus-per-task=" << (step == Step::verify ? 1 : shot.threads) << "\n";
  if (plan.memory_bytes > 0) s << "#SBATCH --mem=" << mem_request(plan.memory_bytes) << "\n";
  if (plan.time_limit_minutes > 0) s << "#SBATCH --time=" << plan.time_limit_minutes << "\n";
  s << "#SBATCH --requeue\n";
  if (step != Step::render) s << "#SBATCH --kill-on-invalid-dep=yes\n";
  for (const auto& a : shot.sbatch_args) s << "#SBATCH " << a << "\n";
  s << "\nset -u\n";
  if (step == Step::verify) {
    s << "exec " << quoted_command({shot.inkpass, "farm", "verify", shot.farm_dir}) << "\n";
    return s.str();
  }
  s << "chunks=(";
  for (size_t i = 0; i < chunks.size(); ++i) s << (i ? " " : "") << format_frame_spec(chunks[i]);
  s << ")\n"
    << "frames=${chunks[$SLURM_ARRAY_TASK_ID]}\n"
    << "task=${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\n"
    << "attempt=$(( ${SLURM_RESTART_COUNT:-0} + 1 ))\n"
    << "echo \"inkpass-farm: " << step_name(step) << " frames $frames, task $task, attempt "
    << "$attempt of " << shot.retries + 1 << ", on $(hostname), $(date -u +%FT%TZ)\"\n";
  std::vector<std::string> command = {shot.inkpass, step_name(step)};
  command.insert(command.end(), plan.args.begin(), plan.args.end());
  s << quoted_command(command) << " --frames \"$frames\" --skip-existing"
    << (step == Step::comp ? " --skip-bad-frames" : "") << " --threads " << shot.threads << "\n"
    << "status=$?\n"
    << "if [ \"$status\" -eq 0 ]; then\n"
    << "  echo \"inkpass-farm: done frames $frames\"\n"
    << "  exit 0\n"
    << "fi\n"
    << "why=\"exit $status\"\n"
    << "if [ \"$status\" -gt 128 ]; then why=\"killed by signal $((status - 128))\"; fi\n"
    << "if [ \"$attempt\" -le " << shot.retries << " ]; then\n"
    << "  echo \"inkpass-farm: failed frames $frames ($why); requeued for attempt "
    << "$((attempt + 1))\"\n"
    << "  # Requeueing the running task ends this script; the sleep waits for that.\n"
    << "  scontrol requeue \"$task\" && sleep 600\n"
    << "fi\n"
    << "echo \"inkpass-farm: failed frames $frames ($why) after $attempt attempts\"\n"
    << "exit \"$status\"\n";
  return s.str();
}

std::vector<std::string> sbatch_command(const Shot& shot, Step step) {
  std::vector<std::string> command = {"sbatch", "--parsable"};
  if (step == Step::comp && shot.render.enabled)
    command.push_back("--dependency=aftercorr:" + shot.render.job_id);
  if (step == Step::verify) {
    const StepPlan& last = shot.step(shot.final_step());
    command.push_back("--dependency=afterany:" + last.job_id);
  }
  command.push_back(script_path(shot, step));
  return command;
}

std::string manifest_path(const std::string& farm_dir) {
  return farm_dir + "/shot.json";
}

void write_manifest(const Shot& shot) {
  nlohmann::json steps = nlohmann::json::object();
  for (Step step : {Step::render, Step::comp, Step::verify}) {
    const StepPlan& p = shot.step(step);
    if (!p.enabled) continue;
    steps[step_name(step)] = {{"args", p.args},
                              {"files", files_json(p.files)},
                              {"memory_bytes", p.memory_bytes},
                              {"memory_basis", p.memory_basis},
                              {"time_limit_minutes", p.time_limit_minutes},
                              {"job", p.job_id}};
  }
  const nlohmann::json j = {{"format", "inkpass-farm-shot"},
                            {"version", 1},
                            {"name", shot.name},
                            {"farm_dir", shot.farm_dir},
                            {"work_dir", shot.work_dir},
                            {"inkpass", shot.inkpass},
                            {"frames", format_frame_spec(shot.frames)},
                            {"chunk", shot.chunk},
                            {"threads", shot.threads},
                            {"retries", shot.retries},
                            {"sbatch_args", shot.sbatch_args},
                            {"steps", steps}};
  io::write_file_atomically(manifest_path(shot.farm_dir), j.dump(2) + "\n");
}

Shot read_manifest(const std::string& farm_dir) {
  const std::string path = manifest_path(farm_dir);
  std::ifstream in(path);
  if (!in) {
    fail_malformed(path, "farm-manifest", "cannot read the shot's manifest",
                   "give the --dir of an 'inkpass farm submit'");
  }
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    if (j.at("format") != "inkpass-farm-shot" || j.at("version") != 1)
      throw std::runtime_error("not an inkpass-farm-shot manifest of version 1");
    Shot shot;
    shot.name = j.at("name");
    shot.farm_dir = j.at("farm_dir");
    shot.work_dir = j.at("work_dir");
    shot.inkpass = j.at("inkpass");
    shot.frames = io::parse_frame_spec(j.at("frames").get<std::string>());
    shot.chunk = j.at("chunk");
    shot.threads = j.at("threads");
    shot.retries = j.at("retries");
    shot.sbatch_args = j.at("sbatch_args").get<std::vector<std::string>>();
    if (shot.chunk < 1) throw std::runtime_error("chunk must be at least 1");
    for (Step step : {Step::render, Step::comp, Step::verify}) {
      const auto it = j.at("steps").find(step_name(step));
      if (it == j.at("steps").end()) continue;
      StepPlan& p = shot.step(step);
      p.enabled = true;
      p.args = it->at("args").get<std::vector<std::string>>();
      for (const auto& [frame, names] : it->at("files").items())
        p.files[std::stoi(frame)] = names.get<std::vector<std::string>>();
      p.memory_bytes = it->at("memory_bytes");
      p.memory_basis = it->at("memory_basis");
      p.time_limit_minutes = it->at("time_limit_minutes");
      p.job_id = it->at("job");
    }
    if (!shot.render.enabled && !shot.comp.enabled)
      throw std::runtime_error("the shot has neither a render nor a comp step");
    return shot;
  } catch (const Failure&) {
    throw;
  } catch (const std::exception& e) {
    fail_malformed(path, "farm-manifest", std::string("malformed manifest: ") + e.what());
  }
}

}  // namespace inkpass::farm
