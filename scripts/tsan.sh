#!/usr/bin/env bash
# The kernel's tests under ThreadSanitizer: a separate build (build-tsan) of kernel_tests and
# what it needs (the kernel, the example and test plugins; no PCL stage), run with the fast
# label. Any reported race fails.
set -euo pipefail
cd "$(dirname "$0")/.."
SRC=$(pwd)
BUILD_DIR=${TSAN_BUILD_DIR:-build-tsan}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS="-fsanitize=thread" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" \
  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=thread" -DCMAKE_MODULE_LINKER_FLAGS="-fsanitize=thread" >/dev/null
cmake --build "$BUILD_DIR" -j "$(nproc)" --target kernel_tests
cd "$BUILD_DIR"
# halt_on_error: the first race fails its test (exit 66) instead of scrolling past.
TSAN_OPTIONS="halt_on_error=1 exitcode=66 second_deadlock_stack=1 suppressions=$SRC/tests/tsan.supp" \
  ctest --output-on-failure -j "$(nproc)" -L fast -R '^kernel:' "$@"
