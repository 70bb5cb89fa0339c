//! PLY meshes (ASCII and binary, either byte order) through `ply-rs-bw`: the `vertex`
//! element's `x y z`, optional `nx ny nz` and texture coordinates (`u v`, `s t`,
//! `texture_u texture_v` or `texture_s texture_t`, as the reference reads them, v down the
//! image as stored: the reference does not flip a PLY's v), and the `face` element's
//! `vertex_indices` (or `vertex_index`) lists, fan-triangulated. Other elements and
//! properties are read past.
//!
//! Bad input is refused with the file's name: a header that does not parse, counts that the
//! payload cannot hold (checked against the bytes after the header before any element is
//! read: each element of a binary file takes at least the sizes of its scalars and list
//! counts, each element of an ASCII file a line of its own), more faces than the triangle
//! limit, a face index out of range, non-finite numbers, a face of fewer than three
//! vertices. Memory stays proportional to the file: vertices are read into fixed-size
//! records, and a face list of n indices needs n values present in the file.

use std::io::Cursor;
use std::path::Path;

use glam::{Vec2, Vec3};
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    Encoding, Header, Property, PropertyAccess, PropertyAccessResult, PropertyType, ScalarType,
};

use super::mesh::Mesh;
use super::{Files, SceneError};

fn error(path: &Path, message: impl Into<String>) -> SceneError {
    SceneError::Format {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The slots of a vertex record, and the property names each is read from.
const SLOTS: [&[&str]; 8] = [
    &["x"],
    &["y"],
    &["z"],
    &["nx"],
    &["ny"],
    &["nz"],
    &["u", "s", "texture_u", "texture_s"],
    &["v", "t", "texture_v", "texture_t"],
];

/// The slot `name` fills, if any.
fn slot(name: &str) -> Option<usize> {
    SLOTS.iter().position(|names| names.contains(&name))
}

/// One vertex: the values of the slots it names (the header decides which are present).
#[derive(Clone, Copy, Default)]
struct Vertex([f64; 8]);

impl PropertyAccess for Vertex {
    fn new() -> Vertex {
        Vertex::default()
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        let Some(i) = slot(name) else {
            return PropertyAccessResult::Ignored;
        };
        match scalar(&property) {
            Some(v) => {
                self.0[i] = v;
                PropertyAccessResult::Set
            }
            None => PropertyAccessResult::UnsupportedType,
        }
    }
}

/// One face: its vertex indices (a negative one as `u32::MAX`, out of range for any mesh).
#[derive(Default)]
struct Face(Vec<u32>);

impl PropertyAccess for Face {
    fn new() -> Face {
        Face::default()
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        if name != "vertex_indices" && name != "vertex_index" {
            return PropertyAccessResult::Ignored;
        }
        match indices(property) {
            Some(list) => {
                self.0 = list;
                PropertyAccessResult::Set
            }
            None => PropertyAccessResult::UnsupportedType,
        }
    }
}

/// An element of no interest, read past without keeping anything.
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Skip {
        Skip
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

/// An integer list property as indices (negative ones as `u32::MAX`).
fn indices(p: Property) -> Option<Vec<u32>> {
    let signed = |v: i64| u32::try_from(v).unwrap_or(u32::MAX);
    Some(match p {
        Property::ListChar(v) => v.into_iter().map(|i| signed(i64::from(i))).collect(),
        Property::ListUChar(v) => v.into_iter().map(u32::from).collect(),
        Property::ListShort(v) => v.into_iter().map(|i| signed(i64::from(i))).collect(),
        Property::ListUShort(v) => v.into_iter().map(u32::from).collect(),
        Property::ListInt(v) => v.into_iter().map(|i| signed(i64::from(i))).collect(),
        Property::ListUInt(v) => v,
        _ => return None,
    })
}

/// Bytes of one binary scalar.
fn size(t: &ScalarType) -> u64 {
    match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

/// Refuses element counts that the `rest` of the file (after the header) cannot hold.
fn check_counts(path: &Path, header: &Header, rest: &[u8]) -> Result<(), SceneError> {
    match header.encoding {
        Encoding::Ascii => {
            let lines = rest
                .split(|&b| b == b'\n')
                .filter(|l| !l.is_empty())
                .count() as u64;
            let declared = header
                .elements
                .values()
                .fold(0u64, |n, e| n.saturating_add(e.count as u64));
            if declared > lines {
                return Err(error(
                    path,
                    format!(
                        "the header declares {declared} elements (one a line) but {lines} lines follow it"
                    ),
                ));
            }
        }
        Encoding::BinaryLittleEndian | Encoding::BinaryBigEndian => {
            let mut needed = 0u64;
            for e in header.elements.values() {
                let each: u64 = e
                    .properties
                    .values()
                    .map(|p| match &p.data_type {
                        PropertyType::Scalar(t) | PropertyType::List(t, _) => size(t),
                    })
                    .sum();
                // An element without properties takes no bytes: a count of them is held to
                // the file's size all the same, so that no count runs unbounded.
                needed = needed.saturating_add((e.count as u64).saturating_mul(each.max(1)));
                if needed > rest.len() as u64 {
                    let size = match each {
                        0 => "without properties".to_string(),
                        1 => "of at least 1 byte each".to_string(),
                        n => format!("of at least {n} bytes each"),
                    };
                    return Err(error(
                        path,
                        format!(
                            "the header declares {} `{}` elements {size}, more than the {} bytes that follow it hold",
                            e.count,
                            e.name,
                            rest.len()
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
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
    let unreadable =
        |e: ply_rs_bw::parser::ParseError| error(path, format!("not a readable PLY file: {e}"));
    let mut reader = Reader::new(Cursor::new(bytes));
    let header = Parser::<Skip>::new()
        .read_header(&mut reader)
        .map_err(unreadable)?;
    let offset = usize::try_from(reader.get_ref().position()).unwrap_or(bytes.len());
    check_counts(path, &header, bytes.get(offset..).unwrap_or_default())?;
    let vertex_def = header
        .elements
        .get("vertex")
        .ok_or_else(|| error(path, "no `vertex` element"))?;
    let present = |i: usize| {
        SLOTS[i]
            .iter()
            .any(|n| vertex_def.properties.contains_key(*n))
    };
    for (i, what) in ["x", "y", "z"].iter().enumerate() {
        if !present(i) {
            return Err(error(path, format!("the vertex element has no `{what}`")));
        }
    }
    let with_normals = (3..6).all(present);
    let with_uvs = (6..8).all(present);
    if let Some(faces) = header.elements.get("face") {
        // Each face gives at least one triangle.
        super::check_triangle_count(faces.count, crate::limits::current())
            .map_err(|e| error(path, e.to_string()))?;
    }
    let (mut vertices, mut faces) = (Vec::new(), Vec::new());
    for (name, def) in &header.elements {
        match name.as_str() {
            "vertex" => {
                vertices = Parser::<Vertex>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(unreadable)?;
            }
            "face" => {
                faces = Parser::<Face>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(unreadable)?;
            }
            _ => {
                Parser::<Skip>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(unreadable)?;
            }
        }
    }
    let finite = |v: f64, i: usize, what: &str| -> Result<f32, SceneError> {
        let v = v as f32;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(error(path, format!("vertex {i} has a non-finite {what}")))
        }
    };
    let mut mesh = Mesh {
        positions: Vec::with_capacity(vertices.len()),
        normals: with_normals.then(|| Vec::with_capacity(vertices.len())),
        uvs: with_uvs.then(|| Vec::with_capacity(vertices.len())),
        triangles: Vec::new(),
    };
    for (i, Vertex(s)) in vertices.iter().enumerate() {
        mesh.positions.push(Vec3::new(
            finite(s[0], i, "x")?,
            finite(s[1], i, "y")?,
            finite(s[2], i, "z")?,
        ));
        if let Some(n) = &mut mesh.normals {
            n.push(Vec3::new(
                finite(s[3], i, "nx")?,
                finite(s[4], i, "ny")?,
                finite(s[5], i, "nz")?,
            ));
        }
        if let Some(uv) = &mut mesh.uvs {
            uv.push(Vec2::new(finite(s[6], i, "u")?, finite(s[7], i, "v")?));
        }
    }
    let with_lists = header.elements.get("face").is_none_or(|f| {
        f.properties.contains_key("vertex_indices") || f.properties.contains_key("vertex_index")
    });
    if !with_lists {
        return Err(error(path, "the face element has no vertex_indices list"));
    }
    let n = mesh.positions.len();
    for (f, Face(list)) in faces.iter().enumerate() {
        if list.len() < 3 {
            return Err(error(path, format!("face {f} has fewer than 3 vertices")));
        }
        if list.iter().any(|&i| i as usize >= n) {
            return Err(error(
                path,
                format!("face {f} has a vertex index out of range (have {n} vertices)"),
            ));
        }
        for k in 1..list.len() - 1 {
            mesh.triangles.push([list[0], list[k], list[k + 1]]);
        }
    }
    super::check_triangle_count(mesh.triangles.len(), crate::limits::current())
        .map_err(|e| error(path, e.to_string()))?;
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
    fn big_endian_other_elements_and_st_coordinates_are_read() {
        let mut b = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nproperty float s\nproperty float t\nproperty uchar red\nelement edge 1\nproperty int vertex1\nproperty int vertex2\nelement face 1\nproperty list uint short vertex_index\nend_header\n".to_vec();
        for (i, v) in [[0.0f64, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
            .iter()
            .enumerate()
        {
            for c in v {
                b.extend(c.to_be_bytes());
            }
            b.extend((i as f32 * 0.25).to_be_bytes());
            b.extend(0.5f32.to_be_bytes());
            b.push(255);
        }
        b.extend(0i32.to_be_bytes());
        b.extend(1i32.to_be_bytes());
        b.extend(3u32.to_be_bytes());
        for i in [2i16, 1, 0] {
            b.extend(i.to_be_bytes());
        }
        let m = parse_ply(Path::new("be.ply"), &b).unwrap();
        assert_eq!(m.positions[2], Vec3::Y);
        assert_eq!(m.triangles, vec![[2, 1, 0]]);
        // The reference keeps a PLY's v as stored.
        assert_eq!(m.uvs.unwrap()[1], Vec2::new(0.25, 0.5));
    }

    #[test]
    fn lying_and_broken_files_are_refused_with_the_file_name() {
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (
                ASCII.replace("vertex 4", "vertex 4000000000").into_bytes(),
                "declares 4000000001 elements (one a line) but 5 lines follow",
            ),
            (
                ASCII.replace("face 1", "face 9").into_bytes(),
                "declares 13 elements",
            ),
            // A face list that claims more indices than its line holds.
            (
                ASCII
                    .replace("4 0 1 2 3", "4000000000 0 1 2 3")
                    .into_bytes(),
                "PLY",
            ),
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
            (binary()[..binary().len() - 3].to_vec(), "PLY"),
            (
                String::from_utf8_lossy(&binary())
                    .replace("vertex 3", "vertex 300")
                    .into_bytes(),
                "300 `vertex` elements of at least 12 bytes each",
            ),
            // Elements without properties take no bytes, and are held to the file's size.
            (
                {
                    let mut b = binary();
                    let at = b.windows(10).position(|w| w == b"end_header").unwrap();
                    b.splice(at..at, b"element nothing 4000000000\n".iter().copied());
                    b
                },
                "4000000000 `nothing` elements",
            ),
            (
                ASCII.replace("property float x\n", "").into_bytes(),
                "no `x`",
            ),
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
