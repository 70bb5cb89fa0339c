#!/usr/bin/env python3
"""Per-stage profile of one `crex render`: instructions from callgrind, or time from perf.

Runs the render under `valgrind --tool=callgrind` (instruction counts: repeatable whatever
else the machine does) and splits the instructions among the stages of a frame by where each
instruction came from in the source. The release build inlines most of the tracer into a few
functions, so a function-level profile would put nearly everything in `Tracer::shade` and the
traversal loops; the line tables of the `profiling` profile (the release profile with
line-tables-only debug information) keep the chain of inlined calls of every instruction,
which `addr2line -i` reads back. An instruction belongs to the innermost function of the
workspace in its chain that names a stage (so `u32::wrapping_mul` inlined into the sampler's
hash counts as random numbers, and the box test shared by both traversals counts as the
traversal that inlined it). Instructions outside the binary (libc's `memcpy`, `malloc`) are
classed by their function's name.

Build and run (one thread, so that the counts are a frame's work and not scheduling):

    cargo build --profile profiling -p crex-cli
    python3 bench/profile.py --scene cbox --spp 8 --size 256x256 [--crex X] [--cycles] \
        [--binary target/profiling/crex] [--keep FILE] [--markdown] [--explain N]

`--scene` takes what `crex render --scene` does (a built-in or a scene file). `--cycles`
simulates the caches and branch predictors and counts KCachegrind's cycle estimate (Ir + 10 ×
(L1 misses + mispredicted branches) + 100 × last-level misses) instead of instructions, about
six times slower. `--keep FILE` keeps callgrind's output (for callgrind_annotate); `--from
FILE` reads a kept output instead of running (give `--binary` the binary it was made with).
`--perf` samples time instead, with `perf record -e cpu-clock` (`--frequency` samples per
second; the software clock, since the hardware counters may be missing in a virtual machine):
the same attribution, with the kernel's page-fault handling counted as memory. `--markdown`
prints the table as Markdown (docs/perf.md), `--title` names it. `--explain N`
lists each stage's N largest functions, to check the attribution.

Valgrind counts each iteration of `rep movsb` as an instruction, so the copies of `memcpy`
weigh more here than in time. Needs valgrind (or perf), binutils' c++filt and nm, and
addr2line (llvm's or binutils').
"""

import argparse
import collections
import os
import re
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The stages of a frame, in the order a ray meets them.
STAGES = [
    "camera generation",
    "traversal (closest hit)",
    "shadow rays (traversal)",
    "shading (surface, BSDF, offsets)",
    "light sampling",
    "random numbers",
    "queues and batches",
    "film",
    "memory (allocation, page faults, copies)",
    "set-up and output",
    "other",
]
TRAVERSAL = {"traversal (closest hit)", "shadow rays (traversal)"}
MEMORY = "memory (allocation, page faults, copies)"
OUTSIDE_FRAME = {"set-up and output"}
AMBIGUOUS = object()

# (pattern on a workspace function's module, pattern on its name, stage): the first match
# names the stage of a frame; AMBIGUOUS sends the search on to the frame's caller (code shared
# by stages, e.g. the box and triangle tests of both traversals, or the closures that hand a
# batch's rays to the traversal). A module is the source file's path in its crate
# (`runtime::geometry::bvh::walk`); a name is the function's own, without its type or generics.
RULES = [
    (r"geometry::bvh::build|geometry::pages", None, "set-up and output"),
    (r"geometry::bvh", r"any|occluded", "shadow rays (traversal)"),
    (r"geometry::bvh", r"closest|intersect|beam|coherent", "traversal (closest hit)"),
    (r"geometry::(bvh|triangle)", None, AMBIGUOUS),
    (r"geometry::offset", None, "shading (surface, BSDF, offsets)"),
    (r"runtime::wavefront$", r"^camera_rays", "camera generation"),
    (r"scene::camera", None, "camera generation"),
    (r"runtime::wavefront$", r"^(sample_light|sample_environment|add_escaped|add_emitted)$",
     "light sampling"),
    (r"shading::(light|mis)", None, "light sampling"),
    (r"shading::environment", r"^(sample|pdf|eval)$", "light sampling"),
    (r"runtime::wavefront$", r"closure", AMBIGUOUS),
    (r"runtime::wavefront$", r"^(trace|trace_observed|trace_all|shade_all\w*)$",
     "queues and batches"),
    (r"runtime::wavefront$", None, "shading (surface, BSDF, offsets)"),
    (r"runtime::sampling", None, "random numbers"),
    (r"shading::environment", None, "set-up and output"),
    (r"runtime::shading", None, "shading (surface, BSDF, offsets)"),
    (r"scene::texture", r"eval|lookup|texel|bilinear", "shading (surface, BSDF, offsets)"),
    (r"runtime::scene$", r"surface|into_triangle|bvh|lights|appearance|materials",
     "shading (surface, BSDF, offsets)"),
    (r"runtime::scene", None, "set-up and output"),
    (r"runtime::(film|aov)", None, "film"),
    (r"runtime::(component|backend|render|tiles|cost)|crex::machine", None,
     "queues and batches"),
    (r"^(runtime|crex|cli)::", None, "set-up and output"),
]

# For instructions with no workspace function in their chain (libc, the dynamic loader, or
# library code called out of line): patterns of the machine function's name.
OUTSIDE_RULES = [
    (r"^(__)?(mem(cpy|move|set|cmp)|malloc|free|realloc|calloc|_int_malloc|_int_free|"
     r"_int_realloc|cfree|malloc_consolidate|unlink_chunk|sysmalloc|__libc_malloc|"
     r"__libc_free)|raw_vec|RawVec|finish_grow|__rust_(alloc|dealloc|realloc)",
     "memory (allocation, page faults, copies)"),
    (r"tobj|image|exr|png|miniz|fdeflate|flate|zune|clap|serde|_dl_|dl_main|do_lookup|"
     r"check_match|strcmp|scanf|dec2flt|from_str|__libc_start|std.*rt|std.*sys|std.*time|"
     r"std.*io|core.*fmt|obvhs|rayon", "set-up and output"),
]


# Kernel functions of memory management (perf samples the kernel too; callgrind does not).
KERNEL_MEMORY = (r"fault|page|pte|pmd|folio|lru|memcg|mm_|_mm|alloc|charge|clear_|"
                 r"list_del|mas_|vma|rmqueue|zone|memset|memcpy|copy_|madvise|munmap|mmap")


def module_of(path):
    """A workspace source file's module path (`runtime::geometry::bvh::walk`), or None."""
    m = re.search(r"(?:^|/)(runtime|crex|cli)/src/(.*)\.rs$", path or "")
    if not m:
        return None
    parts = m.group(2).split("/")
    if parts[-1] in ("mod", "lib", "main"):
        parts = parts[:-1]
    return "::".join([m.group(1)] + parts)


def short_name(name):
    """A function's own name: the last path segment outside generics, without its hash."""
    name = re.sub(r"::h[0-9a-f]{16}$", "", name)
    name = name.replace("$u7b$", "{").replace("$u7d$", "}")
    depth = 0
    out = ""
    for ch in name:
        if ch == "<":
            depth += 1
        elif ch == ">":
            depth = max(depth - 1, 0)
        elif depth == 0:
            out += ch
    return out.split("::")[-1] or name


def symbol_frame(name):
    """A (module, name) frame made from a demangled symbol, for instructions the line tables
    say nothing of (prologues, spills): `crex_runtime::wavefront::Tracer::shade` is
    (`runtime::wavefront`, `shade`)."""
    plain = re.sub(r"::h[0-9a-f]{16}$", "", name)
    plain = re.sub(r"<impl [^>]*>::", "", plain)
    parts = [p for p in re.split(r"::", plain) if p]
    crates = {"crex_runtime": "runtime", "crex_cli": "cli", "crex": "crex"}
    if len(parts) < 2 or parts[0] not in crates:
        return None
    modules = [crates[parts[0]]] + [p for p in parts[1:-1] if p[:1].islower()]
    return ("::".join(modules), short_name(parts[-1]))


def stage_of(chain, outer_name):
    """The stage of an instruction whose inline chain (innermost first) is `chain`, a list of
    (module or None, function name); `outer_name` is the machine function callgrind saw."""
    for module, fn in chain:
        if module is None:
            continue
        for mod_pattern, fn_pattern, stage in RULES:
            if re.search(mod_pattern, module) and (fn_pattern is None or re.search(fn_pattern, fn)):
                if stage is AMBIGUOUS:
                    break
                return stage
    # Shared traversal code with no deciding frame: the machine function decides.
    names = [fn for _, fn in chain] + [outer_name]
    if any(m and re.search(r"geometry::(bvh|triangle)", m) for m, _ in chain):
        if any(re.search(r"any|occluded", n) for n in names):
            return "shadow rays (traversal)"
        return "traversal (closest hit)"
    for pattern, stage in OUTSIDE_RULES:
        if re.search(pattern, outer_name):
            return stage
    # The kernel, in perf's samples: handling page faults of fresh memory, mostly.
    if re.search(KERNEL_MEMORY, outer_name):
        return "memory (allocation, page faults, copies)"
    if any(m for m, _ in chain) or re.search(r"crex_(runtime|cli)|^crex::", outer_name):
        return "set-up and output"
    return "other"


def parse(path):
    """Self instructions (Ir, or estimated cycles) per (object, address, function) of a
    callgrind output made with --dump-instr=yes --dump-line=no, and its calls as (object,
    call-site address, caller, callee, inclusive cost)."""
    names = {"ob": {}, "fn": {}, "fl": {}}
    cost = collections.Counter()
    ob = fn = None
    skip_next = False
    last = 0
    positions = None
    events = ["Ir"]
    calls = []
    callee = None

    def name(kind, value):
        m = re.match(r"\((\d+)\)(?:\s+(.*))?$", value)
        if not m:
            return value
        if m.group(2) is not None:
            names[kind][m.group(1)] = m.group(2)
            return m.group(2)
        return names[kind].get(m.group(1), "???")

    with open(path, encoding="utf-8", errors="replace") as f:
        for raw in f:
            line = raw.rstrip("\n")
            if not line:
                continue
            c = line[0]
            if c.isdigit() or c in "+-*":
                parts = line.split()
                last = position(parts[0], last)
                if skip_next:
                    skip_next = False
                    values = [int(v) for v in parts[1:]]
                    values += [0] * (len(events) - len(values))
                    calls.append((ob, last, fn, callee, estimate(events, values)))
                    continue
                values = [int(v) for v in parts[1:]]
                values += [0] * (len(events) - len(values))
                cost[(ob, last, fn)] += estimate(events, values)
                continue
            if line.startswith("positions:"):
                positions = line.split()[1:]
            elif line.startswith("events:"):
                events = line.split()[1:]
                if events[0] != "Ir":
                    sys.exit(f"profile: expected Ir as the first event: {line}")
            elif line.startswith("ob="):
                ob = name("ob", line[3:])
            elif line.startswith("fn="):
                fn = name("fn", line[3:])
            elif line.startswith(("fl=", "fi=", "fe=")):
                name("fl", line[3:])
            elif line.startswith(("cob=",)):
                name("ob", line[4:])
            elif line.startswith(("cfl=", "cfi=")):
                name("fl", line[4:])
            elif line.startswith("cfn="):
                callee = name("fn", line[4:])
            elif line.startswith("calls="):
                skip_next = True
    if positions != ["instr"]:
        sys.exit(f"profile: expected positions: instr, found {positions}")
    return cost, calls, events


def run(argv, cmd):
    r = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit(f"profile: {' '.join(cmd)} failed:\n{r.stderr[-2000:]}")


def perf_samples(path, binary):
    """Samples per (object, file address, function) of a `perf record` of the render: a
    sample's address is its symbol's address in the file (nm) plus its offset."""
    symbols = {}
    out = subprocess.run(["nm", "--defined-only", binary], capture_output=True,
                         text=True).stdout
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3:
            symbols[parts[2]] = int(parts[0], 16)
    text = subprocess.run(["perf", "script", "-i", path, "--no-demangle", "-F",
                           "ip,sym,symoff,dso"], capture_output=True, text=True).stdout
    cost = collections.Counter()
    for line in text.splitlines():
        m = re.match(r"\s*[0-9a-f]+\s+(\S+?)\+0x([0-9a-f]+)\s+\((.*)\)\s*$", line)
        if not m:
            m2 = re.match(r"\s*[0-9a-f]+\s+(.*?)\s+\((.*)\)\s*$", line)
            if m2:
                cost[(m2.group(2), 0, m2.group(1))] += 1
            continue
        sym, off, dso = m.group(1), int(m.group(2), 16), m.group(3)
        if os.path.abspath(dso) == binary and sym in symbols:
            cost[(dso, symbols[sym] + off, sym)] += 1
        else:
            cost[(dso, 0, sym)] += 1
    if not cost:
        sys.exit(f"profile: no samples in {path}")
    return cost


def estimate(events, values):
    """Instructions, or with cache and branch simulation KCachegrind's cycle estimate:
    Ir + 10 × (branch mispredictions + L1 misses) + 100 × last-level misses."""
    e = dict(zip(events, values))
    l1 = e.get("I1mr", 0) + e.get("D1mr", 0) + e.get("D1mw", 0)
    ll = e.get("ILmr", 0) + e.get("DLmr", 0) + e.get("DLmw", 0)
    bm = e.get("Bcm", 0) + e.get("Bim", 0)
    return e["Ir"] + 10 * (bm + l1) + 100 * ll


def position(token, last):
    if token == "*":
        return last
    if token[0] in "+-":
        step = int(token[1:], 0)
        return last + step if token[0] == "+" else last - step
    return int(token, 0)


def load_base(binary, cost, main):
    """Where valgrind loaded the (position-independent) binary: the offset that puts the
    addresses callgrind saw in a function inside that function's symbol in the file."""
    symbols = {}
    out = subprocess.run(["nm", "-S", "--defined-only", binary], capture_output=True,
                         text=True).stdout
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4:
            symbols[parts[3]] = (int(parts[0], 16), int(parts[1], 16))
    votes = collections.Counter()
    for (ob, addr, fn), ir in cost.items():
        if fn in symbols and ob == main:
            start, size = symbols[fn]
            votes[(addr - start) & ~0xfff] += ir
    if not votes:
        sys.exit("profile: no function of the binary in the profile (was it built with "
                 "--profile profiling, and is it the binary the profile was made with?)")
    return votes.most_common(1)[0][0]


def demangle(names):
    """Demangled function names (callgrind is run with --demangle=no so that its names are
    the binary's symbols, which `load_base` looks up)."""
    names = sorted(names)
    tool = shutil.which("c++filt")
    if tool is None:
        return {n: n for n in names}
    out = subprocess.run([tool], input="".join(n + "\n" for n in names), capture_output=True,
                         text=True).stdout.splitlines()
    return dict(zip(names, out)) if len(out) == len(names) else {n: n for n in names}


def inline_chains(binary, addresses):
    """The chain of inlined function names (innermost first) of each file address."""
    tool = shutil.which("llvm-addr2line") or shutil.which("addr2line")
    if tool is None:
        sys.exit("profile: needs addr2line (binutils or llvm)")
    addresses = sorted(set(addresses))
    inp = "".join(f"0x{a:x}\n" for a in addresses)
    out = subprocess.run([tool, "-f", "-i", "-C", "-a", "-e", binary], input=inp,
                         capture_output=True, text=True).stdout
    chains = {}
    current = None
    lines = out.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("0x") and re.fullmatch(r"0x[0-9a-f]+", line):
            current = int(line, 16)
            chains[current] = []
            i += 1
            continue
        # A function name, then its file:line.
        if current is not None and i + 1 < len(lines):
            file, _, at = lines[i + 1].partition(" ")[0].rpartition(":")
            # Line 0 is code the compiler made without a source location (in lib.rs).
            module = module_of(file) if at not in ("0", "?") else None
            chains[current].append((module, short_name(line)))
        i += 2
    return chains


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="cbox")
    ap.add_argument("--spp", type=int, default=8)
    ap.add_argument("--size", default="256x256")
    ap.add_argument("--crex")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--binary", default=os.path.join(ROOT, "target/profiling/crex"))
    ap.add_argument("--keep", help="keep callgrind's output in this file")
    ap.add_argument("--from", dest="source", help="read a kept callgrind output")
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--explain", type=int, default=0, metavar="N")
    ap.add_argument("--cycles", action="store_true",
                    help="simulate caches and branches; count estimated cycles, not instructions")
    ap.add_argument("--title", help="the table's title (default: scene, size, spp)")
    ap.add_argument("--perf", action="store_true",
                    help="sample time with perf's cpu-clock instead of counting with callgrind")
    ap.add_argument("--frequency", type=int, default=4000, help="perf's samples per second")
    args = ap.parse_args()
    binary = os.path.abspath(args.binary)

    with tempfile.TemporaryDirectory() as tmp:
        out = args.source
        cmd = [binary, "render", "--scene", args.scene, "--spp", str(args.spp),
               "--size", args.size, "--threads", "1", "--seed", str(args.seed),
               "-o", os.path.join(tmp, "frame.exr")]
        if args.crex:
            cmd += ["--crex", args.crex]
        if args.perf:
            out = out or args.keep or os.path.join(tmp, "perf.data")
            if args.source is None:
                run(["perf", "record", "-q", "-e", "cpu-clock", "-F", str(args.frequency),
                     "-o", out, "--"] + cmd, cmd)
            cost, calls, events = perf_samples(out, binary), [], ["samples"]
        else:
            if out is None:
                out = args.keep or os.path.join(tmp, "callgrind.out")
                vg = ["valgrind", "--tool=callgrind", "--dump-instr=yes", "--dump-line=no",
                      "--demangle=no"]
                if args.cycles:
                    vg += ["--cache-sim=yes", "--branch-sim=yes"]
                vg.append(f"--callgrind-out-file={out}")
                run(vg + cmd, cmd)
            cost, calls, events = parse(out)

    # The profiled program is the object with the most instructions that is no shared library
    # (the binary may have been copied or renamed since: `--from` with `--binary`).
    by_object = collections.Counter()
    for (ob, _, _), ir in cost.items():
        if ob and ".so" not in os.path.basename(ob) and "kernel" not in ob:
            by_object[ob] += ir
    main = by_object.most_common(1)[0][0] if by_object else None
    # perf's samples are file addresses already.
    base = 0 if args.perf else load_base(binary, cost, main)
    ours = [a - base for (ob, a, fn) in cost
            if ob == main]
    chains = inline_chains(binary, ours)

    demangled = demangle({fn for (_, _, fn) in cost if fn})
    stage_at = {}
    inner_at = {}
    for (ob, addr, fn) in cost:
        chain = []
        if ob == main:
            chain = chains.get(addr - base, [])
        name = demangled.get(fn, fn or "")
        if not any(m for m, _ in chain):
            frame = symbol_frame(name)
            chain = chain + [frame] if frame else chain
        stage_at[(ob, addr, fn)] = stage_of(chain, name)
        inner_at[(ob, addr, fn)] = next((f"{m}::{f}" for m, f in chain if m), name or "?")

    # Functions no stage claims (library code called out of line: a hash map's hashing, an
    # allocation, a copy) take the stages of their call sites, in proportion to the cost of
    # each call: a `memcpy` of the scene loader's is set-up, one of a batch's is the frame's.
    unresolved = {"other", "memory (allocation, page faults, copies)"}
    callers = collections.defaultdict(list)
    for ob, site, caller, callee, incl in calls:
        callers[callee].append(((ob, site, caller), incl))
    memo = {}

    def caller_stages(fn, seen):
        if fn in memo:
            return memo[fn]
        if fn in seen or not callers.get(fn):
            return None
        seen = seen | {fn}
        dist = collections.Counter()
        for site, incl in callers[fn]:
            stage = stage_at.get(site)
            if stage is None or stage in unresolved:
                up = caller_stages(site[2], seen)
                if up is None:
                    dist[stage or "other"] += incl
                    continue
                for s_, w in up.items():
                    dist[s_] += incl * w
            else:
                dist[stage] += incl
        total = sum(dist.values())
        memo[fn] = {k: v / total for k, v in dist.items()} if total else None
        return memo[fn]

    per_stage = collections.Counter({s: 0 for s in STAGES})
    explain = collections.defaultdict(collections.Counter)
    for key, ir in cost.items():
        stage = stage_at[key]
        shares = {stage: 1.0}
        if stage in unresolved:
            up = caller_stages(key[2], frozenset())
            if up:
                # A copy or allocation made for the frame stays in the memory row; one made
                # for set-up is set-up.
                shares = collections.Counter()
                for s_, w in up.items():
                    frame_copy = stage == MEMORY and s_ not in OUTSIDE_FRAME
                    shares[stage if frame_copy else s_] += w
        for s_, w in shares.items():
            per_stage[s_] += ir * w
            if args.explain:
                explain[s_][inner_at[key][:110]] += ir * w

    total = sum(per_stage.values())
    frame = total - sum(per_stage[s] for s in OUTSIDE_FRAME)
    traversal = sum(per_stage[s] for s in TRAVERSAL)
    rest = frame - traversal
    title = args.title or (f"{args.scene} {args.size} {args.spp} spp"
                           + (f" {args.crex}" if args.crex else ""))
    if events == ["samples"]:
        unit, suffix = f"time (s; {args.frequency} samples/s)", " s"

        def amount(v):
            return f"{v / args.frequency:.3f}"
    else:
        simulated = "D1mr" in events or "Bcm" in events
        unit = "estimated cycles (M)" if simulated else "instructions (M)"
        suffix = " M"

        def amount(v):
            return f"{v / 1e6:.1f}"
    if args.markdown:
        print(f"| {title} | {unit} | share of the frame |")
        print("|---|---:|---:|")
        for s in STAGES:
            if s in OUTSIDE_FRAME:
                continue
            print(f"| {s} | {amount(per_stage[s])} | {100 * per_stage[s] / frame:.1f} % |")
        print(f"| **frame** | **{amount(frame)}** | 100 % |")
        print(f"| traversal (both kinds) | {amount(traversal)} | "
              f"{100 * traversal / frame:.1f} % |")
        print(f"| everything else | {amount(rest)} | {100 * rest / frame:.1f} % "
              f"(**{rest / traversal:.2f}×** traversal) |")
        s = "set-up and output"
        print(f"| (outside the frame: {s}) | {amount(per_stage[s])} | |")
    else:
        print(f"{title}: {unit}")
        for s in STAGES:
            share = "" if s in OUTSIDE_FRAME else f"{100 * per_stage[s] / frame:6.1f} %"
            print(f"  {s:42} {amount(per_stage[s]):>10}{suffix}  {share}")
        print(f"  {'frame':42} {amount(frame):>10}{suffix}")
        print(f"  non-traversal / traversal: {rest / traversal:.2f}")
    for s in STAGES:
        if args.explain and explain[s]:
            print(f"\n{s}:")
            for name, ir in explain[s].most_common(args.explain):
                print(f"  {amount(ir):>9}{suffix}  {name}")


if __name__ == "__main__":
    main()
