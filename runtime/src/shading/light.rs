//! Area lights: every triangle whose material emits. Each radiates its constant radiance into
//! the hemisphere of its front (shading) normal only, like the reference's `area` emitter.
//! Next-event estimation picks an emitter with probability proportional to its area and a
//! point uniformly on it, so the density is 1 / (total emitting area) everywhere on the
//! lights. For a scene with one emitter shape (both references) this is exactly the
//! reference's strategy; with several, the reference first picks a shape uniformly.
//!
//! Two flat emitting triangles that make a parallelogram (a quad light, as a rectangle
//! emitter exported as a mesh is) are sampled as one: the 2D sample maps linearly onto the
//! parallelogram, as the reference samples its `rectangle` shape, so the stratification of
//! the sampler's light pair carries over to the whole light. Picking one of the two
//! triangles with a separate number instead would scatter each triangle's share of the
//! samples at random over it. The density is unchanged (the two triangles have equal areas),
//! and a light of one emitter draws no pick at all ([`LightSet::needs_pick`]).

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
    (bits(*n0) == bits(*n1) && bits(*n1) == bits(*n2)).then_some(*n0)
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
    /// For a parallelogram: `vertices` are its corner and the ends of its two edges from
    /// there (`[p0, p1, p3]`, the triangle above being `p0 p1 p2`), and this is the other
    /// triangle, `p0 p2 p3`, where the parameters have t > s.
    second: Option<Half>,
}

/// What a point on the second triangle of a parallelogram reports of its own triangle.
#[derive(Clone, Copy, Debug)]
struct Half {
    normal: Vec3,
    flat_normal: Vec3,
    triangle: u32,
    offset: SurfaceOffset,
}

impl Emitter {
    fn area(&self) -> f64 {
        let [a, b, c] = self.vertices.map(|p| p.as_dvec3());
        // In f64: the squared length of an f32 cross product overflows for edges beyond
        // about 4e9, which would make the total area, and so every light pdf, meaningless.
        let twice = (b - a).cross(c - a).length();
        if self.second.is_some() {
            twice
        } else {
            0.5 * twice
        }
    }

    /// The parallelogram of `self` and `other` when they are two flat triangles of one
    /// emission and orientation whose union is one: they share an edge (the diagonal) and
    /// their other corners are symmetric about its middle.
    fn parallelogram(&self, other: &Emitter) -> Option<Emitter> {
        if self.second.is_some()
            || other.second.is_some()
            || self.vertex_normals.is_some()
            || other.vertex_normals.is_some()
            || bits(self.emission) != bits(other.emission)
            || self.normal.dot(other.normal) < 1.0 - 1e-6
        {
            return None;
        }
        let shared: Vec<Vec3> = self
            .vertices
            .into_iter()
            .filter(|&v| other.vertices.iter().any(|&w| bits(v) == bits(w)))
            .collect();
        if shared.len() != 2 {
            return None;
        }
        let own = |t: &Emitter| {
            t.vertices
                .into_iter()
                .find(|&v| shared.iter().all(|&s| bits(s) != bits(v)))
        };
        let (p, q) = (own(self)?, own(other)?);
        let (u, v) = (shared[0], shared[1]);
        let [pd, qd, ud, vd] = [p, q, u, v].map(|x| x.as_dvec3());
        let scale = pd
            .abs()
            .max(qd.abs())
            .max(ud.abs())
            .max(vd.abs())
            .max_element();
        let size = (pd - ud).length().max((qd - ud).length());
        // A NaN size compares false, so it is refused with the degenerate ones.
        let degenerate = size.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater);
        if degenerate || (pd + qd - ud - vd).length() > 1e-5 * scale.max(size) {
            return None;
        }
        // The corner u, the edges towards this triangle's own corner and the other's.
        Some(Emitter {
            vertices: [u, p, q],
            second: Some(Half {
                normal: other.normal,
                flat_normal: other.flat_normal,
                triangle: other.triangle,
                offset: other.offset,
            }),
            ..*self
        })
    }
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
        let mut emitters = Vec::new();
        for (i, t) in triangles.iter().enumerate() {
            let le = emission(i);
            let emits = le.max_element() > 0.0;
            if !emits {
                continue;
            }
            let emitter = Emitter {
                vertices: *t,
                normal: normals[i],
                vertex_normals: vertex_normals[i].filter(|n| flat_normal(n).is_none()),
                flat_normal: vertex_normals[i]
                    .and_then(|n| flat_normal(&n))
                    .unwrap_or(normals[i]),
                triangle: i as u32,
                emission: le,
                offset: SurfaceOffset::new(normals[i], triangle_scale(*t)),
                second: None,
            };
            if emitter.area() > 0.0 {
                emitters.push(emitter);
            }
        }
        let mut set = LightSet::default();
        let mut acc = 0.0f64;
        for e in pair_parallelograms(emitters) {
            acc += e.area();
            set.emitters.push(e);
            set.cdf.push(acc);
        }
        set.total_area = acc as f32;
        set.pdf_area = 1.0 / set.total_area;
        set
    }

    /// The number of emitters a sample chooses among (a parallelogram of two triangles is
    /// one).
    pub fn len(&self) -> usize {
        self.emitters.len()
    }

    /// Whether [`LightSet::sample`] reads its `pick`: not for a light of one emitter.
    pub fn needs_pick(&self) -> bool {
        self.emitters.len() > 1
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

    /// A point with density 1/area: `pick` chooses the emitter (read only where
    /// [`LightSet::needs_pick`]), `u` the point on it.
    // Inlined into both shading loops of `Tracer::trace`: with two callers the compiler
    // would call it out of line, at 5 % more instructions on cbox (callgrind).
    #[inline(always)]
    pub fn sample(&self, pick: f32, u: Vec2) -> Option<LightPoint> {
        let k = if self.emitters.len() == 1 {
            0
        } else {
            let target = f64::from(pick) * *self.cdf.last()?;
            self.cdf
                .partition_point(|&c| c <= target)
                .min(self.cdf.len() - 1)
        };
        let e = &self.emitters[k];
        let [a, b, c] = e.vertices;
        if let Some(half) = e.second {
            let p = a + u.x * (b - a) + u.y * (c - a);
            let (normal, flat_normal, triangle, offset) = if u.y > u.x {
                (half.normal, half.flat_normal, half.triangle, half.offset)
            } else {
                (e.normal, e.flat_normal, e.triangle, e.offset)
            };
            return Some(LightPoint {
                triangle,
                p,
                n: flat_normal,
                ng: normal,
                pdf_area: self.pdf_area,
                emission: e.emission,
                offset,
            });
        }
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

/// A vector as the bit patterns of its coordinates: a mesh's shared corners are the same
/// floats, and bits tell −0 from +0 and compare a NaN equal to itself.
fn bits(v: Vec3) -> [u32; 3] {
    v.to_array().map(f32::to_bits)
}

/// The emitters with every pair of triangles that make a parallelogram
/// ([`Emitter::parallelogram`]) joined into one, in the order of their first triangles.
fn pair_parallelograms(emitters: Vec<Emitter>) -> Vec<Emitter> {
    let edge = |a: Vec3, b: Vec3| {
        let (a, b) = (bits(a), bits(b));
        if a <= b { (a, b) } else { (b, a) }
    };
    // Each edge's first emitter still unpaired.
    let mut by_edge: std::collections::HashMap<_, usize> = std::collections::HashMap::new();
    let mut partner: Vec<Option<(usize, Emitter)>> = vec![None; emitters.len()];
    for (j, e) in emitters.iter().enumerate() {
        let [a, b, c] = e.vertices;
        for (x, y) in [(a, b), (b, c), (c, a)] {
            if partner[j].is_some() {
                break;
            }
            match by_edge.get(&edge(x, y)) {
                Some(&i) if partner[i].is_none() && i != j => {
                    if let Some(joined) = emitters[i].parallelogram(e) {
                        partner[i] = Some((j, joined));
                        partner[j] = Some((i, joined));
                    }
                }
                Some(_) => {}
                None => {
                    by_edge.insert(edge(x, y), j);
                }
            }
        }
    }
    emitters
        .iter()
        .enumerate()
        .filter_map(|(i, e)| match partner[i] {
            Some((j, joined)) => (i < j).then_some(joined),
            None => Some(*e),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(triangles: &[[Vec3; 3]], emission: &[Vec3]) -> LightSet {
        let normals: Vec<Vec3> = triangles
            .iter()
            .map(|[a, b, c]| (*b - *a).cross(*c - *a).normalize())
            .collect();
        LightSet::new(triangles, &normals, &vec![None; triangles.len()], |i| {
            emission[i]
        })
    }

    /// A unit square light at height 2 facing down, as two triangles along its diagonal.
    fn square() -> [[Vec3; 3]; 2] {
        let p = |x: f32, z: f32| Vec3::new(x, 2.0, z);
        [
            [p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)],
            [p(0.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)],
        ]
    }

    #[test]
    fn a_quad_of_two_triangles_is_one_emitter_sampled_as_a_parallelogram() {
        let lights = set(&square(), &[Vec3::ONE; 2]);
        assert_eq!(lights.len(), 1);
        assert!(!lights.needs_pick());
        assert!((lights.total_area() - 1.0).abs() < 1e-6);
        // A 16 × 16 grid of cell centres lands one point in each cell of the square: the
        // map is linear, so stratification carries over.
        let mut cells = [0u32; 256];
        for i in 0..256 {
            let u = Vec2::new((i % 16) as f32 + 0.5, (i / 16) as f32 + 0.5) / 16.0;
            let lp = lights.sample(0.3, u).unwrap();
            assert!((lp.p.y - 2.0).abs() < 1e-6);
            assert!((lp.pdf_area - 1.0).abs() < 1e-6);
            let (x, z) = ((lp.p.x * 16.0) as usize, (lp.p.z * 16.0) as usize);
            cells[z * 16 + x] += 1;
            // The point reports the triangle it lies in: the first below the diagonal x = z.
            let expected = if lp.p.z > lp.p.x { 1 } else { 0 };
            assert_eq!(lp.triangle, expected, "{}", lp.p);
        }
        assert!(cells.iter().all(|&c| c == 1));
    }

    #[test]
    fn triangles_that_are_no_parallelogram_stay_apart() {
        let [t0, mut t1] = square();
        // A kite: the far corner moved along the diagonal.
        t1[2] = Vec3::new(-0.5, 2.0, 1.5);
        assert_eq!(set(&[t0, t1], &[Vec3::ONE; 2]).len(), 2);
        // The square, but of two emissions.
        let [t0, t1] = square();
        let two = set(&[t0, t1], &[Vec3::ONE, Vec3::splat(2.0)]);
        assert_eq!(two.len(), 2);
        assert!(two.needs_pick());
        // Each triangle still gets half the picks, by area.
        assert_eq!(two.sample(0.25, Vec2::splat(0.5)).unwrap().triangle, 0);
        assert_eq!(two.sample(0.75, Vec2::splat(0.5)).unwrap().triangle, 1);
        // Facing opposite ways.
        let [t0, t1] = square();
        let flipped = [t0, [t1[0], t1[2], t1[1]]];
        assert_eq!(set(&flipped, &[Vec3::ONE; 2]).len(), 2);
    }

    #[test]
    fn quads_pair_up_among_many_triangles() {
        // Two squares side by side (sharing an edge that is no diagonal) and a lone triangle.
        let [a0, a1] = square();
        let shift = Vec3::new(1.0, 0.0, 0.0);
        let (b0, b1) = (a0.map(|p| p + shift), a1.map(|p| p + shift));
        let lone = [
            Vec3::new(5.0, 2.0, 0.0),
            Vec3::new(6.0, 2.0, 0.0),
            Vec3::new(5.0, 2.0, 1.0),
        ];
        let lights = set(&[a0, a1, b0, b1, lone], &[Vec3::ONE; 5]);
        assert_eq!(lights.len(), 3);
        assert!((lights.total_area() - 2.5).abs() < 1e-6);
    }
}
