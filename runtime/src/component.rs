//! Components (the lobe a ray was sampled from) and path strings (the components from the
//! camera to a ray). A ray is identified by (pixel, sample, path string), so the path string
//! is part of the random-number key and of the queue a ray waits in.

/// The material lobe a ray was sampled from: the language's own type, so
/// that queues, plans and path strings all speak of the same six
/// components (in the same order, `D G S T R M`).
pub use crex::Component;

/// The language's path string, packed into 64 bits; its [`PathString::code`] keys the
/// random numbers.
pub use crex::machine::PathString;

/// The longest path string, as a `usize` length. A path therefore has at most
/// `MAX_PATH_LEN + 1` segments ([`crate::scene::MAX_DEPTH`]).
pub const MAX_PATH_LEN: usize = PathString::MAX_LEN as usize;
