#!/usr/bin/env bash
# Sets up (packages + Release build), then runs the whole test suite on lavapipe with Vulkan validation on.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"
"$here/scripts/setup.sh" "$build"
# Validation layers are on for every engine test; any message they print fails the test that caused it.
export FACSMAP_VALIDATION=1
cd "$build"
ctest --output-on-failure --parallel "$(nproc)" --timeout 900
