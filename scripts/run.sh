#!/usr/bin/env bash
# Set-up command 1 of README.md: install dependencies, build, run the main job.
# Arguments are passed to `copterhealth run` (for example --out DIR --seed N).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)" --target copterhealth_cli
build/copterhealth run "$@"
