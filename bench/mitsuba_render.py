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
    python3 bench/mitsuba_render.py --scene runtime/scenes/cbox/cbox.json \
        --spp 1,4,16,64 --out target/mitsuba-cbox [--repeat 3] [--seed 7]

Writes OUT/mitsuba_spp<N>.exr for each spp and OUT/mitsuba.json with wall and
CPU seconds (median of --repeat renders after one warm-up that compiles the
kernels) and, where the scene folder has ref.exr/ref_var.exr, the RMSE and the
noise-corrected MSE against the reference.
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


def scene_dict(desc, scene_dir, tmp, spp, mi):
    obj = os.path.join(scene_dir, desc.get("obj", os.path.basename(scene_dir) + ".obj"))
    meshes = split_obj(obj, tmp)
    cam = desc["camera"]
    width, height = cam.get("width", 256), cam.get("height", 256)
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": desc["integrator"]["max_depth"],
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
            "sampler": {"type": "independent", "sample_count": spp},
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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", required=True, help="the scene's JSON description")
    ap.add_argument("--spp", default="1,4,16,64")
    ap.add_argument("--out", required=True)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    args = ap.parse_args()

    find_llvm()
    import mitsuba as mi
    import numpy as np
    mi.set_variant(args.variant)

    desc = json.load(open(args.scene))
    scene_dir = os.path.dirname(os.path.abspath(args.scene))
    os.makedirs(args.out, exist_ok=True)
    ref = var = None
    if os.path.exists(os.path.join(scene_dir, "ref.exr")):
        ref = np.array(mi.Bitmap(os.path.join(scene_dir, "ref.exr")))[..., :3]
        if os.path.exists(os.path.join(scene_dir, "ref_var.exr")):
            var = np.array(mi.Bitmap(os.path.join(scene_dir, "ref_var.exr")))[..., :3]

    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for spp in [int(s) for s in args.spp.split(",")]:
            if spp <= 0:
                sys.exit("mitsuba_render: spp must be positive")
            scene = mi.load_dict(scene_dict(desc, scene_dir, tmp, spp, mi))
            mi.render(scene, spp=spp, seed=args.seed)  # warm-up: compiles the kernels
            walls, cpus, img = [], [], None
            for r in range(args.repeat):
                w0, c0 = time.perf_counter(), time.process_time()
                img = mi.render(scene, spp=spp, seed=args.seed + 1 + r)
                arr = np.array(img)
                walls.append(time.perf_counter() - w0)
                cpus.append(time.process_time() - c0)
            path = os.path.join(args.out, f"mitsuba_spp{spp}.exr")
            tmp_path = path + ".tmp.exr"
            mi.util.write_bitmap(tmp_path, img, write_async=False)
            os.replace(tmp_path, path)
            row = {"renderer": "mitsuba", "variant": args.variant, "spp": spp, "image": path,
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
    with open(os.path.join(args.out, "mitsuba.json.tmp"), "w") as f:
        json.dump({"scene": args.scene, "results": results}, f, indent=1)
    os.replace(os.path.join(args.out, "mitsuba.json.tmp"), os.path.join(args.out, "mitsuba.json"))


if __name__ == "__main__":
    main()
