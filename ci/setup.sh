#!/usr/bin/env bash
# Installs everything meniscus needs on a fresh Debian 12 machine. Idempotent:
# a second run only checks that the packages are there.
set -euo pipefail

pkgs=(
  libpetsc-real3.18-dev   # PETSc 3.18, real double, with hypre, PT-Scotch, MUMPS
  libclang-dev            # bindgen
  libopenmpi-dev openmpi-bin
  libhdf5-openmpi-dev hdf5-tools
  pkg-config
  gmsh                    # meshes/*.geo -> .msh
  paraview python3-paraview  # pvpython: the output test reads our XDMF with ParaView
  fonts-dejavu-core       # the font of study.png labels
)

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "ci/setup.sh: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -o DPkg::Lock::Timeout=600
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends \
    -o DPkg::Lock::Timeout=600 "${missing[@]}"
else
  echo "ci/setup.sh: all Debian packages present"
fi

if ! command -v cargo >/dev/null 2>&1; then
  echo "ci/setup.sh: cargo not found; install the Rust toolchain (rustup) first" >&2
  exit 1
fi
rustup component add rustfmt clippy >/dev/null 2>&1 || true
