#!/usr/bin/env bash
# The viewer's server side, without a browser: starts `inkpass view GRAPH --port 0`, then for
# CelShade, Outline and Hatch changes one parameter five times, each followed by the image of
# the Write node, and prints the engine's time per request (X-Compute-Ms) and the display
# conversion's (X-Display-Ms). Figures: docs/performance.md, the viewer.
#   tests/view/server_bench.sh build/release/src/app/inkpass GRAPH.jsonc   (a copy of toon.jsonc)
set -euo pipefail
bin=$1
graph=$2
log=$(mktemp)
trap 'kill $pid 2>/dev/null || true; rm -f "$log"' EXIT
INKPASS_THREADS=${INKPASS_THREADS:-2} "$bin" view "$graph" --port 0 --no-browser >"$log" 2>&1 &
pid=$!
for _ in $(seq 100); do grep -q 'http://' "$log" && break; sleep 0.1; done
url=$(grep -o 'http://[^ ]*' "$log")
base=${url%%/\?*}
token=${url##*token=}
header() { tr -d '\r' | grep -i "^$1:" | cut -d' ' -f2 | cut -d. -f1; }
curl -s -o /dev/null -H "X-Inkpass-Token: $token" "$base/api/image?node=out"
for change in "ink width_px 3 2.5 4 3.5 2" "cel softness 0.1 0.12 0.14 0.16 0.18" \
              "hatch repeat 2.1 2.2 2.3 2.4 2.5"; do
  set -- $change
  node=$1 param=$2
  shift 2
  compute="" display=""
  for value in "$@"; do
    curl -s -o /dev/null -H "X-Inkpass-Token: $token" -X POST \
      -d "{\"node\":\"$node\",\"param\":\"$param\",\"value\":$value}" "$base/api/param"
    headers=$(curl -s -D - -o /dev/null -H "X-Inkpass-Token: $token" "$base/api/image?node=out")
    compute="$compute $(header X-Compute-Ms <<<"$headers")"
    display="$display $(header X-Display-Ms <<<"$headers")"
  done
  echo "$node.$param: engine ms:$compute; display ms:$display"
done
