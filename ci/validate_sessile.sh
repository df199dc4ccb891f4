#!/usr/bin/env bash
# Validation (not a test): sessile drops relaxing to 30, 60, 90 and 120 degrees
# (cases/droplet/sessile2d.toml with the angle edited), equilibrium cap height and contact
# half-width against the circular cap of the same area (tolerance 2 %), with the run time
# of each; then the 3D quarter drop at 60 degrees (cases/droplet/sessile3d.toml, N3 cells
# across the 1.6 box) against the spherical cap. N (cells per initial radius in the slab)
# defaults to 16, N3 to 28.
#
#   ci/validate_sessile.sh [N [N3]]
set -euo pipefail
cd "$(dirname "$0")/.."
source ci/bench/lib.sh
N=${1:-16}
N3=${2:-28}
cargo build --release --locked -q
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
report() {
  python3 - "$1" "$2" <<'PY' | metrics
import json, sys
s = json.load(open(sys.argv[1])); m = s["metrics"]; name = sys.argv[2]
print(f"METRIC {name}_height {m['sessile_height']:.5f} - (cap {m['sessile_height_exact']:.5f}; error {100 * m['sessile_height_error']:.2f} %)")
print(f"METRIC {name}_radius {m['sessile_radius']:.5f} - (cap {m['sessile_radius_exact']:.5f}; error {100 * m['sessile_radius_error']:.2f} %)")
print(f"METRIC {name}_pass {int(m['sessile_pass'])} - (tolerance 2 %; {int(m['steps'])} steps, {m['loop_s']:.1f} s, {m['cell_steps_per_s']:.3g} cell-steps/s; Ca at the end {m['capillary_number']:.2e})")
PY
}
for a in 30 60 90 120; do
  sed -e "s#\.\./\.\./meshes/#$PWD/meshes/#" \
      -e "s/contact_angle = 60.0/contact_angle = $a.0/" \
      -e "s/^angle = 60.0/angle = $a.0/" cases/droplet/sessile2d.toml > "$work/s$a.toml"
  target/release/meniscus run "$work/s$a.toml" --param "N=$N" --no-fields --out "$work/o$a" > "$work/o$a.log" 2>&1 \
    || { tail -5 "$work/o$a.log"; exit 1; }
  report "$work/o$a/summary.json" "sessile${a}_N$N"
done
sed -e "s#\.\./\.\./meshes/#$PWD/meshes/#" cases/droplet/sessile3d.toml > "$work/s3d.toml"
target/release/meniscus run "$work/s3d.toml" --param "N=$N3" --no-fields --out "$work/o3d" > "$work/o3d.log" 2>&1 \
  || { tail -5 "$work/o3d.log"; exit 1; }
report "$work/o3d/summary.json" "sessile3d60_N$N3"
bench_record sessile "N=$N" "N3=$N3"
