#!/usr/bin/env bash
# The libFuzzer targets of tests/fuzz (issue 18): builds them (cmake --preset fuzz, clang 14
# with ASan + UBSan), makes their seed corpora from the repo's samples and Debian's
# assimp-testmodels, and runs them over the seeds, the checked-in regression inputs
# (tests/fuzz/regressions/TARGET) and for a bounded time. Fails on any crash, leak, timeout or
# sanitizer report; the input that caused it is left in build/fuzz/artifacts/TARGET/.
#   scripts/fuzz.sh TARGET [SECONDS] [-- LIBFUZZER_FLAGS]   one of: graph exr frames scene tam_folder view golden_suite
#   scripts/fuzz.sh --all [SECONDS]                         every target in turn (CI: 60 s each)
set -euo pipefail
cd "$(dirname "$0")/.."

targets=(graph exr frames scene tam_folder view golden_suite)
which="${1:-}"
seconds="${2:-60}"
extra=()
if [ "$#" -gt 2 ] && [ "$3" = "--" ]; then extra=("${@:4}"); fi
if [ -z "$which" ]; then
  echo "usage: scripts/fuzz.sh TARGET|--all [SECONDS]   (targets: ${targets[*]})" >&2
  exit 2
fi
if [ "$which" != "--all" ] && [[ ! " ${targets[*]} " =~ " $which " ]]; then
  echo "scripts/fuzz.sh: unknown target '$which' (targets: ${targets[*]})" >&2
  exit 2
fi

scripts/install-deps.sh
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz -j "$(nproc)"

build=build/fuzz
corpus=$build/corpus
models=/usr/share/assimp/models

# Seeds: small, valid inputs of each kind, made fresh from what the repo and Debian ship.
make_corpus() {
  rm -rf "$corpus"
  mkdir -p "$corpus"/{graph,exr,frames,scene,tam_folder,view,golden_suite}
  cp samples/graphs/*.jsonc tests/data/comp/*.jsonc "$corpus/graph/"
  cp tests/golden/suite.jsonc "$corpus/golden_suite/"
  local inkpass=$build/src/app/inkpass
  local tmp
  tmp=$(mktemp -d)
  INKPASS_TAM_CACHE=off "$inkpass" render samples/scenes/still_life.gltf -o "$tmp/r.exr" \
    --size 12x8 --spp 1 >/dev/null
  for c in none zip zips rle piz; do
    "$inkpass" convert "$tmp/r.exr" "$corpus/exr/aovs_$c.exr" --compression "$c" \
      --channels R,G,B,A,Z,N.X,N.Y,N.Z --type float >/dev/null
  done
  "$inkpass" convert "$tmp/r.exr" "$corpus/exr/beauty_half_zip.exr" --layer light >/dev/null
  # A tiled, MIP-mapped texture (maketx, from openimageio-tools) for the level readers.
  if command -v maketx >/dev/null; then
    "$inkpass" convert "$tmp/r.exr" "$tmp/beauty.exr" --channels R,G,B --type half >/dev/null
    maketx --tile 8 8 -o "$corpus/exr/mip_tiled_zip.exr" "$tmp/beauty.exr" >/dev/null
  fi
  rm -rf "$tmp"
  printf '1-10\nshot.####.exr' >"$corpus/frames/range"
  printf '10-1x2\nout/%%04d.png' >"$corpus/frames/step"
  printf '1,3,5-7\nplate.@@@.exr' >"$corpus/frames/list"
  printf '1001-1100y3\ncomp.#.exr' >"$corpus/frames/fill"
  # Scenes: the first byte picks the extension (0 gltf, 1 glb, 2 obj, 3 ply, 4 fbx).
  add_scene() { { printf "\\x$1"; cat "$2"; } >"$corpus/scene/$(basename "$2")"; }
  add_scene 01 "$models/glTF2/BoxTextured-glTF-Binary/BoxTextured.glb"
  add_scene 01 "$models/glTF2/BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb"
  add_scene 02 "$models/OBJ/box_longline.obj"
  add_scene 02 "$models/OBJ/number_formats.obj"
  add_scene 03 "$models/PLY/cube.ply"
  add_scene 03 "$models/PLY/cube_binary.ply"
  add_scene 03 "$models/PLY/cube_uv.ply"
  add_scene 04 "$models/FBX/box.fbx"
  # The viewer's API: requests as the page sends them (and two it must refuse).
  local h=$'Host: 127.0.0.1:0\r\nX-Inkpass-Token: fuzz\r\n'
  add_request() { printf '%s' "$2" >"$corpus/view/$1"; }
  add_request state $'GET /api/state HTTP/1.1\r\n'"$h"$'\r\n'
  add_request image $'GET /api/image?node=comp&port=image&frame=1&channel=rgb&x=0&y=0&w=24&h=16&scale=1 HTTP/1.1\r\n'"$h"$'\r\n'
  add_request probe $'GET /api/probe?node=soft&frame=1&x=3&y=4&token=fuzz HTTP/1.1\r\nHost: 127.0.0.1:0\r\n\r\n'
  add_request param $'POST /api/param HTTP/1.1\r\n'"$h"$'Content-Type: application/json\r\nContent-Length: 50\r\n\r\n{"node": "soft", "param": "sigma_px", "value": 3.5}'
  add_request position $'POST /api/position HTTP/1.1\r\n'"$h"$'Content-Length: 42\r\n\r\n{"node": "graded", "position": [120, 40]}'
  add_request frame $'POST /api/frame HTTP/1.1\r\n'"$h"$'Content-Length: 12\r\n\r\n{"frame": 3}'
  add_request page $'GET /?token=fuzz HTTP/1.1\r\nHost: localhost:0\r\n\r\n'
  add_request no-token $'GET /api/state HTTP/1.1\r\nHost: 127.0.0.1:0\r\n\r\n'
  add_request other-origin $'POST /api/save HTTP/1.1\r\n'"$h"$'Origin: http://evil.example\r\nContent-Length: 0\r\n\r\n'
  cat >"$corpus/tam_folder/tam.json" <<'JSON'
{"images": [
  {"tone": 0, "level": 0, "size": 8, "file": "t0_l0.png", "measured_tone": 0.0},
  {"tone": 0, "level": 1, "size": 16, "file": "t0_l1.png", "measured_tone": 0.0},
  {"tone": 1, "level": 0, "size": 8, "file": "t1_l0.png", "measured_tone": 0.5},
  {"tone": 1, "level": 1, "size": 16, "file": "t1_l1.png", "measured_tone": 0.5}],
 "threshold_maps": [
  {"level": 0, "size": 8, "file": "th_l0.png"},
  {"level": 1, "size": 16, "file": "th_l1.png"}]}
JSON
}

run_target() {
  local target=$1
  local regressions=tests/fuzz/regressions/$target
  local dict=()
  if [ -f "tests/fuzz/$target.dict" ]; then dict=(-dict="tests/fuzz/$target.dict"); fi
  mkdir -p "$build/artifacts/$target" "$regressions"
  echo "== fuzz_$target: ${seconds}s over $(ls "$corpus/$target" | wc -l) seeds and" \
    "$(find "$regressions" -type f ! -name README.md | wc -l) regression inputs"
  # -seed=1: the same sequence of mutations on every run, so a longer run here covers what
  # a shorter one in CI explores.
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
    LSAN_OPTIONS="suppressions=$PWD/tests/sanitizer/lsan.supp" \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    INKPASS_TAM_CACHE=off \
    "$build/tests/fuzz/fuzz_$target" -seed=1 -max_total_time="$seconds" -timeout=20 \
    -rss_limit_mb=2048 -max_len=262144 -print_final_stats=1 \
    -artifact_prefix="$build/artifacts/$target/" "${dict[@]}" "${extra[@]}" \
    "$corpus/$target" "$regressions"
}

make_corpus
if [ "$which" = "--all" ]; then
  for t in "${targets[@]}"; do run_target "$t"; done
  # set -e has stopped at the first failure; here every target ran clean.
  echo "fuzz: ${#targets[@]} passed, 0 failed"
else
  run_target "$which"
fi
