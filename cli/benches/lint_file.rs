//! `crex lint --file` on a 100 000-line file, end to end in-process
//! (reading, checking, rendering diagnostics for the lines with errors).
//! `cargo bench -p crex-cli --bench lint_file`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};

#[path = "../../crex/benches/front_end_lines.rs"]
mod front_end_lines;

fn bench(c: &mut Criterion) {
    let text = front_end_lines::lines(100_000).join("\n") + "\n";
    let path = std::env::temp_dir().join(format!("crex-bench-{}.txt", std::process::id()));
    std::fs::write(&path, &text).expect("temp file");
    let mut g = c.benchmark_group("lint_file");
    g.sample_size(10);
    g.throughput(Throughput::Bytes(text.len() as u64));
    for format in ["human", "json"] {
        g.bench_function(format!("100k_lines_{format}"), |b| {
            b.iter(|| {
                let (mut out, mut err) = (Vec::new(), Vec::new());
                let args = [
                    "crex",
                    "lint",
                    "--color=never",
                    "--format",
                    format,
                    "--file",
                ];
                let mut argv: Vec<std::ffi::OsString> = args.iter().map(Into::into).collect();
                argv.push(path.clone().into());
                let code = crex_cli::run(argv, &mut std::io::empty(), &mut out, &mut err);
                assert_eq!(code, 1, "the file has errors");
                out.len() + err.len()
            })
        });
    }
    g.finish();
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, bench);
criterion_main!(benches);
