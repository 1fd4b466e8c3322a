#!/bin/bash
# Blesses new golden references after an intended change (tests/golden/golden.h).
#
#   scripts/update-goldens.sh [BUILD_DIR] [GTEST_FILTER]     (default: build/release '*Golden*')
#
# Runs the golden tests, which never write a reference themselves: each failing or new case
# leaves its output in BUILD_DIR/golden-candidates/. For each candidate this prints what
# changed against the current reference (inkpass diff's statistics) and copies it over the
# reference in tests/data/golden/. Look at the changed images before committing them.
# Refuses to run under CI (CI set): a reference changes only by a person's commit.
set -euo pipefail

if [[ -n "${CI:-}" ]]; then
  echo "update-goldens: refusing to run under CI (CI=$CI): references change only by a person's commit" >&2
  exit 2
fi
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build/release}
filter=${2:-*Golden*}
candidates="$build/golden-candidates"
inkpass="$build/src/app/inkpass"
tests="$build/tests/inkpass_tests"
for program in "$inkpass" "$tests"; do
  [[ -x "$program" ]] || { echo "update-goldens: $program is not built" >&2; exit 2; }
done

rm -rf "$candidates"
echo "update-goldens: running the golden tests ($filter)"
if INKPASS_TAM_CACHE=off "$tests" --gtest_filter="$filter" --gtest_brief=1; then
  echo "update-goldens: every golden matches its reference; nothing to update"
  exit 0
fi
if [[ ! -d "$candidates" ]]; then
  echo "update-goldens: tests failed without leaving a candidate: fix them first" >&2
  exit 1
fi

updated=0
while IFS= read -r -d '' candidate; do
  name=${candidate#"$candidates/"}
  reference="$root/tests/data/golden/$name"
  if [[ -f "$reference" ]]; then
    echo "== $name: changed"
    "$inkpass" diff "$candidate" "$reference" --warn 0 --fail 0 || true
  else
    echo "== $name: new reference"
    "$inkpass" info "$candidate"
  fi
  mkdir -p "$(dirname "$reference")"
  cp "$candidate" "$reference.tmp.$$"
  mv "$reference.tmp.$$" "$reference"
  updated=$((updated + 1))
done < <(find "$candidates" -type f -print0 | sort -z)
echo "update-goldens: $updated reference(s) rewritten under tests/data/golden/; review them (git diff --stat, open the images), then run the tests again"
