//! An indexed triangle mesh as the shape loaders produce it (PLY, OBJ, the Mitsuba shapes),
//! and its conversion to the scene's triangles under a transform.

use glam::{DVec3, Mat4, Vec2, Vec3};

use super::{Defect, TriangleInput, triangle_geometry};

/// Vertices with optional normals and texture coordinates, and triangles indexing them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Positions.
    pub positions: Vec<Vec3>,
    /// Per-vertex normals (as many as positions), if any.
    pub normals: Option<Vec<Vec3>>,
    /// Per-vertex texture coordinates in the reference's convention (v down the image, see
    /// [`super::texture`]), if any.
    pub uvs: Option<Vec<Vec2>>,
    /// Triangles, counter-clockwise seen from the front; every index below the vertex count.
    pub triangles: Vec<[u32; 3]>,
}

/// The triangles of a mesh ready for [`super::Scene::new`], with their texture coordinates.
#[derive(Clone, Debug, Default)]
pub struct Placed {
    /// The triangles.
    pub triangles: Vec<TriangleInput>,
    /// Per triangle, its texture coordinates (`None` where the mesh has none).
    pub uvs: Vec<Option<[Vec2; 3]>>,
    /// Faces dropped: zero area, or a coordinate too large (see [`triangle_geometry`]).
    pub skipped: usize,
}

impl Mesh {
    /// Vertices with equal positions and texture coordinates merged into one: the sharing
    /// of an OBJ's indexed vertices (the reference keys vertices by their `v`/`vt` indices),
    /// recovered from a mesh that gives each triangle corners of its own.
    pub fn welded(&self) -> Mesh {
        let mut index = std::collections::HashMap::new();
        let mut out = Mesh {
            normals: self.normals.as_ref().map(|_| Vec::new()),
            uvs: self.uvs.as_ref().map(|_| Vec::new()),
            ..Mesh::default()
        };
        let mut map = Vec::with_capacity(self.positions.len());
        for (i, p) in self.positions.iter().enumerate() {
            let uv = self.uvs.as_ref().map(|u| u[i]);
            let n = self.normals.as_ref().map(|n| n[i]);
            let key = (
                p.to_array().map(f32::to_bits),
                uv.map(|u| u.to_array().map(f32::to_bits)),
                n.map(|n| n.to_array().map(f32::to_bits)),
            );
            let k = *index.entry(key).or_insert_with(|| {
                out.positions.push(*p);
                if let (Some(all), Some(uv)) = (out.uvs.as_mut(), uv) {
                    all.push(uv);
                }
                if let (Some(all), Some(n)) = (out.normals.as_mut(), n) {
                    all.push(n);
                }
                out.positions.len() as u32 - 1
            });
            map.push(k);
        }
        out.triangles = self
            .triangles
            .iter()
            .map(|t| t.map(|k| map[k as usize]))
            .collect();
        out
    }

    /// Per-vertex normals as the reference computes them for a mesh that has none (unless
    /// `face_normals`): each face's unit normal weighted by the face's angle at the vertex
    /// (Thürmer and Wüthrich), summed and normalised. Faces of zero area add nothing; a
    /// vertex whose sum vanishes takes the normal of the first face that touches it. Computed
    /// in f64, so that faces of tiny (even subnormal) extent still give unit normals.
    pub fn with_vertex_normals(mut self) -> Mesh {
        let mut sums = vec![DVec3::ZERO; self.positions.len()];
        let mut first = vec![None; self.positions.len()];
        for t in &self.triangles {
            let v = t.map(|k| self.positions[k as usize].as_dvec3());
            let Some(n) = (v[1] - v[0]).cross(v[2] - v[0]).try_normalize() else {
                continue;
            };
            for j in 0..3 {
                let a = (v[(j + 1) % 3] - v[j]).normalize_or_zero();
                let b = (v[(j + 2) % 3] - v[j]).normalize_or_zero();
                let angle = a.dot(b).clamp(-1.0, 1.0).acos();
                let k = t[j] as usize;
                sums[k] += n * angle;
                first[k].get_or_insert(n);
            }
        }
        self.normals = Some(
            sums.iter()
                .zip(&first)
                .map(|(s, f)| {
                    s.try_normalize()
                        .or(*f)
                        .map_or(Vec3::Z, |n| n.as_vec3().normalize_or(Vec3::Z))
                })
                .collect(),
        );
        self
    }

    /// The mesh moved by `to_world`, as triangles of `material`: vertex normals by the inverse
    /// transpose (dropped with `face_normals`), every winding and normal reversed with `flip`
    /// (the reference's `flip_normals`), so that the front stays where the normals point.
    /// Faces [`triangle_geometry`] refuses are dropped and counted; a non-finite vertex after
    /// the transform is an error naming the triangle.
    pub fn place(
        &self,
        to_world: Mat4,
        face_normals: bool,
        flip: bool,
        material: u32,
    ) -> Result<Placed, String> {
        let normal_matrix = to_world.inverse().transpose();
        // A mirroring transform turns counter-clockwise into clockwise.
        let mirrored = to_world.determinant() < 0.0;
        let p: Vec<Vec3> = self
            .positions
            .iter()
            .map(|v| to_world.transform_point3(*v))
            .collect();
        let n: Option<Vec<Vec3>> = match (&self.normals, face_normals) {
            (Some(n), false) => Some(
                n.iter()
                    .map(|v| {
                        let w = normal_matrix.transform_vector3(*v).normalize_or_zero();
                        if flip { -w } else { w }
                    })
                    .collect(),
            ),
            _ => None,
        };
        let mut out = Placed {
            triangles: Vec::with_capacity(self.triangles.len()),
            uvs: Vec::with_capacity(self.triangles.len()),
            skipped: 0,
        };
        for (i, t) in self.triangles.iter().enumerate() {
            let mut idx = t.map(|k| k as usize);
            if mirrored != flip {
                idx.swap(1, 2);
            }
            let v = idx.map(|k| p[k]);
            match triangle_geometry(&v) {
                Ok(_) => {}
                Err(Defect::NonFinite) => {
                    return Err(format!("triangle {i} has a non-finite vertex {v:?}"));
                }
                Err(_) => {
                    out.skipped += 1;
                    continue;
                }
            }
            out.triangles.push(TriangleInput {
                v,
                n: n.as_ref().map(|n| idx.map(|k| n[k])),
                material,
            });
            out.uvs.push(self.uvs.as_ref().map(|uv| idx.map(|k| uv[k])));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> Mesh {
        Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            normals: Some(vec![Vec3::Z; 4]),
            uvs: Some(vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]),
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    fn front(t: &TriangleInput) -> Vec3 {
        (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).normalize()
    }

    #[test]
    fn flipping_and_mirroring_keep_the_front_where_the_normals_point() {
        let m = quad();
        let placed = m.place(Mat4::IDENTITY, false, false, 0).unwrap();
        assert!(placed.triangles.iter().all(|t| front(t).z > 0.99));
        let flipped = m.place(Mat4::IDENTITY, false, true, 0).unwrap();
        for t in &flipped.triangles {
            assert!(front(t).z < -0.99);
            assert!(t.n.unwrap().iter().all(|n| n.z < -0.99));
        }
        // A mirror in z: the normals follow the inverse transpose, the winding follows them.
        let mirror = Mat4::from_scale(Vec3::new(1.0, 1.0, -1.0));
        for t in &m.place(mirror, false, false, 0).unwrap().triangles {
            assert!(front(t).z < -0.99 && t.n.unwrap()[0].z < -0.99);
        }
        // Face normals drop the vertex normals; texture coordinates follow their vertices.
        let faces = m.place(Mat4::IDENTITY, true, false, 3).unwrap();
        assert!(
            faces
                .triangles
                .iter()
                .all(|t| t.n.is_none() && t.material == 3)
        );
        assert_eq!(faces.uvs[1], Some([Vec2::ZERO, Vec2::ONE, Vec2::Y]));
    }

    #[test]
    fn vertex_normals_weight_faces_by_their_angle_as_the_reference_does() {
        use std::f32::consts::FRAC_1_SQRT_2;
        // Two faces meeting at vertices 0 and 2 at different angles; the reference
        // (Mitsuba 3.9.1, a PLY of these faces without normals) gives these normals.
        let m = Mesh {
            positions: vec![
                Vec3::ZERO,
                Vec3::new(4.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, 1.0),
                Vec3::new(-1.0, 0.0, 2.0),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            ..Mesh::default()
        }
        .with_vertex_normals();
        let expected = [
            Vec3::new(0.328_187, -0.667_942, 0.667_942),
            Vec3::new(0.0, -FRAC_1_SQRT_2, FRAC_1_SQRT_2),
            Vec3::new(0.514_447, -0.606_360, 0.606_360),
            Vec3::new(0.816_497, -0.408_248, 0.408_248),
        ];
        for (n, e) in m.normals.unwrap().iter().zip(expected) {
            assert!((*n - e).length() < 1e-5, "{n} vs {e}");
        }
    }

    #[test]
    fn welding_shares_corners_with_equal_position_and_uv() {
        // The quad as two triangles with corners of their own; the diagonal's corners merge.
        let q = quad();
        let mut split = Mesh::default();
        let mut uvs = Vec::new();
        for t in &q.triangles {
            for &k in t {
                split.positions.push(q.positions[k as usize]);
                uvs.push(q.uvs.as_ref().unwrap()[k as usize]);
            }
        }
        split.triangles = vec![[0, 1, 2], [3, 4, 5]];
        split.uvs = Some(uvs.clone());
        let w = split.welded();
        assert_eq!(w.positions.len(), 4);
        assert_eq!(w.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        // A seam: the same position with another uv stays a vertex of its own.
        uvs[3] = Vec2::new(0.5, 0.5);
        split.uvs = Some(uvs);
        assert_eq!(split.welded().positions.len(), 5);
    }

    #[test]
    fn degenerate_faces_are_counted_and_nan_is_an_error() {
        let mut m = quad();
        m.triangles.push([0, 0, 1]);
        assert_eq!(m.place(Mat4::IDENTITY, false, false, 0).unwrap().skipped, 1);
        let nan = Mat4::from_scale(Vec3::new(f32::NAN, 1.0, 1.0));
        assert!(
            m.place(nan, false, false, 0)
                .unwrap_err()
                .contains("non-finite")
        );
    }
}
