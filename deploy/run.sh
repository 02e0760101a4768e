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
# The render server: the web client at / shows the demo volume; PORT=... to choose the port,
# HOST=127.0.0.1 for this machine only (no token then). On every address (the default) the server
# makes a random token and prints the link that opens the client with it (docs/security.md).
port=${PORT:-8080}
host=${HOST:-0.0.0.0}
server_args=(--host "$host" --port "$port" --web-root web_client)
if [ -d ../shared/data ]; then server_args+=(--data-root ../shared/data); fi
if [ "$host" = 0.0.0.0 ]; then
  echo "IVIE server: open the link it prints below (http://$(hostname):${port}/?token=..., or"
  echo "  http://localhost:${port}/?token=... on this machine); Ctrl-C stops it"
else
  echo "IVIE server: open http://${host}:${port}/ (Ctrl-C stops it)"
fi
exec ./build/server/ivie-server "${server_args[@]}"
