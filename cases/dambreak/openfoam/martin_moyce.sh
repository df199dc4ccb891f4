#!/bin/bash
# The Martin & Moyce column collapse (cases/dambreak/martin_moyce.toml) with OpenFOAM's
# interFoam (Debian package openfoam, v1912), same tank, mesh, fluids, walls and Courant
# limit: the peer beside our front curve.
#   martin_moyce.sh [N]        N cells per column width a (default 16)
# Tank 5a x 2.5a (a = 0.05715 m), one cell thick, (5N x 2.5N) square cells; walls no-slip
# (fixedFluxPressure), top slip, water 1000 kg/m3 / nu 1e-6, air 1 kg/m3 / nu 1.8e-5,
# sigma 0. Schemes and solvers: the interFoam damBreak tutorial's (../shared/peers/of_dambreak),
# maxCo = maxAlphaCo = 0.5. The front (largest x of the cell centres with alpha >= 0.5,
# fieldExtents) is printed as FRONT lines "T Z" with T = t sqrt(2g/a), Z = x/a, then
# RESULT with the cell count, steps and wall time.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
PEER="$HERE/../../../../shared/peers/of_dambreak/case"
[ -d "$PEER" ] || { echo "martin_moyce.sh: $PEER not found (the shared peers folder)" >&2; exit 1; }
command -v interFoam > /dev/null || { echo "martin_moyce.sh: interFoam not found (apt-get install openfoam)" >&2; exit 1; }
N=${1:-16}
export WM_PROJECT_DIR=/usr/share/openfoam OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
WORK="${WORK:-${TMPDIR:-/tmp}/meniscus-of-martin-moyce-N$N}"
rm -rf "$WORK"; mkdir -p "$WORK"; cd "$WORK"
mkdir -p 0 constant system
cp "$PEER/system/fvSchemes" "$PEER/system/fvSolution" system/
# a closed tank: the pressure level is fixed in one cell
sed -i 's/^\(\s*nNonOrthogonalCorrectors.*\)$/\1\n    pRefCell 0;\n    pRefValue 0;/' system/fvSolution
cp "$PEER/constant/g" "$PEER/constant/turbulenceProperties" constant/
A=0.05715
NX=$((5 * N)); NY=$(awk -v n="$N" 'BEGIN{printf "%d", 2.5 * n + 0.5}')
H=$(awk -v a="$A" -v n="$N" 'BEGIN{printf "%.10g", a / n}')
header() { printf 'FoamFile { version 2.0; format ascii; class %s; object %s; }\n' "$1" "$2"; }
{ header dictionary blockMeshDict
  cat <<EOD
scale $A;
vertices ( (0 0 0) (5 0 0) (5 2.5 0) (0 2.5 0) (0 0 $(awk -v n="$N" 'BEGIN{print 1/n}')) (5 0 $(awk -v n="$N" 'BEGIN{print 1/n}')) (5 2.5 $(awk -v n="$N" 'BEGIN{print 1/n}')) (0 2.5 $(awk -v n="$N" 'BEGIN{print 1/n}')) );
blocks ( hex (0 1 2 3 4 5 6 7) ($NX $NY 1) simpleGrading (1 1 1) );
boundary (
  walls { type wall; faces ( (0 4 7 3) (1 2 6 5) (0 1 5 4) ); }
  top { type wall; faces ( (3 7 6 2) ); }
  frontAndBack { type empty; faces ( (0 3 2 1) (4 5 6 7) ); }
);
EOD
} > system/blockMeshDict
{ header dictionary transportProperties
  cat <<EOD
phases (water air);
water { transportModel Newtonian; nu 1e-06; rho 1000; }
air { transportModel Newtonian; nu 1.8e-05; rho 1; }
sigma 0;
EOD
} > constant/transportProperties
{ header volScalarField alpha.water
  echo 'dimensions [0 0 0 0 0 0 0]; internalField uniform 0;'
  echo 'boundaryField { walls { type zeroGradient; } top { type zeroGradient; } frontAndBack { type empty; } }'
} > 0/alpha.water
{ header volScalarField p_rgh
  echo 'dimensions [1 -1 -2 0 0 0 0]; internalField uniform 0;'
  echo 'boundaryField { walls { type fixedFluxPressure; value uniform 0; } top { type fixedFluxPressure; value uniform 0; } frontAndBack { type empty; } }'
} > 0/p_rgh
{ header volVectorField U
  echo 'dimensions [0 1 -1 0 0 0 0]; internalField uniform (0 0 0);'
  echo 'boundaryField { walls { type noSlip; } top { type slip; } frontAndBack { type empty; } }'
} > 0/U
{ header dictionary setFieldsDict
  cat <<EOD
defaultFieldValues ( volScalarFieldValue alpha.water 0 );
regions ( boxToCell { box (0 0 -1) ($A $(awk -v a="$A" 'BEGIN{print 2*a}') 1); fieldValues ( volScalarFieldValue alpha.water 1 ); } );
EOD
} > system/setFieldsDict
{ header dictionary controlDict
  cat <<EOD
application interFoam; startFrom startTime; startTime 0; stopAt endTime; endTime 0.1889;
deltaT 1e-4; writeControl adjustable; writeInterval 0.1889; purgeWrite 0; writeFormat ascii;
writePrecision 6; writeCompression off; timeFormat general; timePrecision 6; runTimeModifiable no;
adjustTimeStep yes; maxCo 0.5; maxAlphaCo 0.5; maxDeltaT 1;
functions { front { type fieldExtents; libs ("libfieldFunctionObjects.so"); fields (alpha.water);
  threshold 0.5; internalField yes; baseLevel 0; writeControl timeStep; writeInterval 1; } }
EOD
} > system/controlDict
blockMesh > log.blockMesh 2>&1
setFields > log.setFields 2>&1
t0=$(date +%s.%N)
interFoam > log.interFoam 2>&1 || { echo "interFoam failed: $WORK/log.interFoam" >&2; exit 1; }
t1=$(date +%s.%N)
cells=$(awk '/nCells:/{print $2; exit}' log.blockMesh)
steps=$(grep -c '^Time = ' log.interFoam)
f=$(find postProcessing -name 'fieldExtents.dat' | head -1)
# fieldExtents rows: time (min x y z) (max x y z) of the internal field, then per patch
awk -v a="$A" '!/^#/ { gsub(/[()]/, " "); printf "FRONT %.6f %.6f\n", $1 * sqrt(2 * 9.81 / a), $5 / a }' "$f"
awk -v c="$cells" -v s="$steps" -v t0="$t0" -v t1="$t1" -v n="$N" 'BEGIN{printf "RESULT of_martin_moyce N=%d cells=%d steps=%d wall_s=%.3f cellsteps_per_s=%.4g\n", n, c, s, t1 - t0, c * s / (t1 - t0)}'
