//! `crex animate` on the corridor walk-through: high-quality frames are the uniform render,
//! selective frames shoot fewer rays, frames without a distractor on screen follow their
//! mode, the CSV says what each frame was, and mistakes in the file are refused with their
//! line before anything is written.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

fn crex(args: &[&str]) -> (u8, String) {
    let mut argv: Vec<OsString> = vec!["crex".into()];
    argv.extend(args.iter().map(OsString::from));
    let (mut stdout, mut stderr) = (Vec::new(), Vec::new());
    let code = crex_cli::run(argv, &mut std::io::empty(), &mut stdout, &mut stderr);
    (code, String::from_utf8_lossy(&stderr).into_owned())
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("crex-animate-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_dir_all(&p);
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn walk() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../runtime/scenes/corridor/walk.toml")
}

/// The CSV's rows as maps from column to cell.
fn csv(dir: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(dir.join("frames.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            header
                .iter()
                .zip(l.split(','))
                .map(|(h, c)| (h.to_string(), c.to_string()))
                .collect()
        })
        .collect()
}

fn exr(path: &Path) -> Vec<[f32; 3]> {
    crex_runtime::Image::read_exr(path).unwrap().pixels
}

const PIXELS: u64 = 40 * 30;

#[test]
fn high_quality_frames_are_the_uniform_render_and_selective_ones_cost_less() {
    let out = tmp("walk");
    let (code, err) = crex(&[
        "animate",
        s(&walk()),
        "--out",
        s(&out),
        "--frames",
        "0..3",
        "--size",
        "40x30",
        "--format",
        "exr",
        "--aov",
        "qbuffer,osd",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let rows = csv(&out);
    assert_eq!(rows.len(), 4);
    let camera = |r: &std::collections::BTreeMap<String, String>| -> u64 {
        r["camera_rays"].parse().unwrap()
    };
    for r in &rows[..2] {
        assert_eq!(r["rendered"], "high-quality");
        assert_eq!(camera(r), 16 * PIXELS);
    }
    for r in &rows[2..] {
        assert_eq!(r["rendered"], "selective", "{r:?}");
        assert!(camera(r) < 4 * PIXELS, "{r:?}");
        assert!(r["osd_pixels"].parse::<u64>().unwrap() > 0);
    }
    // Frame 0's camera is the scene's: the frame is `crex render --spp 16`, bit for bit.
    let uniform = out.join("uniform.exr");
    let (code, err) = crex(&[
        "render",
        "--scene",
        "corridor",
        "--spp",
        "16",
        "--size",
        "40x30",
        "--quiet",
        "-o",
        s(&uniform),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(exr(&out.join("frame-00000.exr")), exr(&uniform));
    assert_ne!(exr(&out.join("frame-00002.exr")), exr(&uniform));
    for f in 0..4 {
        for aov in ["qbuffer", "osd"] {
            assert!(out.join(format!("frame-{f:05}.{aov}.png")).is_file());
        }
    }
}

#[test]
fn frames_without_distractors_on_screen_follow_their_mode() {
    // Turned round at the end of the walk: no sign on screen, so `auto` renders at high
    // quality.
    let out = tmp("turned");
    let (code, err) = crex(&[
        "animate",
        s(&walk()),
        "--out",
        s(&out),
        "--frames",
        "23..23",
        "--size",
        "40x30",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let rows = csv(&out);
    assert_eq!(rows[0]["rendered"], "high-quality");
    assert_eq!(rows[0]["osd_pixels"], "0");
    // A selective frame whose only active distractor is behind the camera stays at the base
    // quality (attention is off the screen), with a warning.
    let dir = tmp("offscreen");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("a.toml");
    std::fs::write(
        &file,
        "scene = \"corridor\"\nframes = 1\n[osd]\nbase = 2\n[[keyframe]]\nframe = 0\n\
         origin = [0, 1.6, -11]\ntarget = [0, 1.5, 2]\n[[frame]]\nfirst = 0\nmode = \"selective\"\n\
         distractors = [\"exit-sign-right\"]\n",
    )
    .unwrap();
    let out = dir.join("out");
    let (code, err) = crex(&[
        "animate",
        s(&file),
        "--out",
        s(&out),
        "--size",
        "40x30",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("not on screen"), "{err}");
    let rows = csv(&out);
    assert_eq!(rows[0]["rendered"], "base");
    assert_eq!(rows[0]["camera_rays"], (2 * PIXELS).to_string());
    assert_eq!(rows[0]["quality_shares"], "2:1.0000");
}

#[test]
fn mistakes_in_the_file_are_refused_with_their_line_and_nothing_is_written() {
    let head = "scene = \"corridor\"\nframes = 4\n";
    let key = |f: u32| {
        format!("[[keyframe]]\nframe = {f}\norigin = [0, 1.6, 1]\ntarget = [0, 1.5, -10]\n")
    };
    let cases: Vec<(String, &str)> = vec![
        (head.to_string(), "no [[keyframe]]"),
        (
            format!("{head}{}{}", key(2), key(1)),
            ":7: keyframe at frame 1 after one at frame 2",
        ),
        (
            format!("{head}{}{}", key(1), key(1)),
            "increasing frame order",
        ),
        (format!("{head}{}", key(4)), "the frames are 0 to 3"),
        (format!("{head}colour = 3\n{}", key(0)), ":3:"),
        (
            format!("{head}{}[[frame]]\nfirst = 3\nlast = 1\n", key(0)),
            ":7: frames 3..=1: an empty range",
        ),
        (
            format!(
                "{head}{}[[frame]]\nfirst = 0\nmode = \"sometimes\"\n",
                key(0)
            ),
            ":9:",
        ),
        (
            format!(
                "{head}{}[[frame]]\nfirst = 0\ndistractors = [\"door-far\"]\n",
                key(0)
            ),
            "`door-far` is not an object tagged `distractor`",
        ),
        (format!("{head}[osd]\nradius = 0\n{}", key(0)), "radius"),
        (
            format!(
                "{head}[osd]\nbase = 1\n[importance]\nsource = \"depth\"\n{}",
                key(0)
            ),
            ":5: [importance] and [osd] are two renderers",
        ),
        (
            format!("{head}[importance]\nsource = \"motion:0\"\n{}", key(0)),
            ":3: [importance] source: `motion:0`",
        ),
        (
            format!(
                "{head}[importance]\nsource = \"depth\"\nrpp = \"4..2\"\n{}",
                key(0)
            ),
            ":3: [importance] rpp: 4..2: MIN is above MAX",
        ),
        (
            format!(
                "{head}[importance]\nsource = \"habituation\"\n{}[[frame]]\nfirst = 0\ndistractors = []\n",
                key(0)
            ),
            ":9: distractors",
        ),
        (
            format!("{head}[importance]\nsource = \"task:door\"\n{}", key(0)),
            "no object of the scene is tagged `door`",
        ),
        (format!("fps = 0\n{head}{}", key(0)), ":1: fps = 0"),
        (
            format!(
                "{head}[importance]\nsource = \"depth\"\ntime_budget = 0\n{}",
                key(0)
            ),
            ":3: [importance] time_budget = 0",
        ),
        (
            format!(
                "{head}[importance]\nsource = \"depth\"\npolicy = \"rays\"\n{}",
                key(0)
            ),
            "policy and policy_rpp need a time_budget",
        ),
        (
            format!(
                "{head}[importance]\nsource = \"depth\"\ntime_budget = 1\npolicy = \"fastest\"\n{}",
                key(0)
            ),
            ":3: [importance] policy:",
        ),
        (
            "scene = \"corridor\"\nframes = 0\n".to_string(),
            ":2: frames = 0",
        ),
        (
            format!("{head}[osd]\nrpp = 4\ntime_budget = -1\n{}", key(0)),
            ":3: [osd] time_budget = -1",
        ),
    ];
    for (i, (text, needle)) in cases.iter().enumerate() {
        let dir = tmp(&format!("bad-{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("anim.toml");
        std::fs::write(&file, text).unwrap();
        let out = dir.join("out");
        let (code, err) = crex(&["animate", s(&file), "--out", s(&out), "--size", "8x6"]);
        assert_eq!(code, 2, "case {i}: {err}");
        assert!(err.contains(needle), "case {i}: `{err}` lacks `{needle}`");
        assert!(!out.exists(), "case {i}: {} was created", out.display());
    }
}

/// An animation rendered by importance from the object-space features: under
/// `habituation` every object is new in the first frame (all pixels at the most rays) and
/// grows familiar (fewer rays as the walk goes on); a frame rendered alone equals the same
/// frame of the whole run, since the earlier frames' history is replayed; `motion` is 0
/// while the camera holds still before its first keyframe.
#[test]
fn object_space_features_drive_an_importance_animation() {
    let dir = tmp("object-space");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("anim.toml");
    let keys = "[[keyframe]]\nframe = 2\norigin = [0, 1.6, 1.2]\ntarget = [0, 1.45, -10]\n\
                [[keyframe]]\nframe = 5\norigin = [0, 1.6, -3]\ntarget = [0.5, 1.45, -12]\n";
    let write = |source: &str| {
        std::fs::write(
            &file,
            format!(
                "scene = \"corridor\"\nframes = 6\nfps = 4\n[importance]\nsource = \"{source}\"\nrpp = \"1..4\"\n{keys}"
            ),
        )
        .unwrap();
    };
    let run = |out: &Path, frames: &str| {
        let (code, err) = crex(&[
            "animate",
            s(&file),
            "--out",
            s(out),
            "--frames",
            frames,
            "--size",
            "24x18",
            "--format",
            "exr",
            "--aov",
            "qbuffer",
            "--quiet",
        ]);
        assert_eq!(code, 0, "{err}");
    };
    let mean_rpp =
        |r: &std::collections::BTreeMap<String, String>| -> f64 { r["mean_rpp"].parse().unwrap() };
    write("habituation:0.25");
    let all = dir.join("all");
    run(&all, "0..5");
    let rows = csv(&all);
    assert_eq!(rows.len(), 6);
    assert!(rows.iter().all(|r| r["rendered"] == "selective"));
    // The corridor is closed: every pixel shows an object, all new in frame 0.
    assert_eq!(mean_rpp(&rows[0]), 4.0);
    for pair in rows.windows(2).take(3) {
        assert!(mean_rpp(&pair[1]) < mean_rpp(&pair[0]), "habituation fades");
    }
    let alone = dir.join("alone");
    run(&alone, "3..3");
    assert_eq!(
        exr(&alone.join("frame-00003.exr")),
        exr(&all.join("frame-00003.exr")),
        "frame 3 alone replays frames 0 to 2"
    );
    // Motion: frames 0 to 2 hold still (1 ray everywhere), frame 3 moves.
    write("motion");
    let motion = dir.join("motion");
    run(&motion, "0..3");
    let rows = csv(&motion);
    for r in &rows[..3] {
        assert_eq!(mean_rpp(r), 1.0, "frame {}", r["frame"]);
    }
    assert!(mean_rpp(&rows[3]) > 1.2, "{}", rows[3]["mean_rpp"]);
    let q =
        crex_runtime::aov::read_exr_channel(&motion.join("frame-00003.exr"), "qbuffer.Y").unwrap();
    assert!(
        q.contains(&4.0) && q.contains(&1.0),
        "fast and still pixels"
    );
}

/// A single render has no earlier frames: `motion` and `habituation` are refused there,
/// `depth` renders.
#[test]
fn animation_features_are_refused_in_a_single_render() {
    let single = |source: &str, out: &Path| {
        crex(&[
            "render",
            "--scene",
            "corridor",
            "--size",
            "8x6",
            "--spp",
            "1",
            "--crex",
            "{D}",
            "--importance",
            source,
            "-o",
            s(out),
        ])
    };
    for source in ["motion", "mix:saliency=1,habituation=1"] {
        let out = tmp(&format!("single-{}.png", source.len()));
        let (code, err) = single(source, &out);
        assert_eq!(code, 2, "{source}: {err}");
        assert!(err.contains("is a feature of animations"), "{err}");
        assert!(!out.exists());
    }
    let out = tmp("single-depth.png");
    let (code, err) = single("depth", &out);
    assert_eq!(code, 0, "{err}");
    assert!(out.exists());
}

/// A per-frame time budget: each frame's work (its map included) stops within it, the
/// frame is a complete estimate at fewer rays than the policy's most, and the frame says
/// that its budget ran out.
#[test]
fn an_importance_animation_keeps_each_frame_within_its_time_budget() {
    let dir = tmp("budget");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("anim.toml");
    std::fs::write(
        &file,
        "scene = \"corridor\"\nframes = 2\n[importance]\nsource = \"depth\"\n\
         time_budget = 0.4\npolicy = \"rays\"\npolicy_rpp = 1024\n\
         [[keyframe]]\nframe = 0\norigin = [0, 1.6, 1.2]\ntarget = [0, 1.45, -10]\n",
    )
    .unwrap();
    let out = dir.join("out");
    let (code, err) = crex(&[
        "animate",
        s(&file),
        "--out",
        s(&out),
        "--size",
        "48x36",
        "--threads",
        "2",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("time budget of 0.4 s ended"), "{err}");
    for r in csv(&out) {
        let seconds: f64 = r["seconds"].parse().unwrap();
        let mean: f64 = r["mean_rpp"].parse().unwrap();
        // The scheduler stops pieces predicted not to fit; a loaded machine can stretch the
        // last piece, never by a whole frame's worth.
        assert!(seconds < 0.4 * 1.25, "frame {}: {seconds} s", r["frame"]);
        assert!(
            (1.0..1024.0).contains(&mean),
            "frame {}: {mean}",
            r["frame"]
        );
        let image = frame_shows_light(&out, &r["frame"]);
        assert!(image, "frame {} shows the lit corridor", r["frame"]);
    }
}

/// The OSD renderer under a per-frame budget: a selective frame (a distractor on screen)
/// and a high-quality one each end within the budget, the selective one with its OSD
/// pixels ahead of the rest, and both say that the budget ran out.
#[test]
fn an_osd_animation_keeps_each_frame_within_its_time_budget() {
    let dir = tmp("osd-budget");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("anim.toml");
    std::fs::write(
        &file,
        "scene = \"corridor\"\nframes = 2\n[osd]\nrpp = 1048576\ntime_budget = 0.4\n\
         [[keyframe]]\nframe = 0\norigin = [0, 1.6, 1.2]\ntarget = [0, 1.45, -10]\n\
         [[frame]]\nfirst = 0\nmode = \"selective\"\n\
         [[frame]]\nfirst = 1\nmode = \"high-quality\"\n",
    )
    .unwrap();
    let out = dir.join("out");
    let (code, err) = crex(&[
        "animate",
        s(&file),
        "--out",
        s(&out),
        "--size",
        "48x36",
        "--threads",
        "2",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("time budget ended before every pixel reached its q-buffer target"),
        "{err}"
    );
    assert!(err.contains("time budget of 0.4 s ended"), "{err}");
    let rows = csv(&out);
    assert_eq!(rows.len(), 2);
    for r in &rows {
        let seconds: f64 = r["seconds"].parse().unwrap();
        assert!(seconds < 0.4 * 1.25, "frame {}: {seconds} s", r["frame"]);
        let mean: f64 = r["mean_rpp"].parse().unwrap();
        assert!(
            (1.0..1048576.0).contains(&mean),
            "frame {}: {mean}",
            r["frame"]
        );
        assert!(frame_shows_light(&out, &r["frame"]));
    }
    assert_eq!(rows[0]["rendered"], "selective");
    let osd_pixels: u32 = rows[0]["osd_pixels"].parse().unwrap();
    assert!(osd_pixels > 0, "a sign is on screen");
    assert_eq!(rows[1]["rendered"], "high-quality");
}

/// Whether frame `frame`'s PNG exists and is not all black (an estimate of the scene).
fn frame_shows_light(out: &Path, frame: &str) -> bool {
    let f: u32 = frame.parse().unwrap();
    let png = image::open(out.join(format!("frame-{f:05}.png")))
        .unwrap()
        .to_rgb8();
    png.pixels().any(|p| p.0.iter().any(|&c| c > 0))
}
