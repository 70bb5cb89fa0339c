//! Physically based component path tracer: the ray backend of crex.
//!
//! Stages, one module each: [`scene`] (OBJ/MTL loading, built-in scenes, materials),
//! [`geometry`] (BVH, watertight triangle test, self-intersection offsets), [`shading`] (one
//! module per lobe, area lights, MIS), [`sampling`] (random numbers keyed by ray identity),
//! [`wavefront`] (rays as data, batches per component, per-component queues), [`film`]
//! (images, EXR/PNG) and [`mod@render`] (parallel whole-image rendering). [`metrics`] measures
//! error against a reference (RMSE, relMSE, ꟻLIP, inside and outside an importance mask). [`mod@reference`] compares
//! images with the Mitsuba references shipped with the built-in scenes. [`mod@bench`] measures
//! run time against error (the engine of `crex bench`) and holds the ray-throughput
//! benchmarks' workloads.

pub mod aov;
pub mod backend;
pub mod bench;
pub mod component;
pub mod film;
pub mod geometry;
pub mod importance;
pub mod metrics;
pub mod reference;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod scene_plan;
pub mod shading;
pub mod wavefront;

pub use component::{Component, PathString};
pub use film::{Image, Splat};
pub use importance::ImportanceMap;
pub use render::{RENDERER_VERSION, RenderError, RenderOptions, Rendered, SampleBudget, render};
pub use sampling::Sampler;
pub use scene::{Scene, builtin};
pub use scene_plan::ScenePlan;
pub use wavefront::{PathRay, Queues, Tracer};
