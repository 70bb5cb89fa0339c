"""Mesh building for the generated built-in scenes (desk/, tables/).

A scene is built as named OBJ groups of triangles, each with one material; `write` emits
NAME.obj, NAME.mtl and NAME.json, the description the reference renderer's script reads
(bench/mitsuba_render.py) and `crex render --scene NAME.json` reads too. Every vertex has a
normal (vertex k has normal k): flat parts have unshared vertices whose normal is their
face's; the sides of spheres and cylinders share vertices with the surface's normal (smooth
shading). Both renderers shade with these normals (`mitsuba_face_normals: false`). Every face is wound so that its front
(cross(v1 - v0, v2 - v0)) faces the side it is seen from.
"""

import json
import math


def sub(a, b):
    return [a[i] - b[i] for i in range(3)]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


class Scene:
    def __init__(self):
        self.verts, self.normals, self.groups = [], [], []

    def group(self, name, bsdf, emit=None):
        """Starts group `name` of material `bsdf`; `emit` is its radiance (RGB), if any."""
        self.groups.append({"name": name, "bsdf": bsdf, "emit": emit, "faces": [], "smooth": False})

    def _tri(self, idx, facing, nidx):
        g = self.groups[-1]
        a, b, c = (self.verts[i - 1] for i in idx)
        n = cross(sub(b, a), sub(c, a))
        if dot(n, n) < 1e-24:
            return
        if facing is not None and dot(n, facing) < 0:
            idx = [idx[0], idx[2], idx[1]]
            nidx = [nidx[0], nidx[2], nidx[1]]
        g["faces"].append("f " + " ".join(f"{v}//{n}" for v, n in zip(idx, nidx)))

    def quad(self, p, facing):
        """A planar quad p0..p3 (in order round its edge) whose front faces along `facing`."""
        base = len(self.verts) + 1
        n = cross(sub(p[1], p[0]), sub(p[2], p[0]))
        if dot(n, facing) < 0:
            n = [-x for x in n]
        length = math.sqrt(dot(n, n))
        n = [x / length for x in n]
        self.verts.extend([list(map(float, q)) for q in p])
        self.normals.extend([n] * 4)
        self._tri([base, base + 1, base + 2], facing, [base, base + 1, base + 2])
        self._tri([base, base + 2, base + 3], facing, [base, base + 2, base + 3])

    def box(self, x0, x1, y0, y1, z0, z1, skip=()):
        """An axis-aligned box, faces outwards; `skip` names faces left out ("-y", "+x", ...)."""
        faces = {
            "-y": ([[x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1]], [0, -1, 0]),
            "+y": ([[x0, y1, z0], [x1, y1, z0], [x1, y1, z1], [x0, y1, z1]], [0, 1, 0]),
            "-x": ([[x0, y0, z0], [x0, y1, z0], [x0, y1, z1], [x0, y0, z1]], [-1, 0, 0]),
            "+x": ([[x1, y0, z0], [x1, y1, z0], [x1, y1, z1], [x1, y0, z1]], [1, 0, 0]),
            "-z": ([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0]], [0, 0, -1]),
            "+z": ([[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], [0, 0, 1]),
        }
        for k, (p, n) in faces.items():
            if k not in skip:
                self.quad(p, n)

    def sphere(self, c, r, nu=48, nv=24):
        """A smooth-shaded UV sphere of centre `c` and radius `r`, faces outwards."""
        rows = []
        for j in range(nv + 1):
            th = math.pi * j / nv
            row = []
            for i in range(nu):
                ph = 2 * math.pi * i / nu
                n = [math.sin(th) * math.cos(ph), math.cos(th), math.sin(th) * math.sin(ph)]
                self.verts.append([c[k] + r * n[k] for k in range(3)])
                self.normals.append(n)
                row.append(len(self.verts))
            rows.append(row)
        self._grid(rows, lambda v: sub(self.verts[v - 1], c), wrap=True)

    def cylinder(self, c, r, h, n=40, top=True):
        """A smooth-sided cylinder standing on `c` (its bottom centre), height `h`, with a
        flat top cap when `top`."""
        rows = []
        for y in (c[1], c[1] + h):
            row = []
            for i in range(n):
                ph = 2 * math.pi * i / n
                d = [math.cos(ph), 0.0, math.sin(ph)]
                self.verts.append([c[0] + r * d[0], y, c[2] + r * d[2]])
                self.normals.append(d)
                row.append(len(self.verts))
            rows.append(row)
        self._grid(rows, lambda v: [self.verts[v - 1][0] - c[0], 0.0, self.verts[v - 1][2] - c[2]], wrap=True)
        if top:
            y = c[1] + h
            ring = []
            for i in range(n):
                ph = 2 * math.pi * i / n
                self.verts.append([c[0] + r * math.cos(ph), y, c[2] + r * math.sin(ph)])
                self.normals.append([0.0, 1.0, 0.0])
                ring.append(len(self.verts))
            self.verts.append([c[0], y, c[2]])
            self.normals.append([0.0, 1.0, 0.0])
            centre = len(self.verts)
            for i in range(n):
                tri = [centre, ring[i], ring[(i + 1) % n]]
                self._tri(tri, [0, 1, 0], tri)

    def _grid(self, rows, outward, wrap):
        self.groups[-1]["smooth"] = True
        for j in range(len(rows) - 1):
            for i in range(len(rows[j]) - (0 if wrap else 1)):
                k = (i + 1) % len(rows[j])
                a, b, c2, d = rows[j][i], rows[j][k], rows[j + 1][k], rows[j + 1][i]
                for tri in ([a, b, c2], [a, c2, d]):
                    if len(set(tri)) < 3:
                        continue
                    out = outward(tri[0])
                    self._tri(tri, out, tri)

    def write(self, name, bsdfs, camera, integrator, summary):
        """Writes NAME.obj, NAME.mtl and NAME.json in the working folder."""
        # Smooth groups reference normals with the same index offset as their vertices.
        # An emitting group gets a material of its own in the MTL (its BSDF and its Ke).
        mtl = lambda g: f"{g['name']}-emit" if g["emit"] else g["bsdf"]
        with open(f"{name}.obj", "w") as f:
            f.write(f"# {name}: generated by make_{name}.py (do not edit by hand)\nmtllib {name}.mtl\n")
            for v in self.verts:
                f.write("v %.6f %.6f %.6f\n" % tuple(v))
            for n in self.normals:
                f.write("vn %.9g %.9g %.9g\n" % tuple(n))
            for g in self.groups:
                f.write(f"o {g['name']}\nusemtl {mtl(g)}\n" + "\n".join(g["faces"]) + "\n")
        with open(f"{name}.mtl", "w") as f:
            f.write(f"# {name} materials (linear RGB); {name}.json describes the same scene\n")
            used = {g["bsdf"]: None for g in self.groups if not g["emit"]}
            entries = [(k, bsdfs[k], None) for k in bsdfs if k in used]
            entries += [(mtl(g), bsdfs[g["bsdf"]], g["emit"]) for g in self.groups if g["emit"]]
            for key, b, emit in entries:
                f.write(f"newmtl {key}\n")
                if b["type"] == "diffuse":
                    f.write("Kd %.9g %.9g %.9g\nillum 1\n" % tuple(b["reflectance_rgb"]))
                elif b["type"] == "conductor":
                    f.write("Kd 0 0 0\nKs 1 1 1\nillum 3\n")
                elif b["type"] == "dielectric":
                    f.write("Kd 0 0 0\nKs 1 1 1\nTf 1 1 1\nNi %.9g\nillum 7\n" % (b["int_ior"] / b["ext_ior"]))
                elif b["type"] == "roughconductor":
                    f.write("Kd 0 0 0\nKs 1 1 1\nPr %.9g\nillum 3\n" % b["alpha"])
                else:
                    raise ValueError(b["type"])
                if emit:
                    f.write("Ke %.9g %.9g %.9g\n" % tuple(emit))
                f.write("\n")
        shapes = []
        for g in self.groups:
            area = 0.0
            for face in g["faces"]:
                # The area of the triangle as written (6 decimals), as a reader computes it.
                a, b, c = ([float("%.6f" % x) for x in self.verts[int(t.split("/")[0]) - 1]]
                           for t in face.split()[1:])
                n = cross(sub(b, a), sub(c, a))
                area += 0.5 * math.sqrt(dot(n, n))
            shapes.append({
                "name": g["name"], "obj_group": g["name"], "bsdf": g["bsdf"],
                "triangles": len(g["faces"]), "area": area,
                "normals": "smooth: one vn per vertex (flat parts: the face normal)" if g["smooth"]
                else "flat: one vn per vertex, the face normal",
                "mitsuba_face_normals": False,
                "emitter": {"type": "area", "radiance_rgb": g["emit"]} if g["emit"] else None,
            })
        doc = {
            "source": f"crex: runtime/scenes/{name}/make_{name}.py; references: llvm_ad_rgb",
            "summary": summary,
            "obj": f"{name}.obj", "mtl": f"{name}.mtl",
            "bsdfs": bsdfs, "shapes": shapes, "camera": camera, "integrator": integrator,
        }
        with open(f"{name}.json", "w") as f:
            json.dump(doc, f, indent=1)
            f.write("\n")


def diffuse(r, g, b):
    return {"type": "diffuse", "reflectance_rgb": [r, g, b]}


def mirror():
    return {"type": "conductor", "material": "none", "specular_reflectance": 1.0}


def glass(ior):
    return {"type": "dielectric", "int_ior": ior, "ext_ior": 1.0,
            "specular_reflectance": 1.0, "specular_transmittance": 1.0}


def glossy(alpha):
    return {"type": "roughconductor", "material": "none", "distribution": "ggx", "alpha": alpha}


def camera(origin, target, fov, width, height, axis="x"):
    return {"origin": origin, "target": target, "up": [0.0, 1.0, 0.0], "fov_deg": fov,
            "fov_axis": axis, "width": width, "height": height}
