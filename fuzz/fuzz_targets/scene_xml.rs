#![no_main]
//! Any bytes as a Mitsuba XML scene: the reader never panics, a scene it accepts keeps the
//! limits and its own invariants, and an error names a line of the file.
libfuzzer_sys::fuzz_target!(|data: &[u8]| crex_tests::fuzz_scenes::scene_xml(data));
