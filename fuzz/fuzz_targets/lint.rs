#![no_main]
//! Any bytes: the checker never panics and every span lies inside the input.
libfuzzer_sys::fuzz_target!(|data: &[u8]| crex_tests::fuzz::lint(data));
