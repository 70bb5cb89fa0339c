#![no_main]
//! Any bytes as a PLY mesh: the reader never panics, and a mesh it accepts is no larger
//! than its input, indexes only its vertices and has finite attributes.
libfuzzer_sys::fuzz_target!(|data: &[u8]| crex_tests::fuzz_scenes::scene_ply(data));
