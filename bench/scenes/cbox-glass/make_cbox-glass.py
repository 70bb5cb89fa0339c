#!/usr/bin/env python3
"""Writes cbox-glass.obj, cbox-glass.mtl and cbox-glass.json: the glass-heavy benchmark scene.

cbox-spheres' Cornell box (its walls, light and camera, taken verbatim from
runtime/scenes/cbox-spheres/cbox-spheres.obj and .json) with one finely tessellated,
smooth-shaded glass sphere of index 1.33 hanging in the air, so that its caustic falls on the
open floor in front of it, and a flat mirror panel standing in the back-left, turned so that
the camera sees the glass sphere (and its caustic) in it. Not a built-in scene: crex renders
it with `crex render --scene bench/scenes/cbox-glass/cbox-glass.json`, the reference renderer
with `bench/mitsuba_render.py --scene bench/scenes/cbox-glass/cbox-glass.json`. Run it from
this folder; the outputs are committed, this is their source.
"""

import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..", "..")
sys.path.insert(0, os.path.join(ROOT, "runtime", "scenes"))
from meshgen import Scene, camera, cross, dot, glass, mirror, sub  # noqa: E402

SPHERES = os.path.join(ROOT, "runtime", "scenes", "cbox-spheres")
base = json.load(open(os.path.join(SPHERES, "cbox-spheres.json")))
box = {s["name"]: s for s in base["shapes"] if s["source_type"] == "rectangle"}

# The glass sphere: in the air above the floor's right-front quarter; the light's image
# through it (a ball lens of focal length n r / (2 (n - 1)) = 2.0 r from its centre) falls on
# the floor about 2.3 r below and in front of it, in full view of the camera.
IOR = 1.33
GLASS_C, GLASS_R, LEVEL = [0.35, -0.35, 0.25], 0.3, 5
# The mirror: a 0.8 x 1.44 panel standing on the floor in the back-left, vertical, its normal
# in the xz plane halfway between the directions to the camera and to the glass sphere.
MIRROR_C, MIRROR_W, MIRROR_Y = [-0.5, -0.25, -0.78], 0.8, (-0.99, 0.45)
CAMERA = base["camera"]


def unit(v):
    length = math.sqrt(dot(v, v))
    return [x / length for x in v]


to_cam = unit(sub(CAMERA["origin"], MIRROR_C))
to_glass = unit(sub(GLASS_C, MIRROR_C))
n = unit([to_cam[0] + to_glass[0], 0.0, to_cam[2] + to_glass[2]])
t = unit(cross([0.0, 1.0, 0.0], n))  # along the panel, horizontally
half = MIRROR_W / 2
corners = [[MIRROR_C[0] + s * half * t[0], y, MIRROR_C[2] + s * half * t[2]]
           for s, y in ((-1, MIRROR_Y[0]), (1, MIRROR_Y[0]), (1, MIRROR_Y[1]), (-1, MIRROR_Y[1]))]

s = Scene(exact=True)
copied = s.copy_groups(os.path.join(SPHERES, "cbox-spheres.obj"), list(box))
for name, shape in box.items():
    emit = shape["emitter"]["radiance_rgb"] if shape["emitter"] else None
    s.group(name, shape["bsdf"], emit=emit,
            info={"source": "cbox-spheres (runtime/scenes/cbox-spheres), verbatim",
                  "to_world": shape["to_world"]})
    s.adopt(*copied[name])
s.group("mirror-panel", "mirror", info={
    "generated": {"corners": corners, "normal": n, "size": [MIRROR_W, MIRROR_Y[1] - MIRROR_Y[0]],
                  "method": "one planar quad (2 triangles), vertical, its normal in the xz plane "
                            "bisecting the directions to the camera and to the glass sphere's "
                            "centre; corners rounded to float32"}})
s.quad(corners, n)
s.group("glass-sphere", "glass", info={"generated": {
    "center": GLASS_C, "radius": GLASS_R, "subdivision_level": LEVEL,
    "method": "icosahedron (12 vertices, 20 faces), each triangle split into 4 per level, new "
              "vertices = normalized edge midpoints (float64); vertex = centre + radius*u, "
              "rounded to float32; one vn per vertex = u (smooth shading)"}})
verts, tris = s.icosphere(GLASS_C, GLASS_R, LEVEL)
s.groups[-1]["info"]["obj_vertices"] = verts

bsdfs = {k: base["bsdfs"][k] for k in ("white", "green", "red")}
bsdfs["mirror"] = mirror()
bsdfs["glass"] = glass(IOR)
cam = camera(CAMERA["origin"], CAMERA["target"], CAMERA["fov_deg"], CAMERA["width"],
             CAMERA["height"], axis=CAMERA["fov_axis"])
os.chdir(HERE)
s.write(
    "cbox-glass",
    bsdfs,
    cam,
    {"type": "path", "max_depth": 8, "rr_depth": 5, "hide_emitters": False},
    "cbox-spheres' Cornell box (walls, light, camera) with a smooth-shaded glass sphere of "
    f"index {IOR} ({tris} triangles) in the air above the floor, whose caustic falls on the "
    "floor in front of it, and a flat mirror panel in the back-left that shows the sphere.",
    source="bench/scenes/cbox-glass/make_cbox-glass.py",
    extra={"conventions": base["conventions"], "film": base["film"], "sampler": base["sampler"],
           "reference": {"image": "ref.exr", "variance": "ref_var.exr", "metadata": "ref.json"}},
)
