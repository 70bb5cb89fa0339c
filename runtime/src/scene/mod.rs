//! Scenes: triangles with materials, the camera and the integrator settings, plus the derived
//! acceleration structure and light set. Loaded from OBJ/MTL ([`obj`]), built in ([`builtin`])
//! or assembled in code ([`Scene::new`], with meshes from [`shapes`]).

pub mod builtin;
pub mod camera;
pub mod error;
pub mod file;
pub mod json;
pub mod obj;
pub mod shapes;

pub use camera::{Camera, FovAxis};
pub use error::SceneError;

use glam::Vec3;

use crate::geometry::{Bvh, Hit};
use crate::shading::Bsdf;
use crate::shading::light::LightSet;

/// A named material: how it scatters and what it emits.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name (the MTL `newmtl`).
    pub name: String,
    /// Scattering model.
    pub bsdf: Bsdf,
    /// Emitted radiance (linear RGB), into the front hemisphere only; zero for non-emitters.
    pub emission: Vec3,
}

/// One input triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleInput {
    /// Vertices, counter-clockwise seen from the front.
    pub v: [Vec3; 3],
    /// Per-vertex shading normals, if any (normalised on load).
    pub n: Option<[Vec3; 3]>,
    /// Index into the scene's materials.
    pub material: u32,
}

/// A named run of consecutive triangles (an OBJ `o`/`g` group).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Group {
    /// Group name.
    pub name: String,
    /// First triangle index.
    pub first: usize,
    /// Number of triangles.
    pub count: usize,
}

/// Integrator settings of a scene (the reference's `path` integrator parameters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Settings {
    /// Maximum number of path segments (1 = emitters seen directly only).
    pub max_depth: u32,
    /// First depth at which Russian roulette may end a path.
    pub rr_depth: u32,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            max_depth: 8,
            rr_depth: 5,
        }
    }
}

/// The local geometry at a hit.
#[derive(Clone, Copy, Debug)]
pub struct Surface {
    /// Position, from the barycentric interpolation of the vertices.
    pub p: Vec3,
    /// Unit geometric (front) normal; used only to offset spawned rays.
    pub ng: Vec3,
    /// Unit shading normal: interpolated vertex normals, or `ng` without them.
    pub ns: Vec3,
    /// Material index.
    pub material: u32,
}

/// A scene ready to render.
pub struct Scene {
    /// Name, for reports.
    pub name: String,
    triangles: Vec<[Vec3; 3]>,
    geometric_normals: Vec<Vec3>,
    vertex_normals: Vec<Option<[Vec3; 3]>>,
    triangle_material: Vec<u32>,
    /// Materials, indexed by [`TriangleInput::material`].
    pub materials: Vec<Material>,
    /// Named triangle groups (from the OBJ), in triangle order.
    pub groups: Vec<Group>,
    /// The camera.
    pub camera: Camera,
    /// Integrator settings.
    pub settings: Settings,
    /// Non-fatal problems met while building (skipped faces, replaced normals).
    pub warnings: Vec<String>,
    bvh: Bvh,
    lights: LightSet,
}

impl Scene {
    /// Builds a scene. Non-finite coordinates and unknown materials are errors; degenerate
    /// triangles (zero or non-finite area) are skipped with a warning, and unusable vertex
    /// normals are replaced by the geometric normal with a warning.
    pub fn new(
        name: &str,
        input: Vec<TriangleInput>,
        materials: Vec<Material>,
        camera: Camera,
        settings: Settings,
    ) -> Result<Scene, SceneError> {
        let mut warnings = Vec::new();
        let mut triangles = Vec::with_capacity(input.len());
        let mut geometric_normals = Vec::with_capacity(input.len());
        let mut vertex_normals = Vec::with_capacity(input.len());
        let mut triangle_material = Vec::with_capacity(input.len());
        let mut skipped = 0usize;
        for (i, t) in input.iter().enumerate() {
            if !t.v.iter().all(|v| v.is_finite()) {
                return Err(SceneError::Invalid(format!(
                    "triangle {i} has a non-finite vertex {:?}",
                    t.v
                )));
            }
            if t.material as usize >= materials.len() {
                return Err(SceneError::Invalid(format!(
                    "triangle {i} uses material {} of {}",
                    t.material,
                    materials.len()
                )));
            }
            let cross = (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]);
            let len = cross.length();
            if !(len > 0.0 && len.is_finite()) {
                skipped += 1;
                continue;
            }
            let ng = cross / len;
            let normals = match t.n {
                Some(n) if n.iter().all(|v| v.is_finite() && v.length() > 0.0) => {
                    Some(n.map(|v| v.normalize()))
                }
                Some(_) => {
                    warnings.push(format!(
                        "triangle {i}: unusable vertex normal, using the face normal"
                    ));
                    None
                }
                None => None,
            };
            triangles.push(t.v);
            geometric_normals.push(ng);
            vertex_normals.push(normals);
            triangle_material.push(t.material);
        }
        if skipped > 0 {
            warnings.push(format!("skipped {skipped} degenerate triangle(s)"));
        }
        let bvh = Bvh::build(&triangles);
        let lights = LightSet::new(&triangles, &geometric_normals, &vertex_normals, |i| {
            materials[triangle_material[i] as usize]
                .emission
                .max_element()
                > 0.0
        });
        Ok(Scene {
            name: name.to_string(),
            triangles,
            geometric_normals,
            vertex_normals,
            triangle_material,
            materials,
            groups: Vec::new(),
            camera,
            settings,
            warnings,
            bvh,
            lights,
        })
    }

    /// Number of (non-degenerate) triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Vertices of triangle `i`.
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        self.triangles[i]
    }

    /// Per-vertex shading normals of triangle `i`, if it has them.
    pub fn vertex_normals(&self, i: usize) -> Option<[Vec3; 3]> {
        self.vertex_normals[i]
    }

    /// Material of triangle `i`.
    pub fn material_of(&self, i: usize) -> &Material {
        &self.materials[self.triangle_material[i] as usize]
    }

    /// The acceleration structure.
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The emitting triangles.
    pub fn lights(&self) -> &LightSet {
        &self.lights
    }

    /// Closest hit along `origin + t·dir`, 0 < t < tmax.
    pub fn intersect(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<Hit> {
        self.bvh.intersect(origin, dir, tmax)
    }

    /// Local geometry at `hit`.
    pub fn surface(&self, hit: &Hit) -> Surface {
        let i = hit.triangle as usize;
        let [v0, v1, v2] = self.triangles[i];
        let b0 = 1.0 - hit.b1 - hit.b2;
        let p = b0 * v0 + hit.b1 * v1 + hit.b2 * v2;
        let ng = self.geometric_normals[i];
        let ns = match self.vertex_normals[i] {
            Some([n0, n1, n2]) => {
                let n = b0 * n0 + hit.b1 * n1 + hit.b2 * n2;
                let len = n.length();
                if len > 0.0 { n / len } else { ng }
            }
            None => ng,
        };
        Surface {
            p,
            ng,
            ns,
            material: self.triangle_material[i],
        }
    }
}
