#!/usr/bin/env bash
# Benchmark (not a test): the 3D lid-driven cavity at 64^3, meniscus against OpenFOAM's
# icoFoam (shared/peers/of_cavity3d, Debian's OpenFOAM v1912) in the same run: same hex
# mesh size, Re 100, Courant 0.64, 50 steps, PISO with 2 correctors, Euler, central
# convection. Reports cell-steps/s (time loop, start-up excluded) for both, the ratio, and
# the share of time in the pressure solve.
#
#   ci/bench_cavity3d.sh [RANKS] [N]      defaults: 1 64
# Tolerances: OpenFOAM p 1e-6 absolute (relTol 0.05 on the first corrector), U 1e-5;
# meniscus p rtol 1e-6 on both correctors, U rtol 1e-5 (cases/cavity3d/case.toml).
set -euo pipefail
cd "$(dirname "$0")/.."
source ci/bench/lib.sh
RANKS=${1:-1}
N=${2:-64}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
PEERS=${PEERS:-../shared/peers}
command -v icoFoam >/dev/null || bash "$PEERS/install/install.sh" >/dev/null
cargo build --release --locked -q

run() { if [ "$RANKS" -gt 1 ]; then mpirun -n "$RANKS" --oversubscribe "$@"; else "$@"; fi; }
run target/release/meniscus check cases/cavity3d/case.toml --param N="$N" >/dev/null  # mesh once
out=$(mktemp -d)
run target/release/meniscus run cases/cavity3d/case.toml --param N="$N" --out "$out" >/dev/null 2>&1
read -r m_rate m_pfrac m_pits m_cells < <(python3 -c "
import json; s = json.load(open('$out/summary.json')); m = s['metrics']
print(m['cell_steps_per_s'], m['p_solve_s'] / m['loop_s'], m['p_iterations_per_solve'], s['cells'])")
rm -rf "$out"

peer_log=${PEER_LOG:-$(mktemp)}
VARIANTS="PCG:$RANKS GAMG:$RANKS" bash "$PEERS/of_cavity3d/run.sh" > "$peer_log" 2>&1 || { cat "$peer_log"; exit 1; }
metric() { awk -v n="$1" '$1=="METRIC" && $2==n {v=$3} END{print v}' "$peer_log"; }
of_pcg=$(metric "of_cavity3d_PCG_np${RANKS}_loop_cellsteps_per_s")
of_gamg=$(metric "of_cavity3d_GAMG_np${RANKS}_loop_cellsteps_per_s")
[ -n "$of_pcg" ] && [ -n "$of_gamg" ] || { echo "no OpenFOAM figures in $peer_log" >&2; exit 1; }
grep '^RESULT' "$peer_log" >&2 || true
grep '^WARN' "$peer_log" >&2 || true
python3 - <<PY | metrics
m, pcg, gamg = $m_rate, $of_pcg, $of_gamg
print(f"METRIC meniscus_cavity3d_loop_cellsteps_per_s {m:.4g} cell-steps/s (cells $m_cells, ranks $RANKS, p share {float($m_pfrac):.2f}, p its {float($m_pits):.1f})")
print(f"METRIC icofoam_pcg_loop_cellsteps_per_s {pcg:.4g} cell-steps/s")
print(f"METRIC icofoam_gamg_loop_cellsteps_per_s {gamg:.4g} cell-steps/s")
print(f"METRIC ratio_meniscus_over_icofoam_gamg {m/gamg:.3f} - (target >= 1)")
print(f"METRIC ratio_meniscus_over_icofoam_pcg {m/pcg:.3f} - (target >= 1)")
PY
bench_record cavity3d "ranks=$RANKS" "N=$N"
