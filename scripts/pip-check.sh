#!/usr/bin/env bash
# `pip install` of the Python module as docs/python.md gives it (called by .ci/run): a
# throw-away venv that sees Debian's NumPy, pip without build isolation and without the
# network, then the installed module imported away from the source tree.
set -euo pipefail
cd "$(dirname "$0")/.."
started=$SECONDS
python=$(bash scripts/find-python.sh)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$python" -m venv --system-site-packages "$work/venv"
"$work/venv/bin/pip" install --quiet --no-build-isolation --no-index .
cd "$work"
"$work/venv/bin/python" - <<'PY'
import sys
import copterhealth
assert copterhealth.__file__.startswith(sys.prefix), copterhealth.__file__
H = copterhealth.health_degree([1.0], [[0.0, 0.0, 0.0]], [[[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]]], [0, 0, 0], 0.3)
assert abs(H - 0.9707091134651118) < 1e-12, H  # chi-square(3) at 9: the tests' reference
print("pip check: copterhealth %s from %s" % (copterhealth.__version__, copterhealth.__file__))
PY
echo "pip check: installed and imported in $((SECONDS - started)) s"
