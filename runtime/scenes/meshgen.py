"""Mesh building for the generated scenes (the built-in desk/ and tables/, and the benchmark
scene bench/scenes/cbox-glass/).

A scene is built as named OBJ groups of triangles, each with one material; `write` emits
NAME.obj, NAME.mtl and NAME.json, the description the reference renderer's script reads
(bench/mitsuba_render.py) and `crex render --scene NAME.json` reads too. Every vertex has a
normal (vertex k has normal k): flat parts have unshared vertices whose normal is their
face's; the sides of spheres and cylinders share vertices with the surface's normal (smooth
shading). Both renderers shade with these normals (`mitsuba_face_normals: false`). Every face is wound so that its front
(cross(v1 - v0, v2 - v0)) faces the side it is seen from.

Vertices are written with 6 decimals, or, for a scene made with `Scene(exact=True)`, as
float32 values with %.9g (an exact round trip: both renderers read the very same numbers):
such a scene rounds every vertex it makes to float32, and can take groups verbatim from
another OBJ written that way (`copy_groups`, e.g. cbox-spheres' walls and light).
"""

import json
import math
import struct


def sub(a, b):
    return [a[i] - b[i] for i in range(3)]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def f32(x):
    """`x` rounded to the nearest float32."""
    return struct.unpack("f", struct.pack("f", x))[0]


class Scene:
    def __init__(self, exact=False):
        self.verts, self.normals, self.groups = [], [], []
        self.exact = exact
        self.vfmt = "%.9g" if exact else "%.6f"

    def _vert(self, p):
        return [f32(x) for x in p] if self.exact else [float(x) for x in p]

    def group(self, name, bsdf, emit=None, info=None):
        """Starts group `name` of material `bsdf`; `emit` is its radiance (RGB), if any; `info`
        (a dict) is copied into the shape's entry of the JSON description."""
        self.groups.append({"name": name, "bsdf": bsdf, "emit": emit, "faces": [], "smooth": False,
                            "info": info or {}})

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
        self.verts.extend([self._vert(q) for q in p])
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
                self.verts.append(self._vert([c[k] + r * n[k] for k in range(3)]))
                self.normals.append(n)
                row.append(len(self.verts))
            rows.append(row)
        self._grid(rows, lambda v: sub(self.verts[v - 1], c), wrap=True)

    def icosphere(self, c, r, level):
        """A smooth-shaded icosphere of centre `c` and radius `r`, faces outwards: an
        icosahedron whose triangles are each split into 4, `level` times, the new vertices
        the normalized edge midpoints (20 * 4^level triangles, every vertex on the sphere);
        one normal per vertex, the unit vector from the centre (cbox-spheres' spheres)."""
        t = (1 + math.sqrt(5)) / 2
        units = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                 [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
        units = [[x / math.sqrt(dot(u, u)) for x in u] for u in units]
        faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9),
                 (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2),
                 (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10),
                 (8, 6, 7), (9, 8, 1)]
        for _ in range(level):
            midpoints, split = {}, []

            def mid(a, b):
                key = (min(a, b), max(a, b))
                if key not in midpoints:
                    m = [(units[a][k] + units[b][k]) / 2 for k in range(3)]
                    length = math.sqrt(dot(m, m))
                    units.append([x / length for x in m])
                    midpoints[key] = len(units) - 1
                return midpoints[key]

            for a, b, cc in faces:
                ab, bc, ca = mid(a, b), mid(b, cc), mid(cc, a)
                split += [(a, ab, ca), (b, bc, ab), (cc, ca, bc), (ab, bc, ca)]
            faces = split
        base = len(self.verts) + 1
        for u in units:
            self.verts.append(self._vert([c[k] + r * u[k] for k in range(3)]))
            self.normals.append(u)
        self.groups[-1]["smooth"] = True
        for tri in faces:
            idx = [base + i for i in tri]
            self._tri(idx, units[tri[0]], idx)
        return len(units), len(faces)

    def copy_groups(self, path, names):
        """The OBJ groups `names` of the OBJ file `path`, each as (faces, vertices, normals)
        for `adopt`: faces are lists of (vertex, normal) indices (1-based) into the file's
        vertices and normals, which come as the numbers written there."""
        v, vn, groups, current = [], [], {}, None
        with open(path) as f:
            for line in f:
                parts = line.split()
                if not parts:
                    continue
                if parts[0] == "v":
                    v.append([float(x) for x in parts[1:4]])
                elif parts[0] == "vn":
                    vn.append([float(x) for x in parts[1:4]])
                elif parts[0] == "o":
                    current = parts[1]
                    groups[current] = []
                elif parts[0] == "f" and current is not None:
                    groups[current].append([[int(x) for x in c.split("//")] for c in parts[1:]])
        return {name: (groups[name], v, vn) for name in names}

    def adopt(self, faces, v, vn):
        """Appends the faces of a `copy_groups` entry to the current group, with their own
        (unshared) copies of the vertices and normals they use, in the order they use them."""
        g = self.groups[-1]
        for face in faces:
            refs = []
            for vi, ni in face:
                self.verts.append(list(v[vi - 1]))
                self.normals.append(list(vn[ni - 1]))
                refs.append(len(self.verts))
            # Normal k is vertex k's: the copied normal sits at the vertex's index.
            g["faces"].append("f " + " ".join(f"{i}//{i}" for i in refs))

    def cylinder(self, c, r, h, n=40, top=True):
        """A smooth-sided cylinder standing on `c` (its bottom centre), height `h`, with a
        flat top cap when `top`."""
        rows = []
        for y in (c[1], c[1] + h):
            row = []
            for i in range(n):
                ph = 2 * math.pi * i / n
                d = [math.cos(ph), 0.0, math.sin(ph)]
                self.verts.append(self._vert([c[0] + r * d[0], y, c[2] + r * d[2]]))
                self.normals.append(d)
                row.append(len(self.verts))
            rows.append(row)
        self._grid(rows, lambda v: [self.verts[v - 1][0] - c[0], 0.0, self.verts[v - 1][2] - c[2]], wrap=True)
        if top:
            y = c[1] + h
            ring = []
            for i in range(n):
                ph = 2 * math.pi * i / n
                self.verts.append(self._vert([c[0] + r * math.cos(ph), y, c[2] + r * math.sin(ph)]))
                self.normals.append([0.0, 1.0, 0.0])
                ring.append(len(self.verts))
            self.verts.append(self._vert([c[0], y, c[2]]))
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

    def write(self, name, bsdfs, camera, integrator, summary, source=None, extra=None):
        """Writes NAME.obj, NAME.mtl and NAME.json in the working folder. `source` names the
        generator in the JSON (default: the built-in scenes' runtime/scenes/NAME/make_NAME.py);
        `extra` (a dict) adds top-level fields to the JSON."""
        # Smooth groups reference normals with the same index offset as their vertices.
        # An emitting group gets a material of its own in the MTL (its BSDF and its Ke).
        mtl = lambda g: f"{g['name']}-emit" if g["emit"] else g["bsdf"]
        with open(f"{name}.obj", "w") as f:
            f.write(f"# {name}: generated by make_{name}.py (do not edit by hand)\nmtllib {name}.mtl\n")
            for v in self.verts:
                f.write("v " + " ".join(self.vfmt % x for x in v) + "\n")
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
                # The area of the triangle as written, as a reader computes it.
                a, b, c = ([float(self.vfmt % x) for x in self.verts[int(t.split("/")[0]) - 1]]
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
                **g["info"],
            })
        source = source or f"runtime/scenes/{name}/make_{name}.py"
        doc = {
            "source": f"crex: {source}; references: llvm_ad_rgb",
            "summary": summary,
            "obj": f"{name}.obj", "mtl": f"{name}.mtl",
            **(extra or {}),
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
