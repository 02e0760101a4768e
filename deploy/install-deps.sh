#!/usr/bin/env bash
# Installs every Debian package IVIE's build, server, tests and benchmarks need (idempotent).
# Only Debian's archive and the npm registry are used; nothing else is downloaded.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
packages=(
  build-essential cmake pkg-config git
  libegl-dev libegl-mesa0 libgl1-mesa-dri libgl-dev libgles-dev libosmesa6-dev
  libglm-dev libcpp-httplib-dev nlohmann-json3-dev libturbojpeg0-dev
  libtiff-dev zlib1g-dev libpng-dev libssl-dev prometheus-cpp-dev libpugixml-dev
  libzstd-dev libblosc-dev
  libgtest-dev libgmock-dev libbenchmark-dev clang
  python3 python3-numpy python3-scipy
  python3-matplotlib python3-yaml python3-jsonschema
  python3-zarr python3-numcodecs
  nginx
  ffmpeg
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# IVIE_DEPS=build (deploy/Dockerfile): the build's packages only, not the web tests' below.
[ "${IVIE_DEPS:-all}" = build ] && exit 0

# Browser tests of the web client (tests/web_client): Debian's chromium, Node.js and npm where the
# machine has none, then playwright-core from the npm registry at the locked version (it drives
# the Debian chromium; no browser is ever downloaded).
web_missing=()
dpkg-query -W -f='${Status}' chromium 2>/dev/null | grep -q "install ok installed" || web_missing+=(chromium)
command -v node >/dev/null || web_missing+=(nodejs)
command -v npm >/dev/null || web_missing+=(npm)
if ((${#web_missing[@]})); then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${web_missing[@]}"
fi
web_tests="$(cd "$(dirname "$0")/../tests/web_client" && pwd)"
web_locked=$(node -p "require('$web_tests/package-lock.json').packages['node_modules/playwright-core'].version")
web_have=$(node -p "try { require('$web_tests/node_modules/playwright-core/package.json').version } catch { '' }")
if [ "$web_have" != "$web_locked" ]; then
  (cd "$web_tests" && npm ci --no-audit --no-fund --ignore-scripts)
fi
# tests/zarr's independent Zarr v3 reader: zarrita from the npm registry at the locked version.
zarr_tests="$(cd "$(dirname "$0")/../tests/zarr/zarrita" && pwd)"
zarr_locked=$(node -p "require('$zarr_tests/package-lock.json').packages['node_modules/zarrita'].version")
zarr_have=$(node -p "try { require('$zarr_tests/node_modules/zarrita/package.json').version } catch { '' }")
if [ "$zarr_have" != "$zarr_locked" ]; then
  (cd "$zarr_tests" && npm ci --no-audit --no-fund --ignore-scripts)
fi
