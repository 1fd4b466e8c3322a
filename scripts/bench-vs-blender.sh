#!/usr/bin/env bash
# inkpass against Blender's compositor doing the same work (issue 13): HSL cel bands on S and
# L, Sobel outlines on depth and normal, the lines over the bands, written as float zip EXR.
#
#   scripts/bench-vs-blender.sh [--install] [--frames N] [--runs N] [--workdir DIR]
#
# Makes one 1920x1080 Cycles multilayer EXR with Blender (15 float channels: combined, depth,
# normal, diffuse colour, diffuse direct, mist; the compositing reads 8 of them), copies it
# to N frames (24), then runs Blender's compositor (Separate Color HSL, multiply-round-divide
# on S and L, Combine Color, two Sobel filters, maximum, threshold, mix, File Output float
# zip EXR) and the equivalent inkpass graph (Read with Blender's channel names, CelShade,
# Outline, Over, Write) over the same frames, alternating, and prints wall time and peak
# memory (GNU time) of each run and the ratios. --install installs Blender from Debian.
# Not part of CI (Blender is large and its timings are no test); figures go to
# docs/performance.md.
set -euo pipefail
cd "$(dirname "$0")/.."

frames=24
runs=2
workdir=/tmp/inkpass-bench-vs-blender-15
install=0
while [ $# -gt 0 ]; do
  case "$1" in
    --install) install=1 ;;
    --frames) frames="$2"; shift ;;
    --runs) runs="$2"; shift ;;
    --workdir) workdir="$2"; shift ;;
    *) echo "bench-vs-blender: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done

if ! command -v blender >/dev/null; then
  if [ "$install" = 1 ]; then
    sudo_cmd=()
    if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
    DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends blender time
  else
    echo "bench-vs-blender: blender is not installed (run with --install)" >&2
    exit 77
  fi
fi
[ -x /usr/bin/time ] || { echo "bench-vs-blender: needs GNU time (/usr/bin/time)" >&2; exit 77; }
inkpass=build/release/src/app/inkpass
[ -x "$inkpass" ] || cmake --build --preset release --target inkpass
mkdir -p "$workdir/in" "$workdir/blender" "$workdir/inkpass"

# 1. The input: a Cycles render of Blender's default scene plus a sphere and a ground
# plane, as a multilayer EXR of 15 channels, as a lighting department writes passes beside
# the ones a comp uses.
if [ ! -f "$workdir/in/shot.0001.exr" ]; then
  cat >"$workdir/make_scene.py" <<'EOF'
import bpy, sys
out = sys.argv[sys.argv.index('--') + 1]
scene = bpy.context.scene
scene.render.engine = 'CYCLES'
scene.cycles.samples = 4
scene.cycles.use_denoising = False
scene.render.resolution_x, scene.render.resolution_y = 1920, 1080
scene.render.resolution_percentage = 100
bpy.ops.mesh.primitive_uv_sphere_add(radius=0.8, location=(1.8, 0.5, 0.3))
bpy.ops.mesh.primitive_plane_add(size=20, location=(0, 0, -1))
layer = scene.view_layers[0]
layer.use_pass_z = True
layer.use_pass_normal = True
layer.use_pass_diffuse_color = True
layer.use_pass_diffuse_direct = True
layer.use_pass_mist = True
settings = scene.render.image_settings
settings.file_format = 'OPEN_EXR_MULTILAYER'
settings.color_depth = '32'
settings.exr_codec = 'ZIP'
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
EOF
  blender -b --factory-startup --python "$workdir/make_scene.py" -- "$workdir/in/shot.0001.exr" >"$workdir/make_scene.log" 2>&1
fi
for ((f = 2; f <= frames; ++f)); do
  target=$(printf "%s/in/shot.%04d.exr" "$workdir" "$f")
  [ -f "$target" ] || cp "$workdir/in/shot.0001.exr" "$target"
done

# 2. Blender's compositor over the frames.
cat >"$workdir/blender_comp.py" <<'EOF'
import bpy, sys
args = sys.argv[sys.argv.index('--') + 1:]
first, frames, out_dir = args[0], int(args[1]), args[2]
scene = bpy.context.scene
scene.render.resolution_x, scene.render.resolution_y = 1920, 1080
scene.render.resolution_percentage = 100
scene.frame_start, scene.frame_end = 1, frames
scene.use_nodes = True
scene.render.use_compositing = True
scene.render.use_sequencer = False
tree = scene.node_tree
for n in list(tree.nodes):
    tree.nodes.remove(n)
N, L = tree.nodes.new, tree.links.new
image = bpy.data.images.load(first)
image.source = 'SEQUENCE'
src = N('CompositorNodeImage')
src.image = image
src.frame_duration = frames
src.frame_start = 1
sep = N('CompositorNodeSeparateColor'); sep.mode = 'HSL'
L(src.outputs['Combined'], sep.inputs[0])
comb = N('CompositorNodeCombineColor'); comb.mode = 'HSL'
L(sep.outputs[0], comb.inputs[0])
for channel, bands in ((1, 3), (2, 4)):  # S and L: round(x * n) / n
    mul = N('CompositorNodeMath'); mul.operation = 'MULTIPLY'; mul.inputs[1].default_value = bands
    rnd = N('CompositorNodeMath'); rnd.operation = 'ROUND'
    div = N('CompositorNodeMath'); div.operation = 'DIVIDE'; div.inputs[1].default_value = bands
    L(sep.outputs[channel], mul.inputs[0]); L(mul.outputs[0], rnd.inputs[0])
    L(rnd.outputs[0], div.inputs[0]); L(div.outputs[0], comb.inputs[channel])
L(sep.outputs[3], comb.inputs[3])
sobel_z = N('CompositorNodeFilter'); sobel_z.filter_type = 'SOBEL'
L(src.outputs['Depth'], sobel_z.inputs[1])
sobel_n = N('CompositorNodeFilter'); sobel_n.filter_type = 'SOBEL'
L(src.outputs['Normal'], sobel_n.inputs[1])
edges = N('CompositorNodeMath'); edges.operation = 'MAXIMUM'
L(sobel_z.outputs[0], edges.inputs[0]); L(sobel_n.outputs[0], edges.inputs[1])
line = N('CompositorNodeMath'); line.operation = 'GREATER_THAN'; line.inputs[1].default_value = 0.5
L(edges.outputs[0], line.inputs[0])
mix = N('CompositorNodeMixRGB'); mix.inputs[2].default_value = (0.02, 0.02, 0.025, 1)
L(line.outputs[0], mix.inputs[0]); L(comb.outputs[0], mix.inputs[1])
out = N('CompositorNodeOutputFile')
out.base_path = out_dir
out.format.file_format = 'OPEN_EXR'
out.format.color_depth = '32'
out.format.exr_codec = 'ZIP'
L(mix.outputs[0], out.inputs[0])
composite = N('CompositorNodeComposite')
L(mix.outputs[0], composite.inputs[0])
bpy.ops.render.render(animation=True, write_still=False)
EOF

# 3. The same work in inkpass.
cat >"$workdir/inkpass_comp.jsonc" <<EOF
{ "format": "inkpass-graph", "version": 1, "frames": "1-$frames",
  "nodes": {
    "aovs": { "type": "Read", "params": { "path": "in/shot.####.exr", "channel_map": {
      "beauty.R": "ViewLayer.Combined.R", "beauty.G": "ViewLayer.Combined.G",
      "beauty.B": "ViewLayer.Combined.B", "beauty.A": "ViewLayer.Combined.A",
      "depth.Z": "ViewLayer.Depth.Z", "normal.X": "ViewLayer.Normal.X",
      "normal.Y": "ViewLayer.Normal.Y", "normal.Z": "ViewLayer.Normal.Z" } } },
    "cel":  { "type": "CelShade", "inputs": { "image": "aovs.beauty" },
              "params": { "shades_s": 3, "shades_l": 4, "encoding": "linear" } },
    "ink":  { "type": "Outline", "inputs": { "depth": "aovs.depth", "normal": "aovs.normal" },
              "params": { "depth_mode": "sobel", "depth_threshold": 0.5, "width_px": 1 } },
    "comp": { "type": "Over", "inputs": { "fg": "ink", "bg": "cel" } },
    "out":  { "type": "Write", "inputs": { "image": "comp" },
              "params": { "path": "inkpass/comp.####.exr", "compression": "zip", "type": "float" } }
  }
}
EOF

# One run: prints "seconds peak_MiB".
measure() {
  local log=$1
  shift
  /usr/bin/time -f "%e %M" -o "$log.time" "$@" >"$log" 2>&1 || {
    echo "bench-vs-blender: a run failed; see $log" >&2
    exit 1
  }
  awk '{ printf "%s %.0f\n", $1, $2 / 1024 }' "$log.time"
}

echo "bench-vs-blender: $frames frames at 1920x1080, $runs runs each, alternating"
blender_times=() inkpass_times=() blender_mem=() inkpass_mem=()
for ((r = 1; r <= runs; ++r)); do
  rm -rf "$workdir/blender"/* "$workdir/inkpass"/*
  read -r bt bm < <(measure "$workdir/blender.log" blender -b --factory-startup --python \
    "$workdir/blender_comp.py" -- "$workdir/in/shot.0001.exr" "$frames" "$workdir/blender/")
  read -r it im < <(measure "$workdir/inkpass.log" "$inkpass" comp "$workdir/inkpass_comp.jsonc")
  echo "run $r: blender ${bt} s ${bm} MiB, inkpass ${it} s ${im} MiB"
  blender_times+=("$bt") inkpass_times+=("$it") blender_mem+=("$bm") inkpass_mem+=("$im")
done
python3 - "${blender_times[*]}" "${inkpass_times[*]}" "${blender_mem[*]}" "${inkpass_mem[*]}" <<'EOF'
import statistics, sys
bt, it, bm, im = ([float(v) for v in a.split()] for a in sys.argv[1:5])
b, i = statistics.median(bt), statistics.median(it)
print("median wall: blender %.2f s, inkpass %.2f s: inkpass takes %.2f of Blender's time (%.1fx faster)"
      % (b, i, i / b, b / i))
print("peak memory: blender %.0f MiB, inkpass %.0f MiB: ratio %.2f"
      % (max(bm), max(im), max(im) / max(bm)))
EOF
