#!/usr/bin/env python3
"""Render a scene with Mitsuba 3 for side-by-side comparison with crex.

The scene is read from its authoritative JSON description (the format of
runtime/scenes/*/NAME.json): the OBJ is split into one mesh per `o` group,
BSDFs, emitter, camera, film (box filter) and integrator are rebuilt from the
JSON, so the picture is the one the reference was made of.

Setup (not part of CI):
    pip install mitsuba==3.9.1 drjit==1.5.0 numpy
    apt-get install libllvm19          # DRJIT_LIBLLVM_PATH is found automatically

Usage:
    python3 bench/mitsuba_render.py --scene cbox --spp 1,4,16,64 --out target/mitsuba-cbox \
        [--size 64x64] [--max-depth 8] [--repeat 3] [--seed 7] [--name mitsuba]

--scene is a built-in scene name (cbox, cbox-spheres: runtime/scenes/NAME/NAME.json), the
path of a JSON scene description, a Mitsuba 3 XML scene (read by Mitsuba itself, as
`crex render --scene FILE.xml` reads it), or a crex TOML scene file whose OBJ/MTL uses only
diffuse materials (`Kd`, `map_Kd`, `Ke`; no [materials] or [objects] tables): the OBJ is split
into one mesh per `usemtl` material, each a `diffuse` BSDF with an `rgb` or `bitmap`
reflectance (map_Kd replaces Kd, as crex reads it) and an `area` emitter where Ke is not
zero. --size overrides the film size of a JSON scene; the field of view stays on its axis,
as in `crex bench --size`.

A reference for a convergence test (the mean of CHUNKS renders of CHUNK_SPP samples with
seeds SEED*100000, SEED*100000+1, ..., and the per-pixel variance of that mean), of an XML or
a TOML scene or a JSON description:

    python3 bench/mitsuba_render.py --scene runtime/tests/mitsuba/box.xml \
        --reference 32 --chunk-spp 256 --out runtime/tests/mitsuba/box

writes OUT/ref.exr, OUT/ref_var.exr and OUT/ref.json (spp, seeds, variant), the layout of
the built-in scenes' references.

--sampler independent|multijitter|ldsampler|orthogonal|stratified picks Mitsuba's sampler for
the timed renders of a JSON or TOML scene (default independent; an XML scene keeps its own, a
reference is always independent). The stratified samplers round the count: ldsampler to a
power of two that is a square (32 becomes 64), stratified and orthogonal to a square (8
becomes 9), multijitter to a product of two near factors (32 becomes 35); each row records the count rendered as `spp` (its file is NAME_spp<that>.exr) and
the one asked for as `spp_requested`, and a count that rounds onto one already rendered is
skipped with a note.

Writes OUT/NAME_spp<N>.exr for each spp and OUT/NAME.json with wall and CPU seconds per
spp (median of --repeat renders after one warm-up that compiles the kernels: the timed
renders use other seeds of the same kernels, so no kernel compilation is timed) and, where
the scene folder has ref.exr/ref_var.exr at the same size, the RMSE and the
noise-corrected MSE against the reference. `crex bench --peer NAME=OUT` reads exactly
these files, so one bench run prints our rows and Mitsuba's side by side:

    crex bench --scene cbox --crex '(DGSTRM)*' --spp-list 1,4,16,64 --size 64x64 \
        --peer mitsuba=target/mitsuba-cbox --out target/bench-cbox
"""

import argparse
import glob
import json
import os
import statistics
import sys
import tempfile
import time


def find_llvm():
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        return
    for pattern in ["/usr/lib/x86_64-linux-gnu/libLLVM.so.19*", "/usr/lib/llvm-19/lib/libLLVM*.so*"]:
        hits = sorted(glob.glob(pattern))
        if hits:
            os.environ["DRJIT_LIBLLVM_PATH"] = hits[0]
            return
    sys.exit("mitsuba_render: libLLVM 19 not found; apt-get install libllvm19 or set DRJIT_LIBLLVM_PATH")


def split_obj(obj_path, out_dir):
    """One OBJ per `o` group, with the vertices and normals it uses renumbered."""
    v, vn = [], []
    groups, current = {}, None
    with open(obj_path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                v.append(parts[1:4])
            elif parts[0] == "vn":
                vn.append(parts[1:4])
            elif parts[0] == "o":
                current = parts[1]
                groups[current] = []
            elif parts[0] == "f":
                groups.setdefault(current, []).append(parts[1:])
    paths = {}
    for name, faces in groups.items():
        vmap, nmap, vout, nout, fout = {}, {}, [], [], []
        for face in faces:
            refs = []
            for corner in face:
                fields = corner.split("/")
                vi = int(fields[0])
                vi = vi - 1 if vi > 0 else len(v) + vi
                if vi not in vmap:
                    vmap[vi] = len(vout) + 1
                    vout.append(v[vi])
                ref = str(vmap[vi])
                if len(fields) == 3 and fields[2]:
                    ni = int(fields[2])
                    ni = ni - 1 if ni > 0 else len(vn) + ni
                    if ni not in nmap:
                        nmap[ni] = len(nout) + 1
                        nout.append(vn[ni])
                    ref += "//" + str(nmap[ni])
                refs.append(ref)
            fout.append(refs)
        path = os.path.join(out_dir, f"{name}.obj")
        with open(path, "w") as f:
            for p in vout:
                f.write("v " + " ".join(p) + "\n")
            for n in nout:
                f.write("vn " + " ".join(n) + "\n")
            for refs in fout:
                f.write("f " + " ".join(refs) + "\n")
        paths[name] = path
    return paths


def bsdf_dict(b):
    t = b["type"]
    if t == "diffuse":
        return {"type": "diffuse", "reflectance": {"type": "rgb", "value": b["reflectance_rgb"]}}
    if t == "conductor":
        return {"type": "conductor", "material": b.get("material", "none")}
    if t == "dielectric":
        return {"type": "dielectric", "int_ior": b["int_ior"], "ext_ior": b["ext_ior"]}
    if t == "roughconductor":
        return {"type": "roughconductor", "material": b.get("material", "none"),
                "distribution": b.get("distribution", "ggx"), "alpha": b["alpha"]}
    sys.exit(f"mitsuba_render: BSDF type {t!r} is not supported by this script")


SAMPLERS = ("independent", "multijitter", "ldsampler", "orthogonal", "stratified")


def scene_dict(desc, scene_dir, tmp, spp, mi, size=None, max_depth=None, sampler="independent"):
    obj = os.path.join(scene_dir, desc.get("obj", os.path.basename(scene_dir) + ".obj"))
    meshes = split_obj(obj, tmp)
    cam = desc["camera"]
    width, height = size or (cam.get("width", 256), cam.get("height", 256))
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": max_depth or desc["integrator"]["max_depth"],
                       "rr_depth": desc["integrator"].get("rr_depth", 5),
                       "hide_emitters": desc["integrator"].get("hide_emitters", False)},
        "sensor": {
            "type": "perspective",
            "fov": cam["fov_deg"], "fov_axis": cam.get("fov_axis", "x"),
            "near_clip": cam.get("near_clip", 0.001), "far_clip": cam.get("far_clip", 100.0),
            "to_world": mi.ScalarTransform4f().look_at(
                origin=cam["origin"], target=cam["target"], up=cam["up"]),
            "film": {"type": "hdrfilm", "width": width, "height": height,
                     "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": sampler, "sample_count": spp},
        },
    }
    for s in desc["shapes"]:
        group = s.get("obj_group", s["name"])
        shape = {"type": "obj", "filename": meshes[group],
                 "face_normals": bool(s.get("mitsuba_face_normals", True)),
                 "bsdf": bsdf_dict(desc["bsdfs"][s["bsdf"]])}
        if s.get("emitter"):
            shape["emitter"] = {"type": "area",
                                "radiance": {"type": "rgb", "value": s["emitter"]["radiance_rgb"]}}
        d[s["name"]] = shape
    return d


def obj_statements(path):
    """The statements of an OBJ or MTL file: (keyword, rest of the line) pairs."""
    with open(path) as f:
        for line in f:
            line = line.split("#", 1)[0].strip()
            if line:
                word, _, rest = line.partition(" ")
                yield word, rest.strip()


def read_mtl(path):
    """Diffuse materials by name: {"kd": [r, g, b], "ke": [r, g, b], "map_kd": file or None}."""
    materials, current = {}, None
    for word, rest in obj_statements(path):
        if word == "newmtl":
            current = materials.setdefault(rest, {"kd": [0.0] * 3, "ke": [0.0] * 3, "map_kd": None})
        elif current is None:
            sys.exit(f"mitsuba_render: {path}: `{word}` before any newmtl")
        elif word in ("Kd", "Ke"):
            current[word.lower()] = [float(x) for x in rest.split()]
        elif word == "map_Kd":
            current["map_kd"] = rest.split()[-1]
        elif word == "illum" and rest in ("0", "1"):
            pass
        else:
            sys.exit(f"mitsuba_render: {path}: `{word} {rest}` is not supported (diffuse materials only)")
    return materials


def toml_scene_dict(path, tmp, spp, mi, sampler="independent"):
    """A Mitsuba scene of a crex TOML scene file (diffuse OBJ/MTL materials only)."""
    import tomllib
    with open(path, "rb") as f:
        desc = tomllib.load(f)
    extra = set(desc) - {"obj", "name", "camera", "film", "render"}
    if extra:
        sys.exit(f"mitsuba_render: {path}: {sorted(extra)} are not supported by this script")
    here = os.path.dirname(os.path.abspath(path))
    obj = os.path.join(here, desc["obj"])
    v, vt, vn, faces, libs, material = [], [], [], {}, [], None
    for word, rest in obj_statements(obj):
        if word == "v":
            v.append(rest.split()[:3])
        elif word == "vt":
            vt.append(rest.split()[:2])
        elif word == "vn":
            vn.append(rest.split()[:3])
        elif word == "f":
            faces.setdefault(material, []).append(rest.split())
        elif word == "usemtl":
            material = rest
        elif word == "mtllib":
            libs += rest.split()
        elif word not in ("o", "g", "s"):
            sys.exit(f"mitsuba_render: {obj}: `{word}` is not supported by this script")
    materials = {}
    for lib in libs:
        materials.update(read_mtl(os.path.join(os.path.dirname(obj), lib)))
    cam, film, render = desc["camera"], desc.get("film", {}), desc.get("render", {})
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": render.get("max_depth", 8),
                       "rr_depth": render.get("rr_depth", 5)},
        "sensor": {
            "type": "perspective", "fov": cam["fov"], "fov_axis": cam.get("fov_axis", "x"),
            "to_world": mi.ScalarTransform4f().look_at(
                origin=cam["origin"], target=cam["target"], up=cam.get("up", [0, 1, 0])),
            "film": {"type": "hdrfilm", "width": film.get("width", 256),
                     "height": film.get("height", 256), "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": sampler, "sample_count": spp},
        },
    }
    for i, (name, group) in enumerate(faces.items()):
        if name not in materials:
            sys.exit(f"mitsuba_render: {obj}: faces without a known material ({name!r})")
        m = materials[name]
        # One OBJ per material, its v/vt/vn renumbered; Mitsuba flips vt as crex reads it.
        maps = ({}, {}, {})
        out = ([], [], [])
        lines = []
        for face in group:
            refs = []
            for corner in face:
                fields = (corner.split("/") + ["", ""])[:3]
                ref = []
                for k, (field, table) in enumerate(zip(fields, (v, vt, vn))):
                    if not field:
                        ref.append("")
                        continue
                    j = int(field)
                    j = j - 1 if j > 0 else len(table) + j
                    if j not in maps[k]:
                        maps[k][j] = len(out[k]) + 1
                        out[k].append(table[j])
                    ref.append(str(maps[k][j]))
                refs.append("/".join(ref).rstrip("/"))
            lines.append("f " + " ".join(refs))
        mesh = os.path.join(tmp, f"{i}.obj")
        with open(mesh, "w") as f:
            for word, table in zip(("v", "vt", "vn"), out):
                for row in table:
                    f.write(word + " " + " ".join(row) + "\n")
            f.write("\n".join(lines) + "\n")
        if m["map_kd"]:
            reflectance = {"type": "bitmap", "filename": os.path.join(os.path.dirname(obj), m["map_kd"])}
        else:
            reflectance = {"type": "rgb", "value": m["kd"]}
        shape = {"type": "obj", "filename": mesh, "face_normals": not out[2],
                 "bsdf": {"type": "diffuse", "reflectance": reflectance}}
        if any(m["ke"]):
            shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": m["ke"]}}
        d[f"shape_{i}"] = shape
    return d


def find_llvm_optional(variant):
    """The LLVM variants need libLLVM; the scalar ones do not."""
    if variant.startswith("llvm"):
        find_llvm()


def write_atomic_bitmap(mi, path, img):
    tmp_path = path + ".tmp.exr"
    mi.util.write_bitmap(tmp_path, img, write_async=False)
    os.replace(tmp_path, path)


def load_scene(mi, path, spp, sampler="independent"):
    """An XML scene as Mitsuba reads it, or a TOML scene file rebuilt as a dict."""
    if path.endswith(".toml"):
        with tempfile.TemporaryDirectory() as tmp:
            return mi.load_dict(toml_scene_dict(path, tmp, spp, mi, sampler))
    return mi.load_file(path)


def rendered_spp(scene):
    """The samples per pixel the scene's sampler takes: stratified samplers round the count
    asked for (ldsampler to a power of four, stratified and orthogonal to a square,
    multijitter to a product of two near factors: 32 becomes 35)."""
    return int(scene.sensors()[0].sampler().sample_count())


def render_at(mi, scene, spp, seed, sampler):
    """One render; the independent sampler is given `spp`, the stratified ones render the
    count their sampler was built with (passing spp again would re-round it)."""
    if sampler == "independent":
        return mi.render(scene, spp=spp, seed=seed)
    return mi.render(scene, seed=seed)


def render_xml(mi, args, spps):
    """OUT/NAME_spp<N>.exr and OUT/NAME.json for an XML scene, as for a JSON one."""
    import numpy as np
    os.makedirs(args.out, exist_ok=True)
    results = []
    done = set()
    for spp in spps:
        scene = load_scene(mi, args.scene, spp, args.sampler)
        actual = rendered_spp(scene)
        if actual in done:
            print(f"mitsuba_render: {spp} spp renders as {actual} with {args.sampler}: already done", file=sys.stderr)
            continue
        done.add(actual)
        render_at(mi, scene, spp, args.seed, args.sampler)  # warm-up: compiles the kernels
        walls, cpus, img = [], [], None
        for r in range(args.repeat):
            w0, c0 = time.perf_counter(), time.process_time()
            img = render_at(mi, scene, spp, args.seed + 1 + r, args.sampler)
            np.array(img)
            walls.append(time.perf_counter() - w0)
            cpus.append(time.process_time() - c0)
        path = os.path.join(args.out, f"{args.name}_spp{actual}.exr")
        write_atomic_bitmap(mi, path, img)
        row = {"renderer": "mitsuba", "variant": args.variant, "sampler": args.sampler,
               "spp": actual, "spp_requested": spp, "image": path,
               "seconds": statistics.median(walls), "cpu_seconds": statistics.median(cpus)}
        results.append(row)
        print(json.dumps(row))
    out_json = os.path.join(args.out, f"{args.name}.json")
    with open(out_json + ".tmp", "w") as f:
        json.dump({"scene": args.scene, "repeat": args.repeat, "seed": args.seed,
                   "sampler": args.sampler, "size": None, "results": results}, f, indent=1)
    os.replace(out_json + ".tmp", out_json)


def write_reference(mi, args, scene=None):
    """ref.exr (mean of the chunks), ref_var.exr (variance of that mean), ref.json; of the
    XML scene args.scene, or of `scene` (a JSON description's, loaded)."""
    import numpy as np
    if args.reference < 2 or args.chunk_spp <= 0:
        sys.exit("mitsuba_render: --reference needs at least 2 chunks of positive --chunk-spp")
    os.makedirs(args.out, exist_ok=True)
    if scene is None:
        scene = load_scene(mi, args.scene, args.chunk_spp)
    start = time.perf_counter()
    total = total_sq = None
    seeds = [args.seed * 100000 + i for i in range(args.reference)]
    for seed in seeds:
        img = np.array(mi.render(scene, spp=args.chunk_spp, seed=seed), dtype=np.float64)[..., :3]
        total = img if total is None else total + img
        total_sq = img * img if total_sq is None else total_sq + img * img
    n = args.reference
    mean = total / n
    var_mean = np.maximum(total_sq / n - mean * mean, 0.0) * n / (n - 1) / n
    write_atomic_bitmap(mi, os.path.join(args.out, "ref.exr"), mi.Bitmap(mean.astype(np.float32)))
    write_atomic_bitmap(mi, os.path.join(args.out, "ref_var.exr"), mi.Bitmap(var_mean.astype(np.float32)))
    meta = {"scene": os.path.basename(args.scene), "image": "ref.exr", "variance_image": "ref_var.exr",
            "variance_meaning": "per-pixel, per-channel variance of the mean (sample variance of the chunk images / number of chunks)",
            "made_by": " ".join(["bench/mitsuba_render.py"] + sys.argv[1:]),
            "variant": args.variant, "mitsuba": mi.__version__, "spp": n * args.chunk_spp,
            "chunks": n, "chunk_spp": args.chunk_spp, "seeds": [seeds[0], seeds[-1]],
            "render_seconds": time.perf_counter() - start,
            "mean_radiance_rgb": [float(mean[..., c].mean()) for c in range(3)]}
    with open(os.path.join(args.out, "ref.json.tmp"), "w") as f:
        json.dump(meta, f, indent=1)
    os.replace(os.path.join(args.out, "ref.json.tmp"), os.path.join(args.out, "ref.json"))
    print(json.dumps(meta))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", required=True,
                    help="a built-in scene name (cbox, cbox-spheres), a JSON scene description, a Mitsuba XML scene or a crex TOML scene file")
    ap.add_argument("--spp", default="1,4,16,64")
    ap.add_argument("--out", required=True)
    ap.add_argument("--size", help="film size WxH (default: the scene's)")
    ap.add_argument("--max-depth", type=int, help="path depth (default: the scene's)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--name", default="mitsuba", help="file prefix and the row label in crex bench")
    ap.add_argument("--reference", type=int, metavar="CHUNKS",
                    help="write a reference (ref.exr, ref_var.exr, ref.json) of CHUNKS renders")
    ap.add_argument("--chunk-spp", type=int, default=256)
    ap.add_argument("--sampler", default="independent", choices=SAMPLERS,
                    help="Mitsuba's sampler for the timed renders of a JSON or TOML scene "
                         "(an XML scene keeps its own); references always use independent")
    args = ap.parse_args()
    # Everything is checked before Mitsuba is imported (slow) or anything is written.
    try:
        spps = [int(s) for s in args.spp.split(",")]
    except ValueError:
        sys.exit(f"mitsuba_render: --spp {args.spp!r}: expected positive integers, e.g. 1,4,16")
    if not spps or min(spps) <= 0:
        sys.exit("mitsuba_render: spp must be positive")
    if args.repeat <= 0:
        sys.exit("mitsuba_render: --repeat must be positive")
    size = None
    if args.size:
        try:
            w, h = (int(v) for v in args.size.lower().split("x"))
            assert w > 0 and h > 0
        except (ValueError, AssertionError):
            sys.exit(f"mitsuba_render: --size {args.size!r}: expected WIDTHxHEIGHT, e.g. 64x64")
        size = (w, h)
    if not all(c.isalnum() or c in "-_." for c in args.name):
        sys.exit("mitsuba_render: --name must be letters, digits, '-', '_' or '.'")
    if args.reference and args.sampler != "independent":
        sys.exit("mitsuba_render: a reference is made with the independent sampler (its chunks "
                 "must be independent); drop --sampler")
    if args.scene.endswith(".xml") and args.sampler != "independent":
        sys.exit("mitsuba_render: an XML scene renders with its own <sampler>; --sampler applies "
                 "to JSON and TOML scenes")
    if args.scene.endswith((".xml", ".toml")):
        if args.size or args.max_depth:
            sys.exit("mitsuba_render: --size and --max-depth do not apply to an XML or TOML scene (edit the file)")
        if not os.path.isfile(args.scene):
            sys.exit(f"mitsuba_render: no scene {args.scene}")
        find_llvm_optional(args.variant)
        import mitsuba as mi
        mi.set_variant(args.variant)
        if args.reference:
            write_reference(mi, args)
        else:
            render_xml(mi, args, spps)
        return
    if not args.scene.endswith(".json"):
        here = os.path.dirname(os.path.abspath(__file__))
        args.scene = os.path.join(here, "..", "runtime", "scenes", args.scene, args.scene + ".json")
    if not os.path.isfile(args.scene):
        sys.exit(f"mitsuba_render: no scene description {args.scene}")

    find_llvm()
    import mitsuba as mi
    import numpy as np
    mi.set_variant(args.variant)

    desc = json.load(open(args.scene))
    scene_dir = os.path.dirname(os.path.abspath(args.scene))
    os.makedirs(args.out, exist_ok=True)
    if args.reference:
        with tempfile.TemporaryDirectory() as tmp:
            scene = mi.load_dict(scene_dict(desc, scene_dir, tmp, args.chunk_spp, mi, size,
                                            args.max_depth))
            write_reference(mi, args, scene)
        return
    ref = var = None
    if os.path.exists(os.path.join(scene_dir, "ref.exr")):
        ref = np.array(mi.Bitmap(os.path.join(scene_dir, "ref.exr")))[..., :3]
        if os.path.exists(os.path.join(scene_dir, "ref_var.exr")):
            var = np.array(mi.Bitmap(os.path.join(scene_dir, "ref_var.exr")))[..., :3]
        if size and ref.shape[:2] != (size[1], size[0]):
            ref = var = None  # crex bench compares at other sizes (box-downsampled)

    results = []
    with tempfile.TemporaryDirectory() as tmp:
        done = set()
        for spp in spps:
            scene = mi.load_dict(scene_dict(desc, scene_dir, tmp, spp, mi, size, args.max_depth,
                                            args.sampler))
            actual = rendered_spp(scene)
            if actual in done:
                print(f"mitsuba_render: {spp} spp renders as {actual} with {args.sampler}: already done", file=sys.stderr)
                continue
            done.add(actual)
            # Warm-up: compiles the kernels, so that the timed renders (other seeds, the same
            # kernels) measure rendering alone.
            render_at(mi, scene, spp, args.seed, args.sampler)
            walls, cpus, img = [], [], None
            for r in range(args.repeat):
                w0, c0 = time.perf_counter(), time.process_time()
                img = render_at(mi, scene, spp, args.seed + 1 + r, args.sampler)
                arr = np.array(img)
                walls.append(time.perf_counter() - w0)
                cpus.append(time.process_time() - c0)
            path = os.path.join(args.out, f"{args.name}_spp{actual}.exr")
            tmp_path = path + ".tmp.exr"
            mi.util.write_bitmap(tmp_path, img, write_async=False)
            os.replace(tmp_path, path)
            row = {"renderer": "mitsuba", "variant": args.variant, "sampler": args.sampler,
                   "spp": actual, "spp_requested": spp, "image": path,
                   "seconds": statistics.median(walls), "cpu_seconds": statistics.median(cpus)}
            if ref is not None:
                diff = arr[..., :3].astype(np.float64) - ref
                mse = float(np.mean(diff * diff))
                row["rmse"] = mse ** 0.5
                row["relmse"] = float(np.mean(diff * diff / (ref * ref + 0.01)))
                if var is not None:
                    row["mse_minus_ref_noise"] = mse - float(np.mean(var))
                row["mean_ratio_rgb"] = [float(arr[..., c].mean() / ref[..., c].mean()) for c in range(3)]
            results.append(row)
            print(json.dumps(row))
    out_json = os.path.join(args.out, f"{args.name}.json")
    with open(out_json + ".tmp", "w") as f:
        json.dump({"scene": args.scene, "repeat": args.repeat, "seed": args.seed,
                   "sampler": args.sampler, "size": list(size) if size else None,
                   "results": results}, f, indent=1)
    os.replace(out_json + ".tmp", out_json)


if __name__ == "__main__":
    main()
