//! Area lights: every triangle whose material emits. Each radiates its constant radiance into
//! the hemisphere of its front (shading) normal only, like the reference's `area` emitter.
//! Next-event estimation picks an emitting triangle with probability proportional to its area
//! and a point uniformly on it, so the density is 1 / (total emitting area) everywhere on the
//! lights. For a scene with one emitter shape (both references) this is exactly the
//! reference's strategy; with several, the reference first picks a shape uniformly.

use glam::{Vec2, Vec3};

use crate::geometry::{SurfaceOffset, triangle_scale};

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
    /// Emitted radiance of the triangle's material.
    pub emission: Vec3,
    /// The offset of the shadow ray's end: `offset_ray_origin` with `ng` and the triangle's
    /// `triangle_scale`.
    pub offset: SurfaceOffset,
}

/// The common normal of three vertex normals that are equal bit for bit (signed zeros
/// included: the sign of a zero z picks the orientation of a shading frame).
pub fn flat_normal([n0, n1, n2]: &[Vec3; 3]) -> Option<Vec3> {
    let bits = |n: &Vec3| n.to_array().map(f32::to_bits);
    (bits(n0) == bits(n1) && bits(n1) == bits(n2)).then_some(*n0)
}

/// One emitting triangle, with what a sample on it reports that does not depend on the point:
/// kept together so that a sample reads one record, and derived once rather than per sample.
#[derive(Clone, Copy, Debug)]
struct Emitter {
    vertices: [Vec3; 3],
    normal: Vec3,
    /// The vertex normals where they differ; `None` where the front normal is constant.
    vertex_normals: Option<[Vec3; 3]>,
    /// The constant front normal: the vertex normal where all three are equal (interpolating
    /// and normalising would give it back up to rounding), else the geometric normal.
    flat_normal: Vec3,
    triangle: u32,
    emission: Vec3,
    /// Offset from `normal` and the [`triangle_scale`] of `vertices`.
    offset: SurfaceOffset,
}

/// The emitting triangles and the distribution NEE samples them from.
#[derive(Clone, Debug, Default)]
pub struct LightSet {
    emitters: Vec<Emitter>,
    /// Inclusive prefix sums of the areas (the last entry is the total).
    cdf: Vec<f64>,
    total_area: f32,
    /// `1 / total_area`, the density of every sample.
    pdf_area: f32,
}

impl LightSet {
    /// Collects the triangles whose `emission(i)` has a positive channel; `normals` are the
    /// geometric normals, `vertex_normals` the optional unit shading normals per vertex.
    pub fn new(
        triangles: &[[Vec3; 3]],
        normals: &[Vec3],
        vertex_normals: &[Option<[Vec3; 3]>],
        emission: impl Fn(usize) -> Vec3,
    ) -> LightSet {
        let mut set = LightSet::default();
        let mut acc = 0.0f64;
        for (i, t) in triangles.iter().enumerate() {
            let le = emission(i);
            let emits = le.max_element() > 0.0;
            if !emits {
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
            set.emitters.push(Emitter {
                vertices: *t,
                normal: normals[i],
                vertex_normals: vertex_normals[i].filter(|n| flat_normal(n).is_none()),
                flat_normal: vertex_normals[i]
                    .and_then(|n| flat_normal(&n))
                    .unwrap_or(normals[i]),
                triangle: i as u32,
                emission: le,
                offset: SurfaceOffset::new(normals[i], triangle_scale(*t)),
            });
            set.cdf.push(acc);
        }
        set.total_area = acc as f32;
        set.pdf_area = 1.0 / set.total_area;
        set
    }

    /// True when the scene has no emitter (NEE is skipped).
    pub fn is_empty(&self) -> bool {
        self.emitters.is_empty()
    }

    /// Total emitting area.
    pub fn total_area(&self) -> f32 {
        self.total_area
    }

    /// Area density of NEE at any point of an emitting triangle.
    pub fn pdf_area(&self) -> f32 {
        self.pdf_area
    }

    /// A point with density 1/area: `pick` chooses the triangle, `u` the point on it.
    // Inlined into both shading loops of `Tracer::trace`: with two callers the compiler
    // would call it out of line, at 5 % more instructions on cbox (callgrind).
    #[inline(always)]
    pub fn sample(&self, pick: f32, u: Vec2) -> Option<LightPoint> {
        let total = *self.cdf.last()?;
        let target = f64::from(pick) * total;
        let k = self
            .cdf
            .partition_point(|&c| c <= target)
            .min(self.cdf.len() - 1);
        let e = &self.emitters[k];
        let [a, b, c] = e.vertices;
        // Uniform barycentrics by the square-root parametrisation.
        let su = u.x.sqrt();
        let (b1, b2) = (su * (1.0 - u.y), su * u.y);
        let b0 = 1.0 - b1 - b2;
        let n = match e.vertex_normals {
            Some([n0, n1, n2]) => {
                let n = (b0 * n0 + b1 * n1 + b2 * n2).normalize_or_zero();
                if n != Vec3::ZERO { n } else { e.normal }
            }
            None => e.flat_normal,
        };
        Some(LightPoint {
            triangle: e.triangle,
            p: b0 * a + b1 * b + b2 * c,
            n,
            ng: e.normal,
            pdf_area: self.pdf_area,
            emission: e.emission,
            offset: e.offset,
        })
    }
}
