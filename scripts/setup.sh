#!/usr/bin/env bash
# Installs the Debian packages facsmap needs (idempotent, quiet when all are present) and builds Release into build/.
# Usage: scripts/setup.sh [BUILD_DIR]; FACSMAP_CMAKE_ARGS adds CMake options (scripts/test.sh: -DFACSMAP_WERROR=ON).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"

packages=(
  build-essential cmake ninja-build pkg-config git
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
  glslang-tools glslang-dev spirv-tools
  libeigen3-dev libglm-dev libgtest-dev libgmock-dev libbenchmark-dev
  # OpenBLAS: CHOLMOD's supernodal factorisation (registration) is ~2-3x faster than with the reference BLAS.
  libnanoflann-dev libsuitesparse-dev libopenblas0-pthread libstb-dev nlohmann-json3-dev libcli11-dev
  # glTF export.
  libtinygltf-dev
  # The format check of scripts/test.sh.
  clang-format
  # The batch tests run a real one-node Slurm (slurmctld + slurmd, munge) that they start and stop themselves.
  slurm-wlm munge slurm-client
  # The batch tests' scripts read JSON and pick free ports with it.
  python3
  # The fuzz stage of scripts/test.sh (scripts/fuzz.sh): clang with libFuzzer and the sanitizer runtimes.
  clang libclang-rt-dev
  # `facsmap render --mp4` and its test (ffprobe decodes the video).
  ffmpeg
)
missing=()
# Node.js + npm run the Khronos glTF Validator in the tests; a machine may already have them from elsewhere.
command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}" >&2
  sudo=""; [ "$(id -u)" = 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# shellcheck disable=SC2086 # FACSMAP_CMAKE_ARGS is a list of options
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release ${FACSMAP_CMAKE_ARGS:-} >/dev/null
cmake --build "$build" --parallel "$(nproc)"
# The Khronos glTF Validator for the glTF export tests (they fail without it). Every npm release of it is a 2.0.0-dev
# prerelease, which a plain "@2" range does not match, so the version is pinned.
gltf_validator_version="2.0.0-dev.3.10"
if ! grep -qs "\"version\": \"$gltf_validator_version\"" "$build/node-tools/node_modules/gltf-validator/package.json"; then
  echo "setup: installing gltf-validator@$gltf_validator_version into $build/node-tools" >&2
  npm install --prefix "$build/node-tools" --no-audit --no-fund --loglevel=error --silent \
    "gltf-validator@$gltf_validator_version" >/dev/null
fi
# three.js: the tests load every exported .glb with its GLTFLoader (the web's common viewer), pinned like the validator.
three_version="0.170.0"
if ! grep -qs "\"version\": \"$three_version\"" "$build/node-tools/node_modules/three/package.json"; then
  echo "setup: installing three@$three_version into $build/node-tools" >&2
  npm install --prefix "$build/node-tools" --no-audit --no-fund --loglevel=error --silent "three@$three_version" >/dev/null
fi
