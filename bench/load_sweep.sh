#!/usr/bin/env bash
# The ivie-load sweep behind docs/bench/load.txt: one ivie-server (or, with CLUSTER=N, N servers
# behind nginx via deploy/cluster.sh), then ivie-load at each session count for each volume;
# writes OUT_DIR/<volume>-<pattern>-<n>.json, prints a summary table, draws OUT_DIR/load.png.
#   bench/load_sweep.sh OUT_DIR [VOLUME...]     (default volumes: embryo.nrrd demo)
# Environment: IVIE_BUILD (build), DURATION (10 s), SESSIONS ("1 2 4 8 16 32"), SIZE (512x512),
# PATTERN (orbit), PORT (18080), CLUSTER (0: one server), DATA (../shared/data).
# Depends on: ivie-server, ivie-load, deploy/cluster.sh, python3 (summary), bench/plot_load.py.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:?usage: bench/load_sweep.sh OUT_DIR [VOLUME...]}
shift
volumes=("$@")
((${#volumes[@]})) || volumes=(embryo.nrrd demo)
build=${IVIE_BUILD:-build}
[[ $build = /* ]] || build=$root/$build
port=${PORT:-18080}
data=${DATA:-$root/../shared/data}
mkdir -p "$out"

# ivie-server's socket has SO_REUSEPORT: a second server on a taken port would share its load.
if curl -s -o /dev/null "http://127.0.0.1:$port/healthz"; then
  echo "load_sweep.sh: port $port is in use" >&2
  exit 1
fi
server_pid=""
stop() {
  if [ "${CLUSTER:-0}" != 0 ]; then
    IVIE_BUILD=$build IVIE_CLUSTER_DIR=$out/cluster "$root/deploy/cluster.sh" down
  elif [ -n "$server_pid" ]; then
    kill -TERM "$server_pid" 2>/dev/null || true
    wait "$server_pid" 2>/dev/null || true
  fi
}
trap stop EXIT
if [ "${CLUSTER:-0}" != 0 ]; then
  IVIE_BUILD=$build IVIE_CLUSTER_DIR=$out/cluster IVIE_DATA_ROOT=$data \
    "$root/deploy/cluster.sh" up "$CLUSTER" "$port"
else
  "$build/server/ivie-server" --port "$port" --data-root "$data" --quiet 2>"$out/server.log" &
  server_pid=$!
  for _ in $(seq 1 240); do
    curl -fsS "http://127.0.0.1:$port/healthz" >/dev/null 2>&1 && break
    sleep 0.25
  done
fi
for volume in "${volumes[@]}"; do
  for n in ${SESSIONS:-1 2 4 8 16 32}; do
    "$build/tools/ivie-load" --url "http://127.0.0.1:$port" --sessions "$n" \
      --duration "${DURATION:-10}" --size "${SIZE:-512x512}" --volume "$volume" \
      --pattern "${PATTERN:-orbit}" --json "$out/${volume%%.*}-${PATTERN:-orbit}-$n.json" >/dev/null
  done
done
/usr/bin/python3 - "$out" <<'PY'
import glob, json, sys
rows = [json.load(open(p)) for p in glob.glob(sys.argv[1] + "/*.json")]
rows.sort(key=lambda r: (r["config"]["volume"], r["config"]["pattern"], r["config"]["sessions"]))
print(f"{'volume':12} {'pattern':9} {'N':>3} {'fps/session':>11} {'min':>6} {'max':>6} {'fair':>5} "
      f"{'total':>6} {'p50':>5} {'p95':>5} {'p99':>5} {'scale':>5} {'slices':>6} {'KB':>5} "
      f"{'err':>4} {'hz p50':>6} {'hz max':>6} {'queue':>5}")
for r in rows:
    s = r["sessions"]
    mean = lambda k: sum(x[k] for x in s) / len(s)
    print(f"{r['config']['volume']:12} {r['config']['pattern']:9} {r['config']['sessions']:3d} "
          f"{r['fps_mean']:11.2f} {r['fps_min']:6.2f} {r['fps_max']:6.2f} {r['fairness']:5.2f} "
          f"{r['fps_total']:6.1f} {r['motion']['p50_ms']:5.0f} {r['motion']['p95_ms']:5.0f} "
          f"{r['motion']['p99_ms']:5.0f} {mean('scale'):5.2f} {mean('slices'):6.0f} "
          f"{r['bytes_per_frame'] / 1024:5.1f} {r['errors']:4d} {r['healthz']['p50_ms']:6.0f} "
          f"{r['healthz']['max_ms']:6.0f} {r['render_queue_max']:5.0f}")
PY
/usr/bin/python3 "$root/bench/plot_load.py" "$out/load.png" "$out"/*.json
