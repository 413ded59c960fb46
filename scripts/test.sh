#!/usr/bin/env bash
# The whole test suite (what CI runs): sets up (packages + a Release build with warnings as errors), checks the C++
# formatting, runs every test on lavapipe with Vulkan validation on, then builds the CPU modules and their unit tests
# with AddressSanitizer + UndefinedBehaviorSanitizer and runs those (scripts/sanitize.sh, into BUILD_DIR-sanitize),
# and fuzzes every parser for FACSMAP_FUZZ_SECONDS (default 30) each (scripts/fuzz.sh, into BUILD_DIR-fuzz).
# Usage: scripts/test.sh [BUILD_DIR]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"
FACSMAP_CMAKE_ARGS="-DFACSMAP_WERROR=ON ${FACSMAP_CMAKE_ARGS:-}" "$here/scripts/setup.sh" "$build"
"$here/scripts/check_format.sh"
# Validation layers are on for every engine test; any message they print fails the test that caused it.
export FACSMAP_VALIDATION=1
(cd "$build" && ctest --output-on-failure --parallel "$(nproc)" --timeout 900)
"$here/scripts/sanitize.sh" "$build-sanitize" "$build"
# Every parser fuzzed for a bounded time (clang + libFuzzer + ASan/UBSan; a crash fails with the input named).
"$here/scripts/fuzz.sh" "$build-fuzz" "${FACSMAP_FUZZ_SECONDS:-30}"
