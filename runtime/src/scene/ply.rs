//! PLY meshes (ASCII and binary, either byte order) through `ply-rs-bw`: the `vertex`
//! element's `x y z`, optional `nx ny nz` and texture coordinates (`u v`, `s t` or
//! `texture_u texture_v`, as the reference reads them), and the `face` element's
//! `vertex_indices` (or `vertex_index`) lists, fan-triangulated.
//!
//! Bad input is refused with the file's name: a header that does not parse, counts that the
//! payload does not hold (the reader stops at the end of the file rather than trusting the
//! count), a face index out of range, non-finite numbers, a face of fewer than three
//! vertices. Memory stays proportional to the file: the reader caps what it reserves for a
//! declared count, and a face list of n indices needs n values present in the file.

use std::path::Path;

use glam::{Vec2, Vec3};
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};

use super::mesh::Mesh;
use super::{Files, SceneError};

fn error(path: &Path, message: impl Into<String>) -> SceneError {
    SceneError::Format {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// A scalar property as f64.
fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => f64::from(v),
        Property::UChar(v) => f64::from(v),
        Property::Short(v) => f64::from(v),
        Property::UShort(v) => f64::from(v),
        Property::Int(v) => f64::from(v),
        Property::UInt(v) => f64::from(v),
        Property::Float(v) => f64::from(v),
        Property::Double(v) => v,
        _ => return None,
    })
}

/// A list property as indices (negative ones as `None`).
fn indices(p: &Property) -> Option<Vec<Option<u32>>> {
    let signed = |v: i64| u32::try_from(v).ok();
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&i| signed(i64::from(i))).collect(),
        Property::ListUChar(v) => v.iter().map(|&i| Some(u32::from(i))).collect(),
        Property::ListShort(v) => v.iter().map(|&i| signed(i64::from(i))).collect(),
        Property::ListUShort(v) => v.iter().map(|&i| Some(u32::from(i))).collect(),
        Property::ListInt(v) => v.iter().map(|&i| signed(i64::from(i))).collect(),
        Property::ListUInt(v) => v.iter().map(|&i| Some(i)).collect(),
        _ => return None,
    })
}

/// Reads a PLY file of `files`.
pub fn load_ply(files: Files, path: &Path) -> Result<Mesh, SceneError> {
    let bytes = files.read(path).map_err(|source| SceneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_ply(path, &bytes)
}

/// Parses the contents of a PLY file; `path` names it in errors.
pub fn parse_ply(path: &Path, bytes: &[u8]) -> Result<Mesh, SceneError> {
    let parser = Parser::<DefaultElement>::new();
    let mut reader = std::io::Cursor::new(bytes);
    let ply = parser
        .read_ply(&mut reader)
        .map_err(|e| error(path, format!("not a readable PLY file: {e}")))?;
    let vertices = ply
        .payload
        .get("vertex")
        .ok_or_else(|| error(path, "no `vertex` element"))?;
    let declared = ply.header.elements.get("vertex").map_or(0, |e| e.count);
    if vertices.len() != declared {
        return Err(error(
            path,
            format!(
                "the header declares {declared} vertices, the file holds {}",
                vertices.len()
            ),
        ));
    }
    let first = |e: &DefaultElement, names: &[&str]| -> Option<f64> {
        names.iter().find_map(|n| e.get(*n)).and_then(scalar)
    };
    let has = |names: &[&str]| {
        vertices
            .first()
            .is_some_and(|e| names.iter().any(|n| e.contains_key(*n)))
    };
    let (with_normals, with_uvs) = (
        has(&["nx"]) && has(&["ny"]) && has(&["nz"]),
        has(&["u", "s", "texture_u"]) && has(&["v", "t", "texture_v"]),
    );
    let mut mesh = Mesh {
        positions: Vec::with_capacity(vertices.len()),
        normals: with_normals.then(|| Vec::with_capacity(vertices.len())),
        uvs: with_uvs.then(|| Vec::with_capacity(vertices.len())),
        triangles: Vec::new(),
    };
    for (i, e) in vertices.iter().enumerate() {
        let get = |names: &[&str], what: &str| -> Result<f32, SceneError> {
            let v =
                first(e, names).ok_or_else(|| error(path, format!("vertex {i} has no {what}")))?;
            let v = v as f32;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(error(path, format!("vertex {i} has a non-finite {what}")))
            }
        };
        mesh.positions.push(Vec3::new(
            get(&["x"], "x")?,
            get(&["y"], "y")?,
            get(&["z"], "z")?,
        ));
        if let Some(n) = &mut mesh.normals {
            n.push(Vec3::new(
                get(&["nx"], "nx")?,
                get(&["ny"], "ny")?,
                get(&["nz"], "nz")?,
            ));
        }
        if let Some(uv) = &mut mesh.uvs {
            uv.push(Vec2::new(
                get(&["u", "s", "texture_u"], "u")?,
                get(&["v", "t", "texture_v"], "v")?,
            ));
        }
    }
    let faces = ply.payload.get("face").map_or(&[][..], Vec::as_slice);
    let declared = ply.header.elements.get("face").map_or(0, |e| e.count);
    if faces.len() != declared {
        return Err(error(
            path,
            format!(
                "the header declares {declared} faces, the file holds {}",
                faces.len()
            ),
        ));
    }
    let n = mesh.positions.len();
    for (f, e) in faces.iter().enumerate() {
        let list = e
            .get("vertex_indices")
            .or_else(|| e.get("vertex_index"))
            .and_then(indices)
            .ok_or_else(|| error(path, format!("face {f} has no vertex_indices list")))?;
        if list.len() < 3 {
            return Err(error(path, format!("face {f} has fewer than 3 vertices")));
        }
        let mut corners = Vec::with_capacity(list.len());
        for i in list {
            match i {
                Some(i) if (i as usize) < n => corners.push(i),
                _ => {
                    return Err(error(
                        path,
                        format!("face {f} has a vertex index out of range (have {n} vertices)"),
                    ));
                }
            }
        }
        for k in 1..corners.len() - 1 {
            mesh.triangles
                .push([corners[0], corners[k], corners[k + 1]]);
        }
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    const ASCII: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty float u\nproperty float v\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0 0 0 1 0 0\n1 0 0 0 0 1 1 0\n1 1 0 0 0 1 1 1\n0 1 0 0 0 1 0 1\n4 0 1 2 3\n";

    fn binary() -> Vec<u8> {
        let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
        for v in [[0.0f32, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]] {
            for c in v {
                b.extend(c.to_le_bytes());
            }
        }
        b.push(3);
        for i in [0u32, 1, 2] {
            b.extend(i.to_le_bytes());
        }
        b
    }

    #[test]
    fn ascii_with_normals_and_uvs_is_read_and_fan_triangulated() {
        let m = parse_ply(Path::new("q.ply"), ASCII.as_bytes()).unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.normals.as_ref().unwrap()[2], Vec3::Z);
        assert_eq!(m.uvs.as_ref().unwrap()[2], Vec2::ONE);
    }

    #[test]
    fn binary_little_endian_is_read() {
        let m = parse_ply(Path::new("t.ply"), &binary()).unwrap();
        assert_eq!(m.positions[1], Vec3::new(2.0, 0.0, 0.0));
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        assert!(m.normals.is_none() && m.uvs.is_none());
    }

    #[test]
    fn lying_and_broken_files_are_refused_with_the_file_name() {
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (
                ASCII.replace("vertex 4", "vertex 4000000000").into_bytes(),
                "",
            ),
            (ASCII.replace("face 1", "face 9").into_bytes(), ""),
            (
                ASCII.replace("4 0 1 2 3", "4 0 1 2 9").into_bytes(),
                "out of range",
            ),
            (
                ASCII.replace("4 0 1 2 3", "2 0 1").into_bytes(),
                "fewer than 3",
            ),
            (
                ASCII
                    .replace("1 1 0 0 0 1 1 1", "1 nan 0 0 0 1 1 1")
                    .into_bytes(),
                "",
            ),
            (b"ply\nformat ascii 1.0\nend_header\n".to_vec(), "vertex"),
            (b"not a ply".to_vec(), "PLY"),
            (binary()[..binary().len() - 3].to_vec(), ""),
        ];
        for (bytes, needle) in cases {
            let e = parse_ply(Path::new("bad.ply"), &bytes)
                .expect_err("refused")
                .to_string();
            assert!(e.starts_with("bad.ply: "), "{e}");
            assert!(e.contains(needle), "{e}");
        }
    }
}
