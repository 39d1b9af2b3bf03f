#!/usr/bin/env bash
# Set-up command 2 of README.md: install dependencies, build everything, run every test:
# the C++ suite through CTest (without the label "long", docs/robustness.md), then the Python
# tests with pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
ctest --test-dir build --output-on-failure -j"$(nproc)" -LE long   # the 10^6-step run: ctest -L long
python=$(bash scripts/find-python.sh)
"$python" -m pytest -q -p no:cacheprovider tests/python
