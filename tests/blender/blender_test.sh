#!/bin/bash
# inkpass's AOV EXR in Blender 3.4's compositor (issue 14): every layer inkpass writes is an
# output of an Image node, none is dropped ("unknown channel token"), and the UV pass holds
# inkpass's UVs (it came out magenta while UV had two channels).
#
#   tests/blender/blender_test.sh INKPASS SOURCE_DIR WORKDIR
#
# Exit 0: passed; 1: a check failed; 77: skipped, Blender or oiiotool is not installed.
set -euo pipefail
inkpass=$1 source=$2 work=$3
if ! command -v blender >/dev/null || ! command -v oiiotool >/dev/null; then
  echo "SKIP: blender (Debian's blender package) or oiiotool (openimageio-tools) is not installed"
  exit 77
fi
rm -rf "$work" && mkdir -p "$work"
fail() { echo "blender_test: FAIL: $*" >&2; exit 1; }

# Both layouts: one part, and one part per layer (Blender 3.4 had stopped reading a
# multi-part file at the first part it could not map, the UVd of dUdx... channels).
for layout in single multipart; do
  dir="$work/$layout"
  mkdir -p "$dir"
  "$inkpass" render "$source/samples/scenes/still_life.gltf" -o "$dir/aovs.exr" --size 32x24 \
    --embree-isa sse4.2 --layout "$layout" >/dev/null
  blender -b --factory-startup --python "$source/tests/blender/blender_reads_aovs.py" -- \
    "$dir/aovs.exr" "$dir" 32 24 >"$dir/blender.log" 2>&1 ||
    fail "$layout: blender failed: $(tail -5 "$dir/blender.log")"
  if grep -q "unknown channel token" "$dir/blender.log"; then
    fail "$layout: Blender dropped channels: $(grep "unknown channel token" "$dir/blender.log" | sort -u | tr '\n' ' ')"
  fi
  for layer in Combined Depth N P UV UVd albedo light hull CryptoObject00 CryptoObject01 CryptoObject02; do
    grep -q "^OUTPUT $layer " "$dir/blender.log" ||
      fail "$layout: Blender shows no '$layer' output: $(grep '^OUTPUT' "$dir/blender.log" | tr '\n' ' ')"
  done
  [[ -f "$dir/UV.exr" ]] || fail "$layout: Blender wrote no UV image: $(tail -5 "$dir/blender.log")"
  # Blender's UV output, R and G, against inkpass's UV.U and UV.V (and not magenta); the
  # single-part file's, as oiiotool reads one part (both layouts hold the same pixels).
  oiiotool "$dir/UV.exr" --ch R,G -o "$dir/blender_uv.exr"
  [[ $layout == single ]] &&
    oiiotool "$dir/aovs.exr" --ch UV.U,UV.V --chnames R,G -d float -o "$work/inkpass_uv.exr"
  "$inkpass" diff "$dir/blender_uv.exr" "$work/inkpass_uv.exr" --fail 1e-5 --warn 1e-5 \
    >"$dir/diff.log" || fail "$layout: Blender's UV differs from inkpass's: $(cat "$dir/diff.log")"
done
echo "blender_test: every layer loads in Blender, in both layouts, and its UV pass is inkpass's UVs"
