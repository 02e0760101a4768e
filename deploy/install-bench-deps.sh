#!/usr/bin/env bash
# Optional: the Debian packages of the VTK peer benchmark (bench/vtk_peer.py), not needed to build
# or test IVIE. Depends on: Debian's archive only (python3-vtk9 = VTK 9.1; xvfb-run gives it a display).
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
packages=(python3-vtk9 xvfb xauth python3-numpy)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
