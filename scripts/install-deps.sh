#!/usr/bin/env bash
# Installs the Debian 12 packages inkpass needs to build, test and run.
# Idempotent: does nothing (and needs no network) when every package is present.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config ccache git
  libopenimageio-dev openimageio-tools libopenexr-dev libdeflate-dev
  libopencolorio-dev opencolorio-tools
  libopencv-dev libembree-dev libtbb-dev libhwy-dev
  libassimp-dev assimp-testmodels
  nlohmann-json3-dev libcli11-dev libgtest-dev libgmock-dev libbenchmark-dev
  clang-format
  clang-14 libclang-rt-14-dev
  libcpp-httplib-dev
  chromium chromium-driver python3-selenium
  slurm-wlm slurmctld slurmd slurm-client munge
  blender
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
