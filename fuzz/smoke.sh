#!/usr/bin/env bash
# smoke.sh FUZZER SEEDS [SECONDS]: runs FUZZER from a copy of its seed corpus, deterministically
# (a fixed seed and a fixed number of runs, capped at SECONDS, default 25), so that CI repeats
# the same inputs every time: a regression check, not a search (docs/fuzzing.md has campaigns).
# Fails on any crash, sanitizer report, timeout or out-of-memory finding, and keeps the input in
# the folder it was started from (ctest: the build's fuzz/ folder), or in $FUZZ_KEEP.
set -u
fuzzer=$1 seeds=$2 secs=${3:-25}
keep=${FUZZ_KEEP:-$PWD}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir "$work/corpus"
[[ -d $seeds ]] && cp -r "$seeds/." "$work/corpus/"
cd "$work" || exit 1
VOXRIG_LIBRARY_STDERR=1 ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:allocator_may_return_null=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  "$fuzzer" -seed=1 -runs=20000 -max_total_time="$secs" -use_value_profile=1 -timeout=10 -rss_limit_mb=2048 -max_len=1048576 -print_final_stats=1 corpus \
  >log.txt 2>&1
rc=$?
if [[ $rc -ne 0 ]]; then
  tail -n 40 log.txt
  found=0
  for f in crash-* timeout-* oom-* slow-unit-*; do
    [[ -e $f ]] || continue
    cp "$f" "$keep/$(basename "$fuzzer")-$f" && found=1
    echo "input kept: $keep/$(basename "$fuzzer")-$f" >&2
  done
  [[ $found == 1 ]] || echo "no input was saved (the fault came before or after any input)" >&2
  echo "FAIL: $(basename "$fuzzer") found a fault (exit $rc)" >&2
  exit 1
fi
grep -E '^stat::number_of_executed_units|^stat::new_units_added' log.txt
echo "$(basename "$fuzzer"): no findings in ${secs} s"
