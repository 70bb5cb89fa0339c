//! Front-end throughput: parse + check, on many short lines and on one
//! long expression. `cargo bench -p crex --bench front_end`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

mod front_end_lines;
use front_end_lines::lines;

fn bench(c: &mut Criterion) {
    let lines = lines(100_000);
    let bytes: usize = lines.iter().map(|l| l.len() + 1).sum();
    let mut g = c.benchmark_group("front_end");
    g.sample_size(10);
    g.throughput(Throughput::Bytes(bytes as u64));
    g.bench_function("check_100k_lines", |b| {
        b.iter(|| {
            let mut errors = 0;
            for l in &lines {
                if crex::check_str(black_box(l)).is_err() {
                    errors += 1;
                }
            }
            errors
        })
    });
    let big = "(DGSTRM)*".repeat(1 << 17);
    g.throughput(Throughput::Bytes(big.len() as u64));
    g.bench_function("check_1MiB_expression", |b| {
        b.iter(|| crex::check_str(black_box(&big)).is_ok())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
