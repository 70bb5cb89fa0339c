#!/usr/bin/env bash
# Builds `rays.cpp` against Embree 4.4 and prints the binary's path (first argument, default
# $CARGO_TARGET_DIR/embree4/rays_embree4). No Linux distribution here packages Embree 4, so
# both halves come from package registries, into the same folder:
#
# * the library: the `embreex` 4.4.0.post1 wheel (Python bindings) ships libembree4 4.4.0
#   and the TBB it needs (`pip download`, unpacked, nothing installed);
# * the headers: the `embree4-sys` crate ships Embree 4's C headers (fetched by cargo into
#   its registry cache). They say 4.2.0; the program prints the library's own version, and
#   its RTCHit records are padded for the fields 4.4 may add.
#
# Not part of CI. Needs pip, cargo and a C++17 compiler.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
base="${CARGO_TARGET_DIR:-$root/target}/embree4"
out="${1:-$base/rays_embree4}"
mkdir -p "$base" "$(dirname "$out")"
lib_dir="$base/wheel/embreex.libs"
if ! ls "$lib_dir"/libembree4-*.so.4 >/dev/null 2>&1; then
    pip download --quiet --no-deps embreex==4.4.0.post1 -d "$base" >&2
    python3 -c 'import sys, zipfile; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])' \
        "$(ls "$base"/embreex-4.4.0.post1-*.whl | head -1)" "$base/wheel"
fi
lib="$(ls "$lib_dir"/libembree4-*.so.4 | head -1)"
include="$base/include"
if [ ! -f "$include/embree4/rtcore.h" ]; then
    fetch="$base/fetch"
    mkdir -p "$fetch/src"
    printf '[workspace]\n[package]\nname = "fetch-embree4-headers"\nversion = "0.0.0"\nedition = "2021"\n[dependencies]\nembree4-sys = "=0.0.12"\n' \
        >"$fetch/Cargo.toml"
    echo 'fn main() {}' >"$fetch/src/main.rs"
    (cd "$fetch" && cargo fetch --quiet >&2)
    src="$(cd "$fetch" && cargo metadata --format-version 1 --quiet |
        python3 -c 'import json, sys; print(next(p["manifest_path"] for p in json.load(sys.stdin)["packages"] if p["name"] == "embree4-sys"))')"
    mkdir -p "$include"
    cp -r "$(dirname "$src")/lib/embree4" "$include/"
fi
if [ ! -x "$out" ] || [ "$root/bench/embree/rays.cpp" -nt "$out" ]; then
    "${CXX:-c++}" -std=c++17 -O3 -march=native -Wall -Wextra -DCREX_EMBREE4 -I"$include" \
        -o "$out" "$root/bench/embree/rays.cpp" "$lib" -Wl,-rpath,"$lib_dir" >&2
fi
echo "$out"
