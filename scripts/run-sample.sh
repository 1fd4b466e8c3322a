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

# Render the bundled still life (every default AOV, and Pref for toon_object_space.jsonc),
# then composite it with the sample graphs.
"$inkpass" render samples/scenes/still_life.gltf -o out/sample/still_life.####.exr \
  --size 960x720 --spp 4 --frames 1 --aovs default,pref
"$inkpass" info out/sample/still_life.0001.exr
"$inkpass" convert out/sample/still_life.0001.exr out/sample/beauty.png
for graph in samples/graphs/*.jsonc; do
  "$inkpass" comp "$graph" --stats
done
echo "Open out/sample/*.png"

