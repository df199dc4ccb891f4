#!/usr/bin/env bash
# Benchmark (not a test): the throughput of the one time loop against the five loops it
# replaced, measured in one run. Builds the binary of revision BASE (default 3bb4a3d,
# the last commit with the separate loops) in a temporary worktree, then runs each case
# with both binaries, alternately, REPS times, and reports the cell-steps per second of
# the time loop (start-up excluded) of each and their ratio (best of the repetitions,
# the least disturbed by the shared machine).
#
#   ci/bench_loop.sh [BASE] [REPS]      defaults: 3bb4a3d 3
#   OLD_BIN=path/to/meniscus ci/bench_loop.sh   uses that binary of BASE instead of building it
# Cases: the damBreak on the interFoam tutorial mesh (cases/dambreak/dambreak_of.toml,
# 0.1 s), the 3D cavity at 64^3 (cases/cavity3d/case.toml, 50 steps) and drag case 5
# (cases/drag/case5.toml, 0.01 s: 50 coupled steps).
set -euo pipefail
cd "$(dirname "$0")/.."
source ci/bench/lib.sh
BASE=${1:-3bb4a3d}
REPS=${2:-3}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
cargo build --release --locked -q
new=target/release/meniscus
work=$(mktemp -d)
trap 'git worktree remove --force "$work/base" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
if [ -n "${OLD_BIN:-}" ]; then
  old=$OLD_BIN   # a binary of BASE built before (saves the build)
else
  git worktree add -q --detach "$work/base" "$BASE"
  (cd "$work/base" && CARGO_TARGET_DIR="$work/target" cargo build --release --locked -q)
  old="$work/target/release/meniscus"
fi

cases=(
  "dambreak cases/dambreak/dambreak_of.toml end_time=0.5:end_time=0.1"
  "cavity3d cases/cavity3d/case.toml end_time=0.5:end_time=0.5"
  "drag5 cases/drag/case5.toml end_time=0.2:end_time=0.01"
)
for entry in "${cases[@]}"; do
  read -r name case edit <<<"$entry"
  from=${edit%%:*}; to=${edit##*:}
  edited="$work/$name.toml"
  sed "s#^${from/=/ = }#${to/=/ = }#; s#\.\./\.\./meshes/#$PWD/meshes/#" "$case" > "$edited"
  # Case-relative files (references, meshes of the .geo) resolve from the case folder.
  cp "$edited" "$(dirname "$case")/.bench_$name.toml"
  edited="$(dirname "$case")/.bench_$name.toml"
  "$new" check "$edited" >/dev/null 2>&1 || true   # mesh once (cached)
  best_old=0; best_new=0
  for r in $(seq "$REPS"); do
    for which in old new; do
      bin=$old; [ "$which" = new ] && bin=$new
      out="$work/$name-$which-$r"
      "$bin" run "$edited" --no-fields --out "$out" >/dev/null 2>&1
      rate=$(python3 -c "import json; print(json.load(open('$out/summary.json'))['metrics']['cell_steps_per_s'])" 2>/dev/null \
        || python3 -c "
import json; s = json.load(open('$out/summary.json')); m = s['metrics']
print(s['cells'] * m['steps'] / m['loop_s'])")
      if [ "$which" = old ]; then best_old=$(python3 -c "print(max($best_old, $rate))"); else best_new=$(python3 -c "print(max($best_new, $rate))"); fi
    done
  done
  rm -f "$edited"
  python3 - <<PY | metrics
o, n = $best_old, $best_new
print(f"METRIC loop_{'$name'}_before {o:.4g} cell-steps/s")
print(f"METRIC loop_{'$name'}_after {n:.4g} cell-steps/s")
print(f"RESULT {'$name'}: one loop / five loops = {n / o:.3f} (best of $REPS each)")
PY
done
bench_record loop "base=$BASE" "reps=$REPS"
