#!/usr/bin/env bash
# Time to equal error against Mitsuba 3 with its default sampler and its stratified ones.
#
#   bench/samplers.sh SCENE TARGET_RMSE [OUT] [ROUNDS]
#
# SCENE is a built-in scene name or a scene description (.json) with a Mitsuba reference in
# its folder; TARGET_RMSE the error both renderers are timed to (log-log interpolation between
# the two sample counts that bracket it, `crex bench --target-rmse`). Each round renders the
# scene with Mitsuba's `independent` (its default), `multijitter` and `ldsampler` samplers
# (`bench/mitsuba_render.py`, median of 3 renders per count after a warm-up render that
# compiles the kernels; the timed renders use other seeds, which drjit 1.5 keeps opaque, so no
# kernel is compiled while timing) and then runs one `crex bench` that reads the three as
# peers and renders our `(DGSTRM)*` (median of 3), all at 256×256 on all cores, one after the
# other on the same machine. ldsampler renders powers of four (32 asks become 64); each row
# records the count rendered. Prints each round's time-to-target lines; the rows, CSV and plot
# are in OUT/roundN/bench. Not part of CI; needs `pip install mitsuba==3.9.1` (see
# bench/README.md) and a release build of the CLI (CREX=path/to/crex to use another).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
scene="${1:?usage: bench/samplers.sh SCENE TARGET_RMSE [OUT] [ROUNDS]}"
target="${2:?usage: bench/samplers.sh SCENE TARGET_RMSE [OUT] [ROUNDS]}"
name="$(basename "$scene" .json)"
out="${3:-$root/target/samplers-$name}"
rounds="${4:-1}"
crex="${CREX:-$root/target/release/crex}"
[ -x "$crex" ] || (cd "$root" && cargo build --release --locked -p crex-cli)
ours="${SPP_OURS:-8,16,32,64,128}"
declare -A spps=(
    [independent]="${SPP_INDEPENDENT:-16,32,64,128,256}"
    [multijitter]="${SPP_MULTIJITTER:-8,16,32,64,128}"
    [ldsampler]="${SPP_LDSAMPLER:-4,16,64,256}"
)
for round in $(seq 1 "$rounds"); do
    dir="$out/round$round"
    mkdir -p "$dir"
    peers=()
    for sampler in independent multijitter ldsampler; do
        python3 "$root/bench/mitsuba_render.py" --scene "$scene" --sampler "$sampler" \
            --name "mitsuba-$sampler" --spp "${spps[$sampler]}" --repeat 3 \
            --out "$dir/mitsuba-$sampler" > "$dir/mitsuba-$sampler.log"
        peers+=(--peer "mitsuba-$sampler=$dir/mitsuba-$sampler")
    done
    "$crex" bench --scene "$scene" --crex '(DGSTRM)*' --spp-list "$ours" --repeat 3 \
        "${peers[@]}" --target-rmse "$target" --out "$dir/bench" | tee "$dir/bench.txt"
done
