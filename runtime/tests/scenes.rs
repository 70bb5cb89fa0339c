//! Scene loading: the built-in scenes match their authoritative JSON descriptions exactly, and
//! bad input gives typed errors (file and line) or skipped faces with warnings, never panics.

mod common;

use common::{TempDir, material_of};
use crex_runtime::scene::{Files, SceneError, builtin, obj};
use crex_runtime::shading::Bsdf;
use glam::Vec3;
use serde_json::Value;
use std::path::Path;

fn rgb(v: &Value) -> Vec3 {
    let a: Vec<f32> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect();
    Vec3::new(a[0], a[1], a[2])
}

#[test]
fn builtin_scenes_match_their_json() {
    for name in builtin::WITH_JSON {
        let json: Value = serde_json::from_str(
            &Files::Builtin
                .read_to_string(&builtin::path(name, &format!("{name}.json")))
                .unwrap(),
        )
        .unwrap();
        let scene = builtin::load(name).unwrap();
        assert!(scene.warnings.is_empty(), "{name}: {:?}", scene.warnings);
        let shapes = json["shapes"].as_array().unwrap();
        let mut total = 0;
        for shape in shapes {
            let group_name = shape
                .get("obj_group")
                .and_then(Value::as_str)
                .unwrap_or_else(|| shape["name"].as_str().unwrap());
            let g = scene
                .groups
                .iter()
                .find(|g| g.name == group_name)
                .unwrap_or_else(|| panic!("{name}: no group {group_name}"));
            assert_eq!(
                g.count as u64,
                shape["triangles"].as_u64().unwrap(),
                "{group_name}"
            );
            total += g.count;
            let area: f64 = (g.first..g.first + g.count)
                .map(|t| {
                    let [a, b, c] = scene.triangle(t);
                    0.5 * f64::from((b - a).cross(c - a).length())
                })
                .sum();
            let expected_area = shape["area"].as_f64().unwrap();
            assert!(
                (area / expected_area - 1.0).abs() < 1e-5,
                "{group_name}: area {area} vs {expected_area}"
            );
            let smooth = shape
                .get("normals")
                .and_then(Value::as_str)
                .is_some_and(|n| n.starts_with("smooth"));
            for t in g.first..g.first + g.count {
                let [a, b, c] = scene.triangle(t);
                let ng = (b - a).cross(c - a).normalize();
                match scene.vertex_normals(t) {
                    // Flat groups: the OBJ's per-face vn is the face normal.
                    Some(n) if !smooth => assert!(n.iter().all(|v| v.dot(ng) > 0.99999)),
                    Some(n) => assert!(n.iter().all(|v| (v.length() - 1.0).abs() < 1e-6)),
                    None => assert!(!smooth, "{group_name}: smooth group without normals"),
                }
            }
            let material = material_of(&scene, g.first);
            let bsdf = &json["bsdfs"][shape["bsdf"].as_str().unwrap()];
            match bsdf["type"].as_str().unwrap() {
                "diffuse" => assert_eq!(
                    material.bsdf,
                    Bsdf::Diffuse {
                        albedo: rgb(&bsdf["reflectance_rgb"])
                    },
                    "{group_name}"
                ),
                "conductor" => {
                    assert_eq!(bsdf["material"], "none");
                    let r = bsdf["specular_reflectance"].as_f64().unwrap() as f32;
                    assert_eq!(
                        material.bsdf,
                        Bsdf::Mirror {
                            reflectance: Vec3::splat(r)
                        }
                    );
                }
                "dielectric" => {
                    let eta = bsdf["int_ior"].as_f64().unwrap() / bsdf["ext_ior"].as_f64().unwrap();
                    assert_eq!(material.bsdf, Bsdf::Dielectric { eta: eta as f32 });
                    assert_eq!(bsdf["specular_reflectance"].as_f64(), Some(1.0));
                    assert_eq!(bsdf["specular_transmittance"].as_f64(), Some(1.0));
                }
                "roughconductor" => {
                    assert_eq!(bsdf["material"], "none");
                    assert_eq!(bsdf["distribution"], "ggx");
                    assert_eq!(
                        material.bsdf,
                        Bsdf::RoughConductor {
                            alpha: bsdf["alpha"].as_f64().unwrap() as f32,
                            reflectance: Vec3::ONE
                        },
                        "{group_name}"
                    );
                }
                other => panic!("{group_name}: unexpected bsdf type {other}"),
            }
            match shape["emitter"].as_object() {
                Some(e) => assert_eq!(material.emission, rgb(&e["radiance_rgb"])),
                None => assert_eq!(material.emission, Vec3::ZERO),
            }
        }
        assert_eq!(total, scene.triangle_count());
        let integrator = &json["integrator"];
        assert_eq!(
            u64::from(scene.settings.max_depth),
            integrator["max_depth"].as_u64().unwrap()
        );
        assert_eq!(
            u64::from(scene.settings.rr_depth),
            integrator["rr_depth"].as_u64().unwrap()
        );
        let cam = &json["camera"];
        assert_eq!(
            u64::from(scene.camera.width),
            cam["width"].as_u64().unwrap()
        );
        assert_eq!(
            u64::from(scene.camera.height),
            cam["height"].as_u64().unwrap()
        );
        let origin = rgb(&cam["origin"]);
        assert_eq!(scene.camera.origin, origin);
        // The middle of the film's edge on the field of view's axis: the half field of view
        // from the forward axis.
        let (w, h) = (scene.camera.width as f32, scene.camera.height as f32);
        let horizontal = match cam["fov_axis"].as_str().unwrap() {
            "x" => true,
            "y" => false,
            "smaller" => w <= h,
            other => panic!("{name}: fov_axis {other}"),
        };
        let half = (cam["fov_deg"].as_f64().unwrap() as f32).to_radians() / 2.0;
        let edge = if horizontal {
            scene.camera.direction(w, h / 2.0)
        } else {
            scene.camera.direction(w / 2.0, 0.0)
        };
        let forward = (rgb(&cam["target"]) - origin).normalize();
        assert!((edge.dot(forward).acos() - half).abs() < 1e-5, "{name}");
        let right = scene.camera.direction(w, h / 2.0) - scene.camera.direction(0.0, h / 2.0);
        let up = rgb(&cam["up"]);
        // Image +x is the camera's right: forward × up points right in a right-handed world.
        assert!(
            right.dot(forward.cross(up)) > 0.0,
            "{name}: image x must point right"
        );
        let top = scene.camera.direction(w / 2.0, 0.0);
        assert!(
            top.dot(up) > forward.dot(up),
            "{name}: row 0 must be the top"
        );
    }
}

const MTL: &str = "newmtl w\nKd 0.5 0.5 0.5\n";

fn parse_error_at(r: Result<obj::ObjData, SceneError>, path: &Path, want_line: usize) {
    match r {
        Err(SceneError::Parse { path: p, line, .. }) => {
            assert_eq!(p, path);
            assert_eq!(line, want_line);
        }
        other => panic!("expected a parse error at line {want_line}, got {other:?}"),
    }
}

#[test]
fn bad_obj_input_is_reported_with_file_and_line() {
    let dir = TempDir::new("bad");
    dir.file("m.mtl", MTL);
    let head = "mtllib m.mtl\nusemtl w\nv 0 0 0\nv 1 0 0\n";
    let cases = [
        ("nan.obj", format!("{head}v 0 nan 1\nf 1 2 3\n"), 5),
        ("inf.obj", format!("{head}v 0 1 inf\nf 1 2 3\n"), 5),
        ("word.obj", format!("{head}v 0 1 zero\nf 1 2 3\n"), 5),
        ("short.obj", format!("{head}v 0 1\nf 1 2 3\n"), 5),
        ("range.obj", format!("{head}v 0 1 0\nf 1 2 4\n"), 6),
        (
            "normal.obj",
            format!("{head}v 0 1 0\nf 1//1 2//1 3//1\n"),
            6,
        ),
        ("two.obj", format!("{head}v 0 1 0\nf 1 2\n"), 6),
        ("index.obj", format!("{head}v 0 1 0\nf 1 2 x\n"), 6),
    ];
    for (name, text, line) in cases {
        let path = dir.file(name, &text);
        parse_error_at(obj::load_obj(&path), &path, line);
    }
    let bad_mtl = dir.file("bad.mtl", "newmtl w\nKd 0.5 oops 0.5\n");
    let path = dir.file(
        "badmtl.obj",
        "mtllib bad.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    parse_error_at(obj::load_obj(&path), &bad_mtl, 2);
}

#[test]
fn missing_files_name_the_file() {
    let dir = TempDir::new("missing");
    let missing = dir.0.join("nope.obj");
    match obj::load_obj(&missing) {
        Err(SceneError::Io { path, .. }) => assert_eq!(path, missing),
        other => panic!("expected an I/O error, got {other:?}"),
    }
    let path = dir.file(
        "a.obj",
        "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    match obj::load_obj(&path) {
        Err(e @ SceneError::Io { .. }) => assert!(e.to_string().contains("gone.mtl"), "{e}"),
        other => panic!("expected an I/O error, got {other:?}"),
    }
    assert!(matches!(
        builtin::load("no-such-scene"),
        Err(SceneError::Invalid(_))
    ));
}

#[test]
fn degenerate_faces_are_skipped_with_a_warning() {
    let dir = TempDir::new("degenerate");
    dir.file("m.mtl", MTL);
    let path = dir.file(
        "d.obj",
        "mtllib m.mtl\nusemtl w\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 3 3 1\nf 1 2 3 4\n",
    );
    let data = obj::load_obj(&path).unwrap();
    // f 1 2 3 → 1; f 1 2 4 (collinear) and f 3 3 1 → skipped; the quad → 2 triangles.
    assert_eq!(data.triangles.len(), 3);
    assert_eq!(data.warnings.len(), 2, "{:?}", data.warnings);
    assert!(data.warnings[0].contains(":8:"), "{:?}", data.warnings);
    assert!(data.warnings[1].contains(":9:"), "{:?}", data.warnings);
}

/// A file where some faces name normals and others do not: the latter have no shading
/// normals (they shade with the geometric normal), in the same group and in other groups.
#[test]
fn faces_without_normals_do_not_borrow_another_faces_normals() {
    let dir = TempDir::new("mixed-normals");
    dir.file("m.mtl", MTL);
    let path = dir.file(
        "n.obj",
        "mtllib m.mtl\nusemtl w\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvn 1 0 0\n\
         o smooth\nf 1//1 2//1 3//1\nf 1 2 3\no flat\nf 1 2 3\nf 1/ 2/ 3/\n",
    );
    let data = obj::load_obj(&path).unwrap();
    let normals: Vec<_> = data.triangles.iter().map(|t| t.n).collect();
    assert_eq!(normals[0], Some([Vec3::X; 3]));
    assert_eq!(&normals[1..], &[None, None, None], "{normals:?}");
}

#[test]
fn mtl_statements_map_to_the_documented_models() {
    let dir = TempDir::new("mtl");
    dir.file(
        "m.mtl",
        "newmtl glass\nNi 1.33\nillum 7\nnewmtl mirror\nKs 1 1 1\nillum 3\n\
         newmtl rough\nKs 0.9 0.8 0.7\nPr 0.2\nillum 3\nnewmtl coat\nKd 0.5 0.4 0.3\nKs 1 1 1\nillum 2\n\
         newmtl lamp\nKd 0.1 0.1 0.1\nKe 5 4 3\n",
    );
    let mut text = String::from("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
    for m in ["glass", "mirror", "rough", "coat", "lamp"] {
        text += &format!("usemtl {m}\nf 1 2 3\n");
    }
    let data = obj::load_obj(&dir.file("m.obj", &text)).unwrap();
    let by_name = |n: &str| data.materials.iter().find(|m| m.name == n).unwrap().clone();
    assert_eq!(by_name("glass").bsdf, Bsdf::Dielectric { eta: 1.33 });
    assert_eq!(
        by_name("mirror").bsdf,
        Bsdf::Mirror {
            reflectance: Vec3::ONE
        }
    );
    assert_eq!(
        by_name("rough").bsdf,
        Bsdf::RoughConductor {
            alpha: 0.2,
            reflectance: Vec3::new(0.9, 0.8, 0.7)
        }
    );
    assert_eq!(
        by_name("coat").bsdf,
        Bsdf::Coat {
            albedo: Vec3::new(0.5, 0.4, 0.3),
            eta: 1.5
        }
    );
    assert_eq!(by_name("lamp").emission, Vec3::new(5.0, 4.0, 3.0));
}

#[test]
fn odd_but_valid_input_loads_without_panicking() {
    let dir = TempDir::new("odd");
    dir.file("m.mtl", MTL);
    // Relative indices, a quad, an unknown material, texture coordinates, an empty group.
    let text = "mtllib m.mtl\no empty\no quad\nusemtl nosuch\nv 0 0 0\nv 1 0 0\nv 1 1 0\n\
                v 0 1 0\nvt 0 0\nf -4 -3 -2 -1\nusemtl w\nf 1/1 2/1 3/1\n";
    let data = obj::load_obj(&dir.file("odd.obj", text)).unwrap();
    assert_eq!(data.triangles.len(), 3);
    assert!(
        data.warnings.iter().any(|w| w.contains("default")),
        "{:?}",
        data.warnings
    );
    let empty = dir.file("empty.obj", "# nothing\n");
    let data = obj::load_obj(&empty).unwrap();
    assert!(data.triangles.is_empty());
    // An empty scene renders black instead of failing.
    let scene = crex_runtime::Scene::new(
        "empty",
        data.triangles,
        data.materials,
        builtin::cbox_camera(),
        Default::default(),
    )
    .unwrap();
    let out = common::render_full(&scene, 1, &crex_runtime::RenderOptions::default());
    assert!(out.image.pixels.iter().flatten().all(|&v| v == 0.0));
    // Non-finite vertices given in code are errors, not panics.
    let bad = vec![crex_runtime::scene::TriangleInput {
        v: [Vec3::ZERO, Vec3::X, Vec3::new(0.0, f32::NAN, 0.0)],
        n: None,
        material: 0,
    }];
    assert!(matches!(
        crex_runtime::Scene::new(
            "bad",
            bad,
            Vec::new(),
            builtin::cbox_camera(),
            Default::default()
        ),
        Err(SceneError::Invalid(_))
    ));
}

/// The corridor is the importance work's scene: every component occurs in it, and each of
/// its three exit signs (the task objects) is in view of its camera.
#[test]
fn the_corridor_has_every_component_and_its_task_objects_in_view() {
    use crex_runtime::importance::task;
    use crex_runtime::scene::file::ObjectTags;
    let (scene, tags) = builtin::load_with_tags("corridor").unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let graph = crex_runtime::backend::transition_graph(&scene);
    assert_eq!(graph.producible().len(), 6, "D G S T R M all producible");
    let signs = tags.groups_with("task");
    assert_eq!(
        signs,
        vec!["exit-sign-far", "exit-sign-left", "exit-sign-right"]
    );
    for sign in signs {
        let only = ObjectTags {
            by_group: [(sign.to_string(), vec!["task".to_string()])].into(),
        };
        let covered = task::coverage(&scene, &scene.camera, &only, "task").unwrap();
        let n = covered.iter().filter(|&&b| b).count();
        assert!(n >= 20, "{sign}: {n} pixels in view");
    }
    // Every sign emits: a task object is also something worth looking at.
    for g in scene
        .groups
        .iter()
        .filter(|g| g.name.starts_with("exit-sign-") && !g.name.ends_with("-backing"))
    {
        assert!(
            material_of(&scene, g.first).emission.max_element() > 1.0,
            "{}",
            g.name
        );
    }
}
