#!/usr/bin/env bash
# Set up, build, and run the whole test suite with ctest. Extra arguments go to ctest
# (for example -L fast for the quick subset).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
cd "${BUILD_DIR:-build}"
ctest --output-on-failure -j "$(nproc)" "$@"
