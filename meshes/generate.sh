#!/bin/sh
# Regenerates meshes from the .geo files beside this script.
#
#   meshes/generate.sh               the small committed meshes (N = 4)
#   meshes/generate.sh ladder [DIR]  N = 4, 8, 16, 32 of every .geo into DIR (default
#                                    meshes/ladder/, git-ignored), then check them with
#                                    cargo test --lib ladder_ -- --ignored
#
# The committed meshes were made with gmsh 4.8.4 (Debian 12). The unstructured parts
# (tet_box, mixed_box) depend on the gmsh version; the tests check their exact cell counts.
set -eu
cd "$(dirname "$0")"

version=$(gmsh --version 2>&1)
[ "$version" = "4.8.4" ] || echo "note: gmsh $version, the committed meshes come from 4.8.4" >&2

# mesh GEO N OUT [extra gmsh args]: fails on any gmsh error. (Function variables are global
# in sh, hence the m_ prefix.)
mesh() {
    m_geo=$1 m_n=$2 m_out=$3
    shift 3
    log=$(gmsh -3 "$m_geo" -setnumber N "$m_n" -format msh41 "$@" -o "$m_out" 2>&1) || {
        echo "$log" >&2
        exit 1
    }
    if echo "$log" | grep -q '^Error'; then
        echo "$log" | grep -E '^(Error|Warning)' >&2
        exit 1
    fi
    echo "$m_out"
}

case "${1:-committed}" in
committed)
    mesh hex_box.geo 4 hex_box_4.msh
    mesh hex_box.geo 4 hex_box_4_bin.msh -bin
    mesh tet_box.geo 4 tet_box_4.msh
    mesh distorted_hex_box.geo 4 distorted_hex_box_4.msh
    mesh mixed_box.geo 4 mixed_box_4.msh
    mesh periodic_box.geo 4 periodic_box_4.msh
    mesh periodic_tet_box.geo 4 periodic_tet_box_4.msh
    ;;
ladder)
    dir=${2:-ladder}
    mkdir -p "$dir"
    for geo in hex_box tet_box distorted_hex_box mixed_box periodic_box periodic_tet_box; do
        for n in 4 8 16 32; do
            mesh "$geo.geo" "$n" "$dir/${geo}_$n.msh"
        done
    done
    ;;
*)
    echo "usage: $0 [committed | ladder [DIR]]" >&2
    exit 2
    ;;
esac
