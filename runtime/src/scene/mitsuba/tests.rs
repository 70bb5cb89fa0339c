use super::*;
use crate::scene::TriangleInput;

/// The scenes of the convergence tests, on disk beside the runtime's tests.
fn scenes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mitsuba")
}

/// A folder of its own under the system's temporary folder, holding `files`.
fn folder(name: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("crex-mitsuba-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (file, text) in files {
        std::fs::write(dir.join(file), text).unwrap();
    }
    dir
}

/// A scene of one `body` (elements inside `<scene>`), with a camera unless `body` has one.
fn scene_text(body: &str) -> String {
    let sensor = if body.contains("<sensor") {
        ""
    } else {
        r#"<sensor type="perspective"><float name="fov" value="40"/><transform name="to_world"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform><film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/><rfilter type="box"/></film></sensor>"#
    };
    format!("<scene version=\"3.0.0\">\n{sensor}\n{body}\n</scene>\n")
}

fn load_text(name: &str, text: &str) -> Result<Scene, SceneError> {
    let dir = folder(name, &[("scene.xml", text)]);
    load(Files::Disk, &dir.join("scene.xml"))
}

fn load_body(name: &str, body: &str) -> Result<Scene, SceneError> {
    load_text(name, &scene_text(body))
}

const LIGHT: &str = r#"<shape type="rectangle"><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>"#;

fn bounds(t: &[TriangleInput]) -> (Vec3, Vec3) {
    t.iter().flat_map(|t| t.v).fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), v| (lo.min(v), hi.max(v)),
    )
}

#[test]
fn the_box_scene_maps_every_element() {
    let scene = load(Files::Disk, &scenes().join("box.xml")).expect("loads");
    // `$depth` and `$spp` from <default>, the sampler's count as the default spp.
    assert_eq!(
        scene.settings,
        Settings {
            max_depth: 8,
            rr_depth: 5
        }
    );
    assert_eq!(scene.default_spp, Some(64));
    assert_eq!((scene.camera.width, scene.camera.height), (48, 48));
    let bsdfs: Vec<Bsdf> = scene.materials.iter().map(|m| m.bsdf).collect();
    let kd = Vec3::new(0.2, 0.6, 0.3);
    assert!(bsdfs.iter().any(|b| matches!(b, Bsdf::Coat { albedo, eta } if (*albedo - kd * plastic_albedo(1.5 / 1.000277)).length() < 1e-6 && (*eta - 1.5 / 1.000277).abs() < 1e-6)));
    assert!(bsdfs.iter().any(|b| matches!(b, Bsdf::RoughConductor { alpha, reflectance } if *alpha == 0.2 && *reflectance == Vec3::new(0.9, 0.75, 0.5))));
    assert!(bsdfs.contains(&Bsdf::Mirror {
        reflectance: Vec3::ONE
    }));
    let a = scene
        .appearance()
        .expect("textures and a two-sided material");
    assert_eq!(a.textures.len(), 1);
    assert_eq!(a.two_sided.iter().filter(|&&b| b).count(), 1);
    // The walls share the included, referenced materials: white, red, green, the floor's
    // texture, the light's white+emitter, plastic, GGX, mirror, two-sided.
    assert_eq!(scene.materials.len(), 9);
    let emitters: Vec<&Material> = scene
        .materials
        .iter()
        .filter(|m| m.emission != Vec3::ZERO)
        .collect();
    assert_eq!(emitters.len(), 1);
    assert_eq!(emitters[0].emission, Vec3::new(14.0, 12.0, 9.0));
    // 4 walls, light, mirror, panel (2 each), floor quad (2), cube (12), sphere.
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let per_material: Vec<usize> = (0..scene.materials.len())
        .map(|m| {
            scene
                .triangle_inputs()
                .iter()
                .filter(|t| t.material as usize == m)
                .count()
        })
        .collect();
    assert_eq!(
        scene.triangle_count(),
        7 * 2 + 2 + 12 + 20 * 4usize.pow(SPHERE_SUBDIVISIONS),
        "{per_material:?} {:?}",
        scene.materials.iter().map(|m| &m.name).collect::<Vec<_>>()
    );
    // The box and filter need no warning.
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
}

#[test]
fn the_environment_scene_reads_the_map_ply_and_thin_glass() {
    let scene = load(Files::Disk, &scenes().join("env.xml")).expect("loads");
    let a = scene.appearance().expect("an environment");
    assert!(matches!(a.environment, Some(Environment::Map(_))));
    assert!(
        scene
            .materials
            .iter()
            .any(|m| matches!(m.bsdf, Bsdf::ThinDielectric { .. }))
    );
    assert_eq!(scene.settings.max_depth, 6);
    assert!(scene.has_lights());
}

#[test]
fn transforms_compose_in_document_order() {
    // Scale first, then translate: [-1, 1] → [-2, 2] → [-1, 3].
    let body = r#"<shape type="rectangle"><transform name="to_world"><scale value="2"/><translate x="1"/></transform><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>"#;
    let scene = load_body("order", body).unwrap();
    let (lo, hi) = bounds(&scene.triangle_inputs());
    assert!(
        (lo - Vec3::new(-1.0, -2.0, 0.0)).length() < 1e-6
            && (hi - Vec3::new(3.0, 2.0, 0.0)).length() < 1e-6
    );
    // The same as a row-major matrix.
    let body = r#"<shape type="rectangle"><transform name="to_world"><matrix value="2 0 0 1  0 2 0 0  0 0 2 0  0 0 0 1"/></transform><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>"#;
    let (lo2, hi2) = bounds(&load_body("matrix", body).unwrap().triangle_inputs());
    assert_eq!((lo, hi), (lo2, hi2));
    // A rotation of 90° about y takes the rectangle's +z front to +x.
    let body = r#"<shape type="rectangle"><transform name="to_world"><rotate y="1" angle="90"/></transform><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>"#;
    let t = load_body("rotate", body).unwrap().triangle_inputs();
    let n = (t[0].v[1] - t[0].v[0])
        .cross(t[0].v[2] - t[0].v[0])
        .normalize();
    assert!((n - Vec3::X).length() < 1e-6, "{n}");
}

#[test]
fn the_sensor_is_the_cameras_look_at() {
    let body = format!(
        r#"<sensor type="perspective"><float name="fov" value="30"/><string name="fov_axis" value="y"/><transform name="to_world"><lookat origin="1, 2, 6" target="0, 0.5, 0" up="0, 1, 0"/></transform><film type="hdrfilm"><integer name="width" value="40"/><integer name="height" value="20"/><rfilter type="box"/></film></sensor>{LIGHT}"#
    );
    let scene = load_body("sensor", &body).unwrap();
    let reference = Camera::look_at(
        Vec3::new(1.0, 2.0, 6.0),
        Vec3::new(0.0, 0.5, 0.0),
        Vec3::Y,
        30.0,
        FovAxis::Y,
        40,
        20,
    );
    for (x, y) in [(0.5, 0.5), (20.0, 10.0), (39.5, 3.25)] {
        assert!((scene.camera.direction(x, y) - reference.direction(x, y)).length() < 1e-5);
    }
    assert_eq!(scene.default_spp, None);
}

#[test]
fn the_defaults_and_filters_are_stated() {
    let body = format!(
        r#"<integrator type="path"/><sensor type="perspective"><float name="fov" value="30"/><film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film></sensor>{LIGHT}"#
    );
    let scene = load_body("warn", &body).unwrap();
    let all = scene.warnings.join("\n");
    assert!(
        all.contains("max_depth -1 (unbounded) renders at most 22 segments"),
        "{all}"
    );
    assert!(all.contains("rendered with a box filter"), "{all}");
    assert_eq!(scene.settings.max_depth, MAX_DEPTH);
}

#[test]
fn the_plastic_mapping_uses_the_references_diffuse_fresnel_fit() {
    // Mitsuba 3.9.1: mi.fresnel_diffuse_reflectance(1 / 1.5) = 0.596811056.
    assert!((fresnel_diffuse_reflectance(1.0 / 1.5) - 0.596_811).abs() < 1e-6);
    assert!((fresnel_diffuse_reflectance(1.0 / 1.49) - 0.590_732_5).abs() < 1e-6);
    let eta = 1.5f32;
    assert!((plastic_albedo(eta) - 1.0 / ((1.0 - 0.596_811) * eta * eta)).abs() < 1e-5);
}

#[test]
fn a_bare_sphere_without_a_sensor_gets_a_default_camera_and_says_so() {
    let text = format!("<scene version=\"3.0.0\"><shape type=\"sphere\"/>{LIGHT}</scene>");
    let scene = load_text("nosensor", &text).unwrap();
    assert!(
        scene
            .warnings
            .iter()
            .any(|w| w.contains("default camera") && w.contains("origin = ["))
    );
}

#[test]
fn mistakes_name_the_element_type_and_line() {
    let texture = |file: &str| {
        format!(
            r#"<shape type="rectangle"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="{file}"/></texture></bsdf></shape>"#
        )
    };
    let cases: Vec<(String, usize, &str)> = vec![
        (scene_text("<shape type=\"rectangle\">"), 4, "malformed XML"),
        (
            scene_text("\n<bsdf type=\"velvet\" id=\"v\"/>"),
            4,
            "<bsdf type=\"velvet\">: unsupported BSDF type",
        ),
        (
            scene_text("<shape type=\"torus\"/>"),
            3,
            "<shape type=\"torus\">: unsupported shape type",
        ),
        (
            scene_text("<shape type=\"sphere\"><float name=\"radiuss\" value=\"1\"/></shape>"),
            3,
            "unsupported parameter `radiuss`",
        ),
        (
            scene_text("<shape type=\"sphere\"><string name=\"radius\" value=\"big\"/></shape>"),
            3,
            "`radius` must be a float, not string",
        ),
        (
            scene_text("<bsdf type=\"roughplastic\" id=\"p\"/>"),
            3,
            "our coat is smooth",
        ),
        (
            scene_text("<bsdf type=\"roughconductor\" id=\"p\"/>"),
            3,
            "beckmann",
        ),
        (
            scene_text(
                "<bsdf type=\"conductor\" id=\"p\"><string name=\"material\" value=\"Au\"/></bsdf>",
            ),
            3,
            "complex Fresnel",
        ),
        (
            scene_text("<emitter type=\"point\"/>"),
            3,
            "<emitter type=\"point\">: unsupported emitter",
        ),
        (
            scene_text(
                "<shape type=\"obj\"><string name=\"filename\" value=\"nowhere.obj\"/></shape>",
            ),
            3,
            "nowhere.obj",
        ),
        (scene_text(&texture("nowhere.png")), 3, "nowhere.png"),
        (
            scene_text("<shape type=\"sphere\"><ref id=\"nothing\"/></shape>"),
            3,
            "no BSDF `nothing`",
        ),
        (
            scene_text("<shape type=\"sphere\"><float name=\"radius\" value=\"$r\"/></shape>"),
            3,
            "`$r`",
        ),
        (
            scene_text(
                "<shape type=\"rectangle\"><transform name=\"to_world\"><matrix value=\"1 0 0 nan 0 1 0 0 0 0 1 0 0 0 0 1\"/></transform></shape>",
            ),
            3,
            "not finite",
        ),
        (
            scene_text(
                "<shape type=\"rectangle\"><transform name=\"to_world\"><scale x=\"0\"/></transform></shape>",
            ),
            3,
            "singular",
        ),
        (
            scene_text(
                "<shape type=\"rectangle\"><transform name=\"to_world\"><matrix value=\"1 2 3\"/></transform></shape>",
            ),
            3,
            "a matrix has 16",
        ),
        (
            scene_text(
                "<shape type=\"rectangle\"><transform name=\"to_world\"><rotate angle=\"30\"/></transform></shape>",
            ),
            3,
            "axis is zero",
        ),
        (
            scene_text(
                "<sensor type=\"perspective\"><float name=\"fov\" value=\"30\"/><transform name=\"to_world\"><scale x=\"2\"/></transform></sensor>",
            ),
            3,
            "rotation, translation",
        ),
        (
            scene_text("<sensor type=\"thinlens\"/>"),
            3,
            "<sensor type=\"thinlens\">",
        ),
        (
            scene_text("<sensor type=\"perspective\"><float name=\"fov\" value=\"200\"/></sensor>"),
            3,
            "strictly between 0 and 180",
        ),
        (
            scene_text("<integrator type=\"volpath\"/>"),
            3,
            "only the `path` integrator",
        ),
        (
            scene_text(
                "<integrator type=\"path\"><integer name=\"max_depth\" value=\"0\"/></integrator>",
            ),
            3,
            "max_depth is 0",
        ),
        (
            scene_text("<medium type=\"homogeneous\"/>"),
            3,
            "<medium type=\"homogeneous\">",
        ),
        (
            scene_text(
                "<bsdf type=\"twosided\" id=\"t\"><bsdf type=\"twosided\"><bsdf type=\"diffuse\"/></bsdf></bsdf>",
            ),
            3,
            "a two-sided BSDF inside another",
        ),
        (
            scene_text(
                "<bsdf type=\"diffuse\" id=\"d\"><rgb name=\"reflectance\" value=\"0.5 0.5\"/></bsdf>",
            ),
            3,
            "one or three numbers",
        ),
        (
            scene_text(
                "<shape type=\"rectangle\"><emitter type=\"area\"><rgb name=\"radiance\" value=\"-1\"/></emitter></shape>",
            ),
            3,
            "negative radiance",
        ),
        (
            scene_text(
                "<shape type=\"sphere\"><bsdf type=\"dielectric\"><string name=\"int_ior\" value=\"unobtainium\"/></bsdf></shape>",
            ),
            3,
            "not a known index of refraction",
        ),
        (
            scene_text("<!DOCTYPE scene [<!ENTITY a \"aaaa\">]><shape type=\"sphere\"/>"),
            3,
            "malformed XML",
        ),
        ("<scene>\n</scene>".to_string(), 1, "version"),
        ("<shape/>".to_string(), 1, "root element"),
    ];
    for (text, line, needle) in cases {
        match load_text("mistakes", &text) {
            Err(SceneError::Parse {
                line: got,
                message,
                path,
            }) => {
                assert!(path.ends_with("scene.xml"), "{path:?}");
                assert_eq!(got, line, "`{message}` in\n{text}");
                assert!(
                    message.contains(needle),
                    "`{message}` lacks `{needle}`\n{text}"
                );
            }
            other => panic!(
                "expected a line error for\n{text}\ngot {:?}",
                other.map(|s| s.name)
            ),
        }
    }
}

#[test]
fn a_cyclic_include_is_refused() {
    let dir = folder(
        "cycle",
        &[
            (
                "a.xml",
                "<scene version=\"3.0.0\">\n<include filename=\"b.xml\"/>\n</scene>",
            ),
            (
                "b.xml",
                "<scene version=\"3.0.0\">\n\n<include filename=\"a.xml\"/>\n</scene>",
            ),
        ],
    );
    match load(Files::Disk, &dir.join("a.xml")) {
        Err(SceneError::Parse {
            path,
            line,
            message,
        }) => {
            assert!(path.ends_with("b.xml") && line == 3, "{path:?}:{line}");
            assert!(message.contains("cyclic include"), "{message}");
        }
        other => panic!("{:?}", other.map(|s| s.name)),
    }
}

#[test]
fn an_absurd_texture_is_refused_before_it_is_decoded() {
    // A PNG header declaring 100000 × 100000 texels and nothing else.
    let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR".to_vec();
    png.extend(100_000u32.to_be_bytes());
    png.extend(100_000u32.to_be_bytes());
    png.extend([8, 2, 0, 0, 0, 0, 0, 0, 0]);
    let dir = folder("huge", &[]);
    std::fs::write(dir.join("huge.png"), &png).unwrap();
    let body = r#"<shape type="rectangle"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="huge.png"/></texture></bsdf></shape>"#;
    std::fs::write(dir.join("scene.xml"), scene_text(body)).unwrap();
    let e = load(Files::Disk, &dir.join("scene.xml"))
        .err()
        .expect("refused")
        .to_string();
    assert!(e.contains("huge.png"), "{e}");
}

#[test]
fn includes_are_counted_so_that_repeated_includes_cannot_multiply() {
    // b.xml includes c.xml 40 times, a.xml includes b.xml 40 times: 1640 includes.
    let many = |file: &str| {
        let mut t = String::from("<scene version=\"3.0.0\">\n");
        for _ in 0..40 {
            t.push_str(&format!("<include filename=\"{file}\"/>\n"));
        }
        t + "</scene>\n"
    };
    let dir = folder(
        "includes",
        &[
            ("a.xml", &many("b.xml")),
            ("b.xml", &many("c.xml")),
            ("c.xml", "<scene version=\"3.0.0\"/>"),
        ],
    );
    let e = load(Files::Disk, &dir.join("a.xml"))
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains(&format!("more than {MAX_INCLUDES} includes")),
        "{e}"
    );
}

#[test]
fn a_texture_named_twice_is_read_once_and_an_8_bit_environment_map_is_decoded() {
    let dir = folder("twice", &[]);
    std::fs::copy(scenes().join("checker.png"), dir.join("checker.png")).unwrap();
    let material = r#"<bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="checker.png"/></texture></bsdf>"#;
    let body = format!(
        r#"<shape type="rectangle">{material}</shape><shape type="cube">{material}</shape><emitter type="envmap"><string name="filename" value="checker.png"/></emitter>"#
    );
    std::fs::write(dir.join("scene.xml"), scene_text(&body)).unwrap();
    let scene = load(Files::Disk, &dir.join("scene.xml")).unwrap();
    let a = scene.appearance().unwrap();
    assert_eq!(a.textures.len(), 1);
    // The map holds the texels decoded from sRGB, as the bitmap's, not the raw values.
    let Some(Environment::Map(map)) = &a.environment else {
        panic!("an environment map");
    };
    let as_map = |raw: bool| {
        let t = Texture::read(Files::Disk, &dir.join("checker.png"), Wrap::Repeat, raw).unwrap();
        let (w, h) = t.size();
        let texels: Vec<Vec3> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                t.eval(Vec2::new(
                    (x as f32 + 0.5) / w as f32,
                    (y as f32 + 0.5) / h as f32,
                ))
            })
            .collect();
        EnvironmentMap::new(w, h, &texels, 1.0, Mat3::IDENTITY).unwrap()
    };
    assert_eq!(*map, as_map(false));
    assert_ne!(*map, as_map(true));
}

#[test]
fn a_scene_lit_only_by_its_sky_is_not_warned_black_and_one_without_light_is_warned_once() {
    let sky = r#"<emitter type="constant"/><shape type="sphere"/>"#;
    let scene = load_body("sky-only", sky).unwrap();
    assert!(scene.has_lights());
    assert!(
        scene.warnings.iter().all(|w| !w.contains("black")),
        "{:?}",
        scene.warnings
    );
    let dark = load_body("dark", r#"<shape type="sphere"/>"#).unwrap();
    assert_eq!(
        dark.warnings.iter().filter(|w| w.contains("black")).count(),
        1,
        "{:?}",
        dark.warnings
    );
}

#[test]
fn the_glass_scene_maps_every_element() {
    let scene = load(Files::Disk, &scenes().join("glass.xml")).expect("loads");
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    assert_eq!(
        scene.settings,
        Settings {
            max_depth: 10,
            rr_depth: 3
        }
    );
    // The matrix is the reference's look_at of (0.2, 0.9, 3.3) → (0, −0.15, 0).
    let reference = Camera::look_at(
        Vec3::new(0.2, 0.9, 3.3),
        Vec3::new(0.0, -0.15, 0.0),
        Vec3::Y,
        55.0,
        FovAxis::Diagonal,
        48,
        36,
    );
    for (x, y) in [(0.5, 0.5), (24.0, 18.0), (47.5, 30.25)] {
        let d = scene.camera.direction(x, y) - reference.direction(x, y);
        assert!(d.length() < 1e-5, "{d}");
    }
    let bsdfs: Vec<Bsdf> = scene.materials.iter().map(|m| m.bsdf).collect();
    let eta = 1.5046 / 1.000277;
    assert!(
        bsdfs
            .iter()
            .any(|b| matches!(b, Bsdf::Dielectric { eta: e } if (e - eta).abs() < 1e-6))
    );
    // Nonlinear plastic: Kd / (1 − Kd·F_dr) / η².
    let (kd, eta) = (Vec3::new(0.2, 0.35, 0.8), 1.49 / 1.000277);
    let fdr = fresnel_diffuse_reflectance(1.0 / eta);
    let nonlinear = kd / ((Vec3::ONE - kd * fdr) * eta * eta);
    assert!(
        bsdfs.iter().any(
            |b| matches!(b, Bsdf::Coat { albedo, .. } if (*albedo - nonlinear).length() < 1e-6)
        )
    );
    assert!(bsdfs.contains(&Bsdf::RoughConductor {
        alpha: 0.25,
        reflectance: Vec3::splat(0.85)
    }));
    assert!(bsdfs.contains(&Bsdf::Diffuse {
        albedo: Vec3::splat(0.4)
    }));
    let a = scene.appearance().expect("textures and a sky");
    // wood.jpg (clamp), marble.exr on plastic, checker.png raw.
    assert_eq!(a.textures.len(), 3);
    assert!(matches!(a.environment, Some(Environment::Map(_))));
    // The icosahedron (20 faces) and the pyramid have no normals: they get vertex normals,
    // smooth across their edges (as the glass sphere's radial ones are).
    let smooth = scene
        .triangle_inputs()
        .iter()
        .filter(|t| t.n.is_some_and(|n| (n[0] - n[1]).length() > 1e-3))
        .count();
    assert_eq!(smooth, 20 + 6 + 20 * 4usize.pow(SPHERE_SUBDIVISIONS));
}

#[test]
fn texture_coordinates_flip_as_the_references_do() {
    // The reference (3.9.1) reads vertex 0's (u, v) = (0.1, 0.2) of these files as
    // (0.1, 0.8) for the OBJ and as (0.1, 0.2) for the PLY, and the other way round with
    // flip_tex_coords = false and true.
    let ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty float u\nproperty float v\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0 0.1 0.2\n1 0 0 0.9 0.2\n0 1 0 0.1 0.8\n3 0 1 2\n";
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.1 0.2\nvt 0.9 0.2\nvt 0.1 0.8\nf 1/1 2/2 3/3\n";
    let dir = folder("flip", &[("m.ply", ply), ("m.obj", obj)]);
    std::fs::copy(scenes().join("checker.png"), dir.join("checker.png")).unwrap();
    // A texture, without which the coordinates are not kept.
    let textured = r#"<bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="checker.png"/></texture></bsdf>"#;
    for (file, flip, v) in [
        ("m.obj", None, 0.8),
        ("m.obj", Some(false), 0.2),
        ("m.ply", None, 0.2),
        ("m.ply", Some(true), 0.8),
    ] {
        let option = flip.map_or(String::new(), |f| {
            format!(r#"<boolean name="flip_tex_coords" value="{f}"/>"#)
        });
        let kind = &file[2..];
        let body = format!(
            r#"<shape type="{kind}"><string name="filename" value="{file}"/>{option}{textured}</shape>{LIGHT}"#
        );
        std::fs::write(dir.join("scene.xml"), scene_text(&body)).unwrap();
        let scene = load(Files::Disk, &dir.join("scene.xml")).unwrap();
        let uvs = &scene.appearance().expect("uvs").uvs;
        let first = uvs[0].expect("the mesh's uvs")[0];
        assert!(
            (first - Vec2::new(0.1, v)).length() < 1e-6,
            "{file} {flip:?}: {first}"
        );
    }
}
