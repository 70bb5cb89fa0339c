//! Physically based component path tracer: the ray backend of crex.
//!
//! The rendering half of the pipeline, one way through and typed at each step:
//!
//! ```text
//! Scene (shared, never changed) + crex::Checked ──ScenePlan::bind──▶ ScenePlan
//! importance::Source::evaluate(&Scene, &ScenePlan, …, &RenderOptions) ──▶ ImportanceMap
//! render(&Scene, &ScenePlan, Option<&ImportanceMap>, &SampleBudget, samples, &RenderOptions)
//!     ──▶ Rendered { image, stats, plan_stats, seconds }
//! ```
//!
//! A bound plan renders only the scene it was pruned for, a map only an image of its size;
//! every stage takes the same [`RenderOptions`], so seed, size, depth and threads hold for
//! the snapshot and the maps as for the image.
//!
//! Modules, one stage each:
//! * [`scene`]: OBJ/MTL, scene files (TOML) and the reference renderer's JSON, built-in
//!   scenes, camera, materials;
//! * [`scene_plan`]: a crex lowered and pruned for one scene ([`ScenePlan`]);
//! * [`geometry`]: the BVH, the watertight triangle test, self-intersection offsets;
//! * [`shading`]: one module per lobe, area lights, MIS;
//! * [`sampling`]: random numbers keyed by ray identity;
//! * [`component`]: components and packed path strings;
//! * [`wavefront`]: rays as data, batches of one component, per-component queues;
//! * [`backend`]: the tracer as crex's ray backend, the transition graph, the branching probe;
//! * [`mod@render`]: the one render entry point — tiles, sample passes, budgets;
//! * [`importance`]: importance maps (files, saliency of the snapshot, task maps);
//! * [`irradiance`]: Ward's irradiance cache for the `D` component, its accuracy modulated
//!   by importance;
//! * [`film`]: images, the f64 accumulation film, EXR/PNG;
//! * [`limits`]: the resource limits of every input, and the bounded file reader;
//! * [`output`]: output files written all of a command's or none, never through a symlink;
//! * [`aov`]: the importance and component maps as layers and legends;
//! * [`metrics`]: error against a reference (RMSE, relMSE, ꟻLIP, inside and outside an
//!   importance mask);
//! * [`mod@reference`]: comparison with the Mitsuba references of the built-in scenes;
//! * [`mod@bench`]: run time against error, the engine of `crex bench` (a `BenchSpec` in,
//!   `Results` out), and the ray-throughput benchmarks' ray sets.

#![deny(unsafe_code)]

pub mod animate;
pub mod aov;
pub mod backend;
pub mod bench;
pub mod component;
pub mod cost;
pub mod farm;
pub mod film;
pub mod geometry;
pub mod importance;
pub mod irradiance;
pub mod limits;
pub mod metrics;
pub mod osd;
pub mod output;
pub mod rays;
pub mod reference;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod scene_plan;
pub mod schedule;
pub mod shading;
pub mod tiles;
pub mod wavefront;

pub use component::{Component, PathString};
pub use film::{Image, Splat};
pub use importance::ImportanceMap;
pub use render::{RENDERER_VERSION, RenderError, RenderOptions, Rendered, SampleBudget, render};
pub use sampling::Sampler;
pub use scene::{Scene, builtin};
pub use scene_plan::ScenePlan;
pub use wavefront::{PathRay, Queues, Tracer};
