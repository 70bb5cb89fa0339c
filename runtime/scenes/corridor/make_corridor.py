#!/usr/bin/env python3
"""Writes corridor.obj and corridor.mtl, the built-in `corridor` scene.

A closed corridor (one-sided surfaces all face inwards), lit by ceiling
panels, with three emissive exit signs (tagged `task` in corridor.toml), a
mirror on the left wall, a glossy metal cabinet on the right, a glass sphere
and a polished (specular-coated) floor: every component D G S T R M occurs.
Run it from this folder; the outputs are committed, this is their source.
"""

W, H, Z0, Z1 = 1.5, 3.0, 2.0, -20.0  # half width, height, near and far end
verts, faces, out = [], [], []


def vec(a, b):
    return [b[i] - a[i] for i in range(3)]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def quad(p, facing):
    """A quad p0..p3 whose front faces along `facing` (winding fixed up)."""
    n = cross(vec(p[0], p[1]), vec(p[0], p[2]))
    if dot(n, facing) < 0:
        p = [p[0], p[3], p[2], p[1]]
    base = len(verts) + 1
    verts.extend(p)
    faces.append(f"f {base} {base + 1} {base + 2}")
    faces.append(f"f {base} {base + 2} {base + 3}")


def group(name, material):
    flush()
    out.append((name, material))


pending = []


def flush():
    if out and (faces or pending):
        pending.append((out[-1], list(faces)))
    faces.clear()


def box(x0, x1, y0, y1, z0, z1):
    """An axis-aligned box, faces outwards."""
    quad([[x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1]], [0, -1, 0])
    quad([[x0, y1, z0], [x1, y1, z0], [x1, y1, z1], [x0, y1, z1]], [0, 1, 0])
    quad([[x0, y0, z0], [x0, y1, z0], [x0, y1, z1], [x0, y0, z1]], [-1, 0, 0])
    quad([[x1, y0, z0], [x1, y1, z0], [x1, y1, z1], [x1, y0, z1]], [1, 0, 0])
    quad([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0]], [0, 0, -1])
    quad([[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], [0, 0, 1])


normals = []


def sphere(c, r, nu=32, nv=16):
    import math
    base = len(verts) + 1
    nbase = len(normals) + 1
    rows = []
    for j in range(nv + 1):
        th = math.pi * j / nv
        row = []
        for i in range(nu):
            ph = 2 * math.pi * i / nu
            n = [math.sin(th) * math.cos(ph), math.cos(th), math.sin(th) * math.sin(ph)]
            verts.append([c[k] + r * n[k] for k in range(3)])
            normals.append(n)
            row.append(len(verts))
        rows.append(row)
    for j in range(nv):
        for i in range(nu):
            a, b = rows[j][i], rows[j][(i + 1) % nu]
            c2, d = rows[j + 1][(i + 1) % nu], rows[j + 1][i]
            for tri in ([a, c2, b], [a, d, c2]):
                if len(set(tri)) == 3:
                    pa, pb, pc = (verts[t - 1] for t in tri)
                    n = cross(vec(pa, pb), vec(pa, pc))
                    if dot(n, n) < 1e-20:
                        continue
                    mid = [(pa[k] + pb[k] + pc[k]) / 3 - c[k] for k in range(3)]
                    if dot(n, mid) < 0:
                        tri = [tri[0], tri[2], tri[1]]
                    faces.append("f " + " ".join(f"{t}//{t - base + nbase}" for t in tri))


group("floor", "floor")
quad([[-W, 0, Z0], [W, 0, Z0], [W, 0, Z1], [-W, 0, Z1]], [0, 1, 0])
group("ceiling", "white")
quad([[-W, H, Z0], [W, H, Z0], [W, H, Z1], [-W, H, Z1]], [0, -1, 0])
group("wall-left", "white")
quad([[-W, 0, Z0], [-W, H, Z0], [-W, H, Z1], [-W, 0, Z1]], [1, 0, 0])
group("wall-right", "blue")
quad([[W, 0, Z0], [W, H, Z0], [W, H, Z1], [W, 0, Z1]], [-1, 0, 0])
group("wall-far", "white")
quad([[-W, 0, Z1], [W, 0, Z1], [W, H, Z1], [-W, H, Z1]], [0, 0, 1])
group("wall-near", "white")
quad([[-W, 0, Z0], [W, 0, Z0], [W, H, Z0], [-W, H, Z0]], [0, 0, -1])
group("door-far", "door")
quad([[-0.5, 0, Z1 + 0.002], [0.5, 0, Z1 + 0.002], [0.5, 2.1, Z1 + 0.002], [-0.5, 2.1, Z1 + 0.002]], [0, 0, 1])
group("door-left", "door")
quad([[-W + 0.002, 0, -13.0], [-W + 0.002, 0, -14.0], [-W + 0.002, 2.1, -14.0], [-W + 0.002, 2.1, -13.0]], [1, 0, 0])
group("lights", "ceiling-light")
for z in (-1.0, -5.0, -9.0, -13.0, -17.0):
    quad([[-0.3, H - 0.01, z + 0.6], [0.3, H - 0.01, z + 0.6], [0.3, H - 0.01, z - 0.6], [-0.3, H - 0.01, z - 0.6]], [0, -1, 0])
for name, x0, x1, y0, y1, z in (
    ("exit-sign-far", -0.35, 0.35, 2.25, 2.55, Z1 + 0.004),
    ("exit-sign-left", -1.45, -0.85, 2.45, 2.75, -7.0),
    ("exit-sign-right", 0.85, 1.45, 2.45, 2.75, -15.0),
):
    group(name, "exit-green")
    quad([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], [0, 0, 1])
    if z > Z1 + 0.01:
        group(name + "-backing", "door")
        box(x0 - 0.02, x1 + 0.02, y0 - 0.02, y1 + 0.02, z - 0.05, z - 0.001)
group("mirror", "mirror")
quad([[-W + 0.005, 0.5, -3.0], [-W + 0.005, 2.3, -3.0], [-W + 0.005, 2.3, -5.0], [-W + 0.005, 0.5, -5.0]], [1, 0, 0])
group("cabinet", "metal")
box(0.95, W - 0.001, 0.0, 1.3, -10.5, -8.5)
group("glass-sphere", "glass")
sphere([-0.6, 0.4, -8.0], 0.4)
flush()

with open("corridor.obj", "w") as f:
    f.write("# corridor: generated by make_corridor.py (do not edit by hand)\n")
    f.write("mtllib corridor.mtl\n")
    for v in verts:
        f.write("v %.6f %.6f %.6f\n" % tuple(v))
    for n in normals:
        f.write("vn %.6f %.6f %.6f\n" % tuple(n))
    for (name, material), fs in pending:
        f.write(f"o {name}\nusemtl {material}\n")
        f.write("\n".join(fs) + "\n")

with open("corridor.mtl", "w") as f:
    f.write("""# corridor materials (linear RGB); glossy and coated ones are set in corridor.toml
newmtl white
Kd 0.75 0.74 0.70
illum 1

newmtl blue
Kd 0.25 0.35 0.60
illum 1

newmtl floor
Kd 0.35 0.30 0.25
illum 1

newmtl door
Kd 0.30 0.18 0.10
illum 1

newmtl metal
Kd 0.5 0.5 0.5
illum 1

newmtl ceiling-light
Kd 0.8 0.8 0.8
Ke 6.0 5.8 5.2
illum 1

newmtl exit-green
Kd 0.1 0.5 0.1
Ke 0.4 9.0 1.2
illum 1

newmtl mirror
Kd 0 0 0
Ks 1 1 1
illum 3

newmtl glass
Kd 0 0 0
Ks 1 1 1
Tf 1 1 1
Ni 1.5
illum 7
""")
