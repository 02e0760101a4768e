#!/usr/bin/env bash
# Installs IVIE's dependencies, builds it and renders the embedded demo volume to out/demo.png.
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
mkdir -p out
./build/tools/ivie-render --scene tools/demo_scene.json --out out/demo.png
echo "IVIE rendered the demo volume to $(pwd)/out/demo.png"
