#!/usr/bin/env bash
# The default test suite (README's test command): unit, verification and CLI tests,
# including 2-rank MPI runs and the ParaView read-back of our XDMF output.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
cargo build --release --locked
cargo test --release --locked -- --test-threads=2
