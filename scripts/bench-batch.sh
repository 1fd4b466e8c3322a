#!/usr/bin/env bash
# The toon batch against a pure read and write of the same frames (issue 13): what
# compositing adds to a batch that is mostly file work, and its peak memory.
#
#   scripts/bench-batch.sh [--frames N] [--runs N] [--layout single|multipart] [--workdir DIR]
#                          [-- EXTRA COMP OPTIONS]
#
# Renders 8 frames of the bundled still life at 1920x1080 (a turntable, --spp 1) in the
# layout asked for, copies them to N frames (48), then runs, alternating, over all of them:
#   toon:       samples/graphs/toon.jsonc, writing its PNG and a half zip EXR of the same image;
#   read+write: the same Read, its beauty written as the same PNG and EXR (no compositing).
# Prints per-frame wall time and peak RSS (GNU time) of each run, and toon's time over
# read+write's. Timings are no test: figures go to docs/performance.md.
set -euo pipefail
cd "$(dirname "$0")/.."

frames=48
runs=2
layout=single
workdir=/tmp/inkpass-bench-batch
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --frames) frames="$2"; shift ;;
    --runs) runs="$2"; shift ;;
    --layout) layout="$2"; shift ;;
    --workdir) workdir="$2"; shift ;;
    --) shift; extra=("$@"); break ;;
    *) echo "bench-batch: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
[ -x /usr/bin/time ] || { echo "bench-batch: needs GNU time (/usr/bin/time)" >&2; exit 77; }
inkpass=${INKPASS:-build/release/src/app/inkpass}
[ -x "$inkpass" ] || { echo "bench-batch: build first (cmake --preset release)" >&2; exit 2; }
export INKPASS_TAM_CACHE=off

aovs=$workdir/aovs-$layout
mkdir -p "$aovs" "$workdir/out"
if [ ! -e "$aovs/tt.$(printf %04d "$frames").exr" ]; then
  "$inkpass" render samples/scenes/still_life.gltf -o "$aovs/tt.####.exr" --size 1920x1080 \
    --spp 1 --frames 1-8 --turntable 45 --layout "$layout" >/dev/null
  for ((f = 9; f <= frames; f++)); do
    cp "$aovs/tt.$(printf %04d $(((f - 1) % 8 + 1))).exr" "$aovs/tt.$(printf %04d "$f").exr"
  done
fi

# The two graphs: toon.jsonc with a second Write (EXR), and the Read's beauty to the same two.
python3 - "$workdir" "$aovs" <<'EOF'
import re, sys
work, aovs = sys.argv[1], sys.argv[2]
text = open("samples/graphs/toon.jsonc").read()
text = re.sub(r'"path": "[^"]*still_life\.####\.exr"', f'"path": "{aovs}/tt.####.exr"', text)
text = re.sub(r'"path": "[^"]*toon\.####\.png"', f'"path": "{work}/out/toon.####.png"', text)
out = re.search(r'\n(\s*)"out":[^\n]*\n', text)
text = (text[:out.end() - 1] + ',\n' + out.group(1) +
        f'"exr": {{ "type": "Write", "inputs": {{ "image": "comp" }}, "params": {{ "path": "{work}/out/toon.####.exr", "type": "half" }} }}\n' +
        text[out.end() - 1:])
open(f"{work}/toon.jsonc", "w").write(text)
open(f"{work}/read_write.jsonc", "w").write(f'''{{"format": "inkpass-graph", "version": 1, "nodes": {{
  "aovs": {{"type": "Read", "params": {{"path": "{aovs}/tt.####.exr"}}}},
  "out": {{"type": "Write", "inputs": {{"image": "aovs.beauty"}}, "params": {{"path": "{work}/out/rw.####.png"}}}},
  "exr": {{"type": "Write", "inputs": {{"image": "aovs.beauty"}}, "params": {{"path": "{work}/out/rw.####.exr", "type": "half"}}}}
}}}}
''')
EOF
"$inkpass" validate "$workdir/toon.jsonc" >/dev/null
"$inkpass" validate "$workdir/read_write.jsonc" >/dev/null

run() {  # prints "seconds peak_MiB"
  local log=$workdir/run.log
  /usr/bin/time -f "%e %M" -o "$log.time" "$inkpass" comp "$1" --frames "1-$frames" \
    "${extra[@]}" >"$log" 2>&1 || { cat "$log" >&2; exit 1; }
  awk '{ printf "%s %.0f\n", $1, $2 / 1024 }' "$log.time"
}

echo "bench-batch: $frames frames at 1920x1080, $layout-part AOV files, $(nproc) cores," \
  "comp options: ${extra[*]:-(none)}"
toon_times=() rw_times=() toon_mem=() rw_mem=()
for ((r = 1; r <= runs; r++)); do
  read -r rt rm < <(run "$workdir/read_write.jsonc")
  read -r tt tm < <(run "$workdir/toon.jsonc")
  awk -v r="$r" -v rt="$rt" -v rm="$rm" -v tt="$tt" -v tm="$tm" -v n="$frames" 'BEGIN {
    printf "run %d: read+write %6.2f s (%.3f s a frame, %4d MiB)   toon %6.2f s (%.3f s a frame, %4d MiB)\n",
      r, rt, rt / n, rm, tt, tt / n, tm }'
  toon_times+=("$tt") rw_times+=("$rt") toon_mem+=("$tm") rw_mem+=("$rm")
done
python3 - "${toon_times[*]}" "${rw_times[*]}" "${toon_mem[*]}" "${rw_mem[*]}" "$frames" <<'EOF'
import statistics, sys
toon, rw, tm, rm = ([float(x) for x in a.split()] for a in sys.argv[1:5])
frames = int(sys.argv[5])
t, r = statistics.median(toon), statistics.median(rw)
print("median: toon %.3f s a frame, read+write %.3f s a frame: compositing adds %.0f%%; "
      "peak RSS toon %d MiB, read+write %d MiB" % (t / frames, r / frames, (t / r - 1) * 100,
                                                  max(tm), max(rm)))
EOF
