//! Procedural meshes for tests and scenes built in code.

use glam::Vec3;

use super::TriangleInput;

/// The 12 triangles of the axis-aligned box [min, max], facing outward (`inward` = false) or
/// into the box (`inward` = true), with flat normals.
pub fn cuboid(min: Vec3, max: Vec3, inward: bool, material: u32) -> Vec<TriangleInput> {
    let c = |x: usize, y: usize, z: usize| {
        Vec3::new(
            if x == 1 { max.x } else { min.x },
            if y == 1 { max.y } else { min.y },
            if z == 1 { max.z } else { min.z },
        )
    };
    // Each face as four corners counter-clockwise seen from outside.
    let faces = [
        [c(1, 0, 0), c(1, 1, 0), c(1, 1, 1), c(1, 0, 1)],
        [c(0, 0, 0), c(0, 0, 1), c(0, 1, 1), c(0, 1, 0)],
        [c(0, 1, 0), c(0, 1, 1), c(1, 1, 1), c(1, 1, 0)],
        [c(0, 0, 0), c(1, 0, 0), c(1, 0, 1), c(0, 0, 1)],
        [c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)],
        [c(0, 0, 0), c(0, 1, 0), c(1, 1, 0), c(1, 0, 0)],
    ];
    let mut out = Vec::with_capacity(12);
    for [a, b, c2, d] in faces {
        for mut v in [[a, b, c2], [a, c2, d]] {
            if inward {
                v.swap(1, 2);
            }
            out.push(TriangleInput {
                v,
                n: None,
                material,
            });
        }
    }
    out
}

/// The icosahedron: twelve unit vertices and twenty faces wound outward.
pub(crate) fn icosahedron() -> (Vec<Vec3>, Vec<[usize; 3]>) {
    let g = (1.0 + 5.0f32.sqrt()) / 2.0;
    let verts: Vec<Vec3> = [
        (-1.0, g, 0.0),
        (1.0, g, 0.0),
        (-1.0, -g, 0.0),
        (1.0, -g, 0.0),
        (0.0, -1.0, g),
        (0.0, 1.0, g),
        (0.0, -1.0, -g),
        (0.0, 1.0, -g),
        (g, 0.0, -1.0),
        (g, 0.0, 1.0),
        (-g, 0.0, -1.0),
        (-g, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let faces: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    (verts, faces)
}

/// An icosphere: the icosahedron with each triangle split into four `level` times, new
/// vertices projected onto the sphere; shared vertices, outward winding. With `smooth`, vertex
/// normals point from the centre through each vertex.
pub fn icosphere(
    center: Vec3,
    radius: f32,
    level: u32,
    smooth: bool,
    material: u32,
) -> Vec<TriangleInput> {
    let (mut verts, mut faces) = icosahedron();
    for _ in 0..level {
        let mut midpoints = std::collections::HashMap::new();
        let mut mid = |a: usize, b: usize, verts: &mut Vec<Vec3>| -> usize {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                verts.push((verts[a] + verts[b]).normalize());
                verts.len() - 1
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for [a, b, c] in faces {
            let ab = mid(a, b, &mut verts);
            let bc = mid(b, c, &mut verts);
            let ca = mid(c, a, &mut verts);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    faces
        .iter()
        .map(|f| TriangleInput {
            v: f.map(|i| center + radius * verts[i]),
            n: smooth.then(|| f.map(|i| verts[i])),
            material,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windings_face_as_requested() {
        let centre = Vec3::splat(0.5);
        for t in cuboid(Vec3::ZERO, Vec3::ONE, false, 0) {
            let n = (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]);
            assert!(n.dot(t.v[0] - centre) > 0.0);
        }
        for t in cuboid(Vec3::ZERO, Vec3::ONE, true, 0) {
            let n = (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]);
            assert!(n.dot(t.v[0] - centre) < 0.0);
        }
        let s = icosphere(Vec3::ZERO, 1.0, 2, false, 0);
        assert_eq!(s.len(), 320);
        for t in s {
            let n = (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]);
            assert!(n.dot(t.v[0]) > 0.0);
        }
    }
}
