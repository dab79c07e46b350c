#!/usr/bin/env bash
# Installs every build, test and run dependency of sketch2mocap from Debian 12's packages.
# Run as root (or with sudo available). Does nothing when everything is already installed.
# Arguments name further packages to install with them.
set -euo pipefail

packages=(
  cmake g++ make pkg-config git
  libvulkan-dev mesa-vulkan-drivers vulkan-tools vulkan-validationlayers
  glslang-tools spirv-tools
  libglm-dev libflann-dev libopencv-dev libgif-dev zlib1g-dev
  libopencv-contrib-dev   # opencv2/ximgproc.hpp: thinning, for query --image (engine/sketch/image_strokes.h)
  libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libcli11-dev libcpp-httplib-dev
  chromium   # the sketch pad's browser test (tests/e2e)
  blender    # the BVH export's import test (tests/viewer_test.cc, BvhExportTest.ImportsIntoBlender)
  python3-numpy  # Blender's glTF importer (tests/blender_addon_test.cc imports three.js's Soldier.glb)
  libassimp-dev  # FBX, glTF and Collada input (indexer/assimp_reader.cc)
  liblz4-dev # FLANN serialises its index with LZ4 (engine/match/ann.cc links it)
  libxxhash-dev  # the database's section checksums (XXH3, header-only use)
  python3-dev pybind11-dev pybind11-json-dev  # the Python module (python/, docs/python.md)
  python3-pytest python3-matplotlib  # its tests (tests/python) and the worked example's plot
)
# Extra packages a script needs on top (scripts/fuzz.sh: clang and its runtimes).
packages+=("$@")

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
