#!/usr/bin/env bash
# Installs the Debian 12 packages bnr needs to build and test, if any is missing; packages named
# as arguments too (scripts/fuzz.sh: clang-14 and libFuzzer).
set -euo pipefail
packages=(
  cmake ninja-build g++ pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers glslang-tools
  libglm-dev libopenexr-dev libcli11-dev libgtest-dev libstb-dev
  libglfw3-dev libimgui-dev xvfb xauth
  python3-dev python3-venv pybind11-dev python3-numpy python3-pytest
  "$@"
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "Installing: ${missing[*]}"
sudo_cmd=""
if [ "$(id -u)" -ne 0 ]; then sudo_cmd="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$sudo_cmd apt-get update -qq
$sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
