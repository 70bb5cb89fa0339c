#!/usr/bin/env sh
# Regenerates the selective speed-up tables of docs/selective.md (the seed paper's Table 4:
# gold against selective component-based rendering), one `crex bench` per scene and
# importance source. Gold is the same crex with `{ }` as `( )` (importance 1 everywhere);
# the reference is the gold crex converged at 1024 spp (cached under target/selective/cache).
# Takes about 15 minutes on 2 cores. Run from the repository root.
set -eu
cargo build --release -p crex-cli
crex=target/release/crex
out=target/selective
mkdir -p "$out"
run() { # name scene importance gold crex...
    name=$1 scene=$2 importance=$3 gold=$4
    shift 4
    set -- $(for c in "$@"; do printf -- "--crex %s " "$c"; done)
    "$crex" bench --scene "$scene" --gold "$gold" "$@" --importance "$importance" \
        --spp-list 4,16,64 --repeat 3 --reference-spp 1024 --cache "$out/cache" \
        --table "docs/selective-$name.md" --out "$out/$name" --quiet
}
run512() { # name scene gold crex: saliency, 1 spp, 512×512
    "$crex" bench --scene "$2" --size 512x512 --gold "$3" --crex "$4" --importance saliency \
        --spp-list 1 --repeat 5 --reference-spp 1024 --cache "$out/cache" \
        --table "docs/selective-$1.md" --out "$out/$1" --quiet
}
# `sh docs/selective.sh [paper|two-tier|deep|table4]` runs one group of tables (default: all).
group=${1:-all}
want() { [ "$group" = all ] || [ "$group" = "$1" ]; }
want paper && {
run corridor-task corridor task 'TT(TTMRSGD)2' 'TT{TTMRSGD}2' 'T{RSGM}'
run corridor-saliency corridor saliency 'TT(TTMRSGD)2' 'TT{TTMRSGD}2' 'T{RSGM}'
run cbox-spheres-saliency cbox-spheres saliency 'TTM(RSGDTTRSG)' 'TTM{RSGDTTRSG}' 'T{RSGM}'
}
want two-tier && {
# Two tiers: `{ X Y }` runs X for importance > 0 and Y for importance > 1/2, so every
# attended pixel (importance >= 0.5, bar exactly 0.5) gets the gold crex's full work.
run corridor-task-two-tier corridor task 'TT(M(TTMRSGD)2)' 'TT{M(TTMRSGD)2}'
run corridor-saliency-two-tier corridor saliency 'TT(M(TTMRSGD)2)' 'TT{M(TTMRSGD)2}'
run cbox-spheres-saliency-two-tier cbox-spheres saliency 'TTM(RSGDTTRSG)' 'TTM{R(SGDTTRSG)}'
}
want deep && {
# The same with a deeper gold (six passes of the group: close to the scene's full depth), where
# the pre-selective part is a smaller share of gold's work.
run corridor-task-two-tier-deep corridor task 'TT(M(TTMRSGD)6)' 'TT{M(TTMRSGD)6}'
run corridor-saliency-two-tier-deep corridor saliency 'TT(M(TTMRSGD)6)' 'TT{M(TTMRSGD)6}'
}
want table4 && {
# The paper's own Table 4 settings: saliency maps, one ray per pixel, 512×512; the corridor
# with its crex, and cbox-spheres as the stand-in for the Desk with the Desk's crex.
run512 corridor-saliency-table4 corridor 'TT(TTMRSGD)2' 'TT{TTMRSGD}2'
run512 cbox-spheres-saliency-table4 cbox-spheres 'TTM(RSGDTTRSG)' 'TTM{RSGDTTRSG}'
# The stand-ins for the paper's Desk and Tables scenes, with the Desk's crex.
run512 desk-saliency-table4 desk 'TTM(RSGDTTRSG)' 'TTM{RSGDTTRSG}'
run512 tables-saliency-table4 tables 'TTM(RSGDTTRSG)' 'TTM{RSGDTTRSG}'
}
true
