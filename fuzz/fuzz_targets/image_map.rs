#![no_main]
//! Any bytes as a PNG and as an EXR importance map: reading never panics, and gives a map
//! within the pixel limit with values in [0, 1], or an error.
libfuzzer_sys::fuzz_target!(|data: &[u8]| crex_tests::fuzz::image_map(data));
