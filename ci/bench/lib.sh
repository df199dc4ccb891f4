# Sourced by the benchmark scripts (ci/bench_*.sh, ci/validate_sessile.sh): their METRIC
# lines are piped through `metrics`, and `bench_record NAME ARGS...` at the end of a
# successful run writes them to ci/bench/results/NAME.json, with the date, the commit and
# the machine, which `meniscus report` renders into docs/results/performance.md.
# BENCH_RECORD=0 runs without writing the file (a trial run).
BENCH_METRICS=$(mktemp)
metrics() { tee -a "$BENCH_METRICS"; }
bench_record() {
  if [ "${BENCH_RECORD:-1}" != 0 ]; then
    python3 ci/bench/record.py "$1" "$0" "$BENCH_METRICS" "${@:2}"
  fi
  rm -f "$BENCH_METRICS"
}
