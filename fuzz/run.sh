#!/usr/bin/env bash
# Runs every libFuzzer target of a build for a while on its seeds (made by make_seeds from the
# shared data) and a corpus kept in the build folder; exits non-zero on the first finding.
# Usage: fuzz/run.sh BUILD-DIR SECONDS [TARGET...]   (targets: scene nrrd tiff raw zarr query)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?usage: fuzz/run.sh BUILD-DIR SECONDS [TARGET...]}
seconds=${2:?seconds}
shift 2
targets=("$@")
((${#targets[@]})) || targets=(scene nrrd tiff raw zarr query)
bin="$build/fuzz"
"$bin/make_seeds" "$bin/seeds"
for t in "${targets[@]}"; do
  mkdir -p "$bin/corpus/$t" "$bin/artifacts"
  log="$bin/artifacts/$t.log"
  dict=()
  [ -f "fuzz/$t.dict" ] && dict=(-dict="fuzz/$t.dict")
  echo "== fuzz_$t: $seconds s"
  # -rss_limit_mb: a load within the targets' 64 MiB budget never needs more. -timeout: no input
  # of a few KB may take 60 s (a 0.04 s TIFF once took 12 s on the loaded 2-core machine at
  # nice 19, so a tighter limit would report the scheduler, not the loader).
  if ! "$bin/fuzz_$t" -max_total_time="$seconds" -print_final_stats=1 -timeout=60 \
    -rss_limit_mb=2048 "${dict[@]}" -artifact_prefix="$bin/artifacts/$t-" "$bin/corpus/$t" \
    "$bin/seeds/$t" >"$log" 2>&1; then
    tail -n 80 "$log"
    echo "fuzz_$t: FAILED (the input is in $bin/artifacts/)" >&2
    exit 1
  fi
  grep -E "^#[0-9]+[[:space:]]+DONE|stat::number_of_executed_units|stat::peak_rss_mb" "$log"
done
