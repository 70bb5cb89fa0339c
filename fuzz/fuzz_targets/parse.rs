#![no_main]
//! Any bytes: the parser never panics, and a tree it accepts prints to a
//! canonical form that parses to the same shape and prints the same again.
libfuzzer_sys::fuzz_target!(|data: &[u8]| crex_tests::fuzz::parse(data));
