#!/usr/bin/env bash
# Benchmark (not a test): gravity settling of 10,000 and 50,000 Hertz spheres in a closed
# box, meniscus against LIGGGHTS 3.8.0 (shared/peers/liggghts_settle, Debian's package) in
# the same run, one core each: same contact law (Hertz, tangential history, Coulomb, the
# same damping formula), dt = 1e-5 s, 10,000 steps, skin 0.5 mm, insertion at solid
# fraction 0.30 with |v_i| <= 0.1 m/s, walls of the same material (cases/dem-settle).
# Reports particle-steps/s of the time loop (insertion and output excluded) for both, the
# ratio (target >= 1), and contacts per particle at the end (same physics check).
#
#   ci/bench_dem_settle.sh [N ...]       default: 10000 50000
#   PREDICT=0 also times meniscus with LIGGGHTS' half-step damping velocity.
set -euo pipefail
cd "$(dirname "$0")/.."
source ci/bench/lib.sh
NS=${*:-10000 50000}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
PEERS=${PEERS:-../shared/peers}
command -v liggghts >/dev/null || bash "$PEERS/install/install.sh" >/dev/null
cargo build --release --locked -q

variants=""
for n in $NS; do variants="$variants $n:1"; done
peer_log=${PEER_LOG:-$(mktemp)}
VARIANTS="$variants" bash "$PEERS/liggghts_settle/run.sh" > "$peer_log" 2>&1 || { cat "$peer_log"; exit 1; }
grep '^RESULT' "$peer_log" >&2 || true
grep '^WARN' "$peer_log" >&2 || true

for n in $NS; do
  case_file="cases/dem-settle/settle-$((n / 1000))k.toml"
  [ -f "$case_file" ] || { echo "no $case_file" >&2; exit 1; }
  out=$(mktemp -d)
  target/release/meniscus run "$case_file" --no-fields --out "$out" >/dev/null 2>&1
  extra=""
  if [ "${PREDICT:-1}" = 0 ]; then
    tmpcase="$out/half-step.toml"
    sed 's/^skin = 0.0005$/skin = 0.0005\nvelocity_prediction = false/' "$case_file" > "$tmpcase"
    cp -r "$(dirname "$case_file")"/. "$out/" 2>/dev/null || true
    target/release/meniscus run "$tmpcase" --no-fields --out "$out/hs" >/dev/null 2>&1
    extra="$out/hs/summary.json"
  fi
  lig=$(awk -v n="liggghts_settle_n${n}_np1_particlesteps_per_s" '$1=="METRIC" && $2==n {v=$3} END{print v}' "$peer_log")
  lig_c=$(awk -v n="liggghts_settle_n${n}_np1" '$1=="RESULT" && $2==n {for(i=1;i<=NF;i++) if($i ~ /^end2=/){split($i,a,"="); print a[2]}}' "$peer_log")
  [ -n "$lig" ] || { echo "no LIGGGHTS figure for N=$n in $peer_log" >&2; exit 1; }
  python3 - "$out/summary.json" "$lig" "${lig_c:-nan}" "$n" "$extra" <<'PY' | metrics
import json, sys
s = json.load(open(sys.argv[1]))["metrics"]
lig, lig_c, n = float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
rate = s["particle_steps_per_s"]
print(f"METRIC meniscus_settle_n{n}_particlesteps_per_s {rate:.4g} particle-steps/s "
      f"(dem loop {s['dem_s']:.2f} s, {int(s['steps'])} steps, {int(s['neighbour_rebuilds'])} list rebuilds, "
      f"contacts/particle {2 * s['contacts'] / n:.2f})")
print(f"METRIC liggghts_settle_n{n}_particlesteps_per_s {lig:.4g} particle-steps/s (contacts/particle {lig_c:.2f})")
print(f"METRIC ratio_meniscus_over_liggghts_n{n} {rate / lig:.3f} - (target >= 1)")
if sys.argv[5]:
    h = json.load(open(sys.argv[5]))["metrics"]["particle_steps_per_s"]
    print(f"METRIC meniscus_settle_n{n}_halfstep_particlesteps_per_s {h:.4g} particle-steps/s (ratio {h / lig:.3f})")
PY
  rm -rf "$out"
done
bench_record dem_settle "N=$NS" "PREDICT=${PREDICT:-1}"
