//! Every input kept under `fuzz/regressions/<target>/` (crashes found by
//! fuzzing, and seeds) is replayed through the target's body.

use crex_tests::root;

fn replay(target: &str, body: fn(&[u8])) -> usize {
    let dir = root().join("fuzz/regressions").join(target);
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.expect("entry").path();
        if path.is_file() && path.file_name().is_some_and(|n| n != "README.md") {
            let data = std::fs::read(&path).expect("readable");
            body(&data);
            n += 1;
        }
    }
    n
}

#[test]
fn parse_regressions_hold() {
    assert!(
        replay("parse", crex_tests::fuzz::parse) > 0,
        "no kept inputs"
    );
}

#[test]
fn lint_regressions_hold() {
    assert!(replay("lint", crex_tests::fuzz::lint) > 0, "no kept inputs");
}

#[test]
fn scene_xml_regressions_hold() {
    assert!(
        replay("scene_xml", crex_tests::fuzz_scenes::scene_xml) > 0,
        "no kept inputs"
    );
}

#[test]
fn scene_ply_regressions_hold() {
    assert!(
        replay("scene_ply", crex_tests::fuzz_scenes::scene_ply) > 0,
        "no kept inputs"
    );
}

#[test]
fn scene_toml_regressions_hold() {
    assert!(
        replay("scene_toml", crex_tests::fuzz::scene_toml) > 0,
        "no kept inputs"
    );
}

#[test]
fn scene_json_regressions_hold() {
    assert!(
        replay("scene_json", crex_tests::fuzz::scene_json) > 0,
        "no kept inputs"
    );
}

#[test]
fn scene_obj_regressions_hold() {
    assert!(
        replay("scene_obj", crex_tests::fuzz::scene_obj) > 0,
        "no kept inputs"
    );
}

#[test]
fn image_map_regressions_hold() {
    assert!(
        replay("image_map", crex_tests::fuzz::image_map) > 0,
        "no kept inputs"
    );
}
