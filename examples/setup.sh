#!/usr/bin/env bash
# Install what is missing (Debian 12, as root), configure and build ermorph in ./build.
set -euo pipefail
cd "$(dirname "$0")/.."
packages=(build-essential cmake pkg-config petsc-dev slepc-dev libmetis-dev libcjson-dev openmpi-bin python3 python3-matplotlib python3-vtk9 libopenblas0-serial)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  dpkg --configure -a >/dev/null 2>&1 || true  # finish an install that an earlier run left interrupted
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DERM_WERROR=ON >/dev/null
cmake --build build -j "$(nproc)" 2>&1 | grep -vE "^\[|^Consolidate|^Scanning|Built target|Building C|Linking C" || true
test -x build/ermorph
echo "setup: built $(pwd)/build/ermorph"
