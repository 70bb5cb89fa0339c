//! Shared test support: the corpus reader, the bodies of the fuzz targets
//! (so that `cargo test` replays kept fuzz inputs through exactly the code
//! the fuzzer ran), an AST generator for property tests, and a helper that
//! runs the CLI in-process.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// The repository root.
/// The crexes of the seed paper, the examples every stage is checked on.
pub const PAPER: [&str; 5] = [
    "TTM",
    "T{RSGM}",
    "TTM{RSGDTTRSG}",
    "TT{TTMRSGD}2",
    "MT{TRSGD}3",
];

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is inside the repository")
        .to_path_buf()
}

/// The outcome of `crex ARGS…` run in-process.
pub struct Output {
    pub code: u8,
    pub stdout: String,
    pub stderr: String,
}

pub fn crex<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: Into<OsString>,
{
    crex_stdin(args, b"")
}

pub fn crex_stdin<I, S>(args: I, stdin: &[u8]) -> Output
where
    I: IntoIterator<Item = S>,
    S: Into<OsString>,
{
    let mut argv: Vec<OsString> = vec!["crex".into()];
    argv.extend(args.into_iter().map(Into::into));
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = crex_cli::run(argv, &mut &stdin[..], &mut out, &mut err);
    Output {
        code,
        stdout: String::from_utf8(out).expect("stdout is UTF-8"),
        stderr: String::from_utf8(err).expect("stderr is UTF-8"),
    }
}

/// An OS string with exactly these bytes (expressions need not be UTF-8).
pub fn os(bytes: &[u8]) -> OsString {
    use std::os::unix::ffi::OsStringExt;
    OsString::from_vec(bytes.to_vec())
}

pub mod corpus {
    //! `tests/corpus/*.txt`: one case a line, `EXPECTED<TAB>EXPRESSION`.
    //! EXPECTED is `ok` (valid, no diagnostics) or the codes the checker
    //! reports, comma-separated in the order of their spans. EXPRESSION is
    //! the rest of the line with escapes `\t \n \r \\ \0 \xHH \u{H…}`; a
    //! leading or trailing space is written `\s`.

    use super::root;

    #[derive(Debug, Clone)]
    pub struct Case {
        pub file: String,
        pub line: usize,
        pub expected: Vec<String>,
        pub bytes: Vec<u8>,
    }

    pub fn load(name: &str) -> Vec<Case> {
        let path = root().join("tests/corpus").join(name);
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
        let mut cases = Vec::new();
        for (i, line) in text.lines().enumerate() {
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let (expected, expr) = line
                .split_once('\t')
                .unwrap_or_else(|| panic!("{name}:{}: no tab", i + 1));
            let expected = if expected == "ok" {
                Vec::new()
            } else {
                expected.split(',').map(str::to_string).collect()
            };
            cases.push(Case {
                file: name.to_string(),
                line: i + 1,
                expected,
                bytes: unescape(expr).unwrap_or_else(|e| panic!("{name}:{}: {e}", i + 1)),
            });
        }
        cases
    }

    pub fn unescape(s: &str) -> Result<Vec<u8>, String> {
        let mut out = Vec::new();
        let mut chars = s.chars();
        while let Some(c) = chars.next() {
            if c != '\\' {
                let mut buf = [0; 4];
                out.extend_from_slice(c.encode_utf8(&mut buf).as_bytes());
                continue;
            }
            match chars.next() {
                Some('t') => out.push(b'\t'),
                Some('n') => out.push(b'\n'),
                Some('r') => out.push(b'\r'),
                Some('s') => out.push(b' '),
                Some('0') => out.push(0),
                Some('\\') => out.push(b'\\'),
                Some('x') => {
                    let hex: String = chars.by_ref().take(2).collect();
                    out.push(u8::from_str_radix(&hex, 16).map_err(|e| format!("\\x{hex}: {e}"))?);
                }
                Some('u') => {
                    let rest: String = chars.by_ref().take_while(|c| *c != '}').collect();
                    let hex = rest.strip_prefix('{').ok_or("\\u needs {…}")?;
                    let c = u32::from_str_radix(hex, 16)
                        .ok()
                        .and_then(char::from_u32)
                        .ok_or(format!("bad \\u{{{hex}}}"))?;
                    let mut buf = [0; 4];
                    out.extend_from_slice(c.encode_utf8(&mut buf).as_bytes());
                }
                other => return Err(format!("unknown escape \\{other:?}")),
            }
        }
        Ok(out)
    }
}

pub mod fuzz {
    //! The fuzz targets' bodies. Each panics exactly when a property fails.

    use crex::syntax::{Limits, Parser, Span};

    /// Any bytes: parsing never panics; an accepted tree prints to a
    /// canonical form that parses to the same shape and is a fixed point.
    pub fn parse(data: &[u8]) {
        for limits in [
            Limits::default(),
            Limits {
                max_multiplier: 9,
                max_nesting: 3,
            },
        ] {
            let parser = Parser::new(limits);
            match parser.parse_bytes(data) {
                Ok(ast) => {
                    let printed = crex::print(&ast);
                    let again = parser
                        .parse(&printed)
                        .unwrap_or_else(|e| panic!("canonical `{printed}` does not parse: {e}"));
                    assert!(ast.same_shape(&again), "round trip changed `{printed}`");
                    assert_eq!(
                        crex::print(&again),
                        printed,
                        "printing is not a fixed point"
                    );
                    assert!(!printed.contains(char::is_whitespace));
                }
                Err(e) => {
                    assert!(
                        in_bounds(e.span, data.len()),
                        "{e:?} outside {} bytes",
                        data.len()
                    );
                    if let Some(aux) = e.aux {
                        assert!(in_bounds(aux, data.len()));
                    }
                }
            }
        }
    }

    /// Any bytes: checking never panics, every span is inside the input,
    /// the verdict matches the diagnostics, and the CLI agrees (its human
    /// rendering must not panic either, and its JSON must parse).
    pub fn lint(data: &[u8]) {
        let diags = match crex::check_bytes(data, Limits::default()) {
            Ok(checked) => {
                assert!(checked.warnings().iter().all(|d| !d.is_error()));
                checked.warnings().to_vec()
            }
            Err(diags) => {
                assert!(
                    diags.iter().any(|d| d.is_error()),
                    "rejected without an error"
                );
                diags
            }
        };
        for d in &diags {
            assert!(
                in_bounds(d.span, data.len()),
                "{d:?} outside {} bytes",
                data.len()
            );
            assert!(d.secondary.iter().all(|l| in_bounds(l.span, data.len())));
            assert!(!d.message.is_empty() && d.help.is_some());
        }
        let errors = diags.iter().filter(|d| d.is_error()).count();
        let expected_code = if errors > 0 { 1 } else { 0 };
        let human = super::crex([
            super::os(b"lint"),
            super::os(b"--color=never"),
            super::os(b"--"),
            super::os(data),
        ]);
        assert_eq!(human.code, expected_code, "{}", human.stderr);
        let json = super::crex([
            super::os(b"lint"),
            super::os(b"--format=json"),
            super::os(b"--"),
            super::os(data),
        ]);
        assert_eq!(json.code, expected_code);
        let doc: serde_json::Value = serde_json::from_str(&json.stdout).expect("lint JSON parses");
        assert_eq!(doc["errors"], errors);
        assert_eq!(
            doc["diagnostics"].as_array().map(Vec::len),
            Some(diags.len())
        );
    }

    fn in_bounds(span: Span, len: usize) -> bool {
        span.start <= span.end && span.end <= len
    }

    /// The limits the scene and image targets run under: small, so that every input the
    /// fuzzer makes is read (or refused) in bounded time and memory.
    pub const READER_LIMITS: crex_runtime::limits::Limits = crex_runtime::limits::Limits {
        input_bytes: 1 << 20,
        image_pixels: 1 << 16,
        triangles: 1 << 12,
        line_bytes: 1 << 16,
        outside_references: false,
    };

    /// A scratch folder of this process and thread for `target`, holding a small valid
    /// OBJ/MTL pair (`m.obj`, `m.mtl`) for scene files to name.
    fn scratch(target: &str) -> std::path::PathBuf {
        let thread = format!("{:?}", std::thread::current().id())
            .chars()
            .filter(char::is_ascii_digit)
            .collect::<String>();
        let dir = std::env::temp_dir()
            .join(format!("crex-fuzz-{}-{thread}", std::process::id()))
            .join(target);
        if !dir.join("m.mtl").is_file() {
            std::fs::create_dir_all(&dir).expect("scratch folder");
            std::fs::write(
                dir.join("m.obj"),
                "mtllib m.mtl\no quad\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nusemtl light\nf 1 2 3 4\n",
            )
            .expect("scratch OBJ");
            std::fs::write(
                dir.join("m.mtl"),
                "newmtl light\nKd 0.5 0.5 0.5\nKe 1 1 1\n",
            )
            .expect("scratch MTL");
        }
        dir
    }

    /// Loads the scene file `name` holding `data` (and, for an OBJ, the MTL `mtl` beside
    /// it, when given) as `crex render --scene` does: never a panic; a scene within the
    /// triangle limit, or an error that says something.
    fn scene(target: &str, name: &str, data: &[u8], mtl: Option<&[u8]>) {
        crex_runtime::limits::set(READER_LIMITS);
        let dir = scratch(target);
        let path = dir.join(name);
        std::fs::write(&path, data).expect("scratch file");
        if let Some(mtl) = mtl {
            std::fs::write(dir.join("f.mtl"), mtl).expect("scratch MTL");
        }
        match crex_runtime::scene::json::resolve(&path.to_string_lossy()) {
            Ok((scene, _tags)) => {
                assert!(scene.triangle_count() as u64 <= READER_LIMITS.triangles);
            }
            Err(e) => assert!(!e.to_string().trim().is_empty(), "an empty error"),
        }
    }

    /// Any bytes as a TOML scene file (`s.toml`, beside `m.obj`/`m.mtl`).
    pub fn scene_toml(data: &[u8]) {
        scene("scene_toml", "s.toml", data, None);
    }

    /// Any bytes as a JSON scene description (`s.json`, beside `m.obj`/`m.mtl`).
    pub fn scene_json(data: &[u8]) {
        scene("scene_json", "s.json", data, None);
    }

    /// Any bytes as an OBJ and its MTL library: the bytes up to the first line `---` are
    /// `f.obj`, the rest `f.mtl` (which the OBJ may name with `mtllib f.mtl`); the OBJ is
    /// loaded as a bare model, framed by a default camera.
    pub fn scene_obj(data: &[u8]) {
        let split = data.windows(5).position(|w| w == b"\n---\n");
        let (obj, mtl) = match split {
            Some(i) => (&data[..i + 1], &data[i + 5..]),
            None => (data, &[][..]),
        };
        scene("scene_obj", "f.obj", obj, Some(mtl));
    }

    /// Any bytes as an importance map (`file:` of `render`), read both as a PNG and as an
    /// EXR: never a panic, and a map within the pixel limit with values in [0, 1], or an
    /// error.
    pub fn image_map(data: &[u8]) {
        crex_runtime::limits::set(READER_LIMITS);
        let dir = scratch("image_map");
        for name in ["map.png", "map.exr"] {
            let path = dir.join(name);
            std::fs::write(&path, data).expect("scratch image");
            match crex_runtime::importance::read_map(&path) {
                Ok(map) => {
                    assert!((map.width * map.height) as u64 <= READER_LIMITS.image_pixels);
                    assert_eq!(map.data.len(), map.width * map.height);
                    assert!(map.data.iter().all(|v| (0.0..=1.0).contains(v)));
                }
                Err(e) => assert!(!e.to_string().trim().is_empty(), "an empty error"),
            }
        }
    }
}

pub mod fuzz_scenes;

pub mod arb {
    //! Random expressions for property tests, built from the grammar:
    //! syntactically valid by construction (they may break the `{ }` rules,
    //! which the checker then reports).

    use proptest::prelude::*;

    fn mult() -> impl Strategy<Value = String> {
        prop_oneof![
            6 => Just(String::new()),
            1 => Just("*".to_string()),
            2 => (1u32..=4096).prop_map(|k| k.to_string()),
            2 => (1u32..=12, 0usize..3).prop_map(|(k, z)| format!("{}{k}", "0".repeat(z))),
        ]
    }

    fn ws() -> impl Strategy<Value = &'static str> {
        prop::sample::select(vec!["", "", "", "", " ", "\t", "\n", "\r\n"])
    }

    /// One item (an atom with an optional multiplier and white space).
    pub fn item() -> impl Strategy<Value = String> {
        let leaf = (
            prop::sample::select(vec!['D', 'G', 'S', 'T', 'R', 'M']),
            ws(),
            mult(),
        )
            .prop_map(|(c, w, m)| format!("{c}{w}{m}"));
        leaf.prop_recursive(6, 64, 5, |inner| {
            (
                prop::collection::vec(inner, 1..5),
                prop::sample::select(vec![('(', ')'), ('<', '>'), ('{', '}')]),
                ws(),
                mult(),
            )
                .prop_map(|(items, (o, c), w, m)| format!("{o}{w}{}{c}{w}{m}", items.concat()))
        })
    }

    /// A whole expression.
    pub fn source() -> impl Strategy<Value = String> {
        prop::collection::vec(item(), 1..6).prop_map(|items| items.concat())
    }
}
