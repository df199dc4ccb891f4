#!/usr/bin/env bash
# Benchmark (not a test): Poisson solve time per unknown, meniscus against a minimal C
# program (ci/bench/poisson_petsc.c) that builds the same FV matrix and right-hand side
# on the same uniform N^3 hexahedral mesh and solves it with the same PETSc and the same
# options. Both time KSPSolve (setup included) from a zero initial guess.
#
#   ci/bench_poisson.sh [N] [REPEATS] [RANKS]     defaults: 64 3 1
# Prints METRIC lines and the ratio meniscus / C (target: <= 1.2).
set -euo pipefail
cd "$(dirname "$0")/.."
source ci/bench/lib.sh
N=${1:-64}
REPEATS=${2:-3}
RANKS=${3:-1}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1

cargo build --release --locked -q
mkdir -p target/bench
mpicc -O2 -o target/bench/poisson_petsc ci/bench/poisson_petsc.c \
  $(pkg-config --cflags --libs PETSc) -lm

OPTS=(-u_ksp_type cg -u_pc_type hypre -u_ksp_rtol 1e-10
  -u_pc_hypre_boomeramg_strong_threshold 0.5 -u_pc_hypre_boomeramg_coarsen_type HMIS
  -u_pc_hypre_boomeramg_interp_type ext+i -u_pc_hypre_boomeramg_P_max 4
  -u_pc_hypre_boomeramg_agg_nl 1 -u_pc_hypre_boomeramg_relax_type_down SOR/Jacobi
  -u_pc_hypre_boomeramg_relax_type_up backward-SOR/Jacobi)
run() { if [ "$RANKS" -gt 1 ]; then mpirun -n "$RANKS" --oversubscribe "$@"; else "$@"; fi; }

# Mesh once (cached), so that meshing is not in any timing.
run target/release/meniscus check cases/poisson-mms/case.toml --param N="$N" >/dev/null

best_m=1e9; best_c=1e9; its_m=0; its_c=0; err_m=0; err_c=0
out=$(mktemp -d)
for r in $(seq "$REPEATS"); do
  run target/release/meniscus run cases/poisson-mms/case.toml --param N="$N" --no-fields \
    --out "$out" -- "${OPTS[@]}" 2>/dev/null
  read -r t its err < <(python3 -c "import json;m=json.load(open('$out/summary.json'))['metrics'];print(m['first_solve_s'],int(m['ksp_iterations']),m['l2_error'])")
  best_m=$(python3 -c "print(min($best_m,$t))"); its_m=$its; err_m=$err
  line=$(run target/bench/poisson_petsc -n "$N" "${OPTS[@]}")
  read -r t its err < <(python3 -c "import json;m=json.loads('$line');print(m['solve_s'],m['iterations'],m['l2_error'])")
  best_c=$(python3 -c "print(min($best_c,$t))"); its_c=$its; err_c=$err
  echo "repeat $r: meniscus ${best_m}s  C ${best_c}s (best so far)" >&2
done
rm -rf "$out"
cells=$((N * N * N))
python3 - <<PY | metrics
m, c, n = $best_m, $best_c, $cells
print(f"METRIC poisson_unknowns {n} -")
print(f"METRIC meniscus_solve_s_per_unknown {m/n:.4e} s  (iterations $its_m, l2_error $err_m)")
print(f"METRIC petsc_c_solve_s_per_unknown {c/n:.4e} s  (iterations $its_c, l2_error $err_c)")
print(f"METRIC ratio_meniscus_over_c {m/c:.3f} -  (target <= 1.2; ranks $RANKS, best of $REPEATS)")
PY
bench_record poisson "N=$N" "repeats=$REPEATS" "ranks=$RANKS"
