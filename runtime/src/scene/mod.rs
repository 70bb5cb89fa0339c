//! Scenes: triangles with materials, the camera and the integrator settings, plus the derived
//! acceleration structure and light set. Loaded from OBJ/MTL ([`obj`]), built in ([`builtin`])
//! or assembled in code ([`Scene::new`], with meshes from [`shapes`]); files are read through
//! [`Files`], from disk or from the built-in scenes compiled into the binary.

pub mod appearance;
pub mod builtin;
pub mod camera;
pub mod error;
pub mod file;
pub mod files;
pub mod framing;
pub mod json;
pub mod mesh;
pub mod mitsuba;
pub mod obj;
pub mod ply;
pub mod shapes;
pub mod texture;
pub mod validate;

pub use appearance::Appearance;
pub use camera::{Camera, FovAxis};
pub use error::SceneError;
pub use files::Files;

use glam::Vec3;

use crate::geometry::{Bvh, Hit, SurfaceOffset, on_huge_pages, triangle_scale};
use crate::shading::Bsdf;
use crate::shading::frame::Frame;
use crate::shading::light::{LightSet, flat_normal};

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

fn fingerprint(
    name: &str,
    triangles: &[[Vec3; 3]],
    material_of: &[u32],
    materials: &[Material],
) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    name.hash(&mut h);
    for (t, m) in triangles.iter().zip(material_of) {
        for v in t {
            v.to_array().map(f32::to_bits).hash(&mut h);
        }
        m.hash(&mut h);
    }
    format!("{materials:?}").hash(&mut h);
    h.finish()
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

/// The largest `max_depth` the tracer honours, in path segments: one more than the longest path
/// string ([`PathString::MAX_LEN`](crate::component::PathString::MAX_LEN)), since the camera
/// ray is segment 1 and every later segment adds a component. Past it the continuation's path
/// string would not fit, so a deeper path would be cut short; scenes asking for more are
/// refused instead.
pub const MAX_DEPTH: u32 = crate::component::PathString::MAX_LEN + 1;

/// Integrator settings of a scene (the reference's `path` integrator parameters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Settings {
    /// Maximum number of path segments (1 = emitters seen directly only), at most
    /// [`MAX_DEPTH`].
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
    /// Largest vertex coordinate magnitude of the triangle: the `scale` of
    /// [`offset_ray_origin`](crate::geometry::offset_ray_origin).
    pub scale: f32,
    /// The offset of rays leaving the triangle: `offset_ray_origin` with `ng` and `scale`.
    pub offset: SurfaceOffset,
    /// `Frame::from_normal(ns)` where the shading normal is the same over the whole triangle
    /// (precomputed once); `None` where it varies.
    pub frame: Option<Frame>,
}

/// The largest coordinate magnitude a triangle may have. The watertight ray–triangle test
/// works in f32 and its scaled hit distance is a sum of products of three coordinate
/// differences, which overflows f32 (3.4e38) once coordinates reach about 7e12 and turns a
/// hit into an infinity or a NaN; 1e12 leaves room for differences of twice the magnitude and
/// for the sum of three products.
pub const MAX_COORDINATE: f32 = 1e12;

/// A scene of `count` triangles is refused when it exceeds what the BVH can address
/// ([`crate::geometry::MAX_TRIANGLES`]), before anything is allocated for it.
fn check_triangle_count(count: usize, limits: crate::limits::Limits) -> Result<(), SceneError> {
    crate::limits::check_triangles(count as u64, limits)
        .map_err(|e| SceneError::Invalid(e.to_string()))?;
    let max = crate::geometry::MAX_TRIANGLES;
    if count > max {
        return Err(SceneError::Invalid(format!(
            "{count} triangles: a scene may have at most {max}"
        )));
    }
    Ok(())
}

/// Why a triangle cannot be rendered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Defect {
    /// A vertex has a NaN or infinite coordinate.
    NonFinite,
    /// A coordinate exceeds [`MAX_COORDINATE`] in magnitude.
    TooLarge,
    /// The vertices are collinear or coincide: no area, no normal.
    ZeroArea,
}

impl std::fmt::Display for Defect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Defect::NonFinite => write!(f, "non-finite vertex coordinate"),
            Defect::TooLarge => write!(f, "a coordinate beyond ±{MAX_COORDINATE:e}"),
            Defect::ZeroArea => write!(f, "zero area (collinear or coincident vertices)"),
        }
    }
}

/// Area and unit geometric (front) normal of a triangle, or why it cannot be rendered. Computed
/// in f64: in f32 the squared length of the cross product overflows for edges longer than
/// about 4e9 and underflows for edges shorter than about 1e-11, which would drop valid
/// triangles as degenerate; in f64 only exactly collinear vertices have zero area.
pub fn triangle_geometry(v: &[Vec3; 3]) -> Result<(f64, Vec3), Defect> {
    if !v.iter().all(|p| p.is_finite()) {
        return Err(Defect::NonFinite);
    }
    if v.iter().any(|p| p.abs().max_element() > MAX_COORDINATE) {
        return Err(Defect::TooLarge);
    }
    let [a, b, c] = v.map(|p| p.as_dvec3());
    let cross = (b - a).cross(c - a);
    let len = cross.length();
    if !(len > 0.0 && len.is_finite()) {
        return Err(Defect::ZeroArea);
    }
    Ok((0.5 * len, (cross / len).as_vec3()))
}

/// `n` scaled to unit length, also when its squared length over- or underflows f32.
fn unit(n: Vec3) -> Option<Vec3> {
    let d = n.as_dvec3();
    let len = d.length();
    (len > 0.0 && len.is_finite()).then(|| (d / len).as_vec3())
}

/// Ulps (of the triangle's largest coordinate) by which [`into_triangle`] moves a point.
const INTO_TRIANGLE_ULPS: f32 = 8.0;

/// `p`, a hit point interpolated from barycentrics, moved `step` (a few ulps of the triangle's
/// scale, see [`TriangleData`]) toward the `centroid` of its triangle, never more than halfway.
///
/// Why: rounding leaves the interpolated point up to a few ulps off the triangle, also
/// sideways, beyond an edge. Where another face meets the triangle at a concave edge (a
/// floor and a wall) that puts the point on or behind that face, and the offset along the
/// normal (RTG ch. 6) does not help, since it only moves the point along its own normal: a
/// ray spawned there starts behind the wall and leaks through it (measured: 0.2 % of the
/// continuations of camera rays grazing a box's floor–wall edge 1e-6 away started outside
/// the box). Moving toward the centroid by more than that rounding puts the point strictly
/// inside the triangle; 8 ulps is a relative shift of 1e-6, far below anything visible and
/// well below the normal offset.
fn into_triangle(p: Vec3, centroid: Vec3, step: f32) -> Vec3 {
    let d = centroid - p;
    let dist = d.abs().max_element();
    if dist == 0.0 {
        return p;
    }
    let s = (step / dist).min(0.5);
    p + s * d
}

/// What [`Scene::surface`] needs of a triangle besides its vertices, derived from them once at
/// build time: per hit, recomputing the centroid, the scale and its ulp cost three divisions
/// and a dozen comparisons, and these values depend on the triangle alone.
#[derive(Clone, Copy, Debug)]
struct TriangleData {
    /// Unit geometric (front) normal.
    ng: Vec3,
    /// Material index.
    material: u32,
    /// Centroid, the point [`into_triangle`] moves toward.
    centroid: Vec3,
    /// [`triangle_scale`] of the vertices.
    scale: f32,
    /// [`into_triangle`]'s step: [`INTO_TRIANGLE_ULPS`] ulps of `scale`.
    into_step: f32,
    /// Offset of spawned rays, from `ng` and `scale`.
    offset: SurfaceOffset,
    /// The shading frame where the shading normal is constant: no vertex normals (it is
    /// `ng`) or three equal ones (flat shading written with normals, as the Cornell box's
    /// OBJ does). Interpolating equal normals and normalising gives that normal back up to
    /// rounding; taking it as it is saves the interpolation, a square root, three divisions
    /// and the frame's construction per hit.
    flat: Option<Frame>,
}

impl TriangleData {
    fn new(v: [Vec3; 3], ng: Vec3, normals: Option<[Vec3; 3]>, material: u32) -> TriangleData {
        let scale = triangle_scale(v);
        // The ulp of `scale` (positive and finite for any triangle the scene keeps).
        let ulp = f32::from_bits(scale.to_bits() + 1) - scale;
        TriangleData {
            ng,
            material,
            centroid: (v[0] + v[1] + v[2]) / 3.0,
            scale,
            into_step: INTO_TRIANGLE_ULPS * ulp,
            offset: SurfaceOffset::new(ng, scale),
            flat: match normals {
                None => Some(ng),
                Some(n) => flat_normal(&n),
            }
            .map(Frame::from_normal),
        }
    }
}

/// A scene ready to render.
pub struct Scene {
    /// Name, for reports.
    pub name: String,
    triangles: Vec<[Vec3; 3]>,
    /// Per triangle, parallel to `triangles`.
    data: Vec<TriangleData>,
    vertex_normals: Vec<Option<[Vec3; 3]>>,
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
    /// Samples per pixel the scene asks for (a Mitsuba `<sampler>`'s `sample_count`), the
    /// default of a render that names none.
    pub default_spp: Option<u32>,
    bvh: Bvh,
    lights: LightSet,
    /// Texture coordinates, textures, two-sided materials, environment: `None` for a scene
    /// with none of them, which then shades without looking for them.
    appearance: Option<Box<Appearance>>,
    /// A hash of the name, the triangles and the materials as built.
    fingerprint: u64,
}

impl Scene {
    /// Builds a scene. Non-finite coordinates and unknown materials are errors; triangles with
    /// zero area or coordinates beyond [`MAX_COORDINATE`] are skipped with a warning (see
    /// [`triangle_geometry`]), and unusable vertex normals (zero, non-finite) are replaced by
    /// the geometric normal with a warning.
    pub fn new(
        name: &str,
        input: Vec<TriangleInput>,
        materials: Vec<Material>,
        camera: Camera,
        settings: Settings,
    ) -> Result<Scene, SceneError> {
        check_triangle_count(input.len(), crate::limits::current())?;
        // Loaders report a bad value at its file and line; this is the backstop that holds
        // for every loader (validate.rs).
        for m in &materials {
            validate::material(m).map_err(|p| SceneError::Invalid(p.message))?;
        }
        let mut warnings = Vec::new();
        let mut triangles = Vec::with_capacity(input.len());
        let mut geometric_normals = Vec::with_capacity(input.len());
        let mut vertex_normals = Vec::with_capacity(input.len());
        let mut triangle_material = Vec::with_capacity(input.len());
        let mut skipped = 0usize;
        for (i, t) in input.iter().enumerate() {
            if t.material as usize >= materials.len() {
                return Err(SceneError::Invalid(format!(
                    "triangle {i} uses material {} of {}",
                    t.material,
                    materials.len()
                )));
            }
            let ng = match triangle_geometry(&t.v) {
                Ok((_, ng)) => ng,
                Err(Defect::NonFinite) => {
                    return Err(SceneError::Invalid(format!(
                        "triangle {i} has a non-finite vertex {:?}",
                        t.v
                    )));
                }
                Err(Defect::TooLarge | Defect::ZeroArea) => {
                    skipped += 1;
                    continue;
                }
            };
            let normals = match t.n {
                Some(n) if n.iter().all(|v| unit(*v).is_some()) => {
                    Some(n.map(|v| unit(v).unwrap_or(ng)))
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
            warnings.push(format!(
                "skipped {skipped} triangle(s) with zero area or a coordinate beyond ±{MAX_COORDINATE:e}"
            ));
        }
        warnings.extend(validate::black_scene_warnings(
            triangles.len(),
            &materials,
            &triangle_material,
        ));
        // The hierarchy is most of the work (its build runs on the current rayon pool's
        // threads, see `Bvh::build`); the lights, the per-triangle data and the fingerprint
        // are built beside it, each from the same inputs, so the result does not depend on
        // how many threads there are.
        let (bvh, (lights, (data, fingerprint))) = rayon::join(
            || Bvh::build(&triangles),
            || {
                rayon::join(
                    || {
                        LightSet::new(&triangles, &geometric_normals, &vertex_normals, |i| {
                            materials[triangle_material[i] as usize].emission
                        })
                    },
                    || {
                        rayon::join(
                            || -> Vec<TriangleData> {
                                (0..triangles.len())
                                    .map(|i| {
                                        TriangleData::new(
                                            triangles[i],
                                            geometric_normals[i],
                                            vertex_normals[i],
                                            triangle_material[i],
                                        )
                                    })
                                    .collect()
                            },
                            || fingerprint(name, &triangles, &triangle_material, &materials),
                        )
                    },
                )
            },
        );
        Ok(Scene {
            fingerprint,
            name: name.to_string(),
            // Read at every hit, scattered like the BVH's own arrays (see geometry::pages).
            triangles: on_huge_pages(&triangles),
            data: on_huge_pages(&data),
            vertex_normals,
            materials,
            groups: Vec::new(),
            camera,
            settings,
            warnings,
            default_spp: None,
            bvh,
            lights,
            appearance: None,
        })
    }

    /// The scene with `appearance`, whose per-triangle texture coordinates follow the
    /// triangles as given to [`Scene::new`] (which must have skipped none: loaders drop the
    /// faces [`triangle_geometry`] refuses themselves) and whose per-material entries follow
    /// [`Scene::materials`]. An appearance that changes nothing is dropped.
    pub fn with_appearance(mut self, mut appearance: Appearance) -> Result<Scene, SceneError> {
        let (nt, nm) = (self.triangles.len(), self.materials.len());
        if !(appearance.uvs.is_empty() || appearance.uvs.len() == nt) {
            return Err(SceneError::Invalid(format!(
                "texture coordinates for {} triangles, the scene has {nt}",
                appearance.uvs.len()
            )));
        }
        if appearance.textured.len() != nm || appearance.two_sided.len() != nm {
            return Err(SceneError::Invalid(format!(
                "appearance for {} materials, the scene has {nm}",
                appearance.textured.len()
            )));
        }
        let textures = appearance.textures.len();
        if let Some(t) = appearance
            .textured
            .iter()
            .flatten()
            .find(|t| t.texture as usize >= textures || !t.factor.is_finite())
        {
            return Err(SceneError::Invalid(format!(
                "texture {} of {textures} (factor {})",
                t.texture, t.factor
            )));
        }
        if appearance
            .uvs
            .iter()
            .flatten()
            .any(|t| t.iter().any(|v| !v.is_finite()))
        {
            return Err(SceneError::Invalid(
                "non-finite texture coordinates".to_string(),
            ));
        }
        if appearance.is_empty() {
            return Ok(self);
        }
        if appearance.environment.is_some() {
            // The environment lights the scene and shows where no triangle is.
            self.warnings
                .retain(|w| w != validate::NO_TRIANGLES && w != validate::NO_EMITTER);
        }
        appearance.environment_pick = if self.lights.is_empty() { 1.0 } else { 0.5 };
        let mut h = std::collections::hash_map::DefaultHasher::new();
        std::hash::Hash::hash(&self.fingerprint, &mut h);
        appearance.hash_into(&mut h);
        self.fingerprint = std::hash::Hasher::finish(&h);
        self.appearance = Some(Box::new(appearance));
        Ok(self)
    }

    /// Texture coordinates, textures, two-sided materials and environment, if any.
    #[inline]
    pub fn appearance(&self) -> Option<&Appearance> {
        self.appearance.as_deref()
    }

    /// Whether next-event estimation has anything to sample: emitting triangles or an
    /// environment.
    pub fn has_lights(&self) -> bool {
        !self.lights.is_empty() || self.appearance().is_some_and(|a| a.environment.is_some())
    }

    /// What identifies the scene as built: a hash of its name, triangles (vertices and
    /// materials) and materials. Two loads of the same scene share it; a plan bound to one
    /// scene ([`crate::ScenePlan`]) checks it before rendering another.
    pub fn fingerprint(&self) -> u64 {
        self.fingerprint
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

    /// The scene's triangles as [`Scene::new`] takes them, to build a variant of the scene
    /// (moved, scaled, with other materials).
    pub fn triangle_inputs(&self) -> Vec<TriangleInput> {
        (0..self.triangles.len())
            .map(|i| TriangleInput {
                v: self.triangles[i],
                n: self.vertex_normals[i],
                material: self.data[i].material,
            })
            .collect()
    }

    /// The smallest box holding every triangle: (min, max); inverted (min > max) for a
    /// scene without triangles.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.triangles.iter().flatten().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &v| (lo.min(v), hi.max(v)),
        )
    }

    /// The acceleration structure.
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The scene with its BVH interleaving the rays of a batch or not (see
    /// [`Bvh::set_interleave`]); images are identical either way. The scene is taken by
    /// value: a scene is never changed while plans bound to it may be rendering.
    pub fn with_interleave(mut self, on: bool) -> Scene {
        self.bvh.set_interleave(on);
        self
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
    // Inlined into both shading loops of `Tracer::trace`: with two callers the compiler
    // would call it out of line, at 5 % more instructions on cbox (callgrind).
    #[inline(always)]
    pub fn surface(&self, hit: &Hit) -> Surface {
        let i = hit.triangle as usize;
        let [v0, v1, v2] = self.triangles[i];
        let data = &self.data[i];
        let b0 = 1.0 - hit.b1 - hit.b2;
        let p = into_triangle(
            b0 * v0 + hit.b1 * v1 + hit.b2 * v2,
            data.centroid,
            data.into_step,
        );
        let ng = data.ng;
        let ns = match (data.flat, self.vertex_normals[i]) {
            (Some(frame), _) => frame.n,
            (None, Some([n0, n1, n2])) => {
                let n = b0 * n0 + hit.b1 * n1 + hit.b2 * n2;
                let len = n.length();
                if len > 0.0 { n / len } else { ng }
            }
            (None, None) => ng,
        };
        Surface {
            p,
            ng,
            ns,
            material: data.material,
            scale: data.scale,
            offset: data.offset,
            frame: data.flat,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_count_beyond_the_limit_names_the_flag() {
        let limits = crate::limits::Limits::default();
        assert!(check_triangle_count(limits.triangles as usize, limits).is_ok());
        let err = check_triangle_count(limits.triangles as usize + 1, limits)
            .unwrap_err()
            .to_string();
        assert!(err.contains("--max-triangles"), "{err}");
    }

    #[test]
    fn triangle_count_beyond_the_bvh_limit_is_a_clear_error() {
        let max = crate::geometry::MAX_TRIANGLES;
        let unlimited = crate::limits::Limits {
            triangles: u64::MAX,
            ..Default::default()
        };
        assert!(check_triangle_count(max, unlimited).is_ok());
        let err = check_triangle_count(max + 1, unlimited)
            .unwrap_err()
            .to_string();
        assert!(err.contains(&format!("{} triangles", max + 1)), "{err}");
        assert!(err.contains(&format!("at most {max}")), "{err}");
    }

    fn one_triangle(n: Option<[Vec3; 3]>) -> Scene {
        let camera = Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 40.0, FovAxis::X, 4, 4);
        let material = Material {
            name: "grey".to_string(),
            bsdf: Bsdf::Diffuse {
                albedo: Vec3::splat(0.5),
            },
            emission: Vec3::ZERO,
        };
        let v = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let input = vec![TriangleInput { v, n, material: 0 }];
        Scene::new("t", input, vec![material], camera, Settings::default()).unwrap()
    }

    #[test]
    fn constant_shading_normals_come_with_a_precomputed_frame() {
        let hit = Hit {
            t: 1.0,
            triangle: 0,
            b1: 0.3,
            b2: 0.2,
        };
        let tilted = Vec3::new(-0.0, 0.6, 0.8);
        for (normals, ns) in [(None, Vec3::Z), (Some([tilted; 3]), tilted)] {
            let si = one_triangle(normals).surface(&hit);
            // Bit for bit, the sign of the zero included.
            assert_eq!(
                si.ns.to_array().map(f32::to_bits),
                ns.to_array().map(f32::to_bits)
            );
            let frame = si.frame.expect("a constant normal has a precomputed frame");
            let direct = Frame::from_normal(ns);
            assert_eq!((frame.s, frame.t, frame.n), (direct.s, direct.t, direct.n));
        }
        // Normals that differ, if only in the sign of a zero, are interpolated per hit.
        for normals in [
            [Vec3::Z, Vec3::Z, tilted],
            [tilted, tilted, Vec3::new(0.0, 0.6, 0.8)],
        ] {
            let si = one_triangle(Some(normals)).surface(&hit);
            assert!(si.frame.is_none());
            let [n0, n1, n2] = normals;
            let n = 0.5 * n0 + 0.3 * n1 + 0.2 * n2;
            assert!((si.ns - n / n.length()).length() < 1e-6);
        }
    }
}
