#!/usr/bin/env python3
"""Times `crex render` under fixed and balanced tiles, and at 1 and 2 threads, side by side.

    cargo build --release -p crex-cli
    python3 bench/tiles_and_threads.py [--crex target/release/crex] [--repeat 5]

Prints a Markdown table of the median wall time of the whole command (loading, the task map,
the render and the PNG) for each row, the repeats going round the rows so that the machine's
load falls on all of them alike: the corridor at 640x480 rendered by the combined renderer
(`TT{M(TTMRSGD)6}`, rays per pixel 1..32 and `{ }` items from the task map, 2 threads) under
four tilings, then every built-in scene at 16 spp at 1 and 2 threads for the thread scaling.
"""

import argparse
import os
import platform
import statistics
import subprocess
import tempfile
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--crex", default="target/release/crex")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "out.png")

        def run(extra):
            start = time.perf_counter()
            subprocess.run([args.crex, "render", "--quiet", "-o", out] + extra, check=True,
                           capture_output=True)
            return time.perf_counter() - start

        corridor = ["--scene", "corridor", "--size", "640x480", "--crex", "TT{M(TTMRSGD)6}",
                    "--importance", "task", "--rpp", "1..32", "--threads", "2"]
        tilings = ["fixed:16", "fixed:64", "balanced:32", "balanced:256"]
        scenes = ["cbox", "cbox-glossy", "cbox-spheres", "corridor", "desk", "tables"]
        times = {k: [] for k in tilings + [f"{s} {n}" for s in scenes for n in ("1", "2")]}
        for _ in range(args.repeat):
            for t in tilings:
                times[t].append(run(corridor + ["--tiles", t]))
            for scene in scenes:
                for n in ("1", "2"):
                    times[f"{scene} {n}"].append(run(["--scene", scene, "--spp", "16", "--threads", n]))
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"Machine: {os.cpu_count()} cores, {platform.system().lower()} {platform.machine()}; "
          f"{args.repeat} repeats, median wall time of the whole command.\n")
    print("| render | tiles | time (s) | against fixed:16 |")
    print("|---|---|---:|---:|")
    for t in tilings:
        print(f"| corridor 640x480, `TT{{M(TTMRSGD)6}}`, task map, `--rpp 1..32`, 2 threads | `{t}` | "
              f"{med[t]:.3f} | {med['fixed:16'] / med[t]:.2f}x |")
    print()
    print("| render (16 spp, the scene's size) | 1 thread (s) | 2 threads (s) | scaling |")
    print("|---|---:|---:|---:|")
    for scene in scenes:
        one, two = med[f"{scene} 1"], med[f"{scene} 2"]
        print(f"| {scene} | {one:.3f} | {two:.3f} | {one / two:.2f}x |")


if __name__ == "__main__":
    main()
