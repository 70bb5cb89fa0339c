#!/usr/bin/env bash
# Builds bench/embree/rays.cpp against the system's Embree 3 (Debian: `apt-get install -y
# libembree-dev`). Prints the binary's path on stdout, so callers can run
# `bin=$(bench/embree/build.sh)`.
#
#   bench/embree/build.sh [OUT]   # OUT defaults to $CARGO_TARGET_DIR (or target)/embree/rays_embree
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
out="${1:-${CARGO_TARGET_DIR:-$root/target}/embree/rays_embree}"
if [ ! -f /usr/include/embree3/rtcore.h ]; then
    echo "Embree 3 headers not found: apt-get install -y libembree-dev" >&2
    exit 1
fi
mkdir -p "$(dirname "$out")"
# -march=native like our release build's target (Embree picks its ISA at run time anyway);
# rebuilt only when the source is newer, so the driver's rounds do not recompile.
if [ ! -x "$out" ] || [ "$root/bench/embree/rays.cpp" -nt "$out" ]; then
    "${CXX:-c++}" -std=c++17 -O3 -march=native -Wall -Wextra \
        -o "$out" "$root/bench/embree/rays.cpp" -lembree3 >&2
fi
echo "$out"
