//! Area lights: every triangle whose material emits. Each radiates its constant radiance into
//! the hemisphere of its front (shading) normal only, like the reference's `area` emitter.
//! Next-event estimation picks an emitting triangle with probability proportional to its area
//! and a point uniformly on it, so the density is 1 / (total emitting area) everywhere on the
//! lights. For a scene with one emitter shape (both references) this is exactly the
//! reference's strategy; with several, the reference first picks a shape uniformly.

use glam::{Vec2, Vec3};

use crate::geometry::triangle_scale;

/// A sampled point on a light.
#[derive(Clone, Copy, Debug)]
pub struct LightPoint {
    /// Scene triangle index.
    pub triangle: u32,
    /// Position.
    pub p: Vec3,
    /// Unit front normal: the interpolated vertex normal where the light has them (as the
    /// reference's mesh sampling reports), else the geometric normal.
    pub n: Vec3,
    /// Unit geometric normal (to offset the shadow ray's end off the light).
    pub ng: Vec3,
    /// Area density (1 / total emitting area).
    pub pdf_area: f32,
    /// Largest vertex coordinate magnitude of the triangle (to offset the shadow ray's end).
    pub scale: f32,
}

/// The emitting triangles and the distribution NEE samples them from.
#[derive(Clone, Debug, Default)]
pub struct LightSet {
    triangles: Vec<u32>,
    vertices: Vec<[Vec3; 3]>,
    normals: Vec<Vec3>,
    vertex_normals: Vec<Option<[Vec3; 3]>>,
    /// Inclusive prefix sums of the areas (the last entry is the total).
    cdf: Vec<f64>,
    total_area: f32,
}

impl LightSet {
    /// Collects the triangles for which `emissive(i)` holds; `normals` are the geometric
    /// normals, `vertex_normals` the optional unit shading normals per vertex.
    pub fn new(
        triangles: &[[Vec3; 3]],
        normals: &[Vec3],
        vertex_normals: &[Option<[Vec3; 3]>],
        emissive: impl Fn(usize) -> bool,
    ) -> LightSet {
        let mut set = LightSet::default();
        let mut acc = 0.0f64;
        for (i, t) in triangles.iter().enumerate() {
            if !emissive(i) {
                continue;
            }
            // In f64: the squared length of an f32 cross product overflows for edges beyond
            // about 4e9, which would make the total area, and so every light pdf, meaningless.
            let [a, b, c] = t.map(|p| p.as_dvec3());
            let area = 0.5 * (b - a).cross(c - a).length();
            if area <= 0.0 {
                continue;
            }
            acc += area;
            set.triangles.push(i as u32);
            set.vertices.push(*t);
            set.normals.push(normals[i]);
            set.vertex_normals.push(vertex_normals[i]);
            set.cdf.push(acc);
        }
        set.total_area = acc as f32;
        set
    }

    /// True when the scene has no emitter (NEE is skipped).
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Total emitting area.
    pub fn total_area(&self) -> f32 {
        self.total_area
    }

    /// Area density of NEE at any point of an emitting triangle.
    pub fn pdf_area(&self) -> f32 {
        1.0 / self.total_area
    }

    /// A point with density 1/area: `pick` chooses the triangle, `u` the point on it.
    pub fn sample(&self, pick: f32, u: Vec2) -> Option<LightPoint> {
        let total = *self.cdf.last()?;
        let target = f64::from(pick) * total;
        let k = self
            .cdf
            .partition_point(|&c| c <= target)
            .min(self.cdf.len() - 1);
        let [a, b, c] = self.vertices[k];
        // Uniform barycentrics by the square-root parametrisation.
        let su = u.x.sqrt();
        let (b1, b2) = (su * (1.0 - u.y), su * u.y);
        let b0 = 1.0 - b1 - b2;
        let n = self.vertex_normals[k]
            .map(|[n0, n1, n2]| (b0 * n0 + b1 * n1 + b2 * n2).normalize_or_zero())
            .filter(|n| *n != Vec3::ZERO)
            .unwrap_or(self.normals[k]);
        Some(LightPoint {
            triangle: self.triangles[k],
            p: b0 * a + b1 * b + b2 * c,
            n,
            ng: self.normals[k],
            pdf_area: 1.0 / self.total_area,
            scale: triangle_scale([a, b, c]),
        })
    }
}
