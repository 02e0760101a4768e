#!/usr/bin/env bash
# Installs IVIE's dependencies, builds it, renders the embedded demo volume to out/demo.png and
# starts the render server (the demo volume, plus ../shared/data when it exists) until Ctrl-C.
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
mkdir -p out
./build/tools/ivie-render --scene tools/demo_scene.json --out out/demo.png
echo "IVIE rendered the demo volume to $(pwd)/out/demo.png"
# The render server: the web client at / shows the demo volume; PORT=... to choose the port.
port=${PORT:-8080}
server_args=(--host 0.0.0.0 --port "$port" --web-root web_client)
if [ -d ../shared/data ]; then server_args+=(--data-root ../shared/data); fi
echo "IVIE server: open http://localhost:${port}/ (Ctrl-C stops it)"
exec ./build/server/ivie-server "${server_args[@]}"
