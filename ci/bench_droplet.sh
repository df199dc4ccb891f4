#!/usr/bin/env bash
# Benchmark and validation (not a test): the static 3D drop against OpenFOAM's interFoam
# (../shared/peers/of_droplet3d, Debian's v1912) in the same run: a water sphere
# R = 0.25 mm in air at the centre of a 1 mm cube of 32^3 hexahedra, sigma = 0.07 N/m,
# no gravity, to 2 ms (cases/droplet/static3d.toml). Reports the spurious currents as a
# capillary number Ca = mu_l max|u| / sigma (the largest after 1 ms, as the peer script
# does), the pressure jump against Laplace's 2 sigma / R = 560 Pa, cell-steps/s and wall
# time of both, and the ratio of the two Ca (target >= 10). interFoam runs at its
# script's fixed 2e-6 s; meniscus at 1e-6 s (2e-6 is above its capillary limit, Eq. 49
# with C_dt = 0.5: 1.5e-6 s, and there the currents grow).
#
#   ci/bench_droplet.sh
set -euo pipefail
cd "$(dirname "$0")/.."
source ci/bench/lib.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
PEERS=${PEERS:-../shared/peers}
command -v interFoam >/dev/null || bash "$PEERS/install/install.sh" >/dev/null
cargo build --release --locked -q
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

target/release/meniscus run cases/droplet/static3d.toml --no-fields --out "$work/m" >/dev/null 2>&1
VARIANTS="1" PEER_WORK="$work/of" bash "$PEERS/of_droplet3d/run.sh" > "$work/of.log" 2>&1 || { cat "$work/of.log"; exit 1; }
grep '^RESULT' "$work/of.log" >&2 || true
grep '^WARN' "$work/of.log" >&2 || true
python3 - "$work" <<'PY' | metrics
import json, sys
work = sys.argv[1]
s = json.load(open(f"{work}/m/summary.json")); m = s["metrics"]
ca = [tuple(map(float, l.split(","))) for l in open(f"{work}/m/capillary.csv") if l[0].isdigit()]
ca_late = max(c for t, c in ca if t > 1e-3)
res = [l for l in open(f"{work}/of.log") if l.startswith("RESULT")][0].split()
kv = dict(w.split("=", 1) for w in res[2:] if "=" in w)
of_ca = float(kv["Ca_late"])
of_rate = float(kv["cells"]) * float(kv["steps"]) / float(kv["loop_s"])
print(f"METRIC meniscus_droplet3d_ca_late {ca_late:.3e} - (max over t > 1 ms; at 2 ms {m['capillary_number']:.3e})")
print(f"METRIC interfoam_droplet3d_ca_late {of_ca:.3e} -")
print(f"METRIC ratio_interfoam_over_meniscus_ca {of_ca / ca_late:.1f} - (target >= 10)")
print(f"METRIC meniscus_droplet3d_pressure_jump {m['pressure_jump']:.2f} Pa (Laplace 560; error {100 * m['pressure_jump_error']:.2f} %)")
print(f"METRIC interfoam_droplet3d_p_range_end {kv['p_range_end']} Pa (max - min of p, Laplace 560)")
print(f"METRIC meniscus_droplet3d_loop_cellsteps_per_s {m['cell_steps_per_s']:.4g} cell-steps/s (steps {int(m['steps'])}, loop {m['loop_s']:.1f} s)")
print(f"METRIC interfoam_droplet3d_loop_cellsteps_per_s {of_rate:.4g} cell-steps/s (steps {kv['steps']}, loop {kv['loop_s']} s)")
PY
bench_record droplet3d
