//! `equiv` of two 30-character expressions at depth 6 (every depth 1..=6,
//! every importance band), under the universal graph.

use crex::machine::Graph;
use crex::verify::{Verdict, equiv};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    // The first pair is equivalent, so `equiv` runs every depth 1..=6 in all
    // 11 bands: `<DS>` and `<SD>` take the same rays from the same view, and
    // `(DG)*` and `(GD)*` both run until no D or G ray is left. The second
    // repeats `(DG)` only twice and differs at depth 3 (`GGG`), so `equiv`
    // stops at the first witness.
    let pairs = [
        (
            "equal",
            "TTM{RSGDTTRSG}(DG)*<DS>2T{RS}M",
            "TTM{RSGDTTRSG}(GD)*<SD>2T{RS}M",
        ),
        (
            "different",
            "TTM{RSGDTTRSG}(DG)*<DS>2T{RS}M",
            "TTM{RSGDTTRSG}(DG)2<SD>2T{RS}M",
        ),
    ];
    for (name, a, b) in pairs {
        assert_eq!((a.len(), b.len()), (30, 30));
        let (a, b) = (crex::check_str(a).unwrap(), crex::check_str(b).unwrap());
        let verdict = equiv(&a, &b, &Graph::UNIVERSAL, 6).unwrap();
        assert_eq!(
            matches!(verdict, Verdict::Equivalent { .. }),
            name == "equal"
        );
        c.bench_function(&format!("equiv_depth6_30chars_{name}"), |bench| {
            bench.iter(|| equiv(black_box(&a), black_box(&b), &Graph::UNIVERSAL, 6).unwrap())
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
