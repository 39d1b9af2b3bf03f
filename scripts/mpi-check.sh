#!/usr/bin/env bash
# The MPI build's check (called by .ci/run after scripts/test.sh): configures the optional MPI
# build in build-mpi/ (the command-line tool only), runs a small campaign with
# `mpirun -np 2` and the same campaign threaded with the main build (build/), and fails unless
# the two summary.json are byte-identical and runs.csv agree outside the wall-clock column.
set -euo pipefail
cd "$(dirname "$0")/.."
started=$SECONDS
# Through ccache, as scripts/test.sh builds build/: the library's objects are build/'s (the same
# compiler, flags and sources); only the CLI, which MPI changes, is compiled again.
cmake -S . -B build-mpi -DCMAKE_BUILD_TYPE=Release -DCOPTERHEALTH_WITH_MPI=ON -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
  -DCOPTERHEALTH_BUILD_TESTS=OFF -DCOPTERHEALTH_BUILD_BENCHMARKS=OFF -DCOPTERHEALTH_BUILD_PYTHON=OFF >/dev/null
cmake --build build-mpi -j"$(nproc)" --target copterhealth_cli
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
campaign=(campaign --runs 3 --seed 5 --set duration=40 --sweep health.eps=0.2,0.3)
build/copterhealth "${campaign[@]}" --threads 2 --out "$out/threads"
# OpenMPI refuses to start as root unless told; CI containers run as root.
mpirun --allow-run-as-root --oversubscribe -np 2 build-mpi/copterhealth "${campaign[@]}" --threads 1 --out "$out/mpi"
cmp "$out/threads/summary.json" "$out/mpi/summary.json"
# runs.csv: identical but for the column time_per_cycle_us (wall clock), found by its name (the
# swept values here hold no comma, so the cells split at every comma).
without_time() {
  awk -F, -v OFS=, 'NR == 1 { for (i = 1; i <= NF; ++i) if ($i == "time_per_cycle_us") skip = i }
    { line = ""; for (i = 1; i <= NF; ++i) if (i != skip) line = line (line == "" ? "" : OFS) $i; print line }' "$1"
}
cmp <(without_time "$out/threads/runs.csv") <(without_time "$out/mpi/runs.csv")
echo "MPI check: summary.json byte-identical (mpirun -np 2 vs 2 threads) in $((SECONDS - started)) s"
