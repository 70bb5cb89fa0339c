#!/usr/bin/env python3
"""Writes desk.obj, desk.mtl and desk.json: the built-in `desk` scene.

A stand-in for the seed paper's Desk scene (its Table 4; the paper's own model is not
available): the corner of a study with a wooden desk against the back wall, lit by a ceiling
panel and a desk lamp's bulb. On the desk: a monitor with a faintly glowing screen, a glossy
metal desk lamp, a chrome mug (mirror), a glass paperweight and a glass vase of another index,
a stack of books, a pen pot and a sheet of paper; a picture on the wall. Every component
D G S T R M occurs. Run it from this folder; the outputs are committed, this is their source.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from meshgen import Scene, camera, diffuse, glass, glossy, mirror  # noqa: E402

s = Scene()
X0, X1, Y1, Z0, Z1 = -2.0, 2.0, 2.6, -1.2, 2.5  # room: walls at x0, x1, z0; open behind z1

s.group("floor", "floor")
s.quad([[X0, 0, Z0], [X1, 0, Z0], [X1, 0, Z1], [X0, 0, Z1]], [0, 1, 0])
s.group("ceiling", "white")
s.quad([[X0, Y1, Z0], [X1, Y1, Z0], [X1, Y1, Z1], [X0, Y1, Z1]], [0, -1, 0])
s.group("back-wall", "wall")
s.quad([[X0, 0, Z0], [X1, 0, Z0], [X1, Y1, Z0], [X0, Y1, Z0]], [0, 0, 1])
s.group("left-wall", "wall-left")
s.quad([[X0, 0, Z0], [X0, Y1, Z0], [X0, Y1, Z1], [X0, 0, Z1]], [1, 0, 0])
s.group("right-wall", "wall")
s.quad([[X1, 0, Z0], [X1, Y1, Z0], [X1, Y1, Z1], [X1, 0, Z1]], [-1, 0, 0])
s.group("front-wall", "white")
s.quad([[X0, 0, Z1], [X1, 0, Z1], [X1, Y1, Z1], [X0, Y1, Z1]], [0, 0, -1])
s.group("ceiling-light", "white", emit=[9.0, 8.6, 7.6])
s.quad([[-0.5, Y1 - 0.005, 0.2], [0.5, Y1 - 0.005, 0.2], [0.5, Y1 - 0.005, 1.0], [-0.5, Y1 - 0.005, 1.0]], [0, -1, 0])

# The desk: a top and four legs.
s.group("desk", "wood")
s.box(-0.9, 0.9, 0.72, 0.76, -1.15, -0.35)
for x in (-0.85, 0.81):
    for z in (-1.1, -0.44):
        s.box(x, x + 0.04, 0.0, 0.72, z, z + 0.04, skip=("-y", "+y"))
# The monitor: a stand, a casing and a screen that glows faintly.
s.group("monitor", "plastic-black")
s.box(-0.08, 0.08, 0.76, 0.80, -1.0, -0.88, skip=("-y",))
s.box(-0.02, 0.02, 0.80, 0.95, -0.98, -0.94)
s.box(-0.42, 0.42, 0.95, 1.42, -1.0, -0.96)
s.group("screen", "plastic-black", emit=[0.3, 0.34, 0.42])
s.quad([[-0.39, 0.98, -0.957], [0.39, 0.98, -0.957], [0.39, 1.39, -0.957], [-0.39, 1.39, -0.957]], [0, 0, 1])
# The lamp: a glossy metal base, arm and head; its bulb is the second light.
s.group("lamp", "brushed-metal")
s.cylinder([0.62, 0.76, -0.85], 0.09, 0.02)
s.box(0.605, 0.635, 0.78, 1.18, -0.865, -0.835)
s.box(0.40, 0.64, 1.18, 1.21, -0.90, -0.80)
s.box(0.34, 0.50, 1.12, 1.21, -0.93, -0.77, skip=("-y",))
s.group("lamp-bulb", "white", emit=[12.0, 10.2, 7.2])
s.quad([[0.35, 1.119, -0.92], [0.49, 1.119, -0.92], [0.49, 1.119, -0.78], [0.35, 1.119, -0.78]], [0, -1, 0])
# On the desk.
s.group("mug", "chrome")
s.cylinder([0.28, 0.76, -0.55], 0.045, 0.1)
s.group("paperweight", "glass")
s.sphere([-0.2, 0.81, -0.5], 0.05)
s.group("vase", "glass-dense")
s.cylinder([-0.62, 0.76, -0.8], 0.06, 0.22)
s.group("books", "book-red")
s.box(-0.78, -0.5, 0.76, 0.80, -0.62, -0.42)
s.group("book-blue", "book-blue")
s.box(-0.76, -0.52, 0.80, 0.83, -0.60, -0.44)
s.group("pen-pot", "terracotta")
s.cylinder([0.48, 0.76, -0.45], 0.035, 0.09)
s.group("paper", "paper")
s.quad([[-0.05, 0.7605, -0.7], [0.16, 0.7605, -0.72], [0.18, 0.7605, -0.42], [-0.03, 0.7605, -0.40]], [0, 1, 0])
# A picture on the back wall.
s.group("picture", "picture")
s.quad([[-1.6, 1.3, Z0 + 0.004], [-1.0, 1.3, Z0 + 0.004], [-1.0, 1.8, Z0 + 0.004], [-1.6, 1.8, Z0 + 0.004]], [0, 0, 1])

bsdfs = {
    "white": diffuse(0.78, 0.78, 0.76),
    "wall": diffuse(0.70, 0.66, 0.58),
    "wall-left": diffuse(0.45, 0.55, 0.62),
    "floor": diffuse(0.32, 0.24, 0.18),
    "wood": diffuse(0.45, 0.28, 0.14),
    "plastic-black": diffuse(0.04, 0.04, 0.045),
    "brushed-metal": glossy(0.25),
    "chrome": mirror(),
    "glass": glass(1.5),
    "glass-dense": glass(1.7),
    "book-red": diffuse(0.55, 0.08, 0.07),
    "book-blue": diffuse(0.08, 0.14, 0.5),
    "terracotta": diffuse(0.6, 0.3, 0.18),
    "paper": diffuse(0.85, 0.85, 0.82),
    "picture": diffuse(0.2, 0.45, 0.25),
}
s.write(
    "desk",
    bsdfs,
    camera([0.35, 1.45, 1.15], [0.0, 0.95, -0.7], 50.0, 256, 192),
    {"type": "path", "max_depth": 8, "rr_depth": 5},
    "A stand-in for the seed paper's Desk scene: a study corner with a desk, a monitor, a glossy "
    "metal lamp whose bulb is the second light, a chrome mug, glass of two indices, books.",
)
