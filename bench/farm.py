#!/usr/bin/env python3
"""The farm of `crex render --mpi` measured on this machine and simulated on more processors.

    cargo build --release -p crex-cli --features mpi
    cargo build --release -p crex-runtime --example farm_sim
    python3 bench/farm.py [--repeat 3] [--out docs/farm-results.md]

For each scene of the seed paper's Table 5 (cbox, tables, corridor; the rays-per-pixel
selective renderer: `--importance saliency --rpp 1..64`, gold: `--spp 64`), the repeats going
round the rows so that the machine's load falls on all of them alike, the median wall time of
the whole command (MPI start-up, loading, the snapshot and map, the render, the file):

* gold and selective on one process at 1 thread, selective at 2 threads (thread scaling);
* under `mpirun`: 1 rank (the master renders alone, 2 threads), 2 ranks (1 worker of 2
  threads), 2 ranks with `--threads 1 --master-threads 1` (the master renders on one core,
  its worker on the other: two processors), 3 ranks with `--threads 1` (2 workers of one
  thread, the master beside them), fixed (`fixed:16`) against balanced (`balanced:256`) and
  guided (`guided:256`) tiles, with the farm's load balance and bytes from `--stats`; 4 ranks
  (oversubscribed) only for correctness;
* every farm image is compared byte for byte with the single-process one.

Then the 16-processor farm is simulated (`farm_sim`) from the tile costs of the farm runs with
one worker of two threads (each tile's seconds on a thread of a processor whose every core
renders, as a farm's processors do; the median over the repeats)
under gigabit Ethernet's message cost, for 1 to 64 processors, fixed against balanced and
guided tiles; the 2-processor prediction is checked against the measured 2-processor runs; and
the paper's Table 5 is set
beside the predicted total speed-up over gold (`Tsu`: serial part of the master — loading,
snapshot, map, output — plus the simulated render).
"""

import argparse
import filecmp
import json
import os
import platform
import statistics
import subprocess
import tempfile
import time

PAPER = {  # Table 5: seconds (Tsu) for gold, selective, 2, 4, 8, 16 processors.
    "cbox": [(450, 1), (130, 3.46), (62, 7.26), (34, 13.24), (17, 26.47), (11, 40.91)],
    "tables": [(4057, 1), (1793, 2.26), (832, 4.88), (457, 8.88), (249, 16.29), (149, 27.23)],
    "corridor": [(4500, 1), (1859, 2.42), (882, 5.10), (451, 9.98), (234, 19.23), (141, 31.91)],
}
# --bind-to none: with no more ranks than cores, OpenMPI binds each rank to one core, and a
# worker's threads would share it.
MPIRUN = ["mpirun", "--allow-run-as-root", "--oversubscribe", "--bind-to", "none"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--crex", default="target/release/crex")
    ap.add_argument("--sim", default="target/release/examples/farm_sim")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenes", default="cbox,tables,corridor")
    ap.add_argument("--out", default="docs/farm-results.md")
    args = ap.parse_args()
    crex = os.path.abspath(args.crex)
    scenes = args.scenes.split(",")
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        def run(name, scene, extra, ranks=None, stats=False):
            out = os.path.join(tmp, f"{scene}-{name}.exr")
            cmd = [crex, "render", "--scene", scene, "--quiet", "-o", out] + extra
            st = os.path.join(tmp, f"{scene}-{name}.json")
            if ranks:
                cmd = MPIRUN + ["-np", str(ranks)] + cmd + ["--mpi"] + (["--stats", st] if stats else [])
            start = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            wall = time.perf_counter() - start
            s = json.load(open(st)) if (ranks and stats) else None
            return wall, out, s

        sel = ["--importance", "saliency", "--rpp", "1..64"]
        own = ["--threads", "1", "--master-threads", "1"]
        plan = [
            ("gold t1", ["--spp", "64", "--threads", "1"], None),
            ("selective t1", sel + ["--threads", "1"], None),
            ("selective t2", sel + ["--threads", "2"], None),
            ("mpi 1 rank", sel + ["--threads", "2"], 1),
            ("mpi 2 ranks fixed", sel + ["--threads", "2", "--tiles", "fixed:16"], 2),
            ("mpi 2 ranks balanced", sel + ["--threads", "2", "--tiles", "balanced:256"], 2),
            ("mpi 2 ranks guided", sel + ["--threads", "2", "--tiles", "guided:256"], 2),
            ("mpi 2 ranks fixed:8", sel + ["--threads", "2", "--tiles", "fixed:8"], 2),
            ("mpi 2 ranks balanced:1024", sel + ["--threads", "2", "--tiles", "balanced:1024"], 2),
            ("mpi 2 ranks guided:1024", sel + ["--threads", "2", "--tiles", "guided:1024"], 2),
            ("mpi 2 ranks t1+1 fixed", sel + own + ["--tiles", "fixed:16"], 2),
            ("mpi 2 ranks t1+1 balanced", sel + own + ["--tiles", "balanced:256"], 2),
            ("mpi 2 ranks t1+1 guided", sel + own + ["--tiles", "guided:256"], 2),
            ("mpi 3 ranks t1 fixed", sel + ["--threads", "1", "--tiles", "fixed:16"], 3),
            ("mpi 3 ranks t1 balanced", sel + ["--threads", "1", "--tiles", "balanced:256"], 3),
            ("mpi 3 ranks t1 guided", sel + ["--threads", "1", "--tiles", "guided:256"], 3),
            ("mpi 2 ranks t1 fixed", sel + ["--threads", "1", "--tiles", "fixed:16"], 2),
            ("mpi 2 ranks t1 balanced", sel + ["--threads", "1", "--tiles", "balanced:256"], 2),
            ("mpi 2 ranks t1 guided", sel + ["--threads", "1", "--tiles", "guided:256"], 2),
            ("mpi 4 ranks t1", sel + ["--threads", "1"], 4),
        ]
        for r in range(args.repeat):
            for scene in scenes:
                for name, extra, ranks in plan:
                    wall, out, s = run(name, scene, extra, ranks, stats=True)
                    row = rows.setdefault((scene, name), {"wall": [], "stats": [], "out": out})
                    row["wall"].append(wall)
                    if s:
                        row["stats"].append(s)
                    if ranks:
                        same = filecmp.cmp(out, rows[(scene, "selective t1")]["out"], shallow=False)
                        if not same:
                            raise SystemExit(f"{scene} {name}: the farm's image differs from the single-process one")
        lines = header(args)
        for scene in scenes:
            lines += scene_section(scene, rows, args.sim, tmp)
    with open(args.out, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


def med(xs):
    return statistics.median(xs)


def simulate(sim, tmp, label, stats, processors):
    """farm_sim's lines for the runs' `--stats` (each tile the median of its seconds over
    the runs) at the comma-separated processor counts."""
    paths = []
    for k, st in enumerate(stats):
        path = os.path.join(tmp, f"{label}-{k}.json")
        with open(path, "w") as f:
            json.dump(st, f)
        paths.append(path)
    res = subprocess.run([sim] + paths + [processors], check=True, capture_output=True, text=True)
    return [json.loads(line) for line in res.stdout.splitlines()]


def header(args):
    cpu = "unknown CPU"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return [
        "# The render farm: measured on 2 cores, simulated on 16",
        "",
        "Regenerate (about 2 minutes per repeat on 2 cores):",
        "",
        "```sh",
        "cargo build --release -p crex-cli --features mpi",
        "cargo build --release -p crex-runtime --example farm_sim",
        f"python3 bench/farm.py --repeat {args.repeat}",
        "```",
        "",
        f"Machine: {os.cpu_count()} cores ({cpu}), {platform.system()}; OpenMPI's `mpirun` on",
        "localhost. Times are medians of the repeats of the whole command (MPI start-up, loading,",
        "the snapshot and saliency map, the render, the EXR), the repeats going round all rows.",
        "Every farm image was compared byte for byte with the single-process image of the same",
        "command: all equal (the script stops otherwise).",
        "",
        "Rows: the rays-per-pixel selective renderer of the paper's Table 5 (`--importance",
        "saliency --rpp 1..64`, crex `(DGSTRM)*`) against gold (`--spp 64`) on one thread; the",
        "farm of 1 rank (the master alone, 2 threads), 1 worker of 2 threads (2 ranks), the",
        "master and 1 worker rendering on one thread each (2 ranks, `t1+1`: `--threads 1",
        "--master-threads 1`), 2 workers of one thread (3 ranks), 1 worker of one thread (2",
        "ranks), 1 worker of 2 threads at the other tilings (the simulation's source), and",
        "3 workers oversubscribed (4 ranks, for correctness: the machine has 2 cores). Load",
        "balance: the busiest worker's busy time over the mean (1 is perfect), from `--stats`.",
        "",
    ]


def scene_section(scene, rows, sim, tmp):
    g = med(rows[(scene, "gold t1")]["wall"])
    t1 = med(rows[(scene, "selective t1")]["wall"])
    t2 = med(rows[(scene, "selective t2")]["wall"])
    out = [f"## {scene}", "", "| run | wall s | vs gold | load balance | bytes sent | render s |",
           "|---|---:|---:|---:|---:|---:|"]
    for (sc, name), row in rows.items():
        if sc != scene:
            continue
        w = med(row["wall"])
        if row["stats"]:
            lb = med([s["load_balance"] for s in row["stats"]])
            b = med([s["bytes_sent"] for s in row["stats"]])
            rs = med([s["render_seconds"] for s in row["stats"]])
            extra = f"{lb:.3f} | {b / 1e6:.2f} MB | {rs:.3f}"
        else:
            extra = " | | "
        out.append(f"| {name} | {w:.3f} | {g / w:.2f}x | {extra} |")
    out += ["", f"Thread scaling (selective, 1 → 2 threads, one process): **{t1 / t2:.2f}x**.", ""]
    # The simulation from the one-worker two-thread runs: each tile's seconds on a processor
    # whose every core renders, as a farm's processors do (with the other core idle the
    # same tiles take fewer seconds).
    sources = [("fixed:16", "mpi 2 ranks fixed"), ("balanced:256", "mpi 2 ranks balanced"),
               ("guided:256", "mpi 2 ranks guided"),
               ("fixed:8", "mpi 2 ranks fixed:8"), ("balanced:1024", "mpi 2 ranks balanced:1024"),
               ("guided:1024", "mpi 2 ranks guided:1024")]
    # The same tilings' costs on one rendering core (one worker of one thread), for the
    # validation's comparison.
    one_core = [("fixed:16", "mpi 2 ranks t1 fixed"), ("balanced:256", "mpi 2 ranks t1 balanced"),
                ("guided:256", "mpi 2 ranks t1 guided")]
    pred = {}
    serial = {}
    for tiling, name in one_core:
        for d in simulate(sim, tmp, f"{scene}-one-{tiling}", rows[(scene, name)]["stats"], "2"):
            pred[("one core " + tiling, d["order"], d["processors"])] = d
    for tiling, name in sources:
        row = rows[(scene, name)]
        serial[tiling] = med(row["wall"]) - med([s["render_seconds"] for s in row["stats"]])
        for d in simulate(sim, tmp, f"{scene}-sim-{tiling}", row["stats"], "1,2,4,8,16,64"):
            pred[(tiling, d["order"], d["processors"])] = d
    out += ["Simulated (`farm_sim`, gigabit Ethernet: 50 µs latency, 117 MB/s, 5 µs per message at",
            "the master), from the tile costs of the 1-worker 2-thread runs of each tiling (each tile",
            "the median of its seconds over the repeats, on a thread of a processor whose every core",
            "renders, as a farm's processors do). Parallel",
            "efficiency (the tiles' seconds over processors × makespan) with the tiles handed out",
            "most expensive first, as the farm does, and in image order (the paper's farm), and the",
            "load balance in the farm's order:",
            "",
            "| processors | " + " | ".join(f"{t}: efficiency (image order) | load balance" for t, _ in sources) + " |",
            "|---:|" + "---:|---:|" * len(sources)]
    for p in [1, 2, 4, 8, 16, 64]:
        cells = []
        for t, _ in sources:
            c, i = pred[(t, "cost", p)], pred[(t, "image", p)]
            cells.append(f"{c['efficiency']:.3f} ({i['efficiency']:.3f}) | {c['load_balance']:.3f}")
        out.append(f"| {p} | " + " | ".join(cells) + " |")
    out += ["",
            "Against the paper's Table 5: predicted total = the master's serial part of the",
            "1-worker run (MPI start-up, loading, snapshot, map, output: "
            f"{serial['guided:256']:.2f} s) plus the simulated render of `guided:256`; "
            f"gold measured on one thread ({g:.2f} s).",
            "",
            "| processors | predicted total s | Tsu vs gold | paper: time s | paper Tsu |",
            "|---:|---:|---:|---:|---:|"]
    paper = dict(zip(["gold", "selective", 2, 4, 8, 16], PAPER.get(scene, [])))
    if paper:
        out.append(f"| gold (1) | {g:.3f} | 1.00x | {paper['gold'][0]} | 1 |")
        out.append(f"| selective (1) | {t1:.3f} | {g / t1:.2f}x | {paper['selective'][0]} | {paper['selective'][1]} |")
    for p in [2, 4, 8, 16, 64]:
        total = serial["guided:256"] + pred[("guided:256", "cost", p)]["makespan"]
        pp = paper.get(p)
        out.append(f"| {p} | {total:.3f} | {g / total:.2f}x | {pp[0] if pp else ''} | {pp[1] if pp else ''} |")
    pred2 = {t.split(":")[0]: pred[(t, "cost", 2)] for t in ("fixed:16", "balanced:256", "guided:256")}
    pred2_one = {t.split(":")[0]: pred[("one core " + t, "cost", 2)] for t in ("fixed:16", "balanced:256", "guided:256")}
    # Validation: the 2-processor prediction against the measured 2-processor render phases
    # (the master and one worker on a core each; two workers beside the master, 3 ranks on
    # 2 cores), the workers' idle time between tiles from the tiles' start times, and how
    # much longer the tiles took with both cores rendering than with one.
    out.append("")
    for tiles in ["fixed", "balanced", "guided"]:
        row = rows[(scene, f"mpi 3 ranks t1 {tiles}")]
        gaps, big = [], []
        for st in row["stats"]:
            for r in {t["rank"] for t in st["tiles"]}:
                ts = sorted((t["started"], t["seconds"]) for t in st["tiles"] if t["rank"] == r)
                g = [b[0] - (a[0] + a[1]) for a, b in zip(ts, ts[1:])]
                gaps.append(sum(x for x in g if x > 0))
                big.append(max(g) if g else 0.0)
        out.append(f"- 2 workers × 1 thread beside the master (3 ranks), {tiles} tiles: idle between tiles "
                   f"{med(gaps):.3f} s per worker (median over workers and repeats), longest gap {med(big) * 1e3:.1f} ms.")
    for tiles in ["fixed", "balanced", "guided"]:
        d = pred2[tiles]
        own = rows[(scene, f"mpi 2 ranks t1+1 {tiles}")]["stats"]
        m_own = med([s["render_seconds"] for s in own])
        m3 = med([s["render_seconds"] for s in rows[(scene, f"mpi 3 ranks t1 {tiles}")]["stats"]])
        one = rows[(scene, f"mpi 2 ranks t1 {tiles}")]["stats"]
        busy_one = med([sum(t["seconds"] for t in s["tiles"]) for s in one])
        busy_two = med([sum(t["seconds"] for t in s["tiles"]) for s in own])
        # The same simulation driven by the 2-processor run's own tile costs: what is left is
        # the protocol's model (messages, queues, held requests), not the costs' noise.
        selfpred = [d for d in simulate(sim, tmp, f"{scene}-own-{tiles}", own, "2") if d["order"] == "cost"][0]
        d1 = pred2_one[tiles]
        out.append(f"- {tiles} tiles: predicted 2-processor render {d['makespan']:.3f} s; measured "
                   f"master + 1 worker on a core each {m_own:.3f} s (**{(d['makespan'] / m_own - 1) * 100:+.1f}%**), "
                   f"2 workers beside the master {m3:.3f} s ({(d['makespan'] / m3 - 1) * 100:+.1f}%); "
                   f"predicted from the tile costs on one rendering core {d1['makespan']:.3f} s "
                   f"({(d1['makespan'] / m_own - 1) * 100:+.1f}%); "
                   f"the tiles' seconds summed: {busy_one:.3f} s on one processor, {busy_two:.3f} s on two "
                   f"({(busy_two / busy_one - 1) * 100:+.1f}%); predicted from the 2-processor run's own tile costs "
                   f"{selfpred['makespan']:.3f} s ({(selfpred['makespan'] / m_own - 1) * 100:+.1f}%).")
    out.append("")
    return out


if __name__ == "__main__":
    main()
