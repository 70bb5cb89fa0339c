#!/usr/bin/env bash
# Ray throughput of our BVH against Embree on the same triangles and rays, one thread each.
#
#   bench/rays_vs_embree.sh [ROUNDS] [REPS] [SPHERE_N]     # defaults 5 10 224 (1M triangles)
#
# Builds `runtime/examples/rays` and `bench/embree/rays.cpp`, dumps the example's workloads
# (cbox and the displaced sphere; camera, bounce, random, shadow rays) to a temporary folder,
# then runs the engines alternately: each round runs, for every set, our example on that set
# and Embree on the same set: Embree 3 per ray and through its stream API, and Embree 4.4 per
# ray when `bench/embree/build4.sh` can fetch it (the engine going first alternates between
# rounds), each keeping the best of REPS repetitions; camera rays also as our beams
# (`camera-beam`) against Embree's packets of eight. The machine is shared and noisy, so the
# ratios come only from these interleaved runs: a slow spell hits both engines of a round
# alike. Per set it prints
# the median Mrays/s of each engine over the rounds, the ratio of the medians and the median
# of the per-round ratios, and both hit percentages (equal hit % shows the engines traced the
# same rays), one table per Embree variant. Then BVH build times of the sphere, one build per
# round each: ours against Embree 3's HIGH and MEDIUM builds. Not part of CI. Needs `apt-get
# install -y libembree-dev` (see bench/README.md); Embree 4 needs pip and cargo. With CAMERA=N
# in the environment the camera sets are N×N rays instead of 256×256 (the example's --camera).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
rounds="${1:-5}"
reps="${2:-10}"
sphere_n="${3:-224}"
camera=()
if [ -n "${CAMERA:-}" ]; then camera=(--camera "$CAMERA"); fi
# Both engines on one core, the same one: per-core throughput, and no migration between
# cores (with different loads from other users) in the middle of a measurement.
cpu="${PIN_CPU:-0}"
if command -v taskset >/dev/null 2>&1 && taskset -c "$cpu" true 2>/dev/null; then
    pin=(taskset -c "$cpu")
else
    echo "warning: taskset unavailable: the engines are not pinned" >&2
    pin=()
fi

cargo build --release -q -p crex-runtime --example rays
target_dir="$(cargo metadata --no-deps --format-version 1 | sed -n 's/.*"target_directory":"\([^"]*\)".*/\1/p')"
crex="$target_dir/release/examples/rays"
embree="$(bench/embree/build.sh "$target_dir/embree/rays_embree")"
# Embree 4.4 (the anchors' version) from package registries, when it can be had (see
# bench/embree/build4.sh); without it the Embree 3 columns alone are printed.
if embree4="$(bench/embree/build4.sh "$target_dir/embree4/rays_embree4")"; then
    :
else
    echo "warning: Embree 4 unavailable, comparing with Embree 3 only" >&2
    embree4=""
fi

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$crex" --dump "$work/dump" "${camera[@]}" "" 1 "$sphere_n" >/dev/null
results="$work/results"
: >"$results"

# Appends "ENGINE NAME MRAYS HIT" for each ray-set line and, when the second argument is
# `builds`, "ENGINE NAME SECONDS" for each build line of an engine's table (both engines print
# the same columns).
collect() {
    awk -v engine="$1" -v builds="${2:-}" '
        $1 ~ /\/build/ { if (builds == "builds") print engine, $1, $2; next }
        NF == 5 && $1 ~ /\// { print engine, $1, $4, $5 }
    ' >>"$results"
}
# Embree prints a build line on every run; only the dedicated build runs' lines are kept, so
# each engine contributes the same number of build samples per round.
run_crex() { "${pin[@]}" "$crex" "${camera[@]}" "$1" "${2:-$reps}" "$sphere_n" | collect crex builds; }
run_embree_set() {
    "${pin[@]}" "$embree" "$work/dump" "$1" --sets "$2" --reps "$reps" | collect embree
    "${pin[@]}" "$embree" "$work/dump" "$1" --sets "$2" --reps "$reps" --stream | collect embree-stream
    if [ -n "$embree4" ]; then
        "${pin[@]}" "$embree4" "$work/dump" "$1" --sets "$2" --reps "$reps" | collect embree4
    fi
    # Camera rays also through Embree's packet API (rtcIntersect8), the counterpart of our
    # beams: its lines are named like our example's `camera-beam` line.
    if [ "$2" = camera ]; then
        "${pin[@]}" "$embree" "$work/dump" "$1" --sets camera --reps "$reps" --packets |
            sed 's#/camera #/camera-beam #' | collect embree-packets
        if [ -n "$embree4" ]; then
            "${pin[@]}" "$embree4" "$work/dump" "$1" --sets camera --reps "$reps" --packets |
                sed 's#/camera #/camera-beam #' | collect embree4-packets
        fi
    fi
}
run_embree_builds() { "${pin[@]}" "$embree" "$work/dump" "$1" --sets "" --quality high,medium | collect embree builds; }

sets=(camera bounce random shadow)
start=$SECONDS
for ((r = 1; r <= rounds; r++)); do
    echo "round $r/$rounds ($((SECONDS - start)) s)" >&2
    for scene in cbox sphere; do
        for set in "${sets[@]}"; do
            # The engine that goes first alternates, so neither always runs on a warmer (or
            # cooler) machine than the other.
            if ((r % 2)); then
                run_crex "$scene/$set"
                run_embree_set "$scene" "$set"
            else
                run_embree_set "$scene" "$set"
                run_crex "$scene/$set"
            fi
        done
    done
    # Build times of the sphere: one build per engine and quality per round (reps 1: Embree's
    # HIGH build takes seconds on one thread, so best-of-3 builds would not fit the budget),
    # the median over rounds as for the rays.
    run_crex sphere/build 1
    run_embree_builds sphere
done

echo
echo "$rounds interleaved rounds, best of $reps per run, sphere-n $sphere_n, camera ${CAMERA:-256}², pinned: ${pin[*]:-no}"
awk -v sets="camera camera-beam bounce random shadow" '
    function median(list,    a, n, i, j, t) {
        n = split(list, a, " ")
        for (i = 2; i <= n; i++) {  # insertion sort: at most a few dozen values
            t = a[i] + 0
            for (j = i - 1; j >= 1 && a[j] + 0 > t; j--) a[j + 1] = a[j]
            a[j + 1] = t
        }
        return n % 2 ? a[(n + 1) / 2] : (a[n / 2] + a[n / 2 + 1]) / 2
    }
    {
        key = $1 SUBSEP $2
        if (NF == 4) {
            vals[key] = vals[key] " " $3
            hit[key] = $4
            # The i-th crex and i-th embree result of a set come from the same round.
            cnt[key]++
            round_val[key, cnt[key]] = $3
        } else {
            vals[key] = vals[key] " " $3
        }
    }
    END {
        ns = split(sets, s, " ")
        np = split("embree embree-stream embree-packets embree4 embree4-packets", peers, " ")
        split("Embree 3 per ray (rtcIntersect1/rtcOccluded1)|Embree 3 stream API (rtcIntersect1M/rtcOccluded1M)|Embree 3 packets of 8 (rtcIntersect8) against our beams|Embree 4.4 per ray|Embree 4.4 packets of 8 (rtcIntersect8) against our beams", titles, "|")
        for (p = 1; p <= np; p++) {
            peer = peers[p]
            printed = 0
            for (sc = 1; sc <= 2; sc++) {
                scene = sc == 1 ? "cbox" : "sphere"
                for (i = 1; i <= ns; i++) {
                    name = scene "/" s[i]
                    c = "crex" SUBSEP name; e = peer SUBSEP name
                    if (!(c in vals) || !(e in vals)) continue
                    if (!printed) {
                        print ""
                        print "against " titles[p] ":"
                        printf "%-16s %12s %12s %8s %8s %8s %8s\n", "set", "crex Mray/s", "peer Mray/s", "ratio", "paired", "crex hit", "peer hit"
                        printed = 1
                    }
                    mc = median(vals[c]); me = median(vals[e])
                    pr = ""
                    n = cnt[c] < cnt[e] ? cnt[c] : cnt[e]
                    for (k = 1; k <= n; k++) pr = pr " " round_val[c, k] / round_val[e, k]
                    printf "%-16s %12.2f %12.2f %7.2fx %7.2fx %8s %8s\n", name, mc, me, mc / me, median(pr), hit[c], hit[e]
                }
            }
        }
        print ""
        printf "%-16s %12s %12s %12s %10s\n", "build (s)", "crex", "embree high", "embree medium", "crex/high"
        c = "crex" SUBSEP "sphere/build"; h = "embree" SUBSEP "sphere/build"; m = "embree" SUBSEP "sphere/build@medium"
        if ((c in vals) && (h in vals))
            printf "%-16s %12.3f %12.3f %12.3f %9.2fx\n", "sphere", median(vals[c]), median(vals[h]), (m in vals) ? median(vals[m]) : 0, median(vals[c]) / median(vals[h])
    }
' "$results"
echo "ratio = median crex / median embree; paired = median over rounds of that round's crex / embree"
echo "total $((SECONDS - start)) s"
