//! # crex — the component regular expression of selective rendering
//!
//! A crex such as `TTM{RSGDTTRSG}` tells a ray tracer which light-transport
//! components to compute (`D` indirect diffuse, `G` glossy, `S` specular,
//! `T`/`R` dielectric transmission/reflection, `M` mirror), in which order,
//! how often, and — inside `{ }` — only where a per-pixel importance map is
//! high enough.
//!
//! The crate is one pipeline, one stage per module:
//!
//! ```text
//! &[u8] ──syntax::parse──▶ Ast ──check::check──▶ Checked ──▶ (planner, verifier, renderer)
//!                  │                    │
//!                  └── syntax::Error    └── Vec<Diagnostic> (E… errors, W… lints)
//! ```
//!
//! * [`syntax`]: the [`Ast`] with a byte span on every node, a
//!   nom parser that bounds multipliers and nesting, and the canonical printer.
//! * [`check`](mod@check): the static rules and lints, with stable codes; its output,
//!   [`Checked`], is the only input later stages accept.
//! * [`plan`]: `&Checked` → [`Plan`](plan::Plan), the ray-queue instruction
//!   list, and the optimisation passes.
//! * [`machine`]: the plan interpreter, generic over a
//!   [`RayBackend`](machine::RayBackend); the abstract path-string backend;
//!   the reference machine (the oracle).
//! * [`verify`]: the executed-path language — coverage, equivalence, the
//!   check of every optimisation pass, the dry run, `fmt --simplify`.
//!
//! ```
//! let checked = crex::check::check_str("TT{TTMRSGD}2").unwrap();
//! assert_eq!(checked.canonical(), "TT{TTMRSGD}2");
//! let errors = crex::check::check_str("{D*}").unwrap_err();
//! assert_eq!(errors[0].code.as_str(), "E0012");
//! ```

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod check;
pub mod machine;
pub mod plan;
pub mod syntax;
pub mod verify;

pub use check::{Checked, Code, Diagnostic, Severity, check, check_bytes, check_str};
pub use syntax::{Ast, Component, Limits, parse, print};
