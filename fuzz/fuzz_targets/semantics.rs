#![no_main]
//! Random valid expressions (decoded from the fuzzer's bytes by
//! `tests/gen_crex.rs`, so every input is a checked crex) under random
//! transition graphs and depths: the reference machine, the interpreter on
//! the lowered plan and on the optimised plan execute the same paths in every
//! importance band, the language is prefix-closed, and every run stays
//! within its plan's printed bound.

#[path = "../../tests/gen_crex.rs"]
mod gen_crex;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let case = gen_crex::case(data);
    let checked = crex::check_str(&case.src)
        .unwrap_or_else(|e| panic!("the generator made an invalid crex `{}`: {e:?}", case.src));
    if let Err(e) = crex::verify::agree(&checked, &case.graph, case.depth) {
        panic!("{e} (graph {})", case.graph);
    }
});
