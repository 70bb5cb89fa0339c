#![no_main]
//! Any bytes as an OBJ model and its MTL library (split at a line `---`): loading never
//! panics, and gives a scene within the triangle limit or an error.
libfuzzer_sys::fuzz_target!(|data: &[u8]| crex_tests::fuzz::scene_obj(data));
