#!/usr/bin/env bash
# Optional: the Debian packages of the VTK peer benchmark (bench/vtk_peer.py), not needed to build
# or test IVIE. Depends on: Debian's archive only (python3-vtk9 = VTK 9.1; xvfb-run gives it a display).
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
packages=(python3-vtk9 xvfb xauth python3-numpy)
# dpkg -s fails when any of them is missing; apt-get installs only what is.
if ! dpkg -s "${packages[@]}" >/dev/null 2>&1; then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${packages[@]}"
fi
