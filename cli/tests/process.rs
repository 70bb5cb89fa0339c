//! The real binary, as a shell runs it: exit codes, streams, `--`, files.

use std::io::Write;
use std::process::{Command, Output, Stdio};

fn crex(args: &[&str], stdin: &[u8]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_crex"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the crex binary runs");
    child.stdin.take().unwrap().write_all(stdin).unwrap();
    child.wait_with_output().unwrap()
}

fn code(out: &Output) -> i32 {
    out.status.code().expect("exited, not killed")
}

#[test]
fn exit_codes_are_zero_one_two() {
    assert_eq!(code(&crex(&["lint", "TTM{RSGDTTRSG}"], b"")), 0);
    assert_eq!(code(&crex(&["lint", "D1"], b"")), 0, "warnings alone pass");
    assert_eq!(code(&crex(&["lint", "--deny-warnings", "D1"], b"")), 1);
    assert_eq!(
        code(&crex(&["lint", "D", "{D*}"], b"")),
        1,
        "one error fails the run"
    );
    assert_eq!(code(&crex(&["lint"], b"")), 2, "nothing to lint");
    assert_eq!(code(&crex(&["lint", "--no-such-flag", "D"], b"")), 2);
    assert_eq!(code(&crex(&["lint", "--file", "/no/such/file"], b"")), 2);
    assert_eq!(code(&crex(&["frobnicate"], b"")), 2);
    assert_eq!(code(&crex(&["--help"], b"")), 0);
}

#[test]
fn double_dash_lets_an_expression_start_with_a_dash() {
    let out = crex(&["lint", "--format", "json", "--", "-D"], b"");
    assert_eq!(code(&out), 1);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["diagnostics"][0]["code"], "E0002");
    assert_eq!(doc["diagnostics"][0]["span"]["start"], 0);
}

#[test]
fn missing_file_names_the_file() {
    let out = crex(&["lint", "--file", "/no/such/crex.txt"], b"");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/no/such/crex.txt"), "{err}");
}

#[test]
fn stdin_file_mode_skips_blank_and_comment_lines() {
    let out = crex(
        &["lint", "--format", "json", "--file", "-"],
        b"# comment\n\n   \nTTM\n  # indented comment\nT{RSGM\n",
    );
    assert_eq!(code(&out), 1);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let d = &doc["diagnostics"][0];
    assert_eq!(
        (d["input"].as_u64(), d["line"].as_u64(), d["code"].as_str()),
        (Some(1), Some(6), Some("E0003"))
    );
    assert_eq!(doc["errors"], 1);
}

#[test]
fn fmt_prints_canonical_forms_and_fails_on_errors() {
    let out = crex(&["fmt", " T T { R S G M } 02", "D01*"], b"");
    assert!(code(&out) == 1, "D01* has a second multiplier");
    let out = crex(&["fmt", " T T { R S G M } 02", "(D \n S)*"], b"");
    assert_eq!(code(&out), 0);
    assert_eq!(String::from_utf8_lossy(&out.stdout), "TT{RSGM}2\n(DS)*\n");
    assert_eq!(code(&crex(&["fmt", "--check", "TT{RSGM}2"], b"")), 0);
    assert_eq!(code(&crex(&["fmt", "--check", "TT{RSGM}02"], b"")), 1);
    let bad = crex(&["fmt", "(D>"], b"");
    assert_eq!(code(&bad), 1);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("E0005"));
}

#[test]
fn explain_prints_the_reference_text() {
    let out = crex(&["explain", "e0012"], b"");
    assert_eq!(code(&out), 0);
    assert!(String::from_utf8_lossy(&out.stdout).contains("{D}*"));
    assert_eq!(code(&crex(&["explain", "X1"], b"")), 2);
}

#[cfg(unix)]
#[test]
fn non_utf8_arguments_are_diagnosed_not_rejected() {
    use std::os::unix::ffi::OsStrExt;
    let arg = std::ffi::OsStr::from_bytes(b"TT\xffM");
    let out = Command::new(env!("CARGO_BIN_EXE_crex"))
        .arg("lint")
        .arg("--format=json")
        .arg("--")
        .arg(arg)
        .output()
        .unwrap();
    assert_eq!(code(&out), 1);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["diagnostics"][0]["span"]["start"], 2);
}

#[cfg(unix)]
#[test]
fn a_closed_stdout_is_an_error_not_a_panic() {
    let out = Command::new(env!("CARGO_BIN_EXE_crex"))
        .args(["fmt", "TTM"])
        .stdout(
            std::fs::OpenOptions::new()
                .write(true)
                .open("/dev/full")
                .unwrap(),
        )
        .output()
        .unwrap();
    assert_eq!(code(&out), 2);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}
