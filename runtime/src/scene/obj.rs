//! OBJ/MTL loading with `tobj`.
//!
//! `tobj` reports errors without line numbers, so each file is first checked line by line for
//! the mistakes that matter here (unparsable or non-finite numbers, face indices out of range,
//! faces with fewer than three vertices, missing material libraries); only well-formed input
//! reaches `tobj`.
//!
//! MTL → material mapping (linear RGB, parameters used as given):
//! * `illum 7` (or any material with `Ni` and `Tf`): smooth dielectric, η = `Ni` (outside 1.0);
//! * `illum 3` with `Ks`: a `Pr` roughness > 0 makes a GGX rough conductor with α = `Pr` and
//!   reflectance `Ks`; otherwise a perfect mirror of reflectance `Ks`;
//! * `illum 2` with non-zero `Ks` and `Kd`: a smooth specular coat over Lambertian `Kd`,
//!   coat η = `Ni` (default 1.5);
//! * anything else: Lambertian `Kd` (default 0);
//! * `Ke`: emitted radiance (front side only), whatever the BSDF.

use glam::{Vec2, Vec3};
use std::path::{Path, PathBuf};

use super::appearance::{Appearance, Textured};
use super::mesh::Mesh;
use super::texture::{Texture, Wrap};
use super::{Files, Group, Material, SceneError, TriangleInput, triangle_geometry, validate};
use crate::shading::Bsdf;

/// Triangles, materials and groups read from an OBJ file.
#[derive(Debug)]
pub struct ObjData {
    /// Triangles in file order (polygons fan-triangulated).
    pub triangles: Vec<TriangleInput>,
    /// Materials, in the order the MTL defines them, plus a default for faces without one.
    pub materials: Vec<Material>,
    /// `o`/`g` groups in file order.
    pub groups: Vec<Group>,
    /// Non-fatal problems.
    pub warnings: Vec<String>,
    /// Per triangle, its texture coordinates (the `vt` of its corners, v turned to point down
    /// the image as [`super::texture`] expects), where every corner names one.
    pub uvs: Vec<Option<[Vec2; 3]>>,
    /// The `map_Kd` of each material that has one, by material name: the image file, relative
    /// to the MTL's folder.
    pub diffuse_maps: Vec<(String, PathBuf)>,
}

impl ObjData {
    /// The textures the materials name, read, and the triangles' coordinates into them:
    /// `None` when no material has a `map_Kd`. A texture that cannot be read is an error
    /// naming it. Materials are looked up by name, so that a scene file's replacement of an
    /// MTL material drops its texture.
    pub fn appearance(
        &self,
        files: Files,
        materials: &[Material],
    ) -> Result<Option<Appearance>, SceneError> {
        if self.diffuse_maps.is_empty() {
            return Ok(None);
        }
        let mut appearance = Appearance::for_materials(materials.len());
        for (name, path) in &self.diffuse_maps {
            let Some(index) = materials.iter().position(|m| {
                &m.name == name
                    && matches!(
                        m.bsdf,
                        crate::shading::Bsdf::Diffuse { .. } | crate::shading::Bsdf::Coat { .. }
                    )
            }) else {
                continue;
            };
            let texture = Texture::read(files, path, Wrap::Repeat, false).map_err(|e| match e {
                SceneError::Io { path, source } => SceneError::Format {
                    message: format!(
                        "cannot read the map_Kd texture of material `{name}`: {source}"
                    ),
                    path,
                },
                other => other,
            })?;
            appearance.textured[index] = Some(Textured {
                texture: appearance.textures.len() as u32,
                factor: Vec3::ONE,
            });
            appearance.textures.push(texture);
        }
        appearance.uvs = self.uvs.clone();
        Ok(Some(appearance))
    }
}

fn parse_error(path: &Path, line: usize, message: impl Into<String>) -> SceneError {
    SceneError::Parse {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

/// Parses `count` finite floats from `words`, or explains which is wrong.
fn finite_floats<'a>(
    words: impl Iterator<Item = &'a str>,
    count: usize,
    what: &str,
) -> Result<(), String> {
    // At most three numbers a statement: kept on the stack, as this runs for every line of
    // the file.
    let mut values = [""; 3];
    let mut n = 0;
    for w in words.take(count.min(3)) {
        values[n] = w;
        n += 1;
    }
    if n < count {
        return Err(format!("{what} needs {count} numbers"));
    }
    for &w in &values[..n] {
        match w.parse::<f32>() {
            Ok(x) if x.is_finite() => {}
            Ok(_) => return Err(format!("{what} has a non-finite value `{w}`")),
            Err(_) => return Err(format!("{what} has a malformed number `{w}`")),
        }
    }
    Ok(())
}

/// Checks one OBJ index (1-based, or negative = relative) against the `n` elements so far.
fn index_ok(word: &str, n: usize) -> bool {
    match word.parse::<i64>() {
        Ok(i) if i > 0 => (i as usize) <= n,
        Ok(i) if i < 0 => i.unsigned_abs() as usize <= n,
        _ => false,
    }
}

/// What the line-by-line validation of an OBJ file learns.
#[derive(Debug, PartialEq)]
struct Prescan {
    /// The MTL libraries named by `mtllib`.
    libs: Vec<String>,
    /// Per face: its line number, vertex count (to name the line of a degenerate face) and
    /// whether every corner names a normal.
    faces: Vec<(usize, usize, bool)>,
}

/// Files from this size on are validated in chunks of about this many bytes on the current
/// rayon pool's threads (a chunk costs about a millisecond).
const PRESCAN_CHUNK: usize = 256 * 1024;

/// Line-by-line validation of an OBJ file. A large file is first scanned in chunks of lines
/// in parallel ([`prescan_chunked`]); where that finds anything wrong, or on a small file, one
/// scan from the top names the first problem as a serial reading would. The chunks' result,
/// where it stands, is the serial scan's: the same counts, libraries and faces.
fn prescan_obj(path: &Path, text: &str) -> Result<Prescan, SceneError> {
    if text.len() >= 2 * PRESCAN_CHUNK {
        if let Some(p) = prescan_chunked(text) {
            return Ok(p);
        }
    }
    match scan_lines(path, text, 1, Some([0; 3])) {
        Ok(scan) => Ok(Prescan {
            libs: scan.libs,
            faces: scan.faces,
        }),
        Err(Some(e)) => Err(e),
        Err(None) => unreachable!("a scan against known counts names its error"),
    }
}

/// What [`scan_lines`] learns from a run of lines.
struct Scan {
    /// `v`, `vt` and `vn` statements in the run.
    counts: [usize; 3],
    /// Per kind (`v`, `vt`, `vn`), the most elements a face of the run needs before the run
    /// starts: the largest |index| − (elements of the run so far) over its corners.
    need: [i64; 3],
    /// `mtllib` names in order of first appearance.
    libs: Vec<String>,
    /// Per face: line number, vertex count, whether every corner names a normal.
    faces: Vec<(usize, usize, bool)>,
    /// Triangles of the run's faces (fan triangulation).
    triangles: u64,
    /// Lines in the run.
    lines: usize,
}

/// Validates the lines of `text` (which starts at line `first_line` of the file). With `base`
/// (the `v`, `vt` and `vn` elements before `text`), face indices are checked as they come and
/// the first problem is returned as an error at its line, and so is a triangle count beyond
/// the limit; without it (a chunk of a parallel scan) indices are only recorded in
/// [`Scan::need`], the limit is left to the caller, and any problem is `Err(None)`.
fn scan_lines(
    path: &Path,
    text: &str,
    first_line: usize,
    base: Option<[usize; 3]>,
) -> Result<Scan, Option<SceneError>> {
    let mut scan = Scan {
        counts: [0; 3],
        need: [i64::MIN; 3],
        libs: Vec::new(),
        faces: Vec::new(),
        triangles: 0,
        lines: 0,
    };
    let fail = |line_no: usize, message: String| base.map(|_| parse_error(path, line_no, message));
    for (i, line) in text.lines().enumerate() {
        scan.lines = i + 1;
        let line_no = first_line + i;
        let mut words = line.split_whitespace();
        let first = words.next();
        let element = match first {
            Some("v") => Some((0, 3, "vertex")),
            Some("vt") => Some((1, 1, "texture coordinate")),
            Some("vn") => Some((2, 3, "normal")),
            _ => None,
        };
        if let Some((k, n, what)) = element {
            finite_floats(words, n, what).map_err(|m| fail(line_no, m))?;
            scan.counts[k] += 1;
            continue;
        }
        match first {
            Some("f") => {
                let mut count = 0;
                let mut with_normals = true;
                // Checks one index of kind `k` (see `index_ok`): against the elements so far
                // where they are known, else recorded in `need`.
                let check = |word: &str, k: usize, scan: &mut Scan| -> bool {
                    let local = scan.counts[k];
                    match base {
                        Some(b) => index_ok(word, b[k] + local),
                        None => match word.parse::<i64>() {
                            Ok(i) if i != 0 => {
                                let far = i64::try_from(i.unsigned_abs()).unwrap_or(i64::MAX);
                                scan.need[k] = scan.need[k].max(far - local as i64);
                                true
                            }
                            _ => false,
                        },
                    }
                };
                for corner in words {
                    // `v`, `v/vt`, `v//vn` or `v/vt/vn`. A one-element array pattern tests
                    // character by character: a `char` pattern's memchr searcher costs more
                    // than the short corner it searches (a quarter of the scan's instructions).
                    let mut parts = corner.split(['/']);
                    let v = parts.next().unwrap_or("");
                    if !check(v, 0, &mut scan) {
                        let have = base.map_or(0, |b| b[0]) + scan.counts[0];
                        return Err(fail(
                            line_no,
                            format!("face vertex `{corner}` out of range (have {have} vertices)"),
                        ));
                    }
                    let t = parts.next().unwrap_or("");
                    if !t.is_empty() && !check(t, 1, &mut scan) {
                        return Err(fail(
                            line_no,
                            format!("face texture index in `{corner}` out of range"),
                        ));
                    }
                    let n = parts.next().unwrap_or("");
                    with_normals &= !n.is_empty();
                    if !n.is_empty() && !check(n, 2, &mut scan) {
                        return Err(fail(
                            line_no,
                            format!("face normal index in `{corner}` out of range"),
                        ));
                    }
                    count += 1;
                }
                if count < 3 {
                    return Err(fail(line_no, "face with fewer than 3 vertices".to_string()));
                }
                scan.faces.push((line_no, count, with_normals));
                // Counted before anything is built from the faces: the limit holds for the
                // file, not only for the scene made of it.
                scan.triangles += count as u64 - 2;
                if base.is_some() {
                    crate::limits::check_triangles(scan.triangles, crate::limits::current())
                        .map_err(|e| fail(line_no, e.to_string()))?;
                }
            }
            Some("mtllib") => {
                for lib in words {
                    if !scan.libs.iter().any(|l| l == lib) {
                        scan.libs.push(lib.to_string());
                    }
                }
            }
            _ => {}
        }
    }
    Ok(scan)
}

/// [`prescan_obj`] over chunks of [`PRESCAN_CHUNK`] bytes (cut after a newline, so that each
/// chunk holds whole lines as `str::lines` reads them) scanned in parallel, then joined in
/// file order: element counts and line numbers are offset by the chunks before, every face's
/// [`Scan::need`] is checked against the elements before its chunk, and the triangle limit
/// against the total (the running count only grows). `None` where anything fails.
fn prescan_chunked(text: &str) -> Option<Prescan> {
    use rayon::prelude::*;
    let mut cuts = vec![0];
    while let Some(rest) = cuts
        .last()
        .and_then(|&c| text.as_bytes().get(c + PRESCAN_CHUNK..))
    {
        let from = text.len() - rest.len();
        match rest.iter().position(|&b| b == b'\n') {
            Some(at) if from + at + 1 < text.len() => cuts.push(from + at + 1),
            _ => break,
        }
    }
    cuts.push(text.len());
    let scans: Vec<Scan> = cuts
        .par_windows(2)
        .map(|w| scan_lines(Path::new(""), &text[w[0]..w[1]], 0, None).ok())
        .collect::<Option<_>>()?;
    let mut before = [0usize; 3];
    let mut lines = 0usize;
    let mut triangles = 0u64;
    let mut libs: Vec<String> = Vec::new();
    let mut faces = Vec::with_capacity(scans.iter().map(|s| s.faces.len()).sum());
    for scan in scans {
        for ((have, need), count) in before.iter_mut().zip(scan.need).zip(scan.counts) {
            if need > *have as i64 {
                return None;
            }
            *have += count;
        }
        faces.extend(
            scan.faces
                .iter()
                .map(|&(l, n, normals)| (l + lines + 1, n, normals)),
        );
        for lib in scan.libs {
            if !libs.contains(&lib) {
                libs.push(lib);
            }
        }
        lines += scan.lines;
        triangles += scan.triangles;
    }
    crate::limits::check_triangles(triangles, crate::limits::current()).ok()?;
    Some(Prescan { libs, faces })
}

/// Line-by-line validation of the numeric MTL statements we use.
fn prescan_mtl(path: &Path, text: &str) -> Result<(), SceneError> {
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let check = match words.next() {
            Some(k @ ("Kd" | "Ks" | "Ke" | "Ka" | "Tf")) => finite_floats(words, 3, k),
            Some(k @ ("Ni" | "Pr" | "Ns" | "d")) => finite_floats(words, 1, k),
            Some("illum") => match words.next().map(str::parse::<u8>) {
                Some(Ok(_)) => Ok(()),
                _ => Err("illum needs a small integer".to_string()),
            },
            _ => Ok(()),
        };
        check.map_err(|m| parse_error(path, i + 1, m))?;
    }
    Ok(())
}

fn vec3(a: Option<[f32; 3]>) -> Vec3 {
    a.map_or(Vec3::ZERO, Vec3::from)
}

/// Maps one MTL material to our model (see the module documentation).
pub fn material_from_mtl(m: &tobj::Material) -> Material {
    let kd = vec3(m.diffuse);
    let ks = vec3(m.specular);
    let illum = m.illumination_model.unwrap_or(1);
    let roughness = m
        .unknown_param
        .get("Pr")
        .and_then(|s| s.trim().parse::<f32>().ok())
        .unwrap_or(0.0);
    let tf = m.unknown_param.contains_key("Tf");
    let bsdf = if illum == 7 || (tf && m.optical_density.is_some()) {
        Bsdf::Dielectric {
            eta: m.optical_density.unwrap_or(1.5),
        }
    } else if illum == 3 && ks.max_element() > 0.0 {
        if roughness > 0.0 {
            Bsdf::RoughConductor {
                alpha: roughness,
                reflectance: ks,
            }
        } else {
            Bsdf::Mirror { reflectance: ks }
        }
    } else if illum == 2 && ks.max_element() > 0.0 && kd.max_element() > 0.0 {
        Bsdf::Coat {
            albedo: kd,
            eta: m.optical_density.unwrap_or(1.5),
        }
    } else {
        Bsdf::Diffuse { albedo: kd }
    };
    Material {
        name: m.name.clone(),
        bsdf,
        emission: vec3(m.emissive),
    }
}

/// Loads an OBJ file from disk and the MTL libraries it names (relative to the OBJ's folder).
pub fn load_obj(path: &Path) -> Result<ObjData, SceneError> {
    load_obj_from(Files::Disk, path)
}

/// Loads an OBJ file of `files` and the MTL libraries it names (relative to the OBJ's folder,
/// in `files` too).
pub fn load_obj_from(files: Files, path: &Path) -> Result<ObjData, SceneError> {
    let text = files.read_scene_text(path)?;
    let Prescan {
        libs,
        faces: face_lines,
    } = prescan_obj(path, &text)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    // Each library is read once, checked, and handed to tobj from memory.
    let mut mtl_texts = Vec::with_capacity(libs.len());
    let mut mtl_paths = Vec::with_capacity(libs.len());
    for lib in &libs {
        let mtl_path = files.reference(path, lib).map_err(|message| {
            let line = text
                .lines()
                .position(|l| l.trim_start().starts_with("mtllib") && l.contains(lib.as_str()))
                .map_or(1, |i| i + 1);
            parse_error(path, line, format!("mtllib: {message}"))
        })?;
        let mtl = files.read_scene_text(&mtl_path)?;
        prescan_mtl(&mtl_path, &mtl)?;
        mtl_texts.push(mtl);
        mtl_paths.push(mtl_path);
    }
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let format_error = |p: PathBuf, e: tobj::LoadError| SceneError::Format {
        path: p,
        message: e.to_string(),
    };
    let (models, materials) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |p| {
        // tobj takes the rest of an `mtllib` line as one file name: the line's libraries
        // (each once, all read and checked above) are handed over as one text.
        let line = p.to_string_lossy();
        let mut joined = String::new();
        let mut seen: Vec<&str> = Vec::new();
        for lib in line.split_whitespace() {
            if seen.contains(&lib) {
                continue;
            }
            seen.push(lib);
            match libs.iter().position(|l| l == lib) {
                Some(i) => {
                    joined.push_str(&mtl_texts[i]);
                    joined.push('\n');
                }
                None => return Err(tobj::LoadError::OpenFileFailed),
            }
        }
        tobj::load_mtl_buf(&mut joined.as_bytes())
    })
    .map_err(|e| format_error(path.to_path_buf(), e))?;
    let mtl_path = || dir.join(libs.first().map(String::as_str).unwrap_or(""));
    let tobj_materials = materials.map_err(|e| format_error(mtl_path(), e))?;
    let mut materials: Vec<Material> = tobj_materials.iter().map(material_from_mtl).collect();
    let diffuse_maps: Vec<(String, PathBuf)> = tobj_materials
        .iter()
        .filter_map(|m| {
            // The file is the last word: options such as `-s 1 1 1` come before it.
            let map = m.diffuse_texture.as_ref()?;
            let file = map.split_whitespace().last()?;
            // Named from the MTL's folder, judged from the OBJ's like the MTL itself.
            let lib_dir = libs
                .first()
                .and_then(|lib| Path::new(lib).parent())
                .unwrap_or(Path::new(""));
            let name = lib_dir.join(file);
            Some(
                files
                    .reference(path, &name.to_string_lossy())
                    .map(|p| (m.name.clone(), p))
                    .map_err(|message| {
                        validate::Location::new(&mtl_path(), None)
                            .error(format!("material `{}`: map_Kd {message}", m.name))
                    }),
            )
        })
        .collect::<Result<_, _>>()?;
    // The validator's ranges, as for every format, at the material's `newmtl` line.
    for (m, t) in materials.iter().zip(&tobj_materials) {
        let at = || {
            mtl_paths
                .iter()
                .zip(&mtl_texts)
                .find_map(|(p, text)| {
                    text.lines()
                        .position(|l| {
                            let mut w = l.split_whitespace();
                            w.next() == Some("newmtl") && w.next() == Some(m.name.as_str())
                        })
                        .map(|i| validate::Location::new(p, Some(i + 1)))
                })
                .unwrap_or_else(|| validate::Location::new(&mtl_path(), None))
        };
        validate::material_at(m, &at())?;
        if let (Bsdf::Dielectric { .. }, Some(ni)) = (m.bsdf, t.optical_density) {
            validate::ior(&m.name, "Ni", ni).map_err(|p| at().error(p.message))?;
        }
    }
    let default_material = materials.len() as u32;
    materials.push(Material {
        name: "(default)".to_string(),
        bsdf: Bsdf::Diffuse {
            albedo: Vec3::splat(0.5),
        },
        emission: Vec3::ZERO,
    });

    let mut warnings = Vec::new();
    let mut triangles = Vec::new();
    let mut uvs = Vec::new();
    let mut groups: Vec<Group> = Vec::new();
    // Triangle k of the file comes from face line `tri_lines[k]` (fan triangulation gives
    // n − 2 triangles per n-gon, in file order). Whether it has normals is read from the file
    // too: tobj gives faces without normals index 0 when other faces of the file have some.
    let tri_lines: Vec<(usize, bool)> = face_lines
        .iter()
        .flat_map(|&(line, n, normals)| std::iter::repeat_n((line, normals), n - 2))
        .collect();
    let mut without_material = false;
    let mut file_triangle = 0usize;
    for model in &models {
        let mesh = &model.mesh;
        let material = match mesh.material_id {
            Some(id) if id < tobj_materials.len() => id as u32,
            _ => {
                without_material = true;
                default_material
            }
        };
        let first = triangles.len();
        let pos = |i: u32| {
            let i = 3 * i as usize;
            Vec3::new(
                mesh.positions[i],
                mesh.positions[i + 1],
                mesh.positions[i + 2],
            )
        };
        let nrm = |i: u32| {
            let i = 3 * i as usize;
            Vec3::new(mesh.normals[i], mesh.normals[i + 1], mesh.normals[i + 2])
        };
        for (f, idx) in mesh.indices.chunks_exact(3).enumerate() {
            let v = [pos(idx[0]), pos(idx[1]), pos(idx[2])];
            let k = 3 * f;
            let (line, with_normals) = match tri_lines.get(file_triangle) {
                Some(&(line, normals)) => (Some(line), normals),
                None => (None, false),
            };
            file_triangle += 1;
            let n = (with_normals && mesh.normal_indices.len() >= k + 3).then(|| {
                [
                    nrm(mesh.normal_indices[k]),
                    nrm(mesh.normal_indices[k + 1]),
                    nrm(mesh.normal_indices[k + 2]),
                ]
            });
            if let Err(defect) = triangle_geometry(&v) {
                let line = line.map_or(String::new(), |l| format!(":{l}"));
                warnings.push(format!(
                    "{}{line}: skipped face in group `{}`: {defect}",
                    path.display(),
                    model.name
                ));
                continue;
            }
            let uv = |i: u32| {
                let i = 2 * i as usize;
                Vec2::new(mesh.texcoords[i], 1.0 - mesh.texcoords[i + 1])
            };
            let t = &mesh.texcoord_indices;
            uvs.push((t.len() >= k + 3).then(|| [uv(t[k]), uv(t[k + 1]), uv(t[k + 2])]));
            triangles.push(TriangleInput { v, n, material });
        }
        let count = triangles.len() - first;
        match groups.last_mut() {
            Some(g) if g.name == model.name && g.first + g.count == first => g.count += count,
            _ => groups.push(Group {
                name: model.name.clone(),
                first,
                count,
            }),
        }
    }
    if without_material {
        warnings.push(format!(
            "{}: faces without a known material use a grey diffuse default",
            path.display()
        ));
    }
    Ok(ObjData {
        triangles,
        materials,
        groups,
        warnings,
        uvs,
        diffuse_maps,
    })
}

/// An OBJ file as one mesh, its materials ignored (the reference's `obj` shape): positions,
/// the normals where every face has them, texture coordinates where every face has them.
pub fn load_obj_mesh(files: Files, path: &Path) -> Result<Mesh, SceneError> {
    let data = load_obj_from(files, path)?;
    let mut mesh = Mesh::default();
    let all_normals = data.triangles.iter().all(|t| t.n.is_some());
    let all_uvs = data.uvs.iter().all(Option::is_some);
    if all_normals {
        mesh.normals = Some(Vec::with_capacity(3 * data.triangles.len()));
    }
    if all_uvs {
        mesh.uvs = Some(Vec::with_capacity(3 * data.triangles.len()));
    }
    for (t, uv) in data.triangles.iter().zip(&data.uvs) {
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(t.v);
        if let (Some(n), Some(normals)) = (t.n, mesh.normals.as_mut()) {
            normals.extend(n);
        }
        if let (Some(uv), Some(uvs)) = (uv, mesh.uvs.as_mut()) {
            uvs.extend(uv);
        }
        mesh.triangles.push([base, base + 1, base + 2]);
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An OBJ file of `n` quads in several groups, over more than two prescan chunks: faces
    /// with and without normals and texture coordinates, negative indices, CRLF line ends,
    /// comments and `mtllib` lines (repeated) along the way.
    fn big_obj(n: usize) -> String {
        let mut s = String::from("mtllib a.mtl\n");
        for q in 0..n {
            if q % 1000 == 0 {
                s.push_str(&format!("# group {q}\r\ng g{q}\nmtllib b.mtl a.mtl\n"));
            }
            for c in 0..4 {
                let (x, y) = ((c & 1) as f32, (c >> 1) as f32);
                s.push_str(&format!("v {x} {y} {q}.5\nvt {x} {y}\nvn 0 0 1\n"));
            }
            let b = 4 * q + 1;
            match q % 3 {
                0 => s.push_str(&format!(
                    "f {b}/{b}/{b} {}/{}/{} {}/{}/{} {}/{}/{}\n",
                    b + 1,
                    b + 1,
                    b + 1,
                    b + 3,
                    b + 3,
                    b + 3,
                    b + 2,
                    b + 2,
                    b + 2
                )),
                1 => s.push_str("f -4//-4 -3//-3 -1//-1 -2//-2\r\n"),
                _ => s.push_str(&format!("f {b} {} {}\n", b + 1, b + 3)),
            }
        }
        s
    }

    fn serial(text: &str) -> Result<Prescan, SceneError> {
        scan_lines(Path::new("t.obj"), text, 1, Some([0; 3]))
            .map(|s| Prescan {
                libs: s.libs,
                faces: s.faces,
            })
            .map_err(|e| e.expect("a serial scan names its error"))
    }

    #[test]
    fn the_chunked_prescan_is_the_serial_one() {
        let text = big_obj(20_000);
        assert!(text.len() > 4 * PRESCAN_CHUNK, "{} bytes", text.len());
        let chunked = prescan_chunked(&text).expect("a valid file");
        assert_eq!(chunked, serial(&text).unwrap());
        assert_eq!(chunked.libs, ["a.mtl", "b.mtl"]);
        assert_eq!(chunked.faces.len(), 20_000);
    }

    #[test]
    fn a_problem_in_a_late_chunk_is_named_at_its_line() {
        let good = big_obj(20_000);
        let lines = good.lines().count();
        // A face naming the vertex after the last, one naming one more vertex than precedes
        // it through a negative index, and a malformed number, each near the end.
        let vertices = 4 * 20_000;
        for (bad, message) in [
            (
                format!("f 1 2 {}", vertices + 1),
                "out of range (have 80000 vertices)",
            ),
            (
                format!("f -{} 1 2", vertices + 1),
                "out of range (have 80000 vertices)",
            ),
            ("vn 0 0 x".to_string(), "malformed number `x`"),
        ] {
            let text = format!("{good}{bad}\nv 0 0 0\n");
            assert!(prescan_chunked(&text).is_none(), "{bad}");
            let e = prescan_obj(Path::new("t.obj"), &text)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!(":{}", lines + 1)) && e.contains(message),
                "{bad}: {e}"
            );
        }
        // The same face, after the vertex it names, is fine.
        let text = format!("{good}v 0 0 0\nf 1 2 {}\n", vertices + 1);
        assert_eq!(
            prescan_obj(Path::new("t.obj"), &text).unwrap(),
            serial(&text).unwrap()
        );
    }
}
