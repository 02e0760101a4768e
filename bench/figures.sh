#!/usr/bin/env bash
# Reruns every figure of the README's "Measured" table and rewrites its docs/bench/*.txt, each
# under a header with the date, the commit, the machine and the command (issue 19, item 6). A
# figure this script does not reproduce does not go in the README.
#   bench/figures.sh [BUILD]    (default: build; the benchmarks built there)
# Environment: ONLY (a space-separated subset of: target server window filters levels), DATA, PYTHON
# (default Debian's /usr/bin/python3, where deploy/install-deps.sh puts python3-scipy).
# Depends on: the bench/ programs, python3 (scipy_compare.py needs python3-scipy; its figures
# are skipped without it), git.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-build}
[[ $build = /* ]] || build=$root/$build
out=$root/docs/bench
only=${ONLY:-target server window filters levels}
python=${PYTHON:-$(command -v /usr/bin/python3 || command -v python3)}
commit=$(git -C "$root" rev-parse --short HEAD)$(git -C "$root" diff --quiet || echo "+changes")
cpu=$(sed -n 's/^model name\s*: //p' /proc/cpuinfo | head -1)
machine="$(nproc) cores, $cpu, $(free -g | awk '/^Mem:/ {print $2}') GiB"

# run NAME COMMAND...: COMMAND's output (stdout and stderr) into docs/bench/NAME.txt, headed.
run() {
  local name=$1
  shift
  [[ " $only " == *" $name "* ]] || return 0
  echo "bench/figures.sh: $name: $*" >&2
  {
    echo "# $name: $* (bench/figures.sh)"
    echo "# $(date -u '+%Y-%m-%d %H:%M') UTC, commit $commit, $machine"
    "$@" 2>&1
  } >"$out/$name.txt.new"
  mv "$out/$name.txt.new" "$out/$name.txt"
}

cd "$root"
# Stills to the error target against the oracle, per scene, method and target (30/40/50 dB).
run target "$build/bench/bench_target" --reps 3 --csv "$out/target.csv"
# Its chart: time against error per scene, the oracle's rungs and front, the targets' stills.
[[ " $only " != *" target "* ]] || "$python" bench/plot_target.py "$out/target.csv" "$out/target.svg"
# One session over HTTP at 512²: motion and still frames, split into their parts.
run server "$build/bench/bench_server" 20
# The browser's window sizes (1280x800 and 512x512): drags then a release, as the client sends.
run window "$build/bench/bench_server" --window
filters() {
  local json
  json=$(mktemp)
  "$build/bench/bench_filters" --benchmark_out="$json" --benchmark_out_format=json
  if "$python" -c 'import scipy' 2>/dev/null; then
    "$python" bench/scipy_compare.py --json "$json"
  else
    echo "# python3-scipy is not installed: no scipy.ndimage comparison"
  fi
  rm -f "$json"
}
run filters filters
# A generated 1024^3 two-channel pyramid (4 GiB at level 0, made once in /tmp) on a 512 MiB budget.
run levels "$build/bench/bench_levels" --size 1024 --budget 512
