#!/usr/bin/env bash
# Installs the Debian 12 packages copterhealth builds, tests and draws its figures with.
# Does nothing (and needs no network) when they are all installed already.
set -euo pipefail
packages=(
  cmake g++ make pkg-config ccache
  libeigen3-dev libcli11-dev nlohmann-json3-dev libyaml-cpp-dev
  libgtest-dev libbenchmark-dev libboost-dev libssl-dev
  python3 python3-matplotlib python3-numpy python3-pytest python3-dev pybind11-dev
  python3-venv python3-pip python3-setuptools   # scripts/pip-check.sh: pip install of the module
  libopenmpi-dev openmpi-bin
  clang-14 libclang-rt-14-dev   # scripts/fuzz.sh: libFuzzer
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "copterhealth: installing Debian packages: ${missing[*]}" >&2
  sudo=""
  [[ $(id -u) -eq 0 ]] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
