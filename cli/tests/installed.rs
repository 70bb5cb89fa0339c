//! An installed `crex` needs nothing of the source tree. `cargo install` builds it from a copy
//! of the workspace, the copy is deleted, and the installed binary, run from an empty folder
//! with no `CARGO_*` variable set, renders every built-in scene and explains a code.
//!
//! Building from a copy is what lets this fail: a file found through a path compiled in with
//! `env!("CARGO_MANIFEST_DIR")` would still be found in the source tree the tests run in.
//! The install is a dev-profile build whose intermediate files go to a build folder of its own
//! under the tests' (built once, then reused); a release build (fat LTO, one codegen unit)
//! would take several times as long.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Instant;

/// What `cargo install` needs of the workspace: the root manifest and lock file, the build
/// configuration, every member, and the files the crates include (`spec/diagnostics.md`).
const WORKSPACE: [&str; 8] = [
    "Cargo.toml",
    "Cargo.lock",
    ".cargo",
    "crex",
    "runtime",
    "cli",
    "tests",
    "spec",
];

fn copy_tree(from: &Path, to: &Path) {
    if from.is_dir() {
        std::fs::create_dir_all(to).unwrap();
        for entry in std::fs::read_dir(from).unwrap() {
            let entry = entry.unwrap();
            // A crate's own build folder is not source.
            if entry.file_name() != "target" {
                copy_tree(&entry.path(), &to.join(entry.file_name()));
            }
        }
    } else {
        std::fs::copy(from, to).unwrap_or_else(|e| panic!("copying {}: {e}", from.display()));
    }
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Installs `crex` from a copy of the workspace into `scratch/root`, deletes the copy, and
/// returns the installed binary.
fn install(scratch: &Path) -> PathBuf {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let source = scratch.join("source");
    std::fs::create_dir_all(&source).unwrap();
    for entry in WORKSPACE {
        copy_tree(&workspace.join(entry), &source.join(entry));
    }
    // A build folder of the install's own, kept between runs: sharing the tests' would let
    // the install rebuild the workspace's crates from the copy in place, under the same
    // names, and the tests' later steps (the doctests) would link against those. The
    // install's own target folder keeps its binary from replacing the one the other tests
    // run.
    let build_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("installed-build");
    let root = scratch.join("root");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let started = Instant::now();
    let out = Command::new(cargo)
        .arg("install")
        .arg("--path")
        .arg(source.join("cli"))
        .arg("--root")
        .arg(&root)
        .args(["--locked", "--offline", "--debug", "--quiet"])
        .arg("--target-dir")
        .arg(scratch.join("target"))
        .env("CARGO_BUILD_BUILD_DIR", build_dir)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo install failed:\n{}",
        text(&out.stderr)
    );
    eprintln!("cargo install took {:.1?}", started.elapsed());
    std::fs::remove_dir_all(&source).unwrap();
    root.join("bin")
        .join(format!("crex{}", std::env::consts::EXE_SUFFIX))
}

/// Runs `bin` in `dir` with no variable of cargo's in its environment.
fn run_in(bin: &Path, dir: &Path, args: &[&str]) -> Output {
    let mut command = Command::new(bin);
    command.args(args).current_dir(dir);
    for (name, _) in std::env::vars_os() {
        if name.to_string_lossy().starts_with("CARGO") {
            command.env_remove(&name);
        }
    }
    command.output().expect("the installed crex runs")
}

#[test]
fn an_installed_binary_renders_the_built_in_scenes_and_explains_codes() {
    let scratch = Path::new(env!("CARGO_TARGET_TMPDIR")).join("installed");
    if scratch.exists() {
        std::fs::remove_dir_all(&scratch).unwrap();
    }
    let bin = install(&scratch);
    let empty = scratch.join("empty");
    std::fs::create_dir_all(&empty).unwrap();

    for scene in ["cbox", "cbox-spheres", "corridor"] {
        let png = format!("{scene}.png");
        let args = [
            "render", "--scene", scene, "--spp", "1", "--size", "32x32", "-o", &png,
        ];
        let out = run_in(&bin, &empty, &args);
        assert!(
            out.status.success(),
            "render --scene {scene}:\n{}",
            text(&out.stderr)
        );
        assert_eq!(
            image::image_dimensions(empty.join(&png)).expect("a PNG"),
            (32, 32),
            "{scene}"
        );
    }

    let out = run_in(&bin, &empty, &["explain", "E0012"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let explanation = text(&out.stdout);
    assert!(
        explanation.contains("E0012") && explanation.contains("`*` inside `{ }`"),
        "{explanation}"
    );
}
