#!/usr/bin/env bash
# Installs every Debian package IVIE's build, server, tests and benchmarks need (idempotent).
# Only Debian's archive and the npm registry are used; nothing else is downloaded.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
packages=(
  build-essential cmake pkg-config git
  libegl-dev libegl-mesa0 libgl1-mesa-dri libgl-dev libgles-dev libosmesa6-dev
  libglm-dev libcpp-httplib-dev nlohmann-json3-dev libturbojpeg0-dev
  libtiff-dev zlib1g-dev libpng-dev libssl-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-numpy python3-scipy
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
