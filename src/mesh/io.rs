//! Reading and writing meshes: OBJ, STL (binary and ASCII), OFF and 3MF.
//!
//! Every loader rejects what would poison later stages with an error naming the file: empty or
//! truncated files, bad indices, NaN/infinite coordinates. Every writer writes the triangle list
//! of [`clean::for_writing`] (so STL and 3MF carry the same triangles) and goes through
//! [`crate::fsout`], so an interrupted write never leaves a half-written file behind.

use super::{clean, Mesh};
use nalgebra::{Matrix4, Point3};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// Why a mesh file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file could not be opened or read.
    #[error("{path}: cannot read mesh: {os_error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error (shown in the message, so not a `source`).
        os_error: std::io::Error,
    },
    /// The file exists but holds no triangles.
    #[error("{path}: no geometry (the file holds no triangles); export the mesh again")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The file is cut short.
    #[error("{path}: truncated: {detail}")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// What was expected.
        detail: String,
    },
    /// A 3MF file is not a readable zip package, or a part of it cannot be unpacked.
    #[error("{path}: {what}")]
    Unpack {
        /// The file.
        path: PathBuf,
        /// What could not be read ("not a 3MF (zip) package", or the part's name).
        what: String,
        /// The zip reader's error.
        #[source]
        source: zip::result::ZipError,
    },
    /// A line or record could not be parsed.
    #[error("{path}:{line}: {detail}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 when the format has no lines).
        line: usize,
        /// What is wrong.
        detail: String,
    },
    /// A coordinate is NaN or infinite.
    #[error("{path}: vertex {index} has a non-finite coordinate ({value}); fix or re-export the mesh")]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// 1-based vertex number.
        index: usize,
        /// The offending coordinates as text.
        value: String,
    },
    /// The extension is not one we read or write.
    #[error("{path}: unsupported mesh format (use .obj, .stl, .off or .3mf)")]
    UnsupportedFormat {
        /// The file.
        path: PathBuf,
    },
    /// The path is a FIFO, socket, device or folder (refused without blocking on it).
    #[error("{path}: cannot read mesh: {kind}, not a regular file")]
    NotRegular {
        /// The path.
        path: PathBuf,
        /// What it is.
        kind: &'static str,
    },
    /// The file (or the model inside a 3MF package) is larger than we read.
    #[error("{path}: too large: {detail}")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size and the limit.
        detail: String,
    },
    /// The 3MF package could not be put together.
    #[error("{path}: cannot write mesh")]
    Package {
        /// The file.
        path: PathBuf,
        /// What went wrong (boxed: it is rare, and every error that carries a mesh error stays
        /// small).
        #[source]
        source: Box<ThreeMfError>,
    },
    /// Writing the file failed (or it exists and `force` was not given).
    #[error("{path}: cannot write mesh")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong (boxed, as above).
        #[source]
        source: Box<crate::fsout::OutputError>,
    },
}

/// Why a 3MF package could not be put together in memory.
#[derive(Debug, thiserror::Error)]
pub enum ThreeMfError {
    /// The zip writer refused a part.
    #[error("cannot add {part} to the 3MF package")]
    Start {
        /// The part's name in the package.
        part: &'static str,
        /// The zip writer's error.
        #[source]
        source: zip::result::ZipError,
    },
    /// A part's bytes could not be written.
    #[error("cannot write {part} into the 3MF package")]
    Body {
        /// The part's name in the package.
        part: &'static str,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The package's central directory could not be written.
    #[error("cannot finish the 3MF package")]
    Finish(#[source] zip::result::ZipError),
}

fn lower_ext(path: &Path) -> String {
    path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase()
}

/// Largest mesh file we read (a binary STL of about 21 million triangles).
pub const MAX_MESH_FILE_BYTES: u64 = 1 << 30;
/// Largest decompressed 3MF model part we read (about 2.5 million triangles of XML), so a small
/// package that unpacks to gigabytes (a zip bomb) is refused after reading at most this much.
pub const MAX_3MF_MODEL_BYTES: u64 = 256 << 20;

/// Loads a mesh by extension (.obj, .stl, .off, .3mf), in the file's own units. A FIFO or
/// other non-regular file is refused without blocking; files over [`MAX_MESH_FILE_BYTES`] too.
pub fn load(path: &Path) -> Result<Mesh, MeshError> {
    let bytes = crate::fsout::read_regular_file(path, MAX_MESH_FILE_BYTES).map_err(|e| match e {
        crate::fsout::ReadError::Io(os_error) => MeshError::Io { path: path.to_path_buf(), os_error },
        crate::fsout::ReadError::NotRegular(kind) => MeshError::NotRegular { path: path.to_path_buf(), kind },
        e @ crate::fsout::ReadError::TooLarge { .. } => MeshError::TooLarge { path: path.to_path_buf(), detail: e.to_string() },
    })?;
    if bytes.is_empty() {
        return Err(MeshError::Empty { path: path.to_path_buf() });
    }
    let mesh = match lower_ext(path).as_str() {
        "obj" => parse_obj(path, &bytes)?,
        "stl" => parse_stl(path, &bytes)?,
        "off" => parse_off(path, &bytes)?,
        "3mf" => parse_3mf(path, &bytes)?,
        _ => return Err(MeshError::UnsupportedFormat { path: path.to_path_buf() }),
    };
    if mesh.triangles.is_empty() {
        return Err(MeshError::Empty { path: path.to_path_buf() });
    }
    check_coordinates(path, &mesh.vertices)?;
    Ok(mesh)
}

/// Largest coordinate magnitude accepted in any unit (a thousand kilometres in mm): beyond it
/// the numbers are not lengths, and the exact weld's grid keys (1e9 cells per unit) would
/// overflow.
pub const MAX_COORDINATE: f64 = 1e9;

/// Every coordinate finite and within [`MAX_COORDINATE`].
fn check_coordinates(path: &Path, vertices: &[Point3<f64>]) -> Result<(), MeshError> {
    for (i, p) in vertices.iter().enumerate() {
        let value = || format!("{} {} {}", p.x, p.y, p.z);
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return Err(MeshError::NonFinite { path: path.to_path_buf(), index: i + 1, value: value() });
        }
        if p.coords.iter().any(|x| x.abs() > MAX_COORDINATE) {
            return Err(perr(path, 0, format!("vertex {} has an absurd coordinate ({}); the numbers are not lengths", i + 1, value())));
        }
    }
    Ok(())
}

fn perr(path: &Path, line: usize, detail: impl Into<String>) -> MeshError {
    MeshError::Parse { path: path.to_path_buf(), line, detail: detail.into() }
}

/// Parses Wavefront OBJ with `tobj` (polygons triangulated, `v/vt/vn` and negative indices
/// accepted, every object/group merged into one mesh; materials ignored). When `tobj` refuses
/// the file, our own line scanner ([`scan_obj`]) names the offending line.
pub fn parse_obj(path: &Path, bytes: &[u8]) -> Result<Mesh, MeshError> {
    let opts = tobj::LoadOptions { triangulate: true, ignore_points: true, ignore_lines: true, ..Default::default() };
    let loaded = tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &opts, |_| Err(tobj::LoadError::OpenFileFailed));
    match loaded {
        Ok((models, _materials)) => {
            let mut m = Mesh::default();
            for model in models {
                let base = m.vertices.len() as u32;
                let mesh = model.mesh;
                m.vertices.extend(mesh.positions.chunks_exact(3).map(|c| Point3::new(c[0], c[1], c[2])));
                m.triangles.extend(mesh.indices.chunks_exact(3).map(|t| [base + t[0], base + t[1], base + t[2]]));
            }
            if m.vertices.is_empty() && !bytes.is_empty() {
                // tobj skips what it does not understand; make sure we do not hide a broken file.
                scan_obj(path, bytes)?;
            }
            Ok(m)
        }
        Err(e) => Err(match scan_obj(path, bytes) {
            Err(located) => located,
            Ok(_) => perr(path, 0, format!("OBJ reader: {e}")),
        }),
    }
}

/// Our own OBJ scanner: `v` and `f` lines (polygons fan-triangulated, `v/vt/vn` and negative
/// indices accepted); everything else is ignored. Used to locate errors by line.
pub fn scan_obj(path: &Path, bytes: &[u8]) -> Result<Mesh, MeshError> {
    let text = std::str::from_utf8(bytes).map_err(|_| perr(path, 0, "not a text file (OBJ must be text)"))?;
    let mut m = Mesh::default();
    let mut face = Vec::with_capacity(8);
    for (ln, line) in text.lines().enumerate() {
        let ln = ln + 1;
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let mut c = [0.0; 3];
                for x in c.iter_mut() {
                    let tok = it.next().ok_or_else(|| perr(path, ln, "vertex needs 3 coordinates"))?;
                    *x = tok.parse::<f64>().map_err(|_| perr(path, ln, format!("bad coordinate '{tok}'")))?;
                }
                m.vertices.push(Point3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                face.clear();
                for tok in it {
                    let idx = tok.split('/').next().unwrap_or("");
                    let i: i64 = idx.parse().map_err(|_| perr(path, ln, format!("bad face index '{tok}'")))?;
                    let n = m.vertices.len() as i64;
                    let abs = if i > 0 { i - 1 } else if i < 0 { n + i } else { -1 };
                    if abs < 0 || abs >= n {
                        return Err(perr(path, ln, format!("face index {i} out of range (have {n} vertices)")));
                    }
                    face.push(abs as u32);
                }
                if face.len() < 3 {
                    return Err(perr(path, ln, "face needs at least 3 vertices"));
                }
                for k in 1..face.len() - 1 {
                    m.triangles.push([face[0], face[k], face[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(m)
}

/// Parses STL. A file whose size is exactly the `84 + 50 * n` bytes its binary header promises
/// is binary, even when its 80-byte header begins with "solid" (many CAD exporters write that);
/// a binary file must hold exactly that many bytes (short: truncated; longer by a whole
/// triangle or more: its count is wrong, and reading it would silently drop triangles). ASCII
/// files are read with `stl_io`; when it refuses one, our own reader ([`scan_stl`]) names the
/// problem and line.
pub fn parse_stl(path: &Path, bytes: &[u8]) -> Result<Mesh, MeshError> {
    if !looks_like_ascii_stl(bytes) {
        return scan_stl(path, bytes);
    }
    match stl_io::read_stl(&mut std::io::Cursor::new(bytes)) {
        Ok(indexed) => {
            let vertices = indexed.vertices.iter().map(|v| Point3::new(v[0] as f64, v[1] as f64, v[2] as f64)).collect();
            let triangles = indexed.faces.iter().map(|f| [f.vertices[0] as u32, f.vertices[1] as u32, f.vertices[2] as u32]).collect();
            let m = Mesh::new(vertices, triangles);
            check_coordinates(path, &m.vertices)?;
            Ok(m.weld(0.0))
        }
        Err(e) => Err(match scan_stl(path, bytes) {
            Err(located) => located,
            Ok(_) => perr(path, 0, format!("STL reader: {e}")),
        }),
    }
}

/// The triangle count of a binary STL header, when the file has one.
fn binary_stl_count(bytes: &[u8]) -> Option<u64> {
    (bytes.len() >= 84).then(|| u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64)
}

fn looks_like_ascii_stl(bytes: &[u8]) -> bool {
    // The exact binary size decides first: four text bytes as a count promise gigabytes.
    if binary_stl_count(bytes).is_some_and(|n| n > 0 && 84 + 50 * n == bytes.len() as u64) {
        return false;
    }
    bytes.starts_with(b"solid") && {
        let head = &bytes[..bytes.len().min(1000)];
        head.windows(5).any(|w| w == b"facet") || bytes.len() < 84
    }
}

fn check_binary_stl_size(path: &Path, bytes: &[u8]) -> Result<(), MeshError> {
    if bytes.len() < 84 {
        return Err(MeshError::Truncated {
            path: path.to_path_buf(),
            detail: format!("binary STL needs an 84-byte header, file has {} bytes", bytes.len()),
        });
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
    let want = 84 + 50 * n;
    if bytes.len() < want {
        return Err(MeshError::Truncated {
            path: path.to_path_buf(),
            detail: format!(
                "header says {n} triangles ({want} bytes) but the file has {} bytes ({} whole triangles)",
                bytes.len(),
                (bytes.len() - 84) / 50
            ),
        });
    }
    if bytes.len() - want >= 50 {
        return Err(perr(
            path,
            0,
            format!(
                "binary STL header says {n} triangles ({want} bytes) but the file has {} bytes ({} whole triangles): the count is wrong and triangles would be lost; export the mesh again",
                bytes.len(),
                (bytes.len() - 84) / 50
            ),
        ));
    }
    Ok(())
}

/// Our own STL reader, binary or ASCII (used to locate errors). A binary file must hold
/// `84 + 50 * n` bytes.
pub fn scan_stl(path: &Path, bytes: &[u8]) -> Result<Mesh, MeshError> {
    let looks_ascii = looks_like_ascii_stl(bytes);
    let mut m = Mesh::default();
    if looks_ascii {
        let text = std::str::from_utf8(bytes).map_err(|_| perr(path, 0, "ASCII STL is not valid text"))?;
        let mut corner = Vec::with_capacity(3);
        let mut in_facet = false;
        for (ln, line) in text.lines().enumerate() {
            let mut it = line.split_whitespace();
            match it.next() {
                Some("facet") => {
                    in_facet = true;
                    corner.clear();
                }
                Some("vertex") => {
                    let mut c = [0.0; 3];
                    for x in c.iter_mut() {
                        let tok = it.next().ok_or_else(|| perr(path, ln + 1, "vertex needs 3 coordinates"))?;
                        *x = tok.parse().map_err(|_| perr(path, ln + 1, format!("bad coordinate '{tok}'")))?;
                    }
                    corner.push(Point3::new(c[0], c[1], c[2]));
                }
                Some("endfacet") => {
                    if corner.len() != 3 {
                        return Err(perr(path, ln + 1, format!("facet has {} vertices, expected 3", corner.len())));
                    }
                    let base = m.vertices.len() as u32;
                    m.vertices.extend_from_slice(&corner);
                    m.triangles.push([base, base + 1, base + 2]);
                    in_facet = false;
                }
                _ => {}
            }
        }
        if in_facet {
            return Err(MeshError::Truncated { path: path.to_path_buf(), detail: "file ends inside a facet".into() });
        }
    } else {
        check_binary_stl_size(path, bytes)?;
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        let f = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]) as f64;
        for t in 0..n {
            let o = 84 + 50 * t + 12;
            let base = m.vertices.len() as u32;
            for k in 0..3 {
                let p = o + 12 * k;
                m.vertices.push(Point3::new(f(p), f(p + 4), f(p + 8)));
            }
            m.triangles.push([base, base + 1, base + 2]);
        }
    }
    // STL is a triangle soup: share identical corners so topology checks see a surface.
    check_coordinates(path, &m.vertices)?;
    Ok(m.weld(0.0))
}

/// Parses OFF (`OFF` header, counts, vertices, polygon faces).
pub fn parse_off(path: &Path, bytes: &[u8]) -> Result<Mesh, MeshError> {
    let text = std::str::from_utf8(bytes).map_err(|_| perr(path, 0, "OFF must be text"))?;
    let mut toks = text
        .lines()
        .enumerate()
        .flat_map(|(ln, l)| l.split('#').next().unwrap_or("").split_whitespace().map(move |t| (ln + 1, t)));
    let (ln, head) = toks.next().ok_or_else(|| MeshError::Empty { path: path.to_path_buf() })?;
    let mut first = None;
    if head != "OFF" {
        if let Some(rest) = head.strip_prefix("OFF") {
            first = Some((ln, rest));
        } else {
            return Err(perr(path, ln, "missing OFF header"));
        }
    }
    let mut next = |what: &str| -> Result<(usize, &str), MeshError> {
        if let Some(f) = first.take() {
            if !f.1.is_empty() {
                return Ok(f);
            }
        }
        toks.next().ok_or_else(|| MeshError::Truncated { path: path.to_path_buf(), detail: format!("file ends before {what}") })
    };
    let num = |(ln, t): (usize, &str)| -> Result<f64, MeshError> {
        t.parse::<f64>().map_err(|_| perr(path, ln, format!("bad number '{t}'")))
    };
    let nv = num(next("vertex count")?)? as usize;
    let nf = num(next("face count")?)? as usize;
    let _ne = next("edge count")?;
    let mut m = Mesh::default();
    for _ in 0..nv {
        let x = num(next("vertex")?)?;
        let y = num(next("vertex")?)?;
        let z = num(next("vertex")?)?;
        m.vertices.push(Point3::new(x, y, z));
    }
    for _ in 0..nf {
        let (ln, t) = next("face")?;
        let k = num((ln, t))? as usize;
        let mut f = Vec::with_capacity(k.min(64));
        for _ in 0..k {
            let (ln, t) = next("face index")?;
            let i = num((ln, t))? as usize;
            if i >= nv {
                return Err(perr(path, ln, format!("face index {i} out of range (have {nv} vertices)")));
            }
            f.push(i as u32);
        }
        if k < 3 {
            return Err(perr(path, ln, "face needs at least 3 vertices"));
        }
        for j in 1..k - 1 {
            m.triangles.push([f[0], f[j], f[j + 1]]);
        }
    }
    Ok(m)
}

/// Returns the value of attribute `name` inside one XML tag's text.
fn xml_attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let mut rest = tag;
    while let Some(pos) = rest.find(name) {
        let before_ok = pos == 0 || rest.as_bytes()[pos - 1].is_ascii_whitespace();
        let after = &rest[pos + name.len()..];
        let after_trim = after.trim_start();
        if before_ok && after_trim.starts_with('=') {
            let v = after_trim[1..].trim_start();
            let q = v.chars().next()?;
            if q == '"' || q == '\'' {
                let end = v[1..].find(q)?;
                return Some(&v[1..1 + end]);
            }
        }
        rest = &rest[pos + name.len()..];
    }
    None
}

/// Parses a 3MF package: every `<vertex>`/`<triangle>` of `3D/3dmodel.model`, scaled to mm
/// by the model's `unit`.
pub fn parse_3mf(path: &Path, bytes: &[u8]) -> Result<Mesh, MeshError> {
    parse_3mf_limited(path, bytes, MAX_3MF_MODEL_BYTES)
}

/// [`parse_3mf`] with the decompressed model limited to `max_model` bytes.
fn parse_3mf_limited(path: &Path, bytes: &[u8], max_model: u64) -> Result<Mesh, MeshError> {
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|source| MeshError::Unpack { path: path.to_path_buf(), what: "not a 3MF (zip) package".into(), source })?;
    let name = (0..zip.len())
        .filter_map(|i| zip.by_index(i).ok().map(|f| f.name().to_string()))
        .find(|n| n.to_ascii_lowercase().ends_with(".model"))
        .ok_or_else(|| perr(path, 0, "3MF package has no .model part"))?;
    let mut xml = String::new();
    let mut part = zip.by_name(&name).map_err(|source| MeshError::Unpack { path: path.to_path_buf(), what: format!("cannot unpack {name}"), source })?;
    let too_large = |size: u64| MeshError::TooLarge {
        path: path.to_path_buf(),
        detail: format!("{name} unpacks to {size} bytes or more, over the {max_model}-byte limit"),
    };
    if part.size() > max_model {
        return Err(too_large(part.size()));
    }
    // The declared size may lie: read at most one byte past the limit.
    (&mut part).take(max_model + 1).read_to_string(&mut xml).map_err(|source| MeshError::Unpack {
        path: path.to_path_buf(),
        what: format!("cannot unpack {name}"),
        source: zip::result::ZipError::Io(source),
    })?;
    if xml.len() as u64 > max_model {
        return Err(too_large(xml.len() as u64));
    }
    let mut scale = 1.0;
    let mut m = Mesh::default();
    let mut objects_base = 0u32;
    for raw in xml.split('<').skip(1) {
        let tag = raw.split('>').next().unwrap_or("");
        let tname = tag.split_whitespace().next().unwrap_or("");
        let local = tname.rsplit(':').next().unwrap_or(tname);
        match local {
            "model" => {
                scale = match xml_attr(tag, "unit").unwrap_or("millimeter") {
                    "micron" => 0.001,
                    "millimeter" => 1.0,
                    "centimeter" => 10.0,
                    "inch" => 25.4,
                    "foot" => 304.8,
                    "meter" => 1000.0,
                    other => {
                        return Err(perr(
                            path,
                            0,
                            format!(
                                "unknown 3MF unit \"{}\" (3MF allows micron, millimeter, centimeter, inch, foot, meter)",
                                crate::escape::line_comment(&other.chars().take(40).collect::<String>())
                            ),
                        ))
                    }
                }
            }
            "vertices" => objects_base = m.vertices.len() as u32,
            "vertex" => {
                let g = |a: &str| -> Result<f64, MeshError> {
                    xml_attr(tag, a)
                        .and_then(|v| v.parse::<f64>().ok())
                        .ok_or_else(|| perr(path, 0, format!("vertex without numeric '{a}'")))
                };
                m.vertices.push(Point3::new(g("x")? * scale, g("y")? * scale, g("z")? * scale));
            }
            "triangle" => {
                let g = |a: &str| -> Result<u32, MeshError> {
                    xml_attr(tag, a)
                        .and_then(|v| v.parse::<u32>().ok())
                        .ok_or_else(|| perr(path, 0, format!("triangle without index '{a}'")))
                };
                let t = [g("v1")? + objects_base, g("v2")? + objects_base, g("v3")? + objects_base];
                if t.iter().any(|&i| i as usize >= m.vertices.len()) {
                    return Err(perr(path, 0, "triangle index out of range"));
                }
                m.triangles.push(t);
            }
            _ => {}
        }
    }
    Ok(m)
}

/// Encodes a mesh as binary STL (units are whatever the mesh is in; we always write mm). The
/// triangles are [`clean::for_writing`]'s, the same list [`threemf_bytes`] writes.
pub fn stl_bytes(mesh: &Mesh) -> Vec<u8> {
    let mesh = clean::for_writing(mesh);
    let mut out = Vec::with_capacity(84 + 50 * mesh.triangles.len());
    let mut header = [0u8; 80];
    let h = b"autoconnect binary STL, units: mm";
    header[..h.len()].copy_from_slice(h);
    out.extend_from_slice(&header);
    out.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    for t in 0..mesh.triangles.len() {
        let n = stored_normal(&mesh.corners(t));
        for k in 0..3 {
            out.extend_from_slice(&n[k].to_le_bytes());
        }
        for p in mesh.corners(t) {
            for k in 0..3 {
                out.extend_from_slice(&(p[k] as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

/// The unit normal of a triangle as admesh recomputes it from the stored `f32` corners, in its
/// mixed precision: `f32` edge vectors, each cross-product component `f32(a * b) - c * d` with the
/// products in `f64`, the length and the division in `f64`, the result rounded to `f32`; zero
/// when the cross product is shorter than 1e-12. admesh counts every stored normal more than
/// 0.001 from this as "fixed"; on a near-collinear sliver (a flat strip on a crease, which no
/// edge flip can remove without making another sliver) a pure `f32` or an exact normal differs
/// from its arithmetic by more than that. PrusaSlicer recomputes normals and ignores ours.
fn stored_normal(c: &[Point3<f64>; 3]) -> [f32; 3] {
    let p: Vec<[f32; 3]> = c.iter().map(|q| [q.x as f32, q.y as f32, q.z as f32]).collect();
    let e1 = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]].map(f64::from);
    let e2 = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]].map(f64::from);
    let component = |a: f64, b: f64, c: f64, d: f64| ((a * b) as f32 as f64 - c * d) as f32 as f64;
    let n = [
        component(e1[1], e2[2], e1[2], e2[1]),
        component(e1[2], e2[0], e1[0], e2[2]),
        component(e1[0], e2[1], e1[1], e2[0]),
    ];
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if l >= 1e-12 {
        [(n[0] / l) as f32, (n[1] / l) as f32, (n[2] / l) as f32]
    } else {
        [0.0; 3]
    }
}

/// One object of a multi-object 3MF package ([`threemf_objects_bytes`]).
#[derive(Clone, Debug)]
pub struct ThreeMfObject<'a> {
    /// The object's name, as slicers show it (e.g. `connector`, `cam_pipe_clamp_lever`).
    pub name: String,
    /// Its mesh in object coordinates, mm.
    pub mesh: &'a Mesh,
    /// The build item's transform (object coordinates -> build plate, mm); a rotation and a
    /// translation (identity: the object is printed as it is).
    pub transform: Matrix4<f64>,
    /// The material it is printed in (a 3MF base material, e.g. `PLA`, `TPU 95A`), if known.
    pub material: Option<String>,
}

/// The 3MF `Application` metadata (text in the model goes through [`crate::escape::xml`]).
const APPLICATION: &str = concat!("autoconnect ", env!("CARGO_PKG_VERSION"));

/// A display colour per material name, for slicers that colour by material.
fn material_colour(name: &str) -> &'static str {
    let n = name.to_ascii_lowercase();
    if n.contains("tpu") {
        "#E67E22FF"
    } else if n.contains("petg") {
        "#2EA05AFF"
    } else {
        "#4285D6FF"
    }
}

/// The 3MF `transform` attribute of a 4x4 matrix (3MF multiplies row vectors: the first three
/// triples are the columns of our rotation, the last the translation).
fn threemf_transform(m: &Matrix4<f64>) -> String {
    let mut v = Vec::with_capacity(12);
    for j in 0..4 {
        for i in 0..3 {
            let x = m[(i, j)];
            v.push(format!("{}", if x == 0.0 { 0.0 } else { x }));
        }
    }
    v.join(" ")
}

/// Encodes a mesh as a 3MF package (one object, unit millimeter), from the same triangle list
/// as [`stl_bytes`].
pub fn threemf_bytes(mesh: &Mesh) -> Result<Vec<u8>, ThreeMfError> {
    threemf_objects_bytes(&[ThreeMfObject { name: "connector".into(), mesh, transform: Matrix4::identity(), material: None }])
}

/// Encodes several named objects as one 3MF package (unit millimeter): one `<object>` each
/// (its triangles cleaned by [`clean::for_writing`]), one build item each with its transform,
/// and the materials as 3MF base materials.
pub fn threemf_objects_bytes(objects: &[ThreeMfObject]) -> Result<Vec<u8>, ThreeMfError> {
    use std::fmt::Write as _;
    let cleaned: Vec<Mesh> = objects.iter().map(|o| clean::for_writing(o.mesh)).collect();
    let mut materials: Vec<&str> = Vec::new();
    for o in objects {
        if let Some(m) = &o.material {
            if !materials.contains(&m.as_str()) {
                materials.push(m);
            }
        }
    }
    let size: usize = cleaned.iter().map(|m| m.vertices.len() + m.triangles.len()).sum();
    let mut model = String::with_capacity(64 * size + 1024);
    model.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    model.push_str("<model unit=\"millimeter\" xml:lang=\"en-US\" xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\">\n");
    let _ = writeln!(model, " <metadata name=\"Application\">{}</metadata>", crate::escape::xml(APPLICATION));
    model.push_str(" <metadata name=\"Description\">units: millimetres</metadata>\n <resources>\n");
    let first_object = if materials.is_empty() { 1 } else { 2 };
    if !materials.is_empty() {
        model.push_str("  <basematerials id=\"1\">\n");
        for m in &materials {
            let _ = writeln!(model, "   <base name=\"{}\" displaycolor=\"{}\"/>", crate::escape::xml(m), material_colour(m));
        }
        model.push_str("  </basematerials>\n");
    }
    for (k, (o, mesh)) in objects.iter().zip(&cleaned).enumerate() {
        let id = first_object + k;
        let mat = o
            .material
            .as_ref()
            .and_then(|m| materials.iter().position(|x| x == m))
            .map(|i| format!(" pid=\"1\" pindex=\"{i}\""))
            .unwrap_or_default();
        let _ = writeln!(model, "  <object id=\"{id}\" type=\"model\" name=\"{}\"{mat}>\n   <mesh>\n    <vertices>", crate::escape::xml(&o.name));
        for p in &mesh.vertices {
            let _ = writeln!(model, "     <vertex x=\"{}\" y=\"{}\" z=\"{}\"/>", p.x as f32, p.y as f32, p.z as f32);
        }
        model.push_str("    </vertices>\n    <triangles>\n");
        for t in &mesh.triangles {
            let _ = writeln!(model, "     <triangle v1=\"{}\" v2=\"{}\" v3=\"{}\"/>", t[0], t[1], t[2]);
        }
        model.push_str("    </triangles>\n   </mesh>\n  </object>\n");
    }
    model.push_str(" </resources>\n <build>\n");
    for (k, o) in objects.iter().enumerate() {
        if o.transform == Matrix4::identity() {
            let _ = writeln!(model, "  <item objectid=\"{}\"/>", first_object + k);
        } else {
            let _ = writeln!(model, "  <item objectid=\"{}\" transform=\"{}\"/>", first_object + k, threemf_transform(&o.transform));
        }
    }
    model.push_str(" </build>\n</model>\n");
    let content_types = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Types xmlns=\"http://schemas.openxmlformats.org/package/2006/content-types\"><Default Extension=\"rels\" ContentType=\"application/vnd.openxmlformats-package.relationships+xml\"/><Default Extension=\"model\" ContentType=\"application/vnd.ms-package.3dmanufacturing-3dmodel+xml\"/></Types>\n";
    let rels = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\"><Relationship Target=\"/3D/3dmodel.model\" Id=\"rel0\" Type=\"http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel\"/></Relationships>\n";
    let parts = [("[Content_Types].xml", content_types), ("_rels/.rels", rels), ("3D/3dmodel.model", model.as_str())];
    Ok(zip_package(std::io::Cursor::new(Vec::new()), &parts)?.into_inner())
}

/// Writes `parts` (name in the package, text) deflated into a zip package on `out`.
fn zip_package<W: Write + std::io::Seek>(out: W, parts: &[(&'static str, &str)]) -> Result<W, ThreeMfError> {
    let mut zw = zip::ZipWriter::new(out);
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for &(part, body) in parts {
        zw.start_file(part, opts).map_err(|source| ThreeMfError::Start { part, source })?;
        zw.write_all(body.as_bytes()).map_err(|source| ThreeMfError::Body { part, source })?;
    }
    zw.finish().map_err(ThreeMfError::Finish)
}

/// Writes several named objects as one 3MF package atomically ([`threemf_objects_bytes`]);
/// refuses to replace an existing file unless `force`.
pub fn save_3mf_objects(objects: &[ThreeMfObject], path: &Path, force: bool) -> Result<(), MeshError> {
    let bytes = threemf_objects_bytes(objects).map_err(|e| MeshError::Package { path: path.to_path_buf(), source: Box::new(e) })?;
    crate::fsout::write_atomic(path, &bytes, force).map_err(|e| MeshError::Write { path: path.to_path_buf(), source: Box::new(e) })
}

/// Encodes a mesh as OBJ text (1-based indices; a units comment in the header). Coordinates are
/// written as the STL and 3MF writers store them, in `f32` (shortest text that reads back to
/// the same `f32`), not in all the digits of an `f64`.
pub fn obj_bytes(mesh: &Mesh, comment: &str) -> Vec<u8> {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(40 * (mesh.vertices.len() + mesh.triangles.len()));
    let _ = writeln!(s, "# autoconnect OBJ, units: mm. {}", crate::escape::line_comment(comment));
    for p in &mesh.vertices {
        let _ = writeln!(s, "v {} {} {}", p.x as f32, p.y as f32, p.z as f32);
    }
    for t in &mesh.triangles {
        let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s.into_bytes()
}

/// Writes a mesh by extension (.stl, .3mf, .obj) atomically; refuses to replace an existing
/// file unless `force`.
pub fn save(mesh: &Mesh, path: &Path, force: bool) -> Result<(), MeshError> {
    let bytes = match lower_ext(path).as_str() {
        "stl" => stl_bytes(mesh),
        "3mf" => threemf_bytes(mesh).map_err(|e| MeshError::Package { path: path.to_path_buf(), source: Box::new(e) })?,
        "obj" => obj_bytes(mesh, ""),
        _ => return Err(MeshError::UnsupportedFormat { path: path.to_path_buf() }),
    };
    crate::fsout::write_atomic(path, &bytes, force).map_err(|e| MeshError::Write { path: path.to_path_buf(), source: Box::new(e) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests::unit_cube;

    #[test]
    fn stl_and_3mf_round_trip_keep_the_shape() {
        let m = unit_cube();
        let p = Path::new("x.stl");
        let s = parse_stl(p, &stl_bytes(&m)).unwrap();
        assert_eq!(s.triangles.len(), 12);
        assert_eq!(s.vertices.len(), 8);
        assert!((s.volume() - 1.0).abs() < 1e-6);
        let t = parse_3mf(Path::new("x.3mf"), &threemf_bytes(&m).unwrap()).unwrap();
        assert!((t.volume() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn a_short_binary_stl_is_truncated() {
        let mut b = stl_bytes(&unit_cube());
        b.truncate(b.len() - 10);
        assert!(matches!(parse_stl(Path::new("x.stl"), &b), Err(MeshError::Truncated { .. })));
    }

    #[test]
    fn obj_stores_the_coordinates_the_stl_stores_in_their_shortest_text() {
        // A world-frame transform leaves f64 tails (0.1 + 0.2 = 0.30000000000000004) that no
        // printer or report index needs; the OBJ keeps what the STL keeps, f32, in few digits.
        let mut m = unit_cube();
        let shift = nalgebra::Vector3::new(0.1 + 0.2, -37.324 + 1e-13, 1.0 / 3.0);
        m.vertices.iter_mut().for_each(|p| *p += shift);
        let text = String::from_utf8(obj_bytes(&m, "test")).unwrap();
        assert!(text.lines().any(|l| l == "v 0.3 -37.324 0.33333334"), "{text}");
        let back = parse_obj(Path::new("x.obj"), text.as_bytes()).unwrap();
        let stl = parse_stl(Path::new("x.stl"), &stl_bytes(&m)).unwrap();
        // The same triangles in the same order (report indices name them), corner for corner.
        assert_eq!(back.triangles.len(), m.triangles.len());
        for t in 0..m.triangles.len() {
            for (b, p) in back.corners(t).iter().zip(m.corners(t)) {
                assert_eq!(b.map(|x| x as f32), p.map(|x| x as f32));
                assert!(stl.vertices.iter().any(|s| s.map(|x| x as f32) == b.map(|x| x as f32)), "{b} is not a vertex of the STL");
            }
        }
    }

    #[test]
    fn obj_accepts_quads_and_negative_indices() {
        let src = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4/1 -3/2 -2/3 -1/4\n";
        let m = parse_obj(Path::new("q.obj"), src).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn off_parses_a_triangle() {
        let m = parse_off(Path::new("t.off"), b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").unwrap();
        assert_eq!(m.triangles.len(), 1);
    }

    /// Input that broke it: a valid binary STL whose 80-byte header begins with "solid" was
    /// refused ("line 0: EOF while expecting facet").
    #[test]
    fn a_binary_stl_whose_header_begins_with_solid_is_read_as_binary() {
        let mut b = stl_bytes(&unit_cube());
        b[..80].fill(b' ');
        b[..22].copy_from_slice(b"solid exported by CAD ");
        let m = parse_stl(Path::new("x.stl"), &b).unwrap();
        assert_eq!(m.triangles.len(), 12);
        assert!((m.volume() - 1.0).abs() < 1e-6);
    }

    /// Input that broke it: a binary STL whose count is smaller than its data was silently
    /// read short.
    #[test]
    fn a_binary_stl_with_more_triangles_than_its_count_is_refused() {
        let mut b = stl_bytes(&unit_cube());
        b[80..84].copy_from_slice(&10u32.to_le_bytes());
        let e = parse_stl(Path::new("x.stl"), &b).unwrap_err().to_string();
        assert!(e.contains("says 10 triangles") && e.contains("12 whole triangles"), "{e}");
        // A few stray bytes after the last triangle are no lost triangle.
        let mut c = stl_bytes(&unit_cube());
        c.extend_from_slice(&[0; 10]);
        assert_eq!(parse_stl(Path::new("x.stl"), &c).unwrap().triangles.len(), 12);
    }

    fn threemf_with_unit(unit: &str) -> Vec<u8> {
        let good = threemf_bytes(&unit_cube()).unwrap();
        let mut zip = zip::ZipArchive::new(std::io::Cursor::new(good)).unwrap();
        let mut model = String::new();
        zip.by_name("3D/3dmodel.model").unwrap().read_to_string(&mut model).unwrap();
        let model = model.replace("unit=\"millimeter\"", &format!("unit=\"{unit}\""));
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut zw = zip::ZipWriter::new(&mut buf);
        zw.start_file("3D/3dmodel.model", zip::write::SimpleFileOptions::default()).unwrap();
        zw.write_all(model.as_bytes()).unwrap();
        zw.finish().unwrap();
        buf.into_inner()
    }

    /// Bytes that are no zip: the zip reader's error is the source, named once in the chain.
    #[test]
    fn a_3mf_that_is_no_zip_names_the_zip_error_as_its_source() {
        let e = parse_3mf(Path::new("x.3mf"), b"solid not a zip at all").unwrap_err();
        assert!(matches!(e, MeshError::Unpack { .. }), "{e}");
        let text = crate::error::chain(&e);
        assert!(text.starts_with("x.3mf: not a 3MF (zip) package: "), "{text}");
        assert!(std::error::Error::source(&e).is_some());
    }

    /// Input that broke it: `unit="furlong"` was read as millimetres.
    #[test]
    fn an_unknown_3mf_unit_is_an_error() {
        let e = parse_3mf(Path::new("x.3mf"), &threemf_with_unit("furlong")).unwrap_err().to_string();
        assert!(e.contains("unknown 3MF unit \"furlong\""), "{e}");
        let m = parse_3mf(Path::new("x.3mf"), &threemf_with_unit("centimeter")).unwrap();
        assert!((m.volume() - 1000.0).abs() < 1e-6);
    }

    /// Input that broke it: a 1.5 MB 3MF that unzips to 1.5 GB took 1.5 GB of memory.
    #[test]
    fn a_3mf_model_larger_than_the_limit_is_refused() {
        let b = threemf_bytes(&unit_cube()).unwrap();
        let e = parse_3mf_limited(Path::new("x.3mf"), &b, 200).unwrap_err();
        assert!(matches!(e, MeshError::TooLarge { .. }), "{e}");
        assert!(parse_3mf_limited(Path::new("x.3mf"), &b, 1 << 20).is_ok());
    }

    #[test]
    fn an_off_face_with_an_absurd_vertex_count_is_an_error_not_an_abort() {
        let e = parse_off(Path::new("t.off"), b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n1e18 0 1 2\n").unwrap_err();
        assert!(matches!(e, MeshError::Truncated { .. }), "{e}");
    }

    #[test]
    fn a_fifo_as_a_mesh_is_refused_without_blocking() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("pipe.stl");
        if !std::process::Command::new("mkfifo").arg(&p).status().map(|s| s.success()).unwrap_or(false) {
            return;
        }
        let e = load(&p).unwrap_err().to_string();
        assert!(e.contains("pipe.stl") && e.contains("FIFO"), "{e}");
    }

    /// A sink that refuses every write, as a full disk does.
    #[derive(Debug)]
    struct FullDisk;

    impl Write for FullDisk {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(std::io::Error::new(std::io::ErrorKind::StorageFull, "no space left on the test device"))
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl std::io::Seek for FullDisk {
        fn seek(&mut self, _: std::io::SeekFrom) -> std::io::Result<u64> {
            Ok(0)
        }
    }

    #[test]
    fn a_failed_3mf_write_keeps_the_io_error_in_its_source_chain() {
        let e = zip_package(FullDisk, &[("3D/3dmodel.model", "<model/>")]).unwrap_err();
        let e = MeshError::Package { path: PathBuf::from("parts/print.3mf"), source: Box::new(e) };
        let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(&e);
        let mut io = None;
        while let Some(c) = cause {
            io = io.or(c.downcast_ref::<std::io::Error>());
            cause = c.source();
        }
        let io = io.expect("the chain reaches the io error");
        assert_eq!(io.kind(), std::io::ErrorKind::StorageFull);
        let text = crate::error::chain(&e);
        assert!(text.starts_with("parts/print.3mf: cannot write mesh: "), "{text}");
        assert!(text.contains("3D/3dmodel.model") && text.contains("no space left on the test device"), "{text}");
    }
}
