#!/usr/bin/env bash
# Instructions executed per 4-mode modified IMM cycle, with H(k) (argument 1) or without (0,
# the default): valgrind's callgrind counts them for 2000 and for 6000 cycles of
# copterhealth_cycle_count, and the difference / 4000 leaves out the set-up. Noise-free, unlike
# a timing on a shared machine; instructions are not time (docs/performance.md).
# usage: bench/instruction-count.sh [BUILD_DIR (default build)] [WITH_HEALTH (0 or 1)] [modified|classic]
set -euo pipefail
build=${1:-build}
health=${2:-0}
imm=${3:-modified}
count() {
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$build/bench/copterhealth_cycle_count" "$1" "$health" "$imm" 2>&1 |
    awk '/Collected/ { print $NF }'
}
few=$(count 2000)
many=$(count 6000)
echo "instructions per $imm IMM cycle (health $health): $(((many - few) / 4000))"
