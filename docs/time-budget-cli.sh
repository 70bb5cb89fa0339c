#!/usr/bin/env sh
# The whole `crex render --time-budget` command timed from outside (process start to exit:
# loading, map, probe, rounds and the written EXR with its components AOV), per policy and
# budget, interleaved, on the corridor at 320x240 and 2 threads. Prints a markdown table.
# Run from the repository root after `cargo build --release -p crex-cli`.
set -eu
crex=${CREX:-target/release/crex}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
repeats=${1:-3}
echo "| budget (s) | policy | wall (s), each repeat | worst overrun |"
echo "|---|---|---|---|"
for budget in 0.2 0.5 1; do
    for policy in rays components combined; do
        crexp='MT{TRSGD}3'
        [ "$policy" = rays ] && crexp='MT(TRSGD)3'
        walls=""
        worst=-100
        for _ in $(seq "$repeats"); do
            start=$(date +%s.%N)
            rc=0
            "$crex" render --scene corridor --size 320x240 --crex "$crexp" --importance saliency \
                --time-budget "$budget" --policy "$policy" --threads 2 --aov components \
                --quiet -o "$out/out.exr" 2>/dev/null || rc=$?
            end=$(date +%s.%N)
            if [ "$rc" != 0 ]; then
                walls="$walls refused (exit $rc)"
                continue
            fi
            wall=$(echo "$end - $start" | bc -l)
            walls="$walls $(printf '%.3f' "$wall")"
            over=$(echo "($wall / $budget - 1) * 100" | bc -l)
            worst=$(echo "if ($over > $worst) $over else $worst" | bc -l)
        done
        printf '| %s | %s |%s | %+.1f%% |\n' "$budget" "$policy" "$walls" "$worst"
    done
done
