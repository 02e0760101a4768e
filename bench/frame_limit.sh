#!/usr/bin/env bash
# Issue 23's frame-limit check behind docs/bench/frame_limit.txt: one ivie-server with two render
# threads (THREADS) and the default --max-frame-ms 10000, a 4096² slices2d still of a volume while
# another session draws 128² frames of new views; prints the big frame's status and time and the
# small frames' count and latencies (median, 90th percentile, max).
#   bench/frame_limit.sh [VOLUME]     (default: embryo.nrrd)
# Environment: IVIE_BUILD (build), PORT (18090), DATA (../shared/data), METHOD (slices2d),
# THREADS (2: --render-threads).
# Depends on: ivie-server, curl, python3.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
volume=${1:-embryo.nrrd}
build=${IVIE_BUILD:-build}
[[ $build = /* ]] || build=$root/$build
port=${PORT:-18090}
data=${DATA:-$root/../shared/data}
method=${METHOD:-slices2d}
work=$(mktemp -d)
"$build/server/ivie-server" --host 127.0.0.1 --port "$port" --data-root "$data" --quiet \
  --render-threads "${THREADS:-2}" \
  >"$work/server.log" 2>&1 &
server=$!
trap 'kill $server 2>/dev/null; rm -rf "$work"' EXIT
base=http://127.0.0.1:$port
for _ in $(seq 1 100); do curl -sf "$base/healthz" >/dev/null && break; sleep 0.2; done
sid=$(curl -sf -X POST "$base/api/v1/sessions" \
  -d "{\"volume\":{\"path\":\"$volume\"},\"render\":{\"method\":\"$method\"},\"image\":{\"width\":128,\"height\":128}}" |
  python3 -c 'import json, sys; print(json.load(sys.stdin)["id"])')
curl -sf -o /dev/null "$base/api/v1/sessions/$sid/frame"  # the volume loaded, its textures made
big="{\"volume\":{\"path\":\"$volume\"},\"image\":{\"width\":4096,\"height\":4096,\"format\":\"png\"},\"render\":{\"method\":\"$method\"}}"
curl -s -o "$work/big.body" -w '%{http_code} %{time_total}\n' -X POST "$base/api/v1/render" \
  -d "$big" >"$work/big.txt" &
pending=$!
sleep 0.3
az=0
while kill -0 $pending 2>/dev/null; do
  az=$((az + 2))
  curl -s -o /dev/null -w '%{time_total}\n' -X POST "$base/api/v1/sessions/$sid/frame" \
    -d "{\"camera\":{\"azimuth_deg\":$az}}" >>"$work/small.txt"
done
wait $pending || true
read -r code seconds <"$work/big.txt"
echo "# bench/frame_limit.sh $volume ($method) $(date -u '+%Y-%m-%d %H:%M UTC'), server built at $(git -C "$build" rev-parse --short HEAD 2>/dev/null || echo '?') ($build), $(nproc) cores, load average $(cut -d' ' -f1 /proc/loadavg)"
echo "4096² still: HTTP $code after $seconds s: $(head -c 160 "$work/big.body" | tr -d '\n' | tr -c '[:print:]' '.')"
python3 - "$work/small.txt" <<'PY'
import sys
t = sorted(float(x) for x in open(sys.argv[1]) if x.strip())
if not t:
    print("128² frames of another session meanwhile: none")
else:
    q = lambda f: t[min(len(t) - 1, int(f * len(t)))]
    print(f"128² frames of another session meanwhile: {len(t)}, seconds median {q(0.5):.3f}, "
          f"90% {q(0.9):.3f}, max {t[-1]:.3f}")
PY
