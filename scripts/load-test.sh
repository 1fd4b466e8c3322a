#!/usr/bin/env bash
# The load test of issue 18: a long toon batch with --parallel-frames 2, its resident memory
# sampled while it runs and reported every 10 frames, so growth (a leak, a cache that keeps
# what it should not, fragmentation) shows as a rising column.
#
#   scripts/load-test.sh [--frames N] [--size WxH] [--parallel N] [--workdir DIR]
#
# Renders 10 turntable frames of the bundled still life at SIZE (default 1920x1080, 1 spp)
# and links them under N frame numbers (default 300), so every frame of the batch is a
# different file as in production. Then runs `inkpass comp samples/graphs/toon.jsonc` over
# them and prints, every 10 frames: the frame count, the process's resident memory now
# (VmRSS) and its peak so far (VmHWM). Exits 1 when the resident memory of the last
# sample passes 1.25x the sample at 10% of the run (the memory held once the batch is in
# its stride). Not part of CI (minutes at 1080p); figures go to docs/reliability.md.
set -euo pipefail
cd "$(dirname "$0")/.."

frames=300
size=1920x1080
parallel=2
workdir=/tmp/inkpass-load-test
while [ $# -gt 0 ]; do
  case "$1" in
    --frames) frames="$2"; shift ;;
    --size) size="$2"; shift ;;
    --parallel) parallel="$2"; shift ;;
    --workdir) workdir="$2"; shift ;;
    *) echo "load-test: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
inkpass="${INKPASS:-build/release/src/app/inkpass}"
if [ ! -x "$inkpass" ]; then
  echo "load-test: $inkpass is not built (cmake --preset release && cmake --build --preset release)" >&2
  exit 2
fi

rm -rf "$workdir"
mkdir -p "$workdir/render" "$workdir/aovs" "$workdir/out"
echo "== rendering 10 turntable frames at $size"
INKPASS_TAM_CACHE=off "$inkpass" render samples/scenes/still_life.gltf \
  -o "$workdir/render/still_life.####.exr" --size "$size" --spp 1 --frames 1-10 \
  --turntable 36 >/dev/null
for ((f = 1; f <= frames; ++f)); do
  ln "$workdir/render/still_life.$(printf %04d $(((f - 1) % 10 + 1))).exr" \
    "$workdir/aovs/still_life.$(printf %04d "$f").exr"
done

echo "== inkpass comp toon.jsonc, $frames frames, --parallel-frames $parallel"
log="$workdir/comp.log"
start=$(date +%s.%N)
INKPASS_TAM_CACHE=off "$inkpass" comp samples/graphs/toon.jsonc --frames "1-$frames" \
  --parallel-frames "$parallel" --set "aovs.path=$workdir/aovs/still_life.####.exr" \
  --set "out.path=$workdir/out/toon.####.png" >"$log" 2>"$workdir/comp.err" &
pid=$!
# The resident memory at each 10th frame, sampled as the Progress line appears.
samples="$workdir/rss.tsv"
printf 'frames\tVmRSS_MiB\tVmHWM_MiB\n' >"$samples"
reported=0
while kill -0 "$pid" 2>/dev/null; do
  done_frames=$(grep -c '^Progress:' "$log" || true)
  if [ "$done_frames" -ge $((reported + 10)) ]; then
    reported=$((done_frames / 10 * 10))
    if status=$(cat "/proc/$pid/status" 2>/dev/null); then
      rss=$(awk '/^VmRSS/ {print int($2 / 1024)}' <<<"$status")
      hwm=$(awk '/^VmHWM/ {print int($2 / 1024)}' <<<"$status")
      printf '%s\t%s\t%s\n' "$reported" "$rss" "$hwm" | tee -a "$samples"
    fi
  fi
  sleep 0.1
done
wait "$pid" || { echo "load-test: comp failed" >&2; cat "$workdir/comp.err" >&2; exit 1; }
end=$(date +%s.%N)
written=$(find "$workdir/out" -name 'toon.*.png' | wc -l)
echo "== $written of $frames frames written in $(awk -v a="$start" -v b="$end" "BEGIN {printf \"%.1f\", b - a}") s"
[ "$written" -eq "$frames" ] || { echo "load-test: frames missing" >&2; exit 1; }

# Growth: the last sample against the one at 10% of the run.
awk -v frames="$frames" 'NR > 1 {
    if (!early && $1 >= frames / 10) early = $2
    last = $2
  }
  END {
    if (!early) { print "load-test: too few samples"; exit 1 }
    printf "resident memory: %d MiB at 10%% of the run, %d MiB at the end (%.2fx)\n", early, last, last / early
    exit last > 1.25 * early
  }' "$samples"
