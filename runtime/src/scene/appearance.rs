//! What a scene may have beyond triangles and constant materials: texture coordinates,
//! image textures on diffuse reflectance, two-sided materials and an environment light.
//!
//! Kept apart from the triangles so that a scene without any of them pays nothing: the
//! tracer asks once per batch whether the scene has an [`Appearance`] and runs a shading
//! loop compiled without these lookups when it does not.

use glam::{Vec2, Vec3};

use super::texture::Texture;
use crate::shading::environment::Environment;

/// A material's reflectance read from a texture: texel × `factor`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Textured {
    /// Index into [`Appearance::textures`].
    pub texture: u32,
    /// Per-channel factor applied to the texel (1 for a plain diffuse; the coat's mapping of
    /// the reference's `plastic` scales its reflectance, see the Mitsuba loader).
    pub factor: Vec3,
}

/// Texture coordinates, textures, two-sidedness and the environment of a scene.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Appearance {
    /// Per triangle, in the order given to [`super::Scene::new`]: the texture coordinates of
    /// its vertices (the reference's convention, see [`super::texture`]), or `None` for the
    /// reference's default of the barycentric coordinates (b1, b2). Empty: none anywhere.
    pub uvs: Vec<Option<[Vec2; 3]>>,
    /// Per material: where its reflectance comes from a texture.
    pub textured: Vec<Option<Textured>>,
    /// Per material: whether its back side scatters like its front (the reference's
    /// `twosided`); emission stays front-only.
    pub two_sided: Vec<bool>,
    /// The textures.
    pub textures: Vec<Texture>,
    /// Light from infinitely far away, seen by escaping rays and sampled by NEE.
    pub environment: Option<Environment>,
    /// Probability with which next-event estimation samples the environment rather than the
    /// emitting triangles (1 without triangles, ½ with both); set by the scene.
    pub(crate) environment_pick: f32,
}

impl Appearance {
    /// An appearance with nothing in it for `materials` materials.
    pub fn for_materials(materials: usize) -> Appearance {
        Appearance {
            textured: vec![None; materials],
            two_sided: vec![false; materials],
            ..Appearance::default()
        }
    }

    /// Whether it changes anything: otherwise the scene keeps none.
    pub fn is_empty(&self) -> bool {
        self.environment.is_none()
            && self.textured.iter().all(Option::is_none)
            && !self.two_sided.iter().any(|&b| b)
    }

    /// The texture coordinates of triangle `i` at barycentrics (b1, b2).
    #[inline]
    pub fn uv(&self, i: usize, b1: f32, b2: f32) -> Vec2 {
        match self.uvs.get(i).copied().flatten() {
            Some([t0, t1, t2]) => (1.0 - b1 - b2) * t0 + b1 * t1 + b2 * t2,
            None => Vec2::new(b1, b2),
        }
    }

    /// The environment and the probability of sampling it, if there is one.
    #[inline]
    pub fn environment(&self) -> Option<(&Environment, f32)> {
        self.environment
            .as_ref()
            .map(|e| (e, self.environment_pick))
    }

    /// A hash of everything, for the scene's fingerprint.
    pub(crate) fn hash_into(&self, h: &mut impl std::hash::Hasher) {
        use std::hash::Hash;
        for uv in &self.uvs {
            uv.map(|t| t.map(|v| v.to_array().map(f32::to_bits)))
                .hash(h);
        }
        for t in &self.textured {
            t.map(|t| (t.texture, t.factor.to_array().map(f32::to_bits)))
                .hash(h);
        }
        self.two_sided.hash(h);
        for t in &self.textures {
            t.hash_into(h);
        }
        if let Some(e) = &self.environment {
            e.hash_into(h);
        }
    }
}
