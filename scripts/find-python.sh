#!/usr/bin/env bash
# Prints a Python 3 that has NumPy, matplotlib and pytest: $COPTERHEALTH_PYTHON, the python3 on
# PATH, or Debian's own (a PATH may put a python3 without Debian's packages first).
for python in "${COPTERHEALTH_PYTHON:-}" python3 /usr/bin/python3; do
  [[ -n "$python" ]] || continue
  if "$python" -c 'import numpy, matplotlib, pytest' >/dev/null 2>&1; then
    echo "$python"
    exit 0
  fi
done
echo "copterhealth: no Python 3 with numpy, matplotlib and pytest (run scripts/install-deps.sh)" >&2
exit 1
