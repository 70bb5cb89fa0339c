#!/usr/bin/env python3
"""Writes tables.obj, tables.mtl and tables.json: the built-in `tables` scene.

A stand-in for the seed paper's Tables scene (its Figure 7 and Table 5; the paper's own model
is not available): a room with three tables lit by two ceiling panels. On the tables: a glass
sphere and a glass bowl, a mirror ball, glossy metal cylinders, coloured boxes and a stack of
plates. Every component D G S T R M occurs. Run it from this folder; the outputs are
committed, this is their source.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from meshgen import Scene, camera, diffuse, glass, glossy, mirror  # noqa: E402

s = Scene()
X0, X1, Y1, Z0, Z1 = -3.0, 3.0, 2.8, -3.0, 3.0

s.group("floor", "floor")
s.quad([[X0, 0, Z0], [X1, 0, Z0], [X1, 0, Z1], [X0, 0, Z1]], [0, 1, 0])
s.group("ceiling", "white")
s.quad([[X0, Y1, Z0], [X1, Y1, Z0], [X1, Y1, Z1], [X0, Y1, Z1]], [0, -1, 0])
s.group("walls", "wall")
s.quad([[X0, 0, Z0], [X1, 0, Z0], [X1, Y1, Z0], [X0, Y1, Z0]], [0, 0, 1])
s.quad([[X0, 0, Z1], [X1, 0, Z1], [X1, Y1, Z1], [X0, Y1, Z1]], [0, 0, -1])
s.quad([[X1, 0, Z0], [X1, Y1, Z0], [X1, Y1, Z1], [X1, 0, Z1]], [-1, 0, 0])
s.group("accent-wall", "wall-accent")
s.quad([[X0, 0, Z0], [X0, Y1, Z0], [X0, Y1, Z1], [X0, 0, Z1]], [1, 0, 0])
s.group("lights", "white", emit=[7.0, 6.8, 6.2])
for x, z in ((-1.2, -0.8), (1.2, -0.2)):
    s.quad([[x - 0.5, Y1 - 0.005, z - 0.5], [x + 0.5, Y1 - 0.005, z - 0.5],
            [x + 0.5, Y1 - 0.005, z + 0.5], [x - 0.5, Y1 - 0.005, z + 0.5]], [0, -1, 0])


def table(name, x, z, w, d, h=0.74):
    s.group(name, "wood")
    s.box(x - w / 2, x + w / 2, h - 0.04, h, z - d / 2, z + d / 2)
    for lx in (x - w / 2 + 0.03, x + w / 2 - 0.07):
        for lz in (z - d / 2 + 0.03, z + d / 2 - 0.07):
            s.box(lx, lx + 0.04, 0.0, h - 0.04, lz, lz + 0.04, skip=("-y", "+y"))
    return h


h = table("table-left", -1.3, -1.0, 1.4, 0.8)
s.group("glass-sphere", "glass")
s.sphere([-1.6, h + 0.14, -1.0], 0.14)
s.group("mirror-ball", "mirror")
s.sphere([-0.95, h + 0.11, -1.15], 0.11)
s.group("box-red", "red")
s.box(-1.25, -1.05, h, h + 0.2, -0.8, -0.6)

h = table("table-right", 1.3, -0.6, 1.2, 1.0)
s.group("metal-can", "metal")
s.cylinder([1.0, h, -0.8], 0.08, 0.3)
s.group("metal-jug", "metal-rough")
s.cylinder([1.5, h, -0.9], 0.1, 0.22)
s.group("plates", "porcelain")
for k in range(4):
    s.cylinder([1.45, h + 0.012 * k, -0.35], 0.14, 0.01)

h = table("table-front", 0.1, 0.9, 1.0, 0.7, h=0.7)
s.group("glass-bowl", "glass-dense")
s.cylinder([-0.1, h, 0.85], 0.15, 0.08)
s.group("box-blue", "blue")
s.box(0.25, 0.45, h, h + 0.12, 0.7, 0.95)
s.group("box-yellow", "yellow")
s.box(0.3, 0.42, h + 0.12, h + 0.24, 0.76, 0.9)

bsdfs = {
    "white": diffuse(0.8, 0.8, 0.78),
    "wall": diffuse(0.72, 0.7, 0.64),
    "wall-accent": diffuse(0.62, 0.36, 0.22),
    "floor": diffuse(0.3, 0.3, 0.32),
    "wood": diffuse(0.5, 0.33, 0.18),
    "glass": glass(1.5),
    "glass-dense": glass(1.33),
    "mirror": mirror(),
    "metal": glossy(0.1),
    "metal-rough": glossy(0.35),
    "porcelain": diffuse(0.86, 0.86, 0.84),
    "red": diffuse(0.62, 0.07, 0.06),
    "blue": diffuse(0.07, 0.18, 0.6),
    "yellow": diffuse(0.75, 0.6, 0.08),
}
s.write(
    "tables",
    bsdfs,
    camera([-0.2, 1.75, 2.7], [0.0, 0.65, -0.6], 62.0, 256, 192),
    {"type": "path", "max_depth": 8, "rr_depth": 5},
    "A stand-in for the seed paper's Tables scene: a room with three tables holding glass (two "
    "indices), a mirror ball, glossy metal cylinders, boxes and plates, lit by two ceiling panels.",
)
