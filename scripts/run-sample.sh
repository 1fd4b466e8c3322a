#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds inkpass, and runs the main job on the bundled
# sample. Output goes to out/sample/.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target inkpass
inkpass=build/release/src/app/inkpass
mkdir -p out/sample

# Until the renderer lands, the sample is a synthetic AOV file: a grey ramp with a
# 0.18 mid-grey patch, written by oiiotool, shown through the OCIO display transform.
oiiotool --pattern constant:color=0.18,0.18,0.18 64x32 3 \
  --pattern fill:topleft=0,0,0:topright=1,1,1:bottomleft=0,0,0:bottomright=1,1,1 256x64 3 \
  --paste +96+16 \
  -d float -o out/sample/ramp.exr
"$inkpass" info out/sample/ramp.exr
"$inkpass" convert out/sample/ramp.exr out/sample/ramp.png
