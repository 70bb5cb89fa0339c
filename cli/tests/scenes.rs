//! Users' own scenes through every command that takes `--scene`: Mitsuba 3 XML scenes are
//! linted, dry-run, rendered and benchmarked like the built-ins, and every kind of bad
//! scene input (malformed XML, unknown plugins, missing or outside files, include cycles and
//! fan-outs, texture and PLY headers that lie, NaN and singular transforms) exits 2 with the
//! file and line named, writes nothing, and stays within an address-space limit.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;

use common::{crex, stderr};

/// The Mitsuba scenes of the runtime's convergence tests.
fn mitsuba_scene(name: &str) -> String {
    format!(
        "{}/../runtime/tests/mitsuba/{name}",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// A fresh, empty scratch folder for one case.
fn fresh(name: &str) -> PathBuf {
    let dir = common::tmp("scenes", name);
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

/// Runs `crex` with its address space limited to `mib` MiB (by `prlimit`, when the system
/// has it; without it the run is unlimited and only the outcome is checked).
fn crex_limited(mib: u64, args: &[&str]) -> Output {
    let have_prlimit = Command::new("prlimit")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if have_prlimit {
        Command::new("prlimit")
            .arg(format!("--as={}", mib << 20))
            .arg(env!("CARGO_BIN_EXE_crex"))
            .args(args)
            .output()
            .expect("runs")
    } else {
        crex(args)
    }
}

#[test]
fn lint_and_dry_run_read_a_mitsuba_scenes_materials_and_depth() {
    let env = mitsuba_scene("env.xml");
    // env.xml has no glossy material: `G` never receives a ray there.
    let o = crex(&["lint", "--scene", &env, "G(DS)*"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("W0006") && stderr(&o).contains("`G` never receives a ray"),
        "{}",
        stderr(&o)
    );
    let o = crex(&["lint", "--scene", &env, "(DSTR)*"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stderr(&o).contains("W0006"), "{}", stderr(&o));
    // The depth is the integrator's max_depth (6) less one; the camera rays its film's.
    let o = crex(&["dry-run", "--scene", &env, "(DGSTRM)*"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("at depth 5, 1920 camera rays"),
        "{out}\n{}",
        stderr(&o)
    );
}

#[test]
fn bench_measures_a_mitsuba_scene_against_the_reference_beside_it() {
    let dir = fresh("bench");
    let out = dir.join("b");
    let o = crex(&[
        "bench",
        "--scene",
        &mitsuba_scene("env.xml"),
        "--crex",
        "(DGSTRM)*",
        "--spp-list",
        "1,4",
        "--repeat",
        "1",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("ref-env/ref.exr"), "{e}");
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let rmse: Vec<f64> = results["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["overall"]["rmse"].as_f64().unwrap())
        .collect();
    assert!(rmse.len() == 2 && rmse[1] < rmse[0], "{rmse:?}");
}

/// A CRC-32 (of PNG chunks).
fn crc32(data: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A PNG of a signature, an IHDR declaring `width` × `height` and an empty IDAT: no pixels.
fn png_header(width: u32, height: u32) -> Vec<u8> {
    let mut chunk = b"IHDR".to_vec();
    chunk.extend(width.to_be_bytes());
    chunk.extend(height.to_be_bytes());
    chunk.extend([8, 2, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\x0d".to_vec();
    png.extend(&chunk);
    png.extend(crc32(&chunk).to_be_bytes());
    png.extend(b"\0\0\0\0IDAT");
    png.extend(crc32(b"IDAT").to_be_bytes());
    png.extend(b"\0\0\0\0IEND");
    png.extend(crc32(b"IEND").to_be_bytes());
    png
}

/// A scene of `body` inside `<scene>` after a small camera, on line 3 and on.
fn scene(body: &str) -> String {
    format!(
        "<scene version=\"3.0.0\">\n<sensor type=\"perspective\"><float name=\"fov\" value=\"40\"/><film type=\"hdrfilm\"><integer name=\"width\" value=\"8\"/><integer name=\"height\" value=\"8\"/><rfilter type=\"box\"/></film></sensor>\n{body}\n</scene>\n"
    )
}

fn textured(file: &str) -> String {
    scene(&format!(
        r#"<shape type="rectangle"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="{file}"/></texture></bsdf></shape>"#
    ))
}

const ASCII_PLY: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";

/// One bad scene: its files (the first is the one rendered) and what the message says.
struct Case {
    name: &'static str,
    files: Vec<(&'static str, Vec<u8>)>,
    needles: Vec<String>,
}

fn cases() -> Vec<Case> {
    let text = |t: String| t.into_bytes();
    let many_includes = |file: &str| {
        let mut t = String::from("<scene version=\"3.0.0\">\n");
        for _ in 0..40 {
            t.push_str(&format!("<include filename=\"{file}\"/>\n"));
        }
        (t + "</scene>\n").into_bytes()
    };
    let nested = {
        let depth = 100_000;
        let mut t = String::from("<shape type=\"sphere\">");
        t.push_str(&"<bsdf type=\"twosided\">".repeat(depth));
        t.push_str(&"</bsdf>".repeat(depth));
        t.push_str("</shape>");
        scene(&t)
    };
    let binary_ply = {
        let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement nothing 4000000000\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
        for c in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            b.extend(c.to_le_bytes());
        }
        b.push(3);
        for i in [0u32, 1, 2] {
            b.extend(i.to_le_bytes());
        }
        b
    };
    let ply_shape = |file: &str| {
        scene(&format!(
            r#"<shape type="ply"><string name="filename" value="{file}"/></shape>"#
        ))
    };
    vec![
        Case {
            name: "malformed",
            files: vec![(
                "broken.xml",
                text("<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n</scene>\n".into()),
            )],
            needles: vec!["broken.xml:3:".into(), "malformed XML".into()],
        },
        Case {
            name: "unknown-plugin",
            files: vec![(
                "velvet.xml",
                text(scene("<bsdf type=\"velvet\" id=\"v\"/>")),
            )],
            needles: vec!["velvet.xml:3: <bsdf type=\"velvet\">".into()],
        },
        Case {
            name: "unknown-shape",
            files: vec![("torus.xml", text(scene("<shape type=\"torus\"/>")))],
            needles: vec!["torus.xml:3: <shape type=\"torus\">: unsupported shape type".into()],
        },
        Case {
            name: "missing-mesh",
            files: vec![("scene.xml", text(ply_shape("gone.ply")))],
            needles: vec!["scene.xml:3:".into(), "gone.ply".into()],
        },
        Case {
            name: "missing-texture",
            files: vec![("scene.xml", text(textured("gone.png")))],
            needles: vec!["scene.xml:3:".into(), "gone.png".into()],
        },
        Case {
            name: "outside",
            files: vec![(
                "scene.xml",
                text(scene(
                    r#"<shape type="obj"><string name="filename" value="../outside.obj"/></shape>"#,
                )),
            )],
            needles: vec![
                "scene.xml:3:".into(),
                "outside the scene's folder".into(),
                "--allow-outside-references".into(),
            ],
        },
        Case {
            name: "cycle",
            files: vec![
                (
                    "a.xml",
                    text("<scene version=\"3.0.0\">\n<include filename=\"b.xml\"/>\n</scene>\n".into()),
                ),
                (
                    "b.xml",
                    text("<scene version=\"3.0.0\">\n\n<include filename=\"a.xml\"/>\n</scene>\n".into()),
                ),
            ],
            needles: vec!["b.xml:3:".into(), "cyclic include".into()],
        },
        Case {
            name: "include-fan-out",
            files: vec![
                ("a.xml", many_includes("b.xml")),
                ("b.xml", many_includes("c.xml")),
                ("c.xml", text("<scene version=\"3.0.0\"/>\n".into())),
            ],
            needles: vec!["more than 1024 includes".into()],
        },
        Case {
            name: "nested",
            files: vec![("scene.xml", text(nested))],
            needles: vec!["scene.xml:3:".into(), "inside another".into()],
        },
        Case {
            name: "zero-texture",
            files: vec![
                ("scene.xml", text(textured("zero.png"))),
                ("zero.png", png_header(0, 16)),
            ],
            needles: vec!["scene.xml:3:".into(), "zero.png".into()],
        },
        Case {
            name: "absurd-texture",
            files: vec![
                ("scene.xml", text(textured("huge.png"))),
                ("huge.png", png_header(100_000, 100_000)),
            ],
            needles: vec!["huge.png".into(), "100000x100000".into()],
        },
        Case {
            name: "lying-ply-count",
            files: vec![
                ("scene.xml", text(ply_shape("lying.ply"))),
                (
                    "lying.ply",
                    text(ASCII_PLY.replace("vertex 3", "vertex 3000000000")),
                ),
            ],
            needles: vec![
                "scene.xml:3:".into(),
                "lying.ply".into(),
                "the header declares 3000000001 elements".into(),
            ],
        },
        Case {
            name: "lying-ply-empty-elements",
            files: vec![
                ("scene.xml", text(ply_shape("empty.ply"))),
                ("empty.ply", binary_ply),
            ],
            needles: vec!["empty.ply".into(), "4000000000 `nothing` elements".into()],
        },
        Case {
            name: "bare-lying-ply",
            files: vec![(
                "model.ply",
                text(ASCII_PLY.replace("face 1", "face 2000000000")),
            )],
            needles: vec!["model.ply".into(), "declares".into()],
        },
        Case {
            name: "nan",
            files: vec![(
                "scene.xml",
                text(scene(
                    r#"<shape type="rectangle"><transform name="to_world"><translate x="nan"/></transform></shape>"#,
                )),
            )],
            needles: vec!["scene.xml:3:".into(), "not finite".into()],
        },
        Case {
            name: "singular",
            files: vec![(
                "scene.xml",
                text(scene(
                    r#"<shape type="rectangle"><transform name="to_world"><matrix value="1 0 0 0  0 1 0 0  0 0 0 0  0 0 0 1"/></transform></shape>"#,
                )),
            )],
            needles: vec!["scene.xml:3:".into(), "singular".into()],
        },
        Case {
            name: "singular-sensor",
            files: vec![(
                "scene.xml",
                text(
                    "<scene version=\"3.0.0\">\n\n<sensor type=\"perspective\"><float name=\"fov\" value=\"40\"/><transform name=\"to_world\"><scale value=\"0\"/></transform></sensor>\n</scene>\n"
                        .into(),
                ),
            )],
            needles: vec!["scene.xml:3:".into(), "singular".into()],
        },
    ]
}

#[test]
fn bad_scene_input_exits_2_naming_the_place_and_writes_nothing() {
    for case in cases() {
        let dir = fresh(case.name);
        for (file, bytes) in &case.files {
            std::fs::write(dir.join(file), bytes).unwrap();
        }
        let before = entries(&dir);
        let scene = dir.join(case.files[0].0);
        let out = dir.join("out.exr");
        let r = crex_limited(
            512,
            &["render", "--scene", s(&scene), "--spp", "1", "-o", s(&out)],
        );
        let e = stderr(&r);
        assert_eq!(r.status.code(), Some(2), "{}: {e}", case.name);
        for needle in &case.needles {
            assert!(
                e.contains(needle.as_str()),
                "{}: `{e}` lacks `{needle}`",
                case.name
            );
        }
        assert!(!e.contains("panicked"), "{}: {e}", case.name);
        assert_eq!(entries(&dir), before, "{}: wrote a file", case.name);
    }
}

#[test]
fn every_command_that_takes_a_scene_refuses_a_bad_one_alike() {
    let dir = fresh("commands");
    let broken = dir.join("broken.xml");
    std::fs::write(
        &broken,
        "<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n</scene>\n",
    )
    .unwrap();
    let bench_out = dir.join("b");
    let runs: [Vec<&str>; 3] = [
        vec!["lint", "--scene", s(&broken), "D"],
        vec!["dry-run", "--scene", s(&broken), "D"],
        vec![
            "bench",
            "--scene",
            s(&broken),
            "--crex",
            "D",
            "--spp-list",
            "1",
            "--reference-spp",
            "2",
            "--out",
            s(&bench_out),
        ],
    ];
    for args in runs {
        let r = crex(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", stderr(&r));
        assert!(
            stderr(&r).contains("broken.xml:3:"),
            "{args:?}: {}",
            stderr(&r)
        );
    }
    assert_eq!(entries(&dir), vec!["broken.xml"]);
}
