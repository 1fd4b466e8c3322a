#!/usr/bin/env bash
# The farm on a real Slurm (issue 16): a private single-node cluster (scripts/slurm-cluster.sh),
#   1. a 24-frame render + comp of the bundled sample, --chunk 4; one running render task's
#      inkpass is killed part way: the task is requeued, every frame is made, and every
#      frame is byte-identical to a local `inkpass render` + `inkpass comp`; status says all
#      done (exit 0) and the verify job found 24 whole frames;
#   2. a comp-only shot whose frame 7 has no AOV file, with --missing-frame error: status
#      names frame 7 as failed, with the log line that says why, and the rest done (exit 1);
#   3. a render task over its --mem (64M): Slurm kills it, and status says out of memory;
#   4. sbatch refusing the comp step: submit exits 1 naming it, and the render job it had
#      already submitted is cancelled.
# Usage: slurm_test.sh INKPASS SOURCE_DIR WORK_DIR. Exit 77 (skip) without Slurm or munge.
set -euo pipefail

inkpass=$1
source_dir=$2
work=$3

if [ "${INSIDE_CLUSTER:-}" != 1 ]; then
  rm -rf "$work"
  mkdir -p "$work"
  INSIDE_CLUSTER=1 exec "$source_dir/scripts/slurm-cluster.sh" run "$work/cluster" -- "$0" "$@"
fi

fail() {
  echo "FAIL: $*" >&2
  exit 1
}
say() { echo "== $*"; }
# Waits for the shot in ./farm; its status goes to status.txt and must exit 1 (a failure).
expect_failed_status() {
  local code=0
  timeout 600 "$inkpass" farm status farm --wait --poll 1 >status.txt || code=$?
  cat status.txt
  [ "$code" -eq 1 ] || fail "status exit $code, not 1"
}

cd "$work"
mkdir -p shot local/renders local/comp   # the farm makes its output folders
# Slow enough (about 0.9 s a frame on one thread) that a task can be killed part way.
render_args="$source_dir/samples/scenes/still_life.gltf -o renders/still.####.exr --size 128x96 --spp 128"
graph='{"format": "inkpass-graph", "version": 1, "nodes": {
  "aovs": {"type": "Read", "params": {"path": "renders/still.####.exr"}},
  "cel":  {"type": "CelShade", "inputs": {"image": "aovs.beauty"}, "params": {"shades_l": 4}},
  "ink":  {"type": "Outline", "inputs": {"depth": "aovs.depth", "normal": "aovs.normal"}},
  "comp": {"type": "Over", "inputs": {"fg": "ink", "bg": "cel"}},
  "out":  {"type": "Write", "inputs": {"image": "comp"}, "params": {"path": "comp/toon.####.png"}}}}'
echo "$graph" >shot/graph.jsonc
echo "$graph" >local/graph.jsonc
export INKPASS_TAM_CACHE=off

say "case 1: submit 24 frames, render + comp, chunks of 4"
cd shot
# shellcheck disable=SC2086
"$inkpass" farm submit --dir farm --name sample --frames 1-24 --chunk 4 --threads 1 --retries 2 \
  --render "$render_args" --comp "graph.jsonc" | tee submit.txt
grep -q "render job [0-9]* comp job [0-9]* verify job [0-9]*" submit.txt || fail "no job ids"

say "kill render task 1's inkpass after its first frame"
killed=""
for _ in $(seq 1 1200); do
  if grep -q "^Saved:" farm/logs/render.1.log 2>/dev/null; then
    pid=$(pgrep -f -- "inkpass render .*--frames 5-8" | head -n 1 || true)
    if [ -n "$pid" ]; then
      kill -9 "$pid" && killed=$pid
      break
    fi
  fi
  sleep 0.05
done
[ -n "$killed" ] || fail "render task 1 was never caught running"
echo "killed inkpass (pid $killed)"

timeout 600 "$inkpass" farm status farm --wait --poll 1 | tee status.txt || fail "status: exit $?"
grep -q "24 frames, 24 done" status.txt || fail "not every frame is done"
grep -q "verify: 24 of 24 frames whole" status.txt || fail "the verify job did not pass"
grep -q "failed frames 5-8 (killed by signal 9); requeued for attempt 2" farm/logs/render.1.log ||
  fail "the killed task was not requeued: $(cat farm/logs/render.1.log)"
grep -q "render frames 5-8, task [0-9_]*, attempt 2 of 3" farm/logs/render.1.log ||
  fail "no second attempt in the log"

say "the same frames locally"
cd ../local
# shellcheck disable=SC2086
"$inkpass" render $render_args --frames 1-24 --threads 1 >/dev/null
"$inkpass" comp graph.jsonc --frames 1-24 --threads 1 >/dev/null
cd ..
for f in $(seq -f %04g 1 24); do
  cmp "shot/renders/still.$f.exr" "local/renders/still.$f.exr" || fail "render frame $f differs"
  cmp "shot/comp/toon.$f.png" "local/comp/toon.$f.png" || fail "comp frame $f differs"
done
echo "48 files byte-identical"

say "case 2: comp only, frame 7's AOVs missing, --missing-frame error"
mkdir -p missing/renders
cp local/renders/*.exr missing/renders/
rm missing/renders/still.0007.exr
echo "$graph" >missing/graph.jsonc
cd missing
"$inkpass" farm submit --dir farm --name missing --frames 1-12 --chunk 4 --threads 1 --retries 1 \
  --comp "graph.jsonc --missing-frame error" >/dev/null
expect_failed_status
grep -q "12 frames, 11 done, 1 failed" status.txt || fail "not 11 done and 1 failed"
grep -q "frames 1-6,8-12: done" status.txt || fail "the other frames are not done"
grep -q "frame 7: failed: comp task 1: FAILED, exit 1:0, after 2 attempts: .*still.0007.exr does not exist" \
  status.txt || fail "frame 7's failure is not named with its reason"
grep -q "verify: 11 of 12 frames whole; not whole: 7" status.txt || fail "verify did not name frame 7"
cd ..

say "case 3: a render task over its --mem is reported as out of memory"
mkdir -p oom
cd oom
# shellcheck disable=SC2086
"$inkpass" farm submit --dir farm --name oom --frames 1-8 --chunk 8 --threads 1 --retries 0 \
  --render "$render_args" --render-mem 64M >/dev/null
expect_failed_status
grep -q "render task 0: out of memory (the task asked for --mem 64M): .*exceeded memory limit" \
  status.txt || fail "the task's memory kill is not reported as out of memory"
cd ..

say "case 4: sbatch refusing the comp step (a --mem no node has) cancels the render job"
mkdir -p refused
cd refused
code=0
"$inkpass" farm submit --dir farm --name refused --frames 1-4 --chunk 4 --threads 1 \
  --render "$render_args" --comp "../shot/graph.jsonc" --comp-mem 100000G >/dev/null 2>err.txt ||
  code=$?
cat err.txt
[ "$code" -eq 1 ] || fail "submit exit $code, not 1"
grep -q "comp.sbatch: error\[farm-submit\]: sbatch refused the comp step: " err.txt ||
  fail "the refusal does not name the step and its script"
render_job=$(sed -n 's/.*cancelled what was submitted (render \([0-9]*\)).*/\1/p' err.txt)
[ -n "$render_job" ] || fail "the hint does not name the cancelled render job"
# scancel returns before the job settles: a job that had already started passes through
# COMPLETING (killed by SIGTERM) on its way to CANCELLED, so wait for the final state.
for _ in $(seq 1 60); do
  scontrol -o show job "$render_job" | grep -q "JobState=CANCELLED" && break
  sleep 0.5
done
scontrol -o show job "$render_job" | grep -q "JobState=CANCELLED" ||
  fail "render job $render_job was left queued: $(scontrol -o show job "$render_job")"
[ ! -e farm/shot.json ] || fail "the refused shot's manifest is left behind"
echo "PASS"
