//! The generated input shared by the front-end benches.

/// A deterministic mix of realistic expressions: the paper's, nested
/// groups with multipliers, and one in ten with an error.
pub fn lines(n: usize) -> Vec<String> {
    let base = [
        "TTM{RSGDTTRSG}",
        "TT{TTMRSGD}2",
        "MT{TRSGD}3",
        "(DGSTRM)*",
        "T{RSGM}",
        "<(DS)M>2{D G S}",
        "((D2S)3<MT>)*",
        "{D*}",
        "T{RS(GM)",
        "D01",
    ];
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    (0..n)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let a = base[(state % 10) as usize];
            let b = base[((state >> 8) % 7) as usize];
            format!("{a}{b}")
        })
        .collect()
}
