#!/usr/bin/env bash
# The C++ test suite built with AddressSanitizer and UndefinedBehaviorSanitizer (leak checking
# on, every report fatal) in its own build directory, build-sanitize; called by .ci/run after the
# normal tests. The long numerical run (CTest label "long") is left out: it is a Release test.
# The malloc-counting allocation test switches itself off under ASan. docs/robustness.md.
set -euo pipefail
cd "$(dirname "$0")/.."
started=$SECONDS
# -O1 -g1 (line tables): ASan's recommended optimisation, and a build that fits in CI time on 2 cores.
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCOPTERHEALTH_BUILD_BENCHMARKS=OFF \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
cmake --build build-sanitize -j2
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-sanitize --output-on-failure -j2 -LE long --timeout 1500
echo "sanitizer build and tests finished in $((SECONDS - started)) s"
