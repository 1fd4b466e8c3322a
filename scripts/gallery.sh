#!/usr/bin/env bash
# The look on real assets (issue 15, docs/look.md): renders eight models from Debian's
# assimp-testmodels and composites each with the toon graph as it was before this work
# (cel bands of the beauty, no hysteresis, UV-space hatching) and as the samples are now
# (bands of the light times albedo, hysteresis, object-space hatching for meshes without
# UVs), then prints each model's figures: the share of crease/silhouette pixels in runs
# shorter than 5 px, with and without hysteresis, and Hatch's no-UV warning.
#   scripts/gallery.sh [BUILD_DIR] [OUT_DIR]     (default build/release, out/gallery)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build/release}
out=${2:-$root/out/gallery}
inkpass="$build/src/app/inkpass"
models=/usr/share/assimp/models
[[ -x "$inkpass" ]] || { echo "gallery: $inkpass is not built" >&2; exit 2; }
[[ -d "$models" ]] || { echo "gallery: $models is missing (apt-get install assimp-testmodels)" >&2; exit 2; }
command -v oiiotool >/dev/null || { echo "gallery: needs oiiotool (openimageio-tools)" >&2; exit 2; }
mkdir -p "$out"
export INKPASS_TAM_CACHE=off

# name | file | render options | after graph (toon or toon_object_space) | its --set options
# (object space counts TAM tiles per scene unit: the engine is modelled in millimetres)
gallery=(
  "engine|glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb||toon_object_space|--set hatch.repeat=0.01"
  "spider|OBJ/spider.obj||toon"
  "wuson_ply|PLY/Wuson.ply||toon_object_space"
  "wuson_obj|OBJ/WusonOBJ.obj||toon_object_space"
  "cubes_fbx|FBX/cubes_with_names.fbx||toon"
  "duck|Collada/duck.dae|--any-scene-format|toon"
  "faerie|MD2/faerie.md2|--any-scene-format|toon"
  "jeep|MS3D/jeep1.ms3d|--any-scene-format --smooth-normals 50|toon"
)

# The toon graph before this work, as samples/graphs/toon.jsonc was at 7c3df1e.
cat >"$out/toon_before.jsonc" <<'GRAPH'
{ "format": "inkpass-graph", "version": 1, "frames": "1", "nodes": {
    "aovs":  { "type": "Read", "params": { "path": "in.####.exr" } },
    "cel":   { "type": "CelShade", "inputs": { "image": "aovs.beauty" },
               "params": { "shades_s": 0, "shades_l": 4, "softness": 0.08, "min_lightness": 0.12 } },
    "hatch": { "type": "Hatch", "inputs": { "light": "aovs.light", "uv": "aovs.uv", "uvd": "aovs.uvd", "alpha": "aovs.beauty" },
               "params": { "space": "uv", "repeat": 2, "rotation_deg": 30, "tone_table": "measured",
                           "paper_color": [1.0, 0.97, 0.9] } },
    "shade": { "type": "Multiply", "inputs": { "a": "cel", "b": "hatch" } },
    "ink":   { "type": "Outline", "inputs": { "depth": "aovs.depth", "normal": "aovs.normal", "hull": "aovs.hull" },
               "params": { "width_px": 2, "hysteresis": 1 } },
    "comp":  { "type": "Over", "inputs": { "fg": "ink", "bg": "shade" } },
    "out":   { "type": "Write", "inputs": { "image": "comp" }, "params": { "path": "out.####.png" } } } }
GRAPH
# Lines alone (depth silhouettes and creases, no hull), for the dots figure.
cat >"$out/lines.jsonc" <<'GRAPH'
{ "format": "inkpass-graph", "version": 1, "frames": "1", "nodes": {
    "aovs": { "type": "Read", "params": { "path": "in.####.exr" } },
    "ink":  { "type": "Outline", "inputs": { "depth": "aovs.depth", "normal": "aovs.normal" },
              "params": { "width_px": 1 } },
    "out":  { "type": "Write", "inputs": { "image": "ink" }, "params": { "path": "lines.####.exr", "type": "float" } } } }
GRAPH

# The share of line pixels (A > 0.5) in 8-connected runs of fewer than 5 pixels.
dots() {
  oiiotool --dumpdata:empty=0 "$1" 2>/dev/null | python3 -c '
import re, sys
pixels = {}
for line in sys.stdin:
    m = re.match(r"\s*Pixel \((\d+), (\d+)\): (.*)", line)
    if m and float(m.group(3).split()[-1]) > 0.5: pixels[(int(m.group(1)), int(m.group(2)))] = True
seen, short, total = set(), 0, 0
for p in pixels:
    if p in seen: continue
    stack, size = [p], 0
    seen.add(p)
    while stack:
        x, y = stack.pop(); size += 1
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                q = (x + dx, y + dy)
                if q in pixels and q not in seen: seen.add(q); stack.append(q)
    total += size
    if size < 5: short += size
print(f"{100.0 * short / total:.1f}% of {total}" if total else "no lines")'
}

pairs=()
for entry in "${gallery[@]}"; do
  IFS='|' read -r name file options after after_options <<<"$entry"
  exr="$out/$name.0001.exr"
  # shellcheck disable=SC2086
  "$inkpass" render "$models/$file" -o "$out/$name.####.exr" --size 480x360 --spp 2 \
    --aovs default,pref $options >/dev/null
  "$inkpass" comp "$out/toon_before.jsonc" --set "aovs.path=$out/$name.####.exr" \
    --set "out.path=$out/$name.before.####.png" 2>"$out/$name.before.log" >/dev/null
  # shellcheck disable=SC2086
  "$inkpass" comp "$root/samples/graphs/$after.jsonc" --set "aovs.path=$out/$name.####.exr" \
    --set "out.path=$out/$name.after.####.png" $after_options 2>"$out/$name.after.log" >/dev/null
  for h in 1 0.5; do
    "$inkpass" comp "$out/lines.jsonc" --set "aovs.path=$out/$name.####.exr" \
      --set "ink.hysteresis=$h" --set "out.path=$out/$name.lines_h$h.####.exr" >/dev/null
  done
  no_uv=$(grep -o '[0-9]* of [0-9]* covered pixels ([0-9.]*%)' "$out/$name.before.log" || echo "none")
  printf '%-10s %-55s dots: %s -> %s; without UVs: %s\n' "$name" "$file ($after)" \
    "$(dots "$out/$name.lines_h1.0001.exr")" "$(dots "$out/$name.lines_h0.5.0001.exr")" "$no_uv"
  pairs+=("$out/$name.before.0001.png" "$out/$name.after.0001.png")
done
# Before | after, two models a row.
oiiotool "${pairs[@]}" --mosaic 4x4 --resize 1280x720 -o "$out/gallery.png"
echo "gallery: $out/gallery.png"
