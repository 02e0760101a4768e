#!/usr/bin/env bash
# CI's sanitizer stages (docs/fuzzing.md), each failing on the first report:
#   deploy/sanitize.sh asan [build-dir]  clang ASan+UBSan build of everything with the libFuzzer
#                                        targets (IVIE_FUZZ=ON), the whole ctest suite, then 30 s
#                                        of every fuzz target (FUZZ_SECONDS to change it); the
#                                        browser test runs only in the Release stage
#   deploy/sanitize.sh tsan [build-dir]  GCC ThreadSanitizer build of the server tests, run by ctest
#                                        (those that assert wall-clock bounds left to the Release
#                                        stage)
set -euo pipefail
cd "$(dirname "$0")/.."
stage=${1:?usage: deploy/sanitize.sh asan|tsan [build-dir]}
jobs=$(nproc)
launcher=()
if command -v ccache >/dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
supp="$PWD/deploy/sanitizers"
# Reports abort the process (a failed test), with stacks; leaks are checked (suppressions: only
# what Mesa's and the system libraries' own allocations leave at exit).
export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$supp/tsan.supp"

case "$stage" in
  asan)
    build=${2:-build-asan}
    CC=clang CXX=clang++ cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DIVIE_FUZZ=ON \
      -DIVIE_BUILD_BENCH=OFF "${launcher[@]}"
    cmake --build "$build" -j"$jobs"
    # The suite without leak checks: Mesa's llvmpipe leaves allocations at exit from its JIT code
    # and dlopened drivers ("<unknown module>" in the report), which no suppression can name, so
    # every GL test (and every program that makes a context) would fail on them. Memory errors
    # and undefined behaviour still abort. The fuzz targets (no GL) keep leak checks on.
    # The browser test (label browser) is left to the Release stage: it checks the page, and an
    # instrumented, slower server makes its 30 s frame waits a timing lottery on 2 cores.
    ASAN_OPTIONS="${ASAN_OPTIONS/detect_leaks=1/detect_leaks=0}" \
      ctest --test-dir "$build" --output-on-failure -j"$jobs" -LE browser
    ./fuzz/run.sh "$build" "${FUZZ_SECONDS:-30}"
    ;;
  tsan)
    build=${2:-build-tsan}
    cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DIVIE_SANITIZE=thread \
      -DIVIE_BUILD_BENCH=OFF "${launcher[@]}"
    # Only what tests/server needs (its folder's Makefile builds its targets and their libraries).
    make -C "$build/tests/server" -j"$jobs" --no-print-directory
    # Tests that assert wall-clock bounds (healthz within 1 s under slow clients, motion frames
    # within their budget, a frame stopped by --max-frame-ms in time, bursts of connects, the
    # 1229-case corpus's per-case deadlines) stay in the Release stage: TSan slows every memory
    # access 5-15x, so their bounds would measure the sanitizer. Everything else runs, and any
    # race report aborts its test.
    timing='^(Hardening\.TricklingClients|Hardening\.HopelessReferenceFrames|ServerRender\.Slices2dMotion'
    timing+='|ServerRender\.MotionAfterAChainEdit|ServerRender\.AReferenceFrameOverTheLimit'
    timing+='|ServerRender\.AShearWarpFrameOverTheLimit|RawHttp\.ABurstOf|SlowClients\.|BadInputCorpus)'
    ctest --test-dir "$build/tests/server" --output-on-failure -j"$jobs" -E "$timing"
    ;;
  *)
    echo "deploy/sanitize.sh: unknown stage '$stage' (asan or tsan)" >&2
    exit 2
    ;;
esac
