//! Built-in modules: primitives, transforms (matrices exactly as OpenSCAD builds them),
//! boolean operators, extrusions and `import`, producing [`Csg`] nodes.

use super::builtins::{cos_deg, sin_deg};
use super::error::{Loc, ScadError};
use super::eval::{Args, Env, Evaluator};
use super::value::Value;
use crate::render::csg::{Csg, Matrix};
use std::sync::Arc;

/// Built-in modules of OpenSCAD that the embedded evaluator refuses with an error.
pub const UNSUPPORTED: [&str; 7] = ["minkowski", "offset", "projection", "surface", "text", "roof", "fill"];

const PRIMITIVES: [&str; 8] = ["cube", "sphere", "cylinder", "polyhedron", "square", "circle", "polygon", "import"];
const OPERATORS: [&str; 16] = [
    "translate",
    "rotate",
    "scale",
    "mirror",
    "multmatrix",
    "color",
    "resize",
    "union",
    "difference",
    "intersection",
    "hull",
    "linear_extrude",
    "rotate_extrude",
    "render",
    "group",
    "highlight",
];

/// The smallest radius OpenSCAD treats as non-zero (`GRID_FINE`).
pub const GRID_FINE: f64 = 0.000_000_000_1;

/// True for built-in modules the evaluator implements.
pub fn is_builtin(name: &str) -> bool {
    PRIMITIVES.contains(&name) || OPERATORS.contains(&name)
}

/// Parameters of built-in module `name` as OpenSCAD 2021.01 checks them: the parameters
/// unnamed arguments fill, in order (`None`: not checked, as for `linear_extrude`, whose
/// unnamed arguments OpenSCAD maps specially), and the parameters accepted only by name.
/// `None` for modules that accept anything (`union`, `group`, ...).
pub fn signature(name: &str) -> Option<(Option<&'static [&'static str]>, &'static [&'static str])> {
    Some(match name {
        "cube" | "square" => (Some(&["size", "center"]), &[]),
        "sphere" | "circle" => (Some(&["r"]), &["d"]),
        "cylinder" => (Some(&["h", "r1", "r2", "center"]), &["r", "d", "d1", "d2"]),
        "polyhedron" => (Some(&["points", "faces", "convexity"]), &["triangles"]),
        "polygon" => (Some(&["points", "paths", "convexity"]), &[]),
        "translate" | "scale" | "mirror" => (Some(&["v"]), &[]),
        "rotate" => (Some(&["a", "v"]), &[]),
        "multmatrix" => (Some(&["m"]), &[]),
        "color" => (Some(&["c", "alpha"]), &[]),
        "resize" => (Some(&["newsize", "auto", "convexity"]), &[]),
        "hull" => (Some(&[]), &[]),
        "render" => (Some(&["convexity"]), &[]),
        "linear_extrude" => {
            (None, &["file", "layer", "height", "origin", "scale", "center", "twist", "slices", "segments", "convexity"])
        }
        "rotate_extrude" => (None, &["file", "layer", "origin", "scale", "convexity", "angle"]),
        "import" => (
            None,
            &["file", "layer", "convexity", "origin", "scale", "width", "height", "filename", "layername", "center", "dpi", "id"],
        ),
        _ => return None,
    })
}

/// True for built-ins that take child modules.
pub fn takes_children(name: &str) -> bool {
    OPERATORS.contains(&name)
}

/// OpenSCAD's `get_fragments_from_r`.
pub fn fragments(r: f64, fn_: f64, fa: f64, fs: f64) -> u32 {
    if r < GRID_FINE {
        return 3;
    }
    if fn_ > 0.0 {
        return if fn_ >= 3.0 { fn_ as u32 } else { 3 };
    }
    (360.0 / fa).min(r * 2.0 * std::f64::consts::PI / fs).max(5.0).ceil() as u32
}

const IDENTITY: Matrix = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];

fn mat3(m: [[f64; 3]; 3]) -> Matrix {
    let mut out = IDENTITY;
    for r in 0..3 {
        out[r][..3].copy_from_slice(&m[r]);
    }
    out
}

fn mul3(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] = (0..3).map(|k| a[r][k] * b[k][c]).sum();
        }
    }
    out
}

/// Up to three numbers of a vector, missing ones `fill`; `None` unless a vector of numbers.
fn vec3(v: Option<&Value>, fill: f64) -> Option<[f64; 3]> {
    let list = v?.as_list()?;
    let mut out = [fill; 3];
    for (i, e) in list.iter().take(3).enumerate() {
        out[i] = e.as_f64()?;
    }
    Some(out)
}

fn is_true(v: Option<&Value>) -> bool {
    matches!(v, Some(Value::Bool(true)))
}

/// `rotate(a)` / `rotate([x, y, z])` / `rotate(a, v)` as OpenSCAD builds it.
pub fn rotation(a: Option<&Value>, v: Option<&Value>) -> Matrix {
    match a {
        Some(Value::Vector(_)) => {
            let [x, y, z] = vec3(a, 0.0).unwrap_or([0.0; 3]);
            let (sx, cx, sy, cy, sz, cz) = (sin_deg(x), cos_deg(x), sin_deg(y), cos_deg(y), sin_deg(z), cos_deg(z));
            let rx = [[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]];
            let ry = [[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]];
            let rz = [[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]];
            mat3(mul3(rz, mul3(ry, rx)))
        }
        Some(Value::Number(angle)) => {
            let axis = vec3(v, 0.0).filter(|u| u.iter().any(|c| *c != 0.0)).unwrap_or([0.0, 0.0, 1.0]);
            let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
            let [x, y, z] = [axis[0] / n, axis[1] / n, axis[2] / n];
            let (s, c) = (sin_deg(*angle), cos_deg(*angle));
            let t = 1.0 - c;
            mat3([
                [x * x * t + c, x * y * t - z * s, x * z * t + y * s],
                [y * x * t + z * s, y * y * t + c, y * z * t - x * s],
                [z * x * t - y * s, z * y * t + x * s, z * z * t + c],
            ])
        }
        _ => IDENTITY,
    }
}

fn transform(matrix: Matrix, children: Vec<Csg>) -> Csg {
    let children: Vec<Csg> = children.into_iter().filter(|c| *c != Csg::Empty).collect();
    if children.is_empty() {
        Csg::Empty
    } else {
        Csg::Transform { matrix, children }
    }
}

fn filtered(children: Vec<Csg>) -> Vec<Csg> {
    children.into_iter().filter(|c| *c != Csg::Empty).collect()
}

fn group(children: Vec<Csg>) -> Csg {
    let mut c = filtered(children);
    match c.len() {
        0 => Csg::Empty,
        1 => c.pop().unwrap_or(Csg::Empty),
        _ => Csg::Union(c),
    }
}

/// The radius from `r`/`d` arguments (`d` wins, as in OpenSCAD's `lookup_radius`).
fn radius(ev: &mut Evaluator, a: &Args, d: &str, r: &str, r_pos: Option<usize>, loc: &Loc) -> Option<f64> {
    let rv = a.defined(r, r_pos).and_then(|v| v.as_f64());
    match a.defined(d, None).and_then(|v| v.as_f64()) {
        Some(dv) => {
            if rv.is_some() {
                ev.warn(format!("Ignoring radius variable '{r}' as diameter '{d}' is defined too."), loc);
            }
            Some(dv / 2.0)
        }
        None => rv,
    }
}

/// Vertices of 2-D geometry, for the fragment and slice counts of extrusions.
fn points_2d(c: &Csg) -> Vec<[f64; 2]> {
    match c {
        Csg::Square { size, center } => {
            let (x0, y0) = if *center { (-size[0] / 2.0, -size[1] / 2.0) } else { (0.0, 0.0) };
            vec![[x0, y0], [x0 + size[0], y0], [x0 + size[0], y0 + size[1]], [x0, y0 + size[1]]]
        }
        Csg::Circle { r, fragments } => (0..*fragments)
            .map(|i| {
                let phi = 360.0 * i as f64 / *fragments as f64;
                [r * cos_deg(phi), r * sin_deg(phi)]
            })
            .collect(),
        Csg::Polygon { points, .. } => points.clone(),
        Csg::Transform { matrix, children } => children
            .iter()
            .flat_map(points_2d)
            .map(|[x, y]| [matrix[0][0] * x + matrix[0][1] * y + matrix[0][3], matrix[1][0] * x + matrix[1][1] * y + matrix[1][3]])
            .collect(),
        Csg::Difference(children) => children.first().map(points_2d).unwrap_or_default(),
        Csg::Union(children) | Csg::Intersection(children) | Csg::Hull(children) => children.iter().flat_map(points_2d).collect(),
        Csg::Resize { size, children, .. } => {
            let pts: Vec<[f64; 2]> = children.iter().flat_map(points_2d).collect();
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for p in &pts {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let s: Vec<f64> = (0..2).map(|k| if size[k] > 0.0 && hi[k] > lo[k] { size[k] / (hi[k] - lo[k]) } else { 1.0 }).collect();
            pts.into_iter().map(|p| [p[0] * s[0], p[1] * s[1]]).collect()
        }
        _ => Vec::new(),
    }
}

fn polyhedron(a: &Args, ev: &mut Evaluator, loc: &Loc) -> Result<Csg, ScadError> {
    let bad = |message: String| ScadError::Eval { loc: loc.clone(), message };
    let pts = a.defined("points", Some(0)).ok_or_else(|| bad("polyhedron() needs points = [[x, y, z], ...]".into()))?;
    let pts = pts.as_list().ok_or_else(|| bad("polyhedron(): points must be a vector of [x, y, z]".into()))?;
    let mut points = Vec::with_capacity(pts.len());
    for (i, p) in pts.iter().enumerate() {
        points.push(p.as_vec3().ok_or_else(|| bad(format!("Unable to convert point at index {i} to a vec3 of numbers")))?);
    }
    let faces_v = match a.defined("faces", Some(1)) {
        Some(f) => f,
        None => match a.defined("triangles", None) {
            Some(t) => {
                ev.deprecated_warning("polyhedron(triangles=[]) will be removed in future releases. Use polyhedron(faces=[]) instead.", loc);
                t
            }
            None => return Err(bad("polyhedron() needs faces = [[i, j, k, ...], ...]".into())),
        },
    };
    let faces_l = faces_v.as_list().ok_or_else(|| bad("polyhedron(): faces must be a vector of index vectors".into()))?;
    let mut faces = Vec::with_capacity(faces_l.len());
    for (fi, f) in faces_l.iter().enumerate() {
        let idx = f.as_numbers().ok_or_else(|| bad(format!("polyhedron(): face {fi} is not a vector of point indices")))?;
        let mut face = Vec::with_capacity(idx.len());
        for x in idx {
            if !(x >= 0.0 && (x as usize) < points.len()) {
                return Err(bad(format!(
                    "polyhedron(): point index {x} of face {fi} is out of bounds (from 0 to {})",
                    points.len() as i64 - 1
                )));
            }
            face.push(x as usize);
        }
        faces.push(face);
    }
    Ok(Csg::Polyhedron { points, faces })
}

fn polygon(a: &Args, loc: &Loc) -> Result<Csg, ScadError> {
    let bad = |message: String| ScadError::Eval { loc: loc.clone(), message };
    let pts = a.defined("points", Some(0)).and_then(|v| v.as_list()).ok_or_else(|| bad("polygon() needs points = [[x, y], ...]".into()))?;
    let mut points = Vec::with_capacity(pts.len());
    for (i, p) in pts.iter().enumerate() {
        match p.as_numbers().as_deref() {
            Some([x, y, ..]) => points.push([*x, *y]),
            _ => return Err(bad(format!("polygon(): point {i} is not [x, y]"))),
        }
    }
    let paths = match a.defined("paths", Some(1)) {
        None => None,
        Some(v) => {
            let l = v.as_list().ok_or_else(|| bad("polygon(): paths must be a vector of index vectors".into()))?;
            let mut paths = Vec::new();
            for (pi, p) in l.iter().enumerate() {
                let idx = p.as_numbers().ok_or_else(|| bad(format!("polygon(): path {pi} is not a vector of indices")))?;
                if let Some(x) = idx.iter().find(|x| !(**x >= 0.0 && (**x as usize) < points.len())) {
                    return Err(bad(format!("polygon(): index {x} of path {pi} is out of bounds")));
                }
                paths.push(idx.into_iter().map(|x| x as usize).collect());
            }
            Some(paths)
        }
    };
    Ok(Csg::Polygon { points, paths })
}

fn import(a: &Args, loc: &Loc) -> Result<Csg, ScadError> {
    let Some(Value::String(file)) = a.defined("file", Some(0)) else {
        return Err(ScadError::Eval { loc: loc.clone(), message: "import() needs a file name: import(\"part.stl\")".into() });
    };
    let ext = std::path::Path::new(file).extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if !["stl", "off", "3mf", "obj"].contains(&ext.as_str()) {
        return Err(ScadError::Unsupported { feature: format!("import of .{ext} files"), loc: loc.clone() });
    }
    let base = loc.file.parent().map(|p| p.to_path_buf()).unwrap_or_default();
    let path = base.join(file);
    let mesh = crate::mesh::io::load(&path).map_err(|e| ScadError::Eval { loc: loc.clone(), message: format!("import failed: {e}") })?;
    Ok(Csg::Mesh(Arc::new(mesh)))
}

/// Builds built-in module `name` from its evaluated arguments and children.
pub fn build(ev: &mut Evaluator, name: &str, a: &Args, env: &Env, children: Vec<Csg>, loc: &Loc) -> Result<Csg, ScadError> {
    let (fn_, fa, fs) = ev.fragment_vars(env);
    let center = || is_true(a.get("center", None));
    Ok(match name {
        "cube" => {
            let size = match a.defined("size", Some(0)) {
                Some(Value::Number(s)) => [*s; 3],
                Some(v @ Value::Vector(_)) => match v.as_vec3() {
                    Some(s) => s,
                    None => {
                        ev.warn("Unable to convert cube(size=...) parameter to a number or a vec3 of numbers", loc);
                        [1.0; 3]
                    }
                },
                _ => [1.0; 3],
            };
            let center = is_true(a.get("center", Some(1)));
            Csg::Cube { size, center }
        }
        "sphere" => {
            let r = radius(ev, a, "d", "r", Some(0), loc).unwrap_or(1.0);
            Csg::Sphere { r, fragments: fragments(r, fn_, fa, fs) }
        }
        "circle" => {
            let r = radius(ev, a, "d", "r", Some(0), loc).unwrap_or(1.0);
            Csg::Circle { r, fragments: fragments(r, fn_, fa, fs) }
        }
        "cylinder" => {
            let h = a.defined("h", Some(0)).and_then(|v| v.as_f64()).unwrap_or(1.0);
            let r = radius(ev, a, "d", "r", None, loc);
            let r1 = radius(ev, a, "d1", "r1", Some(1), loc);
            let r2 = radius(ev, a, "d2", "r2", Some(2), loc);
            if r.is_some() && (r1.is_some() || r2.is_some()) {
                ev.warn("Cylinder parameters ambiguous", loc);
            }
            let r1v = r1.or(r).unwrap_or(1.0);
            let r2v = r2.or(r).unwrap_or(1.0);
            let center = is_true(a.get("center", Some(3)));
            Csg::Cylinder { h, r1: r1v, r2: r2v, center, fragments: fragments(r1v.max(r2v), fn_, fa, fs) }
        }
        "square" => {
            let size = match a.defined("size", Some(0)) {
                Some(Value::Number(s)) => [*s; 2],
                Some(v @ Value::Vector(_)) => match v.as_numbers().as_deref() {
                    Some([x, y]) => [*x, *y],
                    _ => {
                        ev.warn("Unable to convert square(size=...) parameter to a number or a vec2 of numbers", loc);
                        [1.0; 2]
                    }
                },
                _ => [1.0; 2],
            };
            Csg::Square { size, center: is_true(a.get("center", Some(1))) }
        }
        "polyhedron" => polyhedron(a, ev, loc)?,
        "polygon" => polygon(a, loc)?,
        "import" => import(a, loc)?,
        "translate" => {
            let v = vec3(a.get("v", Some(0)), 0.0).unwrap_or([0.0; 3]);
            let mut m = IDENTITY;
            for k in 0..3 {
                m[k][3] = v[k];
            }
            transform(m, children)
        }
        "rotate" => transform(rotation(a.get("a", Some(0)), a.get("v", Some(1))), children),
        "scale" => {
            let s = match a.get("v", Some(0)) {
                Some(Value::Number(s)) => [*s; 3],
                v => vec3(v, 1.0).unwrap_or([1.0; 3]),
            };
            let mut m = IDENTITY;
            for k in 0..3 {
                m[k][k] = s[k];
            }
            transform(m, children)
        }
        "mirror" => {
            let v = vec3(a.get("v", Some(0)), 0.0).unwrap_or([1.0, 0.0, 0.0]);
            let n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            let mut m = IDENTITY;
            if n2 > 0.0 {
                for r in 0..3 {
                    for c in 0..3 {
                        m[r][c] = if r == c { 1.0 } else { 0.0 } - 2.0 * v[r] * v[c] / n2;
                    }
                }
            }
            transform(m, children)
        }
        "multmatrix" => {
            let mut m = IDENTITY;
            if let Some(rows) = a.get("m", Some(0)).and_then(|v| v.as_list()) {
                for (r, row) in rows.iter().take(4).enumerate() {
                    if let Some(cols) = row.as_list() {
                        for (c, x) in cols.iter().take(4).enumerate() {
                            if let Some(x) = x.as_f64() {
                                m[r][c] = x;
                            }
                        }
                    }
                }
            }
            transform(m, children)
        }
        "resize" => {
            let size = match a.get("newsize", Some(0)) {
                Some(Value::Number(s)) => [*s; 3],
                v => vec3(v, 0.0).unwrap_or([0.0; 3]),
            };
            let auto = match a.get("auto", Some(1)) {
                Some(Value::Bool(b)) => [*b; 3],
                Some(Value::Vector(v)) => {
                    let mut out = [false; 3];
                    for (i, x) in v.iter().take(3).enumerate() {
                        out[i] = x.truthy();
                    }
                    out
                }
                _ => [false; 3],
            };
            let children = filtered(children);
            if children.is_empty() {
                Csg::Empty
            } else {
                Csg::Resize { size, auto, children }
            }
        }
        "color" | "render" | "group" | "union" | "highlight" => group(children),
        "difference" => {
            let mut it = children.into_iter();
            match it.next() {
                None | Some(Csg::Empty) => Csg::Empty,
                Some(first) => {
                    let rest = filtered(it.collect());
                    if rest.is_empty() {
                        first
                    } else {
                        let mut all = vec![first];
                        all.extend(rest);
                        Csg::Difference(all)
                    }
                }
            }
        }
        "intersection" => {
            let mut c = filtered(children);
            match c.len() {
                0 => Csg::Empty,
                1 => c.pop().unwrap_or(Csg::Empty),
                _ => Csg::Intersection(c),
            }
        }
        "hull" => {
            let c = filtered(children);
            if c.is_empty() {
                Csg::Empty
            } else {
                Csg::Hull(c)
            }
        }
        "linear_extrude" => {
            let height = a
                .defined("height", None)
                .or_else(|| a.positional().next().filter(|v| matches!(v, Value::Number(_))))
                .and_then(|v| v.as_f64())
                .unwrap_or(100.0);
            let twist_deg = a.defined("twist", None).and_then(|v| v.as_f64()).unwrap_or(0.0);
            let scale = match a.defined("scale", None) {
                Some(Value::Number(s)) => [*s; 2],
                Some(v @ Value::Vector(_)) => match v.as_numbers().as_deref() {
                    Some([x, y, ..]) => [*x, *y],
                    _ => [1.0; 2],
                },
                _ => [1.0; 2],
            };
            let children = filtered(children);
            let slices = match a.defined("slices", None).and_then(|v| v.as_f64()) {
                Some(s) => (s.max(1.0)) as u32,
                None if twist_deg != 0.0 => {
                    let r = children.iter().flat_map(points_2d).map(|[x, y]| (x * x + y * y).sqrt()).fold(0.0, f64::max);
                    ((fragments(r, fn_, fa, fs) as f64 * twist_deg.abs() / 360.0) as u32).max(1)
                }
                None => 1,
            };
            if children.is_empty() {
                Csg::Empty
            } else {
                Csg::LinearExtrude { height, center: center(), twist_deg, slices, scale, children }
            }
        }
        "rotate_extrude" => {
            let angle_deg = a.defined("angle", None).and_then(|v| v.as_f64()).unwrap_or(360.0);
            let children = filtered(children);
            let (mut lo, mut hi) = (0.0f64, 0.0f64);
            for [x, _] in children.iter().flat_map(points_2d) {
                lo = lo.min(x);
                hi = hi.max(x);
            }
            if children.is_empty() {
                Csg::Empty
            } else {
                Csg::RotateExtrude { angle_deg, fragments: fragments(hi - lo, fn_, fa, fs), children }
            }
        }
        other => {
            return Err(ScadError::Unsupported { feature: format!("{other}()"), loc: loc.clone() });
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fragment_rule_matches_openscad() {
        assert_eq!(fragments(0.0, 0.0, 12.0, 2.0), 3);
        assert_eq!(fragments(10.0, 0.0, 12.0, 2.0), 30);
        assert_eq!(fragments(1.0, 0.0, 12.0, 2.0), 5);
        assert_eq!(fragments(5.0, 0.0, 12.0, 2.0), 16);
        assert_eq!(fragments(5.0, 2.0, 12.0, 2.0), 3);
        assert_eq!(fragments(5.0, 7.9, 12.0, 2.0), 7);
    }

    #[test]
    fn euler_rotation_is_rz_ry_rx() {
        let m = rotation(Some(&Value::list(vec![Value::Number(90.0), Value::Number(0.0), Value::Number(90.0)])), None);
        // x -> y, y -> z, z -> x
        assert_eq!([m[0][0], m[1][0], m[2][0]], [0.0, 1.0, 0.0]);
        assert_eq!([m[0][2], m[1][2], m[2][2]], [1.0, 0.0, 0.0]);
    }
}
