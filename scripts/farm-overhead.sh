#!/usr/bin/env bash
# What the farm costs on one machine (issue 16, docs/farm.md): the same 24-frame render +
# comp of the bundled sample (a) locally, render with --threads 2 then comp with
# --parallel-frames 2, and (b) through `inkpass farm submit --chunk 4 --threads 1` on the
# private single-node Slurm cluster of scripts/slurm-cluster.sh (2 one-CPU task slots).
# Prints the wall time of each, the farm's time from submission to its first comp frame,
# and the bytes each frame reads and writes. Not part of CI: timings are no test.
#
#   scripts/farm-overhead.sh [BUILD_DIR] [--size WxH] [--spp N] [--runs N] [--workdir DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
source_dir=$(pwd)

build=build/release
size=480x270
spp=16
workdir=/tmp/inkpass-farm-overhead
runs=2
while [ $# -gt 0 ]; do
  case $1 in
    --size) size=$2; shift 2 ;;
    --spp) spp=$2; shift 2 ;;
    --workdir) workdir=$2; shift 2 ;;
    --runs) runs=$2; shift 2 ;;
    *) build=$1; shift ;;
  esac
done
inkpass=$(realpath "$build/src/app/inkpass")

if [ "${INSIDE_CLUSTER:-}" != 1 ]; then
  rm -rf "$workdir"
  mkdir -p "$workdir"
  INSIDE_CLUSTER=1 exec scripts/slurm-cluster.sh run "$workdir/cluster" -- \
    "$0" "$build" --size "$size" --spp "$spp" --workdir "$workdir" --runs "$runs"
fi

now() { date +%s.%N; }
render_args="$source_dir/samples/scenes/still_life.gltf -o renders/still.####.exr --size $size --spp $spp"
graph="$source_dir/samples/graphs/toon.jsonc"
export INKPASS_TAM_CACHE="$workdir/tam"
for d in local farm; do
  mkdir -p "$workdir/$d/renders" "$workdir/$d/out"
  # The sample graph with its paths pointed at this folder's renders.
  sed -e 's|../../out/sample/still_life.####.exr|renders/still.####.exr|' \
    -e 's|../../out/sample/toon.####.png|out/toon.####.png|' "$graph" >"$workdir/$d/toon.jsonc"
done
# The TAM is generated once, before either run (both would load it from the cache).
# shellcheck disable=SC2086
(cd "$workdir/local" && "$inkpass" render $render_args --frames 1 >/dev/null &&
  "$inkpass" comp toon.jsonc --frames 1 >/dev/null && rm -f renders/* out/*)

# Local and farm alternate, --runs times each: this machine's speed drifts between runs.
run_local() {
  cd "$workdir/local" && rm -f renders/* out/*
  local start
  start=$(now)
  # shellcheck disable=SC2086
  "$inkpass" render $render_args --frames 1-24 --threads 2 >/dev/null
  "$inkpass" comp toon.jsonc --frames 1-24 --parallel-frames 2 --threads 2 >/dev/null
  printf 'local (render --threads 2, comp --parallel-frames 2): %.1f s\n' "$(echo "$(now) - $start" | bc)"
}
run_farm() {
  cd "$workdir/farm" && rm -rf renders/* out/* shot
  local start first=""
  start=$(now)
  "$inkpass" farm submit --dir shot --frames 1-24 --chunk 4 --threads 1 --retries 0 \
    --render "$render_args" --comp "toon.jsonc" >/dev/null
  # Polled with ls and grep: `farm status` every 0.2 s (an inkpass start and an scontrol
  # each) would take most of a core from the tasks being measured.
  while :; do
    if [ -z "$first" ] && ls out/toon.*.png >/dev/null 2>&1; then first=$(echo "$(now) - $start" | bc); fi
    if grep -q "^verify: " shot/logs/verify.log 2>/dev/null; then break; fi
    sleep 0.2
  done
  printf 'farm (chunks of 4, 2 one-CPU slots):                 %.1f s, first comp frame after %.1f s\n' \
    "$(echo "$(now) - $start" | bc)" "$first"
  "$inkpass" farm status shot | tail -n 1
}
printf '24 frames at %s, %s spp\n' "$size" "$spp"
for _ in $(seq 1 "$runs"); do
  run_local
  run_farm
done
cd "$workdir/farm"
exr=$(stat -c %s renders/still.0001.exr)
png=$(stat -c %s out/toon.0001.png)
printf 'bytes per frame: AOV EXR %d written and read back, PNG %d written\n' "$exr" "$png"
