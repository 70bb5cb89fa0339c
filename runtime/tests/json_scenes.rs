//! Scenes given by the reference renderer's JSON export load with exactly
//! the reference's materials, camera and depths: the built-in scenes loaded
//! from their JSON render the very same image as the built-in loader.

mod common;

use common::material_of;
use crex_runtime::Image;
use crex_runtime::ScenePlan;
use crex_runtime::render::{RenderOptions, SampleBudget, render};
use crex_runtime::scene::{Files, MAX_DEPTH, Scene, builtin, json};
use crex_runtime::shading::Bsdf;
use std::path::{Path, PathBuf};

fn small(mut scene: Scene) -> Scene {
    scene.camera = scene.camera.with_size(24, 24);
    scene
}

fn image(scene: &Scene) -> Image {
    let opts = RenderOptions {
        seed: 5,
        threads: Some(2),
        ..RenderOptions::default()
    };
    let full = ScenePlan::full(scene);
    render(scene, &full, None, &SampleBudget::Uniform(2), 0..2, &opts)
        .unwrap()
        .image
}

/// A built-in scene's folder in the source tree: what a user's scene folder on disk looks like.
fn source_dir(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

fn json_of(name: &str) -> PathBuf {
    source_dir(name).join(format!("{name}.json"))
}

#[test]
fn built_in_scenes_from_their_json_render_identically() {
    for name in builtin::WITH_JSON {
        let from_json = json::load_from(
            Files::Builtin,
            &builtin::path(name, &format!("{name}.json")),
        )
        .expect("loads");
        assert_eq!(
            from_json.settings,
            builtin::load(name).unwrap().settings,
            "{name}"
        );
        let (a, b) = (
            image(&small(from_json)),
            image(&small(builtin::load(name).unwrap())),
        );
        assert_eq!(a.pixels, b.pixels, "{name}: JSON and built-in differ");
        // A folder resolves to the JSON named after it. cbox-glossy reads cbox-spheres' OBJ
        // from the folder beside its own: on disk that is outside its folder, refused unless
        // the user allows it (built in, by name, it loads).
        let by_dir = json::resolve(source_dir(name).to_str().unwrap());
        if name == "cbox-glossy" {
            let e = by_dir.err().expect("outside its folder").to_string();
            assert!(e.contains("--allow-outside-references"), "{e}");
            continue;
        }
        let (by_dir, _) = by_dir.expect("folder");
        assert_eq!(image(&small(by_dir)).pixels, a.pixels, "{name} by folder");
    }
}

/// cbox's OBJ and MTL copied into `dir`: a scene file references only files inside its own
/// folder.
fn copy_cbox_mesh(dir: &std::path::Path) {
    std::fs::create_dir_all(dir).unwrap();
    for f in ["cbox.obj", "cbox.mtl"] {
        std::fs::copy(source_dir("cbox").join(f), dir.join(f)).unwrap();
    }
}

/// A copy of cbox's description with the boxes made of GGX rough metal.
fn glossy_cbox(dir: &std::path::Path, bsdf: serde_json::Value) -> PathBuf {
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(json_of("cbox")).unwrap()).unwrap();
    doc["bsdfs"]["metal"] = bsdf;
    for s in doc["shapes"].as_array_mut().unwrap() {
        if s["name"].as_str().unwrap().ends_with("-box") {
            s["bsdf"] = "metal".into();
        }
    }
    doc["obj"] = "cbox.obj".into();
    copy_cbox_mesh(dir);
    let path = dir.join("glossy.json");
    std::fs::write(&path, doc.to_string()).unwrap();
    path
}

#[test]
fn a_rough_conductor_scene_loads_as_ggx_and_renders_finite() {
    let dir = std::env::temp_dir().join(format!("crex-json-{}", std::process::id()));
    let path = glossy_cbox(
        &dir,
        serde_json::json!({"type": "roughconductor", "distribution": "ggx", "alpha": 0.2, "material": "none"}),
    );
    let scene = json::load(&path).expect("loads");
    let g = scene.groups.iter().find(|g| g.name == "small-box").unwrap();
    assert!(
        matches!(material_of(&scene, g.first).bsdf, Bsdf::RoughConductor { alpha, .. } if alpha == 0.2)
    );
    let light = scene.groups.iter().find(|g| g.name == "light").unwrap();
    assert!(
        material_of(&scene, light.first).emission.max_element() > 18.0,
        "the light keeps its emitter"
    );
    let floor = scene.groups.iter().find(|g| g.name == "floor").unwrap();
    assert_eq!(
        material_of(&scene, floor.first).emission.max_element(),
        0.0,
        "the floor shares `white` but emits nothing"
    );
    let img = image(&small(scene));
    assert!(img.all_finite() && img.mean() > 0.0);
}

/// cbox's description as shipped, line for line, with `from` replaced by `to` and the OBJ
/// copied beside it; and the line of the replacement.
fn cbox_edited(dir: &std::path::Path, from: &str, to: &str) -> (PathBuf, usize) {
    let text = std::fs::read_to_string(json_of("cbox")).unwrap();
    let line = 1 + text
        .lines()
        .position(|l| l.contains(from))
        .expect("in cbox");
    let text = text
        .replacen('{', "{\"obj\": \"cbox.obj\",", 1)
        .replace(from, to);
    copy_cbox_mesh(dir);
    let path = dir.join("edited.json");
    std::fs::write(&path, text).unwrap();
    (path, line)
}

#[test]
fn a_max_depth_beyond_the_tracer_is_refused_with_its_line() {
    let dir = std::env::temp_dir().join(format!("crex-json-deep-{}", std::process::id()));
    let depth = |d: u32| cbox_edited(&dir, "\"max_depth\": 8,", &format!("\"max_depth\": {d},"));
    let (path, line) = depth(64);
    let e = json::load(&path).err().expect("an error").to_string();
    assert!(
        e.contains(&format!(
            "edited.json:{line}: integrator.max_depth: it is 64; it must be 1 to 22"
        )),
        "{e}"
    );
    let (path, _) = depth(MAX_DEPTH);
    assert_eq!(json::load(&path).unwrap().settings.max_depth, MAX_DEPTH);
    let (path, _) = depth(MAX_DEPTH + 1);
    assert!(json::load(&path).is_err());
}

#[test]
fn a_camera_that_cannot_be_built_is_refused_with_its_line() {
    let dir = std::env::temp_dir().join(format!("crex-json-camera-{}", std::process::id()));
    for (from, to, needle) in [
        (
            "\"fov_deg\": 39.3077,",
            "\"fov_deg\": 180,",
            "camera.fov_deg: the field of view is 180",
        ),
        (
            "\"width\": 256,",
            "\"width\": 0,",
            "camera.width: the width is 0",
        ),
        (
            "\"height\": 256",
            "\"height\": 20000",
            "camera.height: the height is 20000",
        ),
    ] {
        let (path, line) = cbox_edited(&dir, from, to);
        let e = json::load(&path).err().expect("an error").to_string();
        assert!(e.contains(&format!("edited.json:{line}: {needle}")), "{e}");
    }
}

#[test]
fn unsupported_or_broken_descriptions_name_the_problem() {
    let dir = std::env::temp_dir().join(format!("crex-json-bad-{}", std::process::id()));
    for (bsdf, needle) in [
        (
            serde_json::json!({"type": "plastic"}),
            "`plastic` is not supported",
        ),
        (
            serde_json::json!({"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2}),
            "beckmann",
        ),
        (
            serde_json::json!({"type": "conductor", "material": "Au"}),
            "`Au`",
        ),
        (
            serde_json::json!({"type": "roughconductor", "alpha": 0.0}),
            "alpha",
        ),
        (
            serde_json::json!({"type": "diffuse", "reflectance_rgb": [0.5, "x", 0.5]}),
            "reflectance",
        ),
    ] {
        let path = glossy_cbox(&dir, bsdf);
        let e = json::load(&path).err().expect("an error").to_string();
        assert!(
            e.contains(needle) && e.contains("glossy.json"),
            "`{e}` lacks `{needle}`"
        );
    }
    let broken = dir.join("broken.json");
    std::fs::write(&broken, "{\n  \"shapes\": [\n  oops\n}").unwrap();
    let e = json::load(&broken).err().unwrap().to_string();
    assert!(e.contains("broken.json:3"), "{e}");
    assert!(json::resolve("/no/such/scene.json").is_err());
    // A format crex does not read is named as such; a bare OBJ is read, so a missing one is
    // an error about the file.
    assert!(
        json::resolve("scene.blend")
            .err()
            .unwrap()
            .to_string()
            .contains("expected a built-in scene")
    );
    let missing = json::resolve("no-such-model.obj")
        .err()
        .unwrap()
        .to_string();
    assert!(missing.contains("no-such-model.obj"), "{missing}");
}
