//! The red-team suite: inputs an adversarial user tries, each with the property a
//! production tool keeps — a clear error and the contract's exit code, bounded memory and
//! time, and no file left behind or written where it should not be. Inputs are generated at
//! test time and kept tiny; the runs that could exhaust memory run under an address-space
//! limit (`prlimit`), so a regression fails the test instead of the machine.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;

use common::{crex, stderr};

/// A fresh, empty scratch folder for one test.
fn fresh(name: &str) -> PathBuf {
    let dir = common::tmp("redteam", name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The names in `dir`, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The CPU seconds a limited run may take: a hang guard (the run is killed past it), far
/// above what any of these runs needs, not a speed target.
const CPU_SECONDS: u32 = 120;

/// Runs `crex` with its address space limited to `mib` MiB and its CPU time to
/// [`CPU_SECONDS`] (by `prlimit`, when the system has it; without it the run is unlimited
/// and only the exit code is checked).
fn crex_limited(mib: u64, args: &[&str]) -> Output {
    let bytes = (mib << 20).to_string();
    let have_prlimit = Command::new("prlimit")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if have_prlimit {
        Command::new("prlimit")
            .arg(format!("--as={bytes}"))
            .arg(format!("--cpu={CPU_SECONDS}"))
            .arg(env!("CARGO_BIN_EXE_crex"))
            .args(args)
            .output()
            .expect("runs")
    } else {
        crex(args)
    }
}

fn code(o: &Output) -> i32 {
    o.status.code().unwrap_or(-1)
}

// ---------------------------------------------------------------------------------------
// Exit codes: 0 ok, 1 a crex failed a check, 2 usage or I/O — for every subcommand.

#[test]
fn every_subcommand_follows_the_exit_code_contract() {
    let dir = fresh("exit-codes");
    let out = dir.join("x.png");
    let o = s(&out);
    let bench_out = dir.join("b");
    let b = s(&bench_out);
    let cases: &[(&[&str], i32)] = &[
        (&["lint", "D"], 0),
        (&["lint", "D("], 1),
        (&["lint", "--max-multiplier", "0", "D"], 2),
        (&["fmt", "D"], 0),
        (&["fmt", "D("], 1),
        (&["fmt", "--check", " D"], 1),
        (&["explain", "E0005"], 0),
        (&["explain", "E9999"], 2),
        (&["plan", "D"], 0),
        (&["plan", "D("], 1),
        (&["coverage", "D"], 0),
        (&["coverage", "D("], 1),
        (&["coverage", "(DGSTRM)*", "--depth", "12"], 1),
        (&["equiv", "D", "D"], 0),
        (&["equiv", "D", "DD"], 1),
        (&["equiv", "D(", "D"], 1),
        (&["equiv", "D", "D", "--depth", "0"], 2),
        (&["dry-run", "D"], 0),
        (&["dry-run", "D("], 1),
        (
            &[
                "render", "--crex", "D(", "--size", "4x4", "--spp", "1", "-o", o,
            ],
            1,
        ),
        (&["render", "--spp", "0", "--size", "4x4", "-o", o], 2),
        (&["saliency", "/no/such/image.png", "-o", o], 2),
        (&["bench", "--crex", "D(", "--out", b], 1),
        (&["bench", "--crex", "D", "--repeat", "0", "--out", b], 2),
        (&["no-such-subcommand"], 2),
    ];
    for (args, want) in cases {
        let r = crex(args);
        assert_eq!(code(&r), *want, "{args:?}: {}", stderr(&r));
    }
    assert!(!out.exists() && !dir.join("b").exists());
}

#[test]
fn equiv_refuses_depth_zero_instead_of_claiming_equivalence() {
    let r = crex(&["equiv", "D", "DD", "--depth", "0"]);
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(!out.contains("equivalent"), "{out}");
    assert!(stderr(&r).contains("--depth"), "{}", stderr(&r));
}

#[test]
fn a_zero_multiplier_limit_is_refused_as_an_option() {
    let r = crex(&["lint", "--max-multiplier", "0", "D2"]);
    assert_eq!(code(&r), 2);
    let e = stderr(&r);
    assert!(e.contains("--max-multiplier"), "{e}");
    assert!(!e.contains("at most 0"), "{e}");
}

#[test]
fn terminal_control_characters_are_escaped_in_human_diagnostics() {
    let dir = fresh("controls");
    // ESC in the file name, C1 CSI (U+009B) and ESC in the expression.
    let file = dir.join("evil\u{1b}[31m.crex");
    std::fs::write(&file, "D\u{9b}2J(\u{1b}[2J\n").unwrap();
    let r = crex(&["lint", "--color", "never", "--file", s(&file)]);
    assert_eq!(code(&r), 1, "{}", stderr(&r));
    let e = stderr(&r);
    assert!(!e.contains('\u{1b}'), "raw ESC in {e:?}");
    assert!(!e.contains('\u{9b}'), "raw CSI in {e:?}");
    assert!(e.contains("\\u{1b}"), "{e}");
}

// ---------------------------------------------------------------------------------------
// Output files: exclusive temporaries, never through a symlink, all or none.

#[cfg(unix)]
#[test]
fn a_symlink_at_the_output_is_replaced_and_its_target_kept() {
    let dir = fresh("symlink-out");
    let victim = dir.join("victim.txt");
    std::fs::write(&victim, b"precious").unwrap();
    let out = dir.join("image.png");
    std::os::unix::fs::symlink(&victim, &out).unwrap();
    let r = crex(&[
        "render",
        "--size",
        "4x4",
        "--spp",
        "1",
        "--crex",
        "D",
        "-o",
        s(&out),
    ]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
    let meta = std::fs::symlink_metadata(&out).unwrap();
    assert!(meta.file_type().is_file(), "the output is still a symlink");
    assert!(std::fs::read(&out).unwrap().starts_with(b"\x89PNG"));
    assert_eq!(entries(&dir), vec!["image.png", "victim.txt"]);
}

#[test]
fn an_aov_that_cannot_be_written_leaves_no_output_at_all() {
    let dir = fresh("aov-fail");
    let out = dir.join("img.exr");
    // The components map's name is taken by a folder: refused before rendering, and neither
    // the image nor the other AOV is written.
    std::fs::create_dir(dir.join("img.components.png")).unwrap();
    let r = crex(&[
        "render",
        "--size",
        "4x4",
        "--spp",
        "1",
        "--crex",
        "D{D}",
        "--aov",
        "importance,components",
        "-o",
        s(&out),
    ]);
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    assert!(stderr(&r).contains("img.components.png"), "{}", stderr(&r));
    assert_eq!(entries(&dir), vec!["img.components.png"]);
}

#[test]
fn the_longest_legal_output_name_renders_and_a_longer_one_is_refused_first() {
    let dir = fresh("long-name");
    let limit = crex_runtime::output::name_limit(&dir) as usize;
    let longest = dir.join(format!("{}.png", "n".repeat(limit - 4)));
    let r = crex(&[
        "render",
        "--size",
        "4x4",
        "--spp",
        "1",
        "--crex",
        "D",
        "-o",
        s(&longest),
    ]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    assert!(longest.exists());
    let too_long = dir.join(format!("{}.png", "n".repeat(limit - 3)));
    let start = std::time::Instant::now();
    // A render that would take minutes is refused before it starts.
    let r = crex(&[
        "render",
        "--size",
        "4096x4096",
        "--spp",
        "64",
        "-o",
        s(&too_long),
    ]);
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    assert!(stderr(&r).contains("at most"), "{}", stderr(&r));
    assert!(start.elapsed().as_secs() < 30);
    assert_eq!(entries(&dir).len(), 1);
}

#[test]
fn a_failed_bench_leaves_no_files_and_no_empty_folder() {
    let dir = fresh("bench-fail");
    let blocker = dir.join("file");
    std::fs::write(&blocker, b"").unwrap();
    let out = dir.join("nested").join("out");
    // The Markdown table cannot be written (its folder would be under a file): the bench
    // fails at the end, after rendering.
    let r = crex(&[
        "bench",
        "--crex",
        "D",
        "--spp-list",
        "1",
        "--size",
        "8x8",
        "--reference-spp",
        "2",
        "--repeat",
        "1",
        "--table",
        s(&blocker.join("table.md")),
        "--out",
        s(&out),
    ]);
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    // The reference cache is kept (it is valid and costly); results, plots and the table are
    // all absent, and no folder the bench created is left empty.
    assert!(!out.join("results.csv").exists());
    assert!(!out.join("results.json").exists());
    assert!(!out.join("error_vs_time.svg").exists());
    let mut stack = vec![dir.join("nested")];
    while let Some(d) = stack.pop() {
        if !d.exists() {
            continue;
        }
        let inside: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
        assert!(!inside.is_empty(), "empty folder {} left", d.display());
        for e in inside {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
}

#[cfg(unix)]
#[test]
fn sigterm_during_the_write_removes_the_temporary() {
    let dir = fresh("sigterm");
    let out = dir.join("big.png");
    let mut child = Command::new(env!("CARGO_BIN_EXE_crex"))
        .args([
            "render",
            "--size",
            "4096x4096",
            "--spp",
            "1",
            "--crex",
            "D",
            "--quiet",
            "-o",
            s(&out),
        ])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait for the temporary of the final write (the one made by the writability check is
    // removed at once), then interrupt.
    let start = std::time::Instant::now();
    let mut seen = false;
    while start.elapsed().as_secs() < 120 {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if entries(&dir).iter().any(|n| n.ends_with(".tmp")) {
            seen = true;
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    if seen {
        let killed = Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
    }
    let status = child.wait().unwrap();
    assert!(seen, "no temporary seen; the render ended with {status}");
    if status.code() == Some(130) {
        assert_eq!(entries(&dir), Vec::<String>::new(), "left behind");
    } else {
        // The write finished before the signal arrived: the output is whole, no temporary.
        assert_eq!(entries(&dir), vec!["big.png"]);
    }
}

// ---------------------------------------------------------------------------------------
// Resource limits, checked before allocating.

/// A tiny valid EXR whose header then claims `side × side` pixels: the data and display
/// windows patched in place (the offset table no longer fits, which a decoder that
/// allocates from the header never gets to see).
fn exr_bomb(path: &Path, side: i32) {
    use exr::prelude::*;
    let channels = SpecificChannels::rgb(|_: Vec2<usize>| (0.5f32, 0.5f32, 0.5f32));
    Image::from_channels((1, 1), channels)
        .write()
        .to_file(path)
        .unwrap();
    let mut bytes = std::fs::read(path).unwrap();
    for name in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = bytes
            .windows(name.len())
            .position(|w| w == name)
            .expect("the attribute is there")
            + name.len()
            + 4;
        bytes[at + 8..at + 12].copy_from_slice(&(side - 1).to_le_bytes());
        bytes[at + 12..at + 16].copy_from_slice(&(side - 1).to_le_bytes());
    }
    std::fs::write(path, bytes).unwrap();
}

/// The CRC-32 of PNG chunks (ISO 3309), bit by bit: the test's PNGs are a few bytes.
fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A PNG that declares `width × height` 8-bit grey pixels in its header and holds no pixel
/// data.
fn png_header_only(path: &Path, width: u32, height: u32) {
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |kind: &[u8], data: &[u8]| {
        png.extend((data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend(data);
        png.extend(&body);
        png.extend(crc32(&body).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend(width.to_be_bytes());
    ihdr.extend(height.to_be_bytes());
    ihdr.extend([8, 0, 0, 0, 0]);
    chunk(b"IHDR", &ihdr);
    // The start of a zlib stream and nothing more: decoders read the header up to here.
    chunk(b"IDAT", &[0x78, 0x9c]);
    chunk(b"IEND", &[]);
    std::fs::write(path, png).unwrap();
}

#[test]
fn an_exr_header_declaring_ten_billion_pixels_is_refused_before_allocating() {
    let dir = fresh("exr-bomb");
    let bomb = dir.join("bomb.exr");
    exr_bomb(&bomb, 100_000);
    assert!(std::fs::metadata(&bomb).unwrap().len() < 1000);
    let out = dir.join("o.png");
    let map = format!("file:{}", s(&bomb));
    let bench_out = dir.join("b");
    let runs: [Vec<&str>; 3] = [
        vec![
            "render",
            "--size",
            "8x8",
            "--spp",
            "1",
            "--crex",
            "D{D}",
            "--importance",
            &map,
            "-o",
            s(&out),
        ],
        vec!["saliency", s(&bomb), "-o", s(&out)],
        vec![
            "bench",
            "--crex",
            "D",
            "--size",
            "8x8",
            "--spp-list",
            "1",
            "--reference",
            s(&bomb),
            "--out",
            s(&bench_out),
        ],
    ];
    for args in runs {
        let r = crex_limited(512, &args);
        assert_eq!(code(&r), 2, "{args:?}: {}", stderr(&r));
        let e = stderr(&r);
        assert!(e.contains("100000x100000"), "{args:?}: {e}");
        assert!(e.contains("16384"), "{args:?}: {e}");
    }
    assert_eq!(entries(&dir), vec!["bomb.exr"]);
}

/// A 4×4 EXR of 702 bytes whose tiles are declared 64×8388672 (found by the `image_map` fuzz
/// target): the decoder allocates a whole tile per block, so tiles are bounded like images.
#[test]
fn an_exr_declaring_giant_tiles_for_a_tiny_image_is_refused_before_allocating() {
    let dir = fresh("exr-tiles");
    let bomb = dir.join("tiles.exr");
    std::fs::write(
        &bomb,
        include_bytes!(
            "../../fuzz/regressions/image_map/oom-2fbd1d52dbdf7ca05a667cc10c5820d04ba2a4ee"
        ),
    )
    .unwrap();
    let out = dir.join("o.png");
    let map = format!("file:{}", s(&bomb));
    let runs: [Vec<&str>; 2] = [
        vec![
            "render",
            "--size",
            "8x8",
            "--spp",
            "1",
            "--crex",
            "D{D}",
            "--importance",
            &map,
            "-o",
            s(&out),
        ],
        vec!["saliency", s(&bomb), "-o", s(&out)],
    ];
    for args in runs {
        let r = crex_limited(512, &args);
        assert_eq!(code(&r), 2, "{args:?}: {}", stderr(&r));
        let e = stderr(&r);
        assert!(e.contains("tiles of 64x8388672"), "{args:?}: {e}");
    }
    assert_eq!(entries(&dir), vec!["tiles.exr"]);
}

#[test]
fn a_png_declaring_sixteen_thousand_squared_is_refused_before_decoding() {
    let dir = fresh("png-bomb");
    let big = dir.join("big.png");
    png_header_only(&big, 16000, 16000);
    let out = dir.join("o.png");
    let map = format!("file:{}", s(&big));
    for args in [
        vec!["saliency", s(&big), "-o", s(&out)],
        vec![
            "render",
            "--size",
            "32x32",
            "--spp",
            "1",
            "--crex",
            "D{D}",
            "--importance",
            &map,
            "-o",
            s(&out),
        ],
    ] {
        let r = crex_limited(512, &args);
        assert_eq!(code(&r), 2, "{args:?}: {}", stderr(&r));
        assert!(
            stderr(&r).contains("--max-image-pixels"),
            "{args:?}: {}",
            stderr(&r)
        );
    }
    // The flag raises the limit: the same file then fails only for its missing data.
    let r = crex_limited(
        1024,
        &[
            "saliency",
            "--max-image-pixels",
            "300000000",
            s(&big),
            "-o",
            s(&out),
        ],
    );
    assert_eq!(code(&r), 2);
    assert!(!stderr(&r).contains("--max-image-pixels"), "{}", stderr(&r));
    assert!(!out.exists());
}

#[cfg(unix)]
#[test]
fn devices_and_endless_inputs_are_refused_or_read_within_the_limit() {
    let dir = fresh("endless");
    let scene = dir.join("zero.toml");
    std::fs::write(
        &scene,
        "obj = \"/dev/zero\"\n[camera]\norigin = [0, 0, 1]\ntarget = [0, 0, 0]\nfov = 40\n",
    )
    .unwrap();
    let out = dir.join("o.png");
    let r = crex_limited(
        512,
        &[
            "render",
            "--allow-outside-references",
            "--scene",
            s(&scene),
            "--size",
            "4x4",
            "--spp",
            "1",
            "-o",
            s(&out),
        ],
    );
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    assert!(stderr(&r).contains("not a regular file"), "{}", stderr(&r));
    let r = crex_limited(512, &["lint", "--file", "/dev/zero"]);
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    assert!(stderr(&r).contains("--max-line-bytes"), "{}", stderr(&r));
    // Lines of newlines only: the total input limit stops it.
    let r = crex_limited(
        512,
        &[
            "lint",
            "--max-input-bytes",
            "100000",
            "--file",
            "/dev/zero",
            "--max-line-bytes",
            "200000",
        ],
    );
    assert_eq!(code(&r), 2);
    assert!(stderr(&r).contains("--max-input-bytes"), "{}", stderr(&r));
    assert!(!out.exists());
}

#[test]
fn thread_counts_are_capped_at_a_small_multiple_of_the_cores() {
    let dir = fresh("threads");
    let out = dir.join("o.png");
    let start = std::time::Instant::now();
    let r = crex(&[
        "render",
        "--threads",
        "100000",
        "--size",
        "4x4",
        "--spp",
        "1",
        "-o",
        s(&out),
    ]);
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    assert!(stderr(&r).contains("per core"), "{}", stderr(&r));
    let r = crex(&[
        "bench",
        "--threads",
        "100000",
        "--crex",
        "D",
        "--out",
        s(&dir.join("b")),
    ]);
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    assert!(stderr(&r).contains("per core"), "{}", stderr(&r));
    assert!(start.elapsed().as_secs() < 30);
    assert_eq!(entries(&dir), Vec::<String>::new());
}

// ---------------------------------------------------------------------------------------
// Time and output linear in the input: `fmt --simplify`, human and JSON `lint`.

#[test]
fn fmt_simplify_is_bounded_on_deep_nesting_and_long_repetition() {
    let nested = |n: usize| format!("{}D{}", "(".repeat(n), ")".repeat(n));
    for (args, want) in [
        (
            vec!["fmt", "--simplify", &nested(256)][..].to_vec(),
            "D".to_string(),
        ),
        (
            vec!["fmt", "--simplify", "--max-nesting", "4096", &nested(4096)],
            "D".to_string(),
        ),
        // Runs longer than the multiplier limit merge as far as it allows.
        (
            vec!["fmt", "--simplify", &"D".repeat(10_000)],
            "D4096D4096D1808".to_string(),
        ),
        (
            vec!["fmt", "--simplify", &"{DS}".repeat(5000)],
            "{DS}4096{DS}904".to_string(),
        ),
    ] {
        let r = crex_limited(512, &args);
        assert_eq!(code(&r), 0, "{}", stderr(&r));
        assert_eq!(String::from_utf8_lossy(&r.stdout).trim(), want);
    }
}

#[test]
fn human_lint_output_of_one_line_is_capped_with_a_count_of_the_rest() {
    let dir = fresh("lint-cap");
    // 20 000 items in one `< >`: each after the first is starved (W0004).
    let file = dir.join("starved.crex");
    std::fs::write(&file, format!("<{}>\n", "D".repeat(20_000))).unwrap();
    let r = crex_limited(512, &["lint", "--color", "never", "--file", s(&file)]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    let e = stderr(&r);
    // Drawing every diagnostic under the 20 KB line would write hundreds of megabytes.
    assert!(e.len() < 1 << 20, "{} bytes of diagnostics", e.len());
    assert!(
        e.contains("19979 more diagnostics are not shown"),
        "{}",
        &e[e.len() - 400..]
    );
    assert!(
        e.contains("19999 warnings in 1 expression"),
        "{}",
        &e[e.len() - 400..]
    );
    // Deep nesting: one W0002 per level, each quoting at most a short excerpt.
    let deep = format!("{}D{}", "(".repeat(4096), ")".repeat(4096));
    let r = crex_limited(
        512,
        &["lint", "--color", "never", "--max-nesting", "4096", &deep],
    );
    assert_eq!(code(&r), 0);
    assert!(r.stderr.len() < 1 << 20, "{} bytes", r.stderr.len());
    let r = crex_limited(
        512,
        &["lint", "--format", "json", "--max-nesting", "4096", &deep],
    );
    // JSON lists every one (4096 lints), each a few hundred bytes, not a copy of the input.
    assert!(r.stdout.len() < 4 << 20, "{} bytes", r.stdout.len());
    let doc: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(doc["warnings"], 4096);
}

#[test]
fn lint_json_of_a_line_with_a_million_warnings_stays_in_bounded_memory() {
    let dir = fresh("lint-json");
    let file = dir.join("million.crex");
    std::fs::write(&file, format!("<{}>\n", "D".repeat(1_000_000))).unwrap();
    let r = crex_limited(512, &["lint", "--format", "json", "--file", s(&file)]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    let doc: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(doc["warnings"], 999_999);
    let kept = doc["diagnostics"].as_array().unwrap().len();
    assert_eq!(kept, crex::check::MAX_LINTS);
    assert_eq!(doc["omitted"], 999_999 - kept);
    let r = crex_limited(512, &["lint", "--color", "never", "--file", s(&file)]);
    assert_eq!(code(&r), 0);
    assert!(stderr(&r).contains("999999 warnings in 1 expression"));
}

// ---------------------------------------------------------------------------------------
// Values: exact importances, escaped control characters, graphs.

#[test]
fn importances_of_any_length_are_parsed_exactly() {
    // `D{DS}` runs `S` for an importance above 1/2 only.
    let cases = [
        (format!("0.5{}1", "0".repeat(40)), true),
        (format!("0.4{}", "9".repeat(60)), false),
        (format!("0.5{}", "0".repeat(60)), false),
        (format!("0.{}", "9".repeat(80)), true),
        (format!("{}1/{}2", "0".repeat(30), "0".repeat(30)), false),
    ];
    for (importance, runs_s) in cases {
        let r = crex(&[
            "coverage",
            "D{DS}",
            "--depth",
            "1",
            "--importance",
            &importance,
        ]);
        assert_eq!(code(&r), 0, "{importance}: {}", stderr(&r));
        let out = String::from_utf8_lossy(&r.stdout);
        let paths = out
            .lines()
            .find(|l| l.starts_with("length 1"))
            .unwrap_or("");
        assert_eq!(
            paths.split_whitespace().any(|w| w == "S"),
            runs_s,
            "{importance}: {out}"
        );
        // The band is stated, and the value as written when no short ratio is it.
        let band = if runs_s {
            "(1/2 < I <= 1)"
        } else {
            "(0 < I <= 1/2)"
        };
        assert!(out.contains(band), "{importance}: {out}");
    }
    for bad in [
        format!("1.{}1", "0".repeat(40)),
        "2/3/4".to_string(),
        "1e-3".into(),
    ] {
        let r = crex(&["coverage", "D{DS}", "--importance", &bad]);
        assert_eq!(code(&r), 2, "{bad}");
        assert!(
            stderr(&r).contains("not an importance in [0, 1]"),
            "{}",
            stderr(&r)
        );
    }
}

#[test]
fn control_characters_in_file_names_are_escaped_in_every_error() {
    let dir = fresh("controls-everywhere");
    let evil = dir.join("a\u{1b}]0;owned\u{7}\u{9b}31m");
    let out = dir.join("o.png");
    let runs: [Vec<String>; 4] = [
        vec![
            "render".into(),
            "--scene".into(),
            format!("{}.toml", s(&evil)),
            "-o".into(),
            s(&out).into(),
        ],
        vec![
            "saliency".into(),
            format!("{}.png", s(&evil)),
            "-o".into(),
            s(&out).into(),
        ],
        vec![
            "render".into(),
            "--size".into(),
            "4x4".into(),
            "--crex".into(),
            "D{D}".into(),
            "--importance".into(),
            format!("file:{}.exr", s(&evil)),
            "-o".into(),
            s(&out).into(),
        ],
        vec!["lint".into(), "--file".into(), s(&evil).into()],
    ];
    for args in runs {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let r = crex(&args);
        assert_eq!(code(&r), 2, "{args:?}: {}", stderr(&r));
        let e = stderr(&r);
        for c in ['\u{1b}', '\u{7}', '\u{9b}'] {
            assert!(!e.contains(c), "{args:?}: raw {c:?} in {e:?}");
        }
        assert!(e.contains("\\u{1b}"), "{args:?}: {e}");
    }
}

#[test]
fn an_empty_graph_is_refused_by_every_subcommand_that_takes_one() {
    for sub in ["plan", "coverage", "dry-run"] {
        let r = crex(&[sub, "D", "--graph", ""]);
        assert_eq!(code(&r), 2, "{sub}: {}", stderr(&r));
        assert!(stderr(&r).contains("the graph is empty"), "{}", stderr(&r));
    }
    let r = crex(&["equiv", "D", "DD", "--graph", " , "]);
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    // A graph with edges that spawn nothing is a graph, and says so.
    let r = crex(&["coverage", "D2", "--graph", ">D,D>"]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
}

// ---------------------------------------------------------------------------------------
// Bench inputs.

/// Writes an RGB EXR of `w × h` pixels of 0.5 with `value` at pixel (1, 0).
fn exr_with(path: &Path, w: usize, h: usize, value: f32) {
    let mut img = crex_runtime::Image::new(w, h);
    for p in &mut img.pixels {
        *p = [0.5; 3];
    }
    img.pixels[1] = [0.5, value, 0.5];
    img.write_exr(path).unwrap();
}

fn bench_args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "bench",
        "--crex",
        "D",
        "--size",
        "8x8",
        "--spp-list",
        "1",
        "--repeat",
        "1",
        "--out",
        out,
    ];
    v.extend(extra);
    if !extra.contains(&"--reference") {
        v.extend(["--reference-spp", "2"]);
    }
    v
}

#[test]
fn bench_refuses_references_and_peers_with_nan_or_infinity() {
    let dir = fresh("bench-nan");
    let out = dir.join("out");
    for value in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let reference = dir.join("ref.exr");
        exr_with(&reference, 8, 8, value);
        let r = crex(&bench_args(s(&out), &["--reference", s(&reference)]));
        assert_eq!(code(&r), 2, "{value}: {}", stderr(&r));
        assert!(
            stderr(&r).contains(&format!("pixel (1, 0) is {value}")),
            "{}",
            stderr(&r)
        );
        assert!(stderr(&r).contains("must be finite"), "{}", stderr(&r));

        let peer = dir.join("peer");
        std::fs::create_dir_all(&peer).unwrap();
        exr_with(&peer.join("p_spp1.exr"), 8, 8, value);
        std::fs::write(
            peer.join("p.json"),
            r#"{"results": [{"spp": 1, "seconds": 0.5, "cpu_seconds": 0.5}], "repeat": 1}"#,
        )
        .unwrap();
        let spec = format!("p={}", s(&peer));
        let r = crex(&bench_args(s(&out), &["--peer", &spec]));
        assert_eq!(code(&r), 2, "{value}: {}", stderr(&r));
        assert!(stderr(&r).contains("must be finite"), "{}", stderr(&r));
    }
    assert!(!out.join("results.csv").exists());
}

#[test]
fn peer_timings_beyond_reason_are_refused_and_large_ones_still_plot() {
    let dir = fresh("bench-peer-time");
    let peer = dir.join("peer");
    std::fs::create_dir_all(&peer).unwrap();
    exr_with(&peer.join("p_spp1.exr"), 8, 8, 0.5);
    let spec = format!("p={}", s(&peer));
    let timing = |seconds: &str| {
        std::fs::write(
            peer.join("p.json"),
            format!(
                r#"{{"results": [{{"spp": 1, "seconds": {seconds}, "cpu_seconds": 1}}], "repeat": 1}}"#
            ),
        )
        .unwrap();
    };
    let out = dir.join("out");
    for bad in ["1e308", "-1", "1e8"] {
        timing(bad);
        let r = crex_limited(1024, &bench_args(s(&out), &["--peer", &spec]));
        assert_eq!(code(&r), 2, "{bad}: {}", stderr(&r));
        assert!(stderr(&r).contains("no valid `seconds`"), "{}", stderr(&r));
    }
    // The largest accepted timing spans ten decades of the plot's axis: it is drawn.
    timing("1e7");
    let r = crex_limited(1024, &bench_args(s(&out), &["--peer", &spec]));
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    assert!(out.join("error_vs_time.svg").exists());
}

#[test]
fn bench_refuses_unsorted_or_repeated_levels() {
    let dir = fresh("bench-levels");
    let out = dir.join("out");
    for (flag, list, needle) in [
        ("--spp-list", "4,1", "1 comes after 4"),
        ("--spp-list", "1,4,4", "4 comes after 4"),
        ("--time-list", "0.5,0.5", "0.5 comes after 0.5"),
    ] {
        let r = crex(&["bench", "--crex", "D", flag, list, "--out", s(&out)]);
        assert_eq!(code(&r), 2, "{list}: {}", stderr(&r));
        assert!(stderr(&r).contains(needle), "{}", stderr(&r));
        assert!(stderr(&r).contains("increasing order"), "{}", stderr(&r));
    }
    assert!(!out.exists());
}

#[test]
fn mix_weights_that_sum_to_infinity_are_refused() {
    let dir = fresh("mix-inf");
    let out = dir.join("o.png");
    let r = crex(&[
        "render",
        "--size",
        "4x4",
        "--spp",
        "1",
        "--crex",
        "D{D}",
        "--importance",
        "mix:task=1e308,saliency=1e308",
        "-o",
        s(&out),
    ]);
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    assert!(stderr(&r).contains("use smaller weights"), "{}", stderr(&r));
    let r = crex(&[
        "bench",
        "--crex",
        "D{D}",
        "--importance",
        "mix:task=1e308,saliency=1e308",
        "--out",
        s(&dir.join("b")),
    ]);
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    assert!(stderr(&r).contains("use smaller weights"), "{}", stderr(&r));
    assert_eq!(entries(&dir), Vec::<String>::new());
}

// ---------------------------------------------------------------------------------------
// Scenes: one validator for every format, references inside the scene's folder.

/// The shipped Cornell box's files.
fn cbox_source() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../runtime/scenes/cbox")
}

/// A copy of the Cornell box in `dir`: its OBJ, its MTL with `edit` applied, and its JSON
/// description naming the OBJ with `json` applied. Returns the JSON's and the OBJ's paths.
fn cbox_copy(
    dir: &Path,
    edit_mtl: impl Fn(String) -> String,
    json: impl Fn(&mut serde_json::Value),
) -> (PathBuf, PathBuf) {
    let src = cbox_source();
    std::fs::create_dir_all(dir).unwrap();
    std::fs::copy(src.join("cbox.obj"), dir.join("cbox.obj")).unwrap();
    let mtl = std::fs::read_to_string(src.join("cbox.mtl")).unwrap();
    std::fs::write(dir.join("cbox.mtl"), edit_mtl(mtl)).unwrap();
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(src.join("cbox.json")).unwrap()).unwrap();
    doc["obj"] = "cbox.obj".into();
    json(&mut doc);
    let path = dir.join("scene.json");
    std::fs::write(&path, serde_json::to_string_pretty(&doc).unwrap()).unwrap();
    (path, dir.join("cbox.obj"))
}

/// The MTL's `white` material replaced by `statements`.
fn white_is(statements: &'static str) -> impl Fn(String) -> String {
    move |mtl: String| {
        let old = "newmtl white\nKd 0.885809 0.698859 0.666422\nKs 0 0 0\nKe 0 0 0\nillum 1";
        assert!(mtl.contains(old), "the shipped MTL changed");
        mtl.replace(old, &format!("newmtl white\n{statements}"))
    }
}

fn render_scene(scene: &Path, out: &Path) -> Output {
    crex(&[
        "render",
        "--scene",
        s(scene),
        "--size",
        "8x8",
        "--spp",
        "1",
        "-o",
        s(out),
    ])
}

/// A render of `scene` fails with exit 2, naming `file` (and `line` when given) and saying
/// `needle`, and writes nothing.
fn refused(scene: &Path, file: &str, line: Option<usize>, needle: &str) {
    let out = scene.with_file_name("out.png");
    let r = render_scene(scene, &out);
    assert_eq!(code(&r), 2, "{needle}: {}", stderr(&r));
    let e = stderr(&r);
    let at = match line {
        Some(l) => format!("{file}:{l}:"),
        None => file.to_string(),
    };
    assert!(e.contains(&at), "`{e}` lacks `{at}`");
    assert!(e.contains(needle), "`{e}` lacks `{needle}`");
    assert!(!out.exists());
}

#[test]
fn mtl_values_that_gain_or_lose_energy_are_refused_at_their_line() {
    let dir = fresh("mtl-ranges");
    for (i, (statements, needle)) in [
        ("Kd 10 10 10", "reflectance must be three numbers in [0, 1]"),
        (
            "Kd -5 0.5 0.5",
            "reflectance must be three numbers in [0, 1]",
        ),
        (
            "Kd 0.5 0.5 0.5\nKs 0.04 0.04 0.04\nNi -2\nillum 2",
            "ior is -2",
        ),
        (
            "Kd 0.5 0.5 0.5\nNi 0\nillum 7",
            "relative index of refraction is 0",
        ),
        (
            "Kd 0.5 0.5 0.5\nNi -1.5\nillum 7",
            "relative index of refraction is -1.5",
        ),
        ("Kd 0.5 0.5 0.5\nNi 1e30\nillum 7", "it must lie in"),
        ("Ks 1 1 1\nPr 1e-30\nillum 3", "alpha is"),
        (
            "Kd 0.5 0.5 0.5\nKe -1 -1 -1",
            "emission must be three finite numbers",
        ),
        (
            "Kd 0.5 0.5 0.5\nKe 3e38 3e38 3e38",
            "emission must be three finite numbers",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let (json, obj) = cbox_copy(&dir.join(i.to_string()), white_is(statements), |_| {});
        // `newmtl white` is the file's second line.
        refused(&json, "cbox.mtl", Some(2), needle);
        refused(&obj, "cbox.mtl", Some(2), needle);
    }
}

#[test]
fn json_values_out_of_range_or_of_the_wrong_type_are_refused() {
    let dir = fresh("json-ranges");
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let bsdf =
        |v: serde_json::Value| -> Edit { Box::new(move |d| d["bsdfs"]["white"] = v.clone()) };
    let camera = |k: &'static str, v: serde_json::Value| -> Edit {
        Box::new(move |d| d["camera"][k] = v.clone())
    };
    let cases: Vec<(Edit, &str)> = vec![
        (
            bsdf(serde_json::json!({"type": "diffuse", "reflectance_rgb": [10, 10, 10]})),
            "reflectance",
        ),
        (
            bsdf(serde_json::json!({"type": "diffuse", "reflectance_rgb": [-5, 0.5, 0.5]})),
            "reflectance",
        ),
        (
            bsdf(serde_json::json!({"type": "dielectric", "int_ior": 0})),
            "int_ior is 0",
        ),
        (
            bsdf(serde_json::json!({"type": "dielectric", "int_ior": -1.5})),
            "int_ior is -1.5",
        ),
        (
            bsdf(serde_json::json!({"type": "dielectric", "int_ior": 1e30})),
            "int_ior is",
        ),
        (
            bsdf(serde_json::json!({"type": "roughconductor", "alpha": 1e-30})),
            "alpha is",
        ),
        (
            Box::new(|d| {
                d["shapes"][0]["emitter"]["radiance_rgb"] = serde_json::json!([-1, -1, -1])
            }),
            "negative radiance",
        ),
        (
            Box::new(|d| {
                d["shapes"][0]["emitter"]["radiance_rgb"] = serde_json::json!([3e38, 3e38, 3e38])
            }),
            "emission must be three finite numbers",
        ),
        // A field of the wrong type is an error, never replaced by a default.
        (
            camera("width", serde_json::json!(-5)),
            "camera.width: must be a whole number",
        ),
        (
            camera("width", serde_json::json!("32")),
            "camera.width: must be a whole number",
        ),
        (
            camera("width", serde_json::json!(32.5)),
            "camera.width: must be a whole number",
        ),
        (
            Box::new(|d| d["integrator"]["max_depth"] = serde_json::json!("8")),
            "integrator.max_depth: must be a whole number",
        ),
        // Finite points whose difference overflows.
        (
            Box::new(|d| {
                d["camera"]["origin"] = serde_json::json!([3e38, 3e38, 3e38]);
                d["camera"]["target"] = serde_json::json!([-3e38, -3e38, -3e38]);
            }),
            "at most 1e12 in magnitude",
        ),
    ];
    for (i, (edit, needle)) in cases.into_iter().enumerate() {
        let (json, _) = cbox_copy(&dir.join(i.to_string()), |m| m, edit);
        // A BSDF's problem is placed at its key, an emitter's at its radiance (the values
        // carry no position of their own).
        let text = std::fs::read_to_string(&json).unwrap();
        let anchor = if needle.contains("radiance") || needle.starts_with("emission") {
            Some("\"radiance_rgb\"")
        } else if needle.starts_with("camera.")
            || needle.starts_with("integrator.")
            || needle.contains("magnitude")
        {
            None
        } else {
            Some("\"white\": {")
        };
        let line = anchor.map(|a| {
            text.lines()
                .position(|l| l.contains(a))
                .expect("the anchor is in the written scene")
                + 1
        });
        refused(&json, "scene.json", line, needle);
    }
    // A document that is not an object says so (not "missing .obj").
    let array = dir.join("array.json");
    std::fs::write(&array, "[1, 2]").unwrap();
    refused(&array, "array.json", None, "a JSON object, not an array");
}

#[test]
fn a_bare_model_without_faces_is_refused_naming_its_file() {
    let dir = fresh("bare-no-faces");
    let obj = dir.join("points.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap();
    refused(&obj, "points.obj", None, "no triangles to frame");
    let ply = dir.join("points.ply");
    std::fs::write(
        &ply,
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
         property float z\nelement face 0\nproperty list uchar int vertex_indices\n\
         end_header\n0 0 0\n",
    )
    .unwrap();
    refused(&ply, "points.ply", None, "no triangles to frame");
}

/// A TOML scene file in `dir` naming `obj`, with `camera` as its camera table's body.
fn toml_scene(dir: &Path, obj: &str, camera: &str) -> PathBuf {
    let path = dir.join("scene.toml");
    std::fs::write(
        &path,
        format!("obj = \"{obj}\"\n[camera]\n{camera}\nfov = 40\n"),
    )
    .unwrap();
    path
}

#[test]
fn toml_arrays_of_the_wrong_length_and_overflowing_cameras_are_refused() {
    let dir = fresh("toml-camera");
    cbox_copy(&dir, |m| m, |_| {});
    for (camera, needle) in [
        (
            "origin = [0, 0, 3.9, 7]\ntarget = [0, 0, 0]",
            "invalid length 4, expected exactly three",
        ),
        (
            "origin = [0, 0]\ntarget = [0, 0, 0]",
            "invalid length 2, expected exactly three",
        ),
        (
            "origin = [3e38, 3e38, 3e38]\ntarget = [-3e38, -3e38, -3e38]",
            "at most 1e12 in magnitude",
        ),
    ] {
        let scene = toml_scene(&dir, "cbox.obj", camera);
        refused(&scene, "scene.toml", Some(3), needle);
    }
}

#[test]
fn scenes_without_triangles_or_without_light_render_with_a_warning() {
    let dir = fresh("black-scenes");
    let camera = "origin = [0, 0, 3]\ntarget = [0, 0, 0]";
    for (obj, text, needle) in [
        (
            "empty.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\n",
            "the scene has no triangles",
        ),
        (
            "dark.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            "no triangle of the scene emits light",
        ),
    ] {
        std::fs::write(dir.join(obj), text).unwrap();
        let scene = toml_scene(&dir, obj, camera);
        let out = dir.join("out.png");
        let r = render_scene(&scene, &out);
        assert_eq!(code(&r), 0, "{}", stderr(&r));
        assert!(stderr(&r).contains(needle), "{}", stderr(&r));
        assert!(
            stderr(&r).contains("the image will be black"),
            "{}",
            stderr(&r)
        );
        std::fs::remove_file(&out).unwrap();
    }
}

#[test]
fn references_outside_the_scene_folder_are_refused_without_reading_them() {
    let root = fresh("outside");
    // A file beside the scene's folder, whose contents must not appear in any message.
    let secret = root.join("secret.obj");
    std::fs::write(&secret, "o SECRET-CONTENTS\nv 0 0 0\n").unwrap();
    let dir = root.join("scene");
    std::fs::create_dir_all(&dir).unwrap();
    cbox_copy(&dir, |m| m, |_| {});
    let camera = "origin = [0, 0, 3.9]\ntarget = [0, 0, 0]";
    let out = dir.join("out.png");
    let mut scenes = vec![
        toml_scene(&dir, "../secret.obj", camera),
        toml_scene(&dir, "../../../../../../../../etc/passwd", camera),
        toml_scene(&dir, s(&secret), camera),
    ];
    let (json, _) = cbox_copy(&dir, |m| m, |d| d["obj"] = "../secret.obj".into());
    scenes.push(json);
    // An OBJ whose `mtllib` climbs out.
    std::fs::write(dir.join("climbs.obj"), "mtllib ../secret.mtl\nv 0 0 0\n").unwrap();
    std::fs::write(
        root.join("secret.mtl"),
        "newmtl SECRET-CONTENTS\nKd 1 1 1\n",
    )
    .unwrap();
    scenes.push(dir.join("climbs.obj"));
    #[cfg(unix)]
    {
        let link = dir.join("link.obj");
        std::os::unix::fs::symlink(&secret, &link).unwrap();
        scenes.push(toml_scene(&dir, "link.obj", camera));
    }
    for scene in scenes {
        let scene_text = std::fs::read_to_string(&scene).unwrap_or_default();
        let r = render_scene(&scene, &out);
        assert_eq!(code(&r), 2, "{scene_text}: {}", stderr(&r));
        let e = stderr(&r);
        assert!(
            e.contains("outside the scene's folder"),
            "{scene_text}: {e}"
        );
        assert!(e.contains("--allow-outside-references"), "{e}");
        assert!(
            !e.contains("SECRET-CONTENTS") && !e.contains("root:"),
            "{e}"
        );
        assert!(!out.exists());
    }
    // The option allows it.
    let scene = toml_scene(&dir, "../secret.obj", camera);
    let r = crex(&[
        "render",
        "--allow-outside-references",
        "--scene",
        s(&scene),
        "--size",
        "4x4",
        "--spp",
        "1",
        "-o",
        s(&out),
    ]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
}

#[test]
fn an_mtllib_that_names_one_library_twice_reads_it_once() {
    let dir = fresh("mtllib-twice");
    let (_, obj) = cbox_copy(&dir, |m| m, |_| {});
    let text = std::fs::read_to_string(&obj).unwrap();
    std::fs::write(
        &obj,
        text.replacen("mtllib cbox.mtl", "mtllib cbox.mtl cbox.mtl", 1),
    )
    .unwrap();
    let out = dir.join("out.png");
    let r = render_scene(&obj, &out);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    assert!(!stderr(&r).contains("failed"), "{}", stderr(&r));
    assert!(out.exists());
}

#[test]
fn an_obj_beyond_the_triangle_limit_is_refused_while_it_is_read() {
    let dir = fresh("triangles");
    // 200 000 triangles (8 MB of text): refused at the 1001st under a limit of 1000, in
    // bounded memory.
    let mut obj = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    for _ in 0..200_000 {
        obj.push_str("f 1 2 3\n");
    }
    let path = dir.join("many.obj");
    std::fs::write(&path, obj).unwrap();
    let out = dir.join("out.png");
    let r = crex_limited(
        256,
        &[
            "render",
            "--max-triangles",
            "1000",
            "--scene",
            s(&path),
            "--size",
            "4x4",
            "--spp",
            "1",
            "-o",
            s(&out),
        ],
    );
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    let e = stderr(&r);
    assert!(e.contains("many.obj:1004:"), "{e}");
    assert!(
        e.contains("1001 triangles") && e.contains("--max-triangles"),
        "{e}"
    );
    assert!(!out.exists());
}

// ---------------------------------------------------------------------------------------
// Importance maps: values and channels.

/// An EXR with one channel per `(name, values)`.
fn exr_channels(path: &Path, w: usize, h: usize, channels: &[(&str, Vec<f32>)]) {
    use exr::prelude::*;
    let list: SmallVec<[AnyChannel<FlatSamples>; 4]> = channels
        .iter()
        .map(|(name, values)| AnyChannel::new(*name, FlatSamples::F32(values.clone())))
        .collect();
    let layer = Layer::new(
        (w, h),
        LayerAttributes::default(),
        Encoding::UNCOMPRESSED,
        AnyChannels::sort(list),
    );
    Image::from_layer(layer).write().to_file(path).unwrap();
}

#[test]
fn importance_maps_name_infinite_values_and_read_one_channel_maps() {
    let dir = fresh("maps");
    let out = dir.join("o.exr");
    let render = |map: &Path| {
        crex(&[
            "render",
            "--size",
            "8x8",
            "--spp",
            "1",
            "--crex",
            "D{D}",
            "--importance",
            &format!("file:{}", s(map)),
            "--aov",
            "importance",
            "-o",
            s(&out),
        ])
    };
    let (w, h) = (4, 4);
    let mut values = vec![0.5f32; w * h];
    values[5] = f32::INFINITY;
    let mut neg = vec![0.5f32; w * h];
    neg[5] = f32::NEG_INFINITY;
    let inf = dir.join("inf.exr");
    exr_channels(
        &inf,
        w,
        h,
        &[("R", values.clone()), ("G", neg.clone()), ("B", values)],
    );
    let r = render(&inf);
    assert_eq!(code(&r), 2, "{}", stderr(&r));
    let e = stderr(&r);
    assert!(e.contains("pixel (1, 1)") && e.contains("inf"), "{e}");
    assert!(!e.contains("NaN"), "{e}");
    let y = dir.join("y.exr");
    exr_channels(&y, w, h, &[("Y", vec![0.25; w * h])]);
    let r = render(&y);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    let map = crex_runtime::aov::read_exr_channel(&out, "importance.Y").unwrap();
    assert!(map.iter().all(|&v| v == 0.25), "{map:?}");
    let bad_y = dir.join("y-inf.exr");
    exr_channels(&bad_y, w, h, &[("Y", neg)]);
    let r = render(&bad_y);
    assert_eq!(code(&r), 2);
    assert!(stderr(&r).contains("-inf"), "{}", stderr(&r));
}

#[test]
fn a_million_triangle_mesh_loads_and_renders_in_bounded_memory() {
    let dir = fresh("million");
    // A 708×708 grid of quads (1 002 528 triangles) under an area light, as the README's
    // 1M-triangle measurement: about 490 bytes a triangle, well inside the limit.
    let n = 708usize;
    let mut obj = String::with_capacity(40 << 20);
    obj.push_str("mtllib grid.mtl\no grid\nusemtl grey\n");
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (
                i as f32 / n as f32 * 2.0 - 1.0,
                j as f32 / n as f32 * 2.0 - 1.0,
            );
            obj.push_str(&format!(
                "v {x} {} {z}\n",
                0.05 * (7.0 * x).sin() * (5.0 * z).cos()
            ));
        }
    }
    let at = |i: usize, j: usize| j * (n + 1) + i + 1;
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            obj.push_str(&format!("f {a} {d} {c}\nf {a} {c} {b}\n"));
        }
    }
    let top = (n + 1) * (n + 1);
    obj.push_str("o light\nusemtl light\nv -0.5 2 -0.5\nv 0.5 2 -0.5\nv 0.5 2 0.5\nv -0.5 2 0.5\n");
    obj.push_str(&format!(
        "f {} {} {} {}\n",
        top + 1,
        top + 2,
        top + 3,
        top + 4
    ));
    std::fs::write(dir.join("grid.obj"), obj).unwrap();
    std::fs::write(
        dir.join("grid.mtl"),
        "newmtl grey\nKd 0.5 0.5 0.5\nnewmtl light\nKd 0 0 0\nKe 5 5 5\n",
    )
    .unwrap();
    let out = dir.join("grid.png");
    let r = crex_limited(
        1024,
        &[
            "render",
            "--threads",
            "1",
            "--scene",
            s(&dir.join("grid.obj")),
            "--size",
            "64x64",
            "--spp",
            "1",
            "--quiet",
            "-o",
            s(&out),
        ],
    );
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    assert!(out.exists());
}

#[test]
fn control_characters_in_names_are_escaped_in_warnings_and_progress_lines_too() {
    let dir = fresh("controls-warnings");
    // A scene without a light (a warning naming the scene) written to an output whose name
    // holds ESC: every line of the run is free of raw control characters.
    let scene = dir.join("dark\u{1b}[2J.obj");
    std::fs::write(&scene, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let out = dir.join("out\u{1b}[31m.png");
    let r = crex(&[
        "render",
        "--scene",
        s(&scene),
        "--size",
        "4x4",
        "--spp",
        "1",
        "-o",
        s(&out),
    ]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    let e = stderr(&r);
    assert!(e.contains("warning:") && e.contains("wrote"), "{e}");
    assert!(!e.contains('\u{1b}'), "raw ESC in {e:?}");
    assert!(out.exists());
    let map = dir.join("map\u{9b}1m.png");
    let r = crex(&["saliency", s(&out), "-o", s(&map)]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    assert!(
        !stderr(&r).contains('\u{1b}') && !stderr(&r).contains('\u{9b}'),
        "{}",
        stderr(&r)
    );
}
