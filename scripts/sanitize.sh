#!/usr/bin/env bash
# Builds the CPU modules and their unit tests with AddressSanitizer + UndefinedBehaviorSanitizer (any report fails the
# test) and runs them. Left to the plain build (scripts/test.sh): the engine (lavapipe's own allocations are not ours
# to sanitize), the CLI, and the real-data suites that conform whole faces (ConformIct, ConformOtherFaces,
# TransferQualityIct, TransferBehaviour, TransferPipeline*: minutes each under the sanitizers on two cores), and the
# 100-transfer long run (TransferLongRun: the same code as the transfer tests, a hundred times).
# Built at -O1 without debug information: on two cores that build takes about 7 minutes where RelWithDebInfo (-O2 -g)
# took about 40; the reports still name every function (frame pointers are kept).
# Usage: scripts/sanitize.sh [BUILD_DIR [PLAIN_BUILD_DIR]]   (run scripts/setup.sh first: it installs the packages,
# and the glTF tests use the validator it installed into PLAIN_BUILD_DIR/node-tools, default build/)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build-sanitize}"
plain="${2:-$here/build}"
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1" \
  -DFACSMAP_WERROR=ON \
  -DFACSMAP_SANITIZE_ADDRESS=ON -DFACSMAP_SANITIZE_UNDEFINED=ON -DFACSMAP_BUILD_ENGINE=OFF \
  -DFACSMAP_BUILD_SAMPLES=OFF -DFACSMAP_GLTF_VALIDATOR_DIR="$plain/node-tools/node_modules/gltf-validator" >/dev/null
cmake --build "$build" --parallel "$(nproc)"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:halt_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
cd "$build"
ctest --output-on-failure --parallel "$(nproc)" --timeout 900 -E "^(Seeds/)?(ConformIct[A-Za-z]*|ConformOtherFaces|TransferQualityIct[A-Za-z]*|TransferBehaviour|TransferPipeline[A-Za-z]*|TransferLongRun)\."
