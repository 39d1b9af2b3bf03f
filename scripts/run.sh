#!/usr/bin/env bash
# Set-up command 1 of README.md: install dependencies, build the CLI and the Python module (for
# the Python that scripts/find-python.sh finds, as scripts/test.sh does), run the main job.
# Arguments are passed to `copterhealth run` (for example --out DIR --seed N). Beside the case
# study it flies the `marginal` scenario at its eps of 0.3 m and at 0.1 m, where H and the 0/1
# rule differ (the report's section "Where H and the 0/1 rule differ").
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
python=$(bash scripts/find-python.sh)
python=$("$python" -c 'import sys; print(sys.executable)')
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE="$python" -DCMAKE_CXX_COMPILER_LAUNCHER=ccache
cmake --build build -j"$(nproc)" --target copterhealth_cli copterhealth_python
echo "copterhealth: the Python module is in build/python: PYTHONPATH=build/python $python -c 'import copterhealth'" >&2
build/copterhealth run --beside marginal --beside "marginal health.eps=0.1" "$@"
