#!/usr/bin/env bash
# Builds the libFuzzer harnesses (tests/fuzz/) with clang-14 and runs each for a bounded time on
# a copy of its seed corpus, so the tree is never written to. Exits non-zero if a harness crashes,
# leaks, times out or breaks an invariant; the inputs that did are kept in the artifact folder.
#
#   tools/run-fuzzers.sh [SECONDS] [HARNESS...]    SECONDS per harness (default 30); all harnesses
#                                                  unless some are named
#   --no-build                                     run what is built, do not configure or build
#
# Environment: CR10_FUZZ_BUILD_DIR (default build-fuzz), CR10_FUZZ_JOBS (build jobs and harnesses
# run at a time, default 2), CR10_FUZZ_ARTIFACTS (default <build dir>/fuzz-artifacts: crashing
# inputs and their logs). Needs tools/bootstrap.sh --fuzz.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=30
build=1
harnesses=()
for arg in "$@"; do
  case "$arg" in
    --no-build) build=0 ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *[!0-9]*) harnesses+=("$arg") ;;
    *) seconds="$arg" ;;
  esac
done
if [ "$seconds" -lt 1 ]; then
  echo "run-fuzzers: SECONDS must be at least 1" >&2
  exit 2
fi

build_dir="${CR10_FUZZ_BUILD_DIR:-build-fuzz}"
artifacts="${CR10_FUZZ_ARTIFACTS:-$build_dir/fuzz-artifacts}"
corpora=tests/fuzz/corpus
if [ "${#harnesses[@]}" -eq 0 ]; then
  for d in "$corpora"/*/; do
    harnesses+=("$(basename "$d")")
  done
fi

t_start=$SECONDS
if [ "$build" -eq 1 ]; then
  # -O1 keeps the harnesses fast and assert() active (no NDEBUG); CR10_SANITIZE puts ASan and
  # UBSan into the libraries the harnesses link as well.
  CC=clang-14 CXX=clang++-14 cmake -S . -B "$build_dir" -DCR10_FUZZ=ON -DCR10_SANITIZE=ON \
    -DCR10_BUILD_TESTS=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
    >/dev/null
  cmake --build "$build_dir" --target "${harnesses[@]}" -j "${CR10_FUZZ_JOBS:-2}"
fi
t_built=$SECONDS

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
mkdir -p "$artifacts"
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"

# One harness: its row of the table in $work/<h>.row, its log kept on failure.
fuzz_one() {
  local h="$1" bin="$build_dir/bin/$1" log="$work/$1.log" rc execs rate seeds grown result
  if [ ! -x "$bin" ] || [ ! -d "$corpora/$h" ]; then
    printf '%-22s %6s %10s %9s %8s %s\n' "$h" - - - - "FAILED (no harness or seed corpus)" \
      >"$work/$h.row"
    return
  fi
  cp -r "$corpora/$h" "$work/$h"
  seeds=$(find "$work/$h" -type f | wc -l)
  rc=0
  "$bin" -max_total_time="$seconds" -timeout=5 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$artifacts/$h-" "$work/$h" >"$log" 2>&1 || rc=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
  grown=$(find "$work/$h" -type f | wc -l)
  result=ok
  if [ "$rc" -ne 0 ]; then
    result="FAILED (exit $rc; input in $artifacts/)"
    cp "$log" "$artifacts/$h.log"
  fi
  printf '%-22s %6s %10s %9s %8s %s\n' "$h" "$rc" "${execs:-?}" "${rate:-?}" "$seeds->$grown" \
    "$result" >"$work/$h.row"
}

# As many harnesses at a time as there are build jobs (each uses one core).
parallel="${CR10_FUZZ_JOBS:-2}"
running=0
for h in "${harnesses[@]}"; do
  if [ "$running" -ge "$parallel" ]; then
    wait -n || true
    running=$((running - 1))
  fi
  fuzz_one "$h" &
  running=$((running + 1))
done
wait

failed=()
printf '%-22s %6s %10s %9s %8s %s\n' harness status execs exec/s corpus result
for h in "${harnesses[@]}"; do
  cat "$work/$h.row"
  if ! grep -q ' ok$' "$work/$h.row"; then
    failed+=("$h")
    if [ -f "$artifacts/$h.log" ]; then
      echo "---- $h: last lines of its log ($artifacts/$h.log) ----"
      tail -n 40 "$artifacts/$h.log"
      echo "----"
    fi
  fi
done

echo "run-fuzzers: build $((t_built - t_start)) s, fuzzing $((SECONDS - t_built)) s" \
     "(${#harnesses[@]} harnesses x ${seconds} s, $parallel at a time)"
if [ "${#failed[@]}" -ne 0 ]; then
  echo "run-fuzzers: FAILED: ${failed[*]}" >&2
  exit 1
fi
echo "run-fuzzers: all ${#harnesses[@]} harnesses ran clean"
