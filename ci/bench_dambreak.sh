#!/usr/bin/env bash
# Benchmark and validation (not a test): the dam break against OpenFOAM's interFoam
# (Debian's v1912) in the same run.
#  1. Throughput: interFoam's damBreak tutorial (../shared/peers/of_dambreak, to 0.5 s) and
#     cases/dambreak/dambreak_of.toml on the same mesh (meshes/dambreak_of.geo, R = 1: the
#     tutorial's 2268 cells, R = 2: its "fine" 9072) and end time: loop cell-steps/s
#     (start-up excluded), steps, and the ratio (target >= 1 on one core); both with the
#     tutorial's sigma = 0.07 N/m. The time to solution is printed too (meniscus takes
#     more steps: its capillary step limit, Eq. 49, binds now and then).
#  2. Accuracy: the Martin & Moyce column (cases/dambreak/martin_moyce.toml) and the same
#     tank, mesh and fluids in interFoam (cases/dambreak/openfoam/martin_moyce.sh): the
#     front against Martin & Moyce's Table 2, raw and after one fitted shift of the time
#     origin, for both codes, with cost.
#
#   ci/bench_dambreak.sh [N]     N: cells per column width of the Martin & Moyce runs (16)
set -euo pipefail
cd "$(dirname "$0")/.."
source ci/bench/lib.sh
N=${1:-16}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
PEERS=${PEERS:-../shared/peers}
command -v interFoam >/dev/null || bash "$PEERS/install/install.sh" >/dev/null
cargo build --release --locked -q
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# --- 1. throughput on the tutorial's meshes ---
for r in 1 2; do
  target/release/meniscus run cases/dambreak/dambreak_of.toml --param R=$r --out "$work/db$r" >/dev/null 2>&1
done
VARIANTS="coarse:1 fine:1" PEER_WORK="$work/of" bash "$PEERS/of_dambreak/run.sh" > "$work/of.log" 2>&1 || { cat "$work/of.log"; exit 1; }
grep '^RESULT' "$work/of.log" >&2 || true
grep '^WARN' "$work/of.log" >&2 || true
metric() { awk -v n="$1" '$1=="METRIC" && $2==n {v=$3} END{print v}' "$work/of.log"; }
steps() { awk -v n="$1" '$1=="RESULT" && $2==n {for(i=3;i<=NF;i++) if ($i ~ /^steps=/) {sub("steps=","",$i); print $i}}' "$work/of.log"; }
of1=$(metric of_dambreak_coarse_np1_loop_cellsteps_per_s); of2=$(metric of_dambreak_fine_np1_loop_cellsteps_per_s)
s1=$(steps of_dambreak_coarse_np1); s2=$(steps of_dambreak_fine_np1)
[ -n "$of1" ] && [ -n "$of2" ] || { echo "no OpenFOAM figures in $work/of.log" >&2; exit 1; }

# --- 2. the Martin & Moyce front, both codes on one mesh ---
target/release/meniscus run cases/dambreak/martin_moyce.toml --param N="$N" --out "$work/mm" >/dev/null 2>&1
WORK="$work/ofmm" bash cases/dambreak/openfoam/martin_moyce.sh "$N" > "$work/ofmm.log" 2>&1 || { cat "$work/ofmm.log"; exit 1; }

python3 - "$work" "$of1" "$of2" "$s1" "$s2" <<'PY' | metrics
import json, sys, tomllib
work, of1, of2, s1, s2 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
for r, of, so, name in ((1, of1, s1, "coarse"), (2, of2, s2, "fine")):
    s = json.load(open(f"{work}/db{r}/summary.json")); m = s["metrics"]
    print(f"METRIC meniscus_dambreak_{name}_loop_cellsteps_per_s {m['cell_steps_per_s']:.4g} cell-steps/s "
          f"(cells {s['cells']}, steps {int(m['steps'])}; interFoam steps {so})")
    print(f"METRIC interfoam_dambreak_{name}_loop_cellsteps_per_s {of:.4g} cell-steps/s")
    print(f"METRIC ratio_meniscus_over_interfoam_dambreak_{name} {m['cell_steps_per_s'] / of:.3f} - (target >= 1)")
    t_m, t_o = s["cells"] * m["steps"] / m["cell_steps_per_s"], s["cells"] * so / of
    print(f"METRIC dambreak_{name}_loop_time_meniscus_over_interfoam {t_m / t_o:.3f} - ({t_m:.2f} s vs {t_o:.2f} s)")

case = tomllib.load(open("cases/dambreak/martin_moyce.toml", "rb"))["free_surface"]["front"]
T, Z = case["reference_time"], case["reference_position"]
def interp(curve, t):
    for (t0, z0), (t1, z1) in zip(curve, curve[1:]):
        if t0 <= t <= t1:
            return z0 + (z1 - z0) * (t - t0) / (t1 - t0) if t1 > t0 else z1
    return None
def deviation(curve, shift):
    d = [interp(curve, t - shift) for t in T]
    if any(x is None for x in d):
        return None
    e = [x - z for x, z in zip(d, Z)]
    return (sum(v * v for v in e) / len(e)) ** 0.5, max(abs(v) for v in e)
def fit(curve):
    raw = deviation(curve, 0.0)
    best = min(((s / 1000, deviation(curve, s / 1000)) for s in range(-1000, 1001)
                if deviation(curve, s / 1000) is not None), key=lambda p: p[1][0])
    return raw, best
ours = []
for line in open(f"{work}/mm/front.csv"):
    if line[0].isdigit() or line[0] == "-":
        t, x, tt, z = map(float, line.split(","))
        ours.append((tt, z))
peer = [tuple(map(float, l.split()[1:3])) for l in open(f"{work}/ofmm.log") if l.startswith("FRONT")]
res = [l for l in open(f"{work}/ofmm.log") if l.startswith("RESULT")][0].split()
of_rate = float([w for w in res if w.startswith("cellsteps_per_s=")][0].split("=")[1])
m = json.load(open(f"{work}/mm/summary.json"))["metrics"]
for name, curve in (("meniscus", ours), ("interfoam", peer)):
    (rms, mx), (shift, (srms, smx)) = fit(curve)
    print(f"METRIC {name}_martin_moyce_front_rms {rms:.4f} a (max {mx:.3f} a; raw, against Table 2)")
    print(f"METRIC {name}_martin_moyce_front_shifted_rms {srms:.4f} a (max {smx:.3f} a; time origin shifted by {shift:+.3f}; tolerance 0.1 a)")
# the two codes' curves against each other at the reference times
dz = [interp(ours, t) - interp(peer, t) for t in T]
print(f"METRIC meniscus_vs_interfoam_martin_moyce_front_rms {(sum(v * v for v in dz) / len(dz)) ** 0.5:.4f} a")
print(f"METRIC meniscus_martin_moyce_loop_cellsteps_per_s {m['cell_steps_per_s']:.4g} cell-steps/s (steps {int(m['steps'])}, loop {m['loop_s']:.2f} s)")
print(f"METRIC interfoam_martin_moyce_cellsteps_per_s {of_rate:.4g} cell-steps/s (wall, start-up included)")
PY
bench_record dambreak "N=$N"
