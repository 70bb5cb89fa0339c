//! The bodies of the scene readers' fuzz targets `scene_xml` and `scene_ply`. Each panics
//! exactly when a property fails: the reader returned a scene or mesh that breaks its own
//! invariants or is larger than its input allows, or an error that does not say where.
//! (A panic inside the reader fails them too.)

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crex_runtime::scene::camera::MAX_PIXELS;
use crex_runtime::scene::{Files, SceneError, mitsuba, ply};

/// The files a fuzzed XML scene may name (relative to its own folder), so that the fuzzer
/// reaches the mesh, texture, environment and include readers, not only missing files.
const FIXTURES: &[(&str, &[u8])] = &[
    (
        "checker.png",
        include_bytes!("../runtime/tests/mitsuba/checker.png"),
    ),
    (
        "sky.exr",
        include_bytes!("../runtime/tests/mitsuba/sky.exr"),
    ),
    (
        "pyramid.ply",
        include_bytes!("../runtime/tests/mitsuba/pyramid.ply"),
    ),
    (
        "ground.ply",
        include_bytes!("../runtime/tests/mitsuba/ground.ply"),
    ),
    (
        "dusk.png",
        include_bytes!("../runtime/tests/mitsuba/dusk.png"),
    ),
    (
        "wood.jpg",
        include_bytes!("../runtime/tests/mitsuba/wood.jpg"),
    ),
    (
        "marble.exr",
        include_bytes!("../runtime/tests/mitsuba/marble.exr"),
    ),
    (
        "floor.obj",
        include_bytes!("../runtime/tests/mitsuba/floor.obj"),
    ),
    (
        "ico.obj",
        include_bytes!("../runtime/tests/mitsuba/ico.obj"),
    ),
    (
        "box-materials.xml",
        include_bytes!("../runtime/tests/mitsuba/box-materials.xml"),
    ),
];

/// A folder of this process holding [`FIXTURES`], written once.
fn fixtures() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("crex-fuzz-scene-xml-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a scratch folder");
        for (name, bytes) in FIXTURES {
            std::fs::write(dir.join(name), bytes).expect("a fixture");
        }
        dir
    })
}

/// Any bytes as a Mitsuba XML scene (`fuzz.xml` beside the fixtures; not UTF-8 is refused
/// before parsing, as the loader's file reading does): no panic; a scene within the
/// triangle and image limits whose triangles are finite and name its materials; a parse
/// error on a line of the file it names.
pub fn scene_xml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = fixtures().join("fuzz.xml");
    match mitsuba::load_text(Files::Disk, &path, text) {
        Ok(scene) => {
            let limits = crex_runtime::limits::current();
            assert!(scene.triangle_count() as u64 <= limits.triangles);
            let (w, h) = (
                u64::from(scene.camera.width),
                u64::from(scene.camera.height),
            );
            assert!(w >= 1 && h >= 1 && w * h <= MAX_PIXELS, "{w}x{h}");
            let materials = scene.materials.len();
            for t in scene.triangle_inputs() {
                assert!(t.v.iter().all(|v| v.is_finite()), "{t:?}");
                assert!(t.n.is_none_or(|n| n.iter().all(|v| v.is_finite())), "{t:?}");
                assert!((t.material as usize) < materials, "{t:?}");
            }
            assert!(scene.warnings.iter().all(|w| !w.is_empty()));
        }
        Err(SceneError::Parse {
            path: file,
            line,
            message,
        }) => {
            assert!(line >= 1, "line 0: {message}");
            if file == path {
                let lines = text.lines().count() + 1;
                assert!(line <= lines, "line {line} of {lines}: {message}");
            }
            assert!(!message.is_empty());
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

/// Any bytes as a PLY file: no panic; a mesh no larger than its input (each vertex and each
/// triangle takes at least a byte of it), whose indices are in range, whose attributes
/// match its vertices and are finite, and whose vertex normals (the reference's, computed
/// for a mesh without them) are unit vectors; an error naming the file.
pub fn scene_ply(data: &[u8]) {
    let path = Path::new("fuzz.ply");
    match ply::parse_ply(path, data) {
        Ok(mesh) => {
            let n = mesh.positions.len();
            assert!(n <= data.len(), "{n} vertices from {} bytes", data.len());
            assert!(
                mesh.triangles.len() <= data.len(),
                "{} triangles from {} bytes",
                mesh.triangles.len(),
                data.len()
            );
            assert!(mesh.triangles.iter().flatten().all(|&i| (i as usize) < n));
            assert!(mesh.positions.iter().all(|p| p.is_finite()));
            if let Some(normals) = &mesh.normals {
                assert_eq!(normals.len(), n);
                assert!(normals.iter().all(|v| v.is_finite()));
            }
            if let Some(uvs) = &mesh.uvs {
                assert_eq!(uvs.len(), n);
                assert!(uvs.iter().all(|v| v.is_finite()));
            }
            let smooth = mesh.clone().with_vertex_normals();
            for v in smooth.normals.iter().flatten() {
                assert!((v.length() - 1.0).abs() < 1e-3, "normal {v}");
            }
            let _ = mesh.place(glam::Mat4::IDENTITY, false, false, 0);
        }
        Err(e) => {
            let message = e.to_string();
            assert!(message.starts_with("fuzz.ply: "), "{message}");
        }
    }
}
