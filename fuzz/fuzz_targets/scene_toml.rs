#![no_main]
//! Any bytes as a TOML scene file: loading never panics, and gives a scene within the
//! triangle limit or an error.
libfuzzer_sys::fuzz_target!(|data: &[u8]| crex_tests::fuzz::scene_toml(data));
