//! Turns a [`crate::render::csg::Csg`] tree into a checked mesh on manifold3d.
//!
//! Where OpenSCAD 2021.01 defines the geometry we reproduce it point for point: sphere rings
//! (`(fragments+1)/2` rings at `phi = 180*(i+0.5)/rings`, each a `fragments`-gon starting at
//! angle 0), circles and cylinders with points at `360*i/n`, `linear_extrude` slices (top =
//! scale * rotate(-twist) of the bottom, OpenSCAD's choice of quad diagonal), `rotate_extrude`
//! rings (`floor(fragments*|angle|/360)` steps, at least 1, starting at angle 0), `resize` (scale
//! about the origin, `auto` axes take the factor of the largest requested size). Children equal
//! to [`Csg::Empty`] are dropped before an operator sees them, as OpenSCAD drops absent nodes.
//! Booleans and hulls run in manifold; the final solid is checked (status, volume > 0, a
//! printable mesh) before it is returned.

mod sweep;

use crate::manifold::{FillRule, ManifoldError, Section, Solid};
use crate::mesh::check::inspect;
use crate::mesh::Mesh;
use crate::render::csg::{Csg, Matrix};
use nalgebra::{Matrix3, Matrix4, Point3, Vector3};
use rayon::prelude::*;

/// Why a geometry tree could not become a printable mesh.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum GeometryError {
    /// A manifold operation failed while building `node`.
    #[error("{node}: {source}")]
    Manifold {
        /// The OpenSCAD node being built (`union`, `polyhedron`, ...).
        node: &'static str,
        /// What manifold reported.
        #[source]
        source: ManifoldError,
    },
    /// An operator got both 2-D and 3-D children.
    #[error("{op}() mixes 2-D and 3-D children; extrude the 2-D ones (linear_extrude/rotate_extrude) or move them out of this {op}()")]
    MixedDimensions {
        /// The operator.
        op: &'static str,
    },
    /// An extrusion got 3-D children.
    #[error("{op}() needs 2-D children (square, circle, polygon) but got a 3-D object")]
    Expected2d {
        /// The extrusion.
        op: &'static str,
    },
    /// A node's parameters make no geometry OpenSCAD could build.
    #[error("{node}: {reason}")]
    InvalidParameter {
        /// The node.
        node: &'static str,
        /// What is wrong and how to fix it.
        reason: String,
    },
    /// The whole tree is 2-D, which has no volume to print.
    #[error("the top-level object is 2-D; wrap it in linear_extrude() or rotate_extrude() to get a printable solid")]
    TopLevel2d,
    /// The whole tree produced nothing.
    #[error("the model is empty (nothing left after the booleans, or every object has zero size)")]
    EmptyResult,
    /// The final mesh failed the printability check.
    #[error("the result is not printable: {problems}")]
    NotPrintable {
        /// What [`crate::mesh::check::MeshReport::problems`] found.
        problems: String,
    },
}

/// The checked result of [`build_detailed`].
#[derive(Clone, Debug)]
pub struct Built {
    /// The watertight, outward-oriented mesh.
    pub mesh: Mesh,
    /// Enclosed volume (mm^3).
    pub volume: f64,
    /// Genus of the whole mesh as manifold reports it (`1 - euler/2`; 0 for one ball).
    pub genus: i32,
    /// Connected components.
    pub components: usize,
}

/// Builds one checked, watertight mesh from a geometry tree.
pub fn build(csg: &Csg) -> Result<Mesh, GeometryError> {
    build_detailed(csg).map(|b| b.mesh)
}

/// Like [`build`], also reporting volume, genus and component count.
pub fn build_detailed(csg: &Csg) -> Result<Built, GeometryError> {
    let solid = match eval(csg)? {
        Geom::None => return Err(GeometryError::EmptyResult),
        Geom::Flat(_) => return Err(GeometryError::TopLevel2d),
        Geom::Solid(s) => s,
    };
    if solid.is_empty() {
        return Err(GeometryError::EmptyResult);
    }
    let solid = solid.require_solid("result").map_err(|source| GeometryError::Manifold { node: "result", source })?;
    let mesh = solid.to_mesh();
    let report = inspect(&mesh);
    if let Some(problems) = report.problems() {
        return Err(GeometryError::NotPrintable { problems });
    }
    Ok(Built { mesh, volume: solid.volume(), genus: solid.genus(), components: report.components })
}

/// An evaluated node.
enum Geom {
    /// No node at all (dropped by operators).
    None,
    /// A 3-D solid (possibly empty).
    Solid(Solid),
    /// A 2-D region (possibly empty).
    Flat(Section),
}

fn mf(node: &'static str) -> impl Fn(ManifoldError) -> GeometryError {
    move |source| GeometryError::Manifold { node, source }
}

fn invalid(node: &'static str, reason: String) -> GeometryError {
    GeometryError::InvalidParameter { node, reason }
}

fn finite(node: &'static str, what: &str, v: &[f64]) -> Result<(), GeometryError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(invalid(node, format!("{what} {v:?} must be finite numbers")))
    }
}

/// Children evaluated (in parallel), absent ones dropped, all of one dimension.
enum Kids {
    None,
    Solids(Vec<Solid>),
    Flats(Vec<Section>),
}

fn eval_children(children: &[Csg], op: &'static str) -> Result<Kids, GeometryError> {
    let geoms: Vec<Geom> = if children.len() > 1 {
        children.par_iter().map(eval).collect::<Result<_, _>>()?
    } else {
        children.iter().map(eval).collect::<Result<_, _>>()?
    };
    let mut solids = Vec::new();
    let mut flats = Vec::new();
    for g in geoms {
        match g {
            Geom::None => {}
            Geom::Solid(s) => solids.push(s),
            Geom::Flat(f) => flats.push(f),
        }
    }
    match (solids.is_empty(), flats.is_empty()) {
        (true, true) => Ok(Kids::None),
        (false, true) => Ok(Kids::Solids(solids)),
        (true, false) => Ok(Kids::Flats(flats)),
        (false, false) => Err(GeometryError::MixedDimensions { op }),
    }
}

fn union_children(children: &[Csg], op: &'static str) -> Result<Geom, GeometryError> {
    Ok(match eval_children(children, op)? {
        Kids::None => Geom::None,
        Kids::Solids(s) => Geom::Solid(Solid::union_all(&s).map_err(mf(op))?),
        Kids::Flats(f) => Geom::Flat(Section::batch(&f, crate::manifold::BoolOp::Union)),
    })
}

fn eval(csg: &Csg) -> Result<Geom, GeometryError> {
    use crate::manifold::BoolOp;
    match csg {
        Csg::Empty => Ok(Geom::None),
        Csg::Cube { size, center } => {
            finite("cube", "size", size)?;
            if size.iter().any(|&s| s <= 0.0) {
                return Ok(Geom::Solid(Solid::empty()));
            }
            Ok(Geom::Solid(Solid::cube(*size, *center).map_err(mf("cube"))?))
        }
        Csg::Sphere { r, fragments } => sphere(*r, *fragments).map(Geom::Solid),
        Csg::Cylinder { h, r1, r2, center, fragments } => {
            finite("cylinder", "h, r1, r2", &[*h, *r1, *r2])?;
            if *h <= 0.0 || (*r1 <= 0.0 && *r2 <= 0.0) {
                return Ok(Geom::Solid(Solid::empty()));
            }
            let n = check_fragments("cylinder", *fragments)?;
            let s = Solid::cylinder(*h, r1.max(0.0), r2.max(0.0), n, *center).map_err(mf("cylinder"))?;
            Ok(Geom::Solid(s))
        }
        Csg::Polyhedron { points, faces } => polyhedron(points, faces).map(Geom::Solid),
        Csg::Square { size, center } => {
            finite("square", "size", size)?;
            if size.iter().any(|&s| s <= 0.0) {
                return Ok(Geom::Flat(Section::empty()));
            }
            Ok(Geom::Flat(Section::square(*size, *center).map_err(mf("square"))?))
        }
        Csg::Circle { r, fragments } => {
            finite("circle", "r", &[*r])?;
            if *r <= 0.0 {
                return Ok(Geom::Flat(Section::empty()));
            }
            let n = check_fragments("circle", *fragments)?;
            Ok(Geom::Flat(Section::from_polygons(&[circle_points(*r, n)], FillRule::NonZero).map_err(mf("circle"))?))
        }
        Csg::Polygon { points, paths } => polygon(points, paths.as_deref()).map(Geom::Flat),
        Csg::Transform { matrix, children } => transform(matrix, children),
        Csg::Resize { size, auto, children } => resize(size, auto, children),
        Csg::Union(children) => union_children(children, "union"),
        Csg::Difference(children) => combine(children, "difference", BoolOp::Difference),
        Csg::Intersection(children) => combine(children, "intersection", BoolOp::Intersection),
        Csg::Hull(children) => Ok(match eval_children(children, "hull")? {
            Kids::None => Geom::None,
            Kids::Solids(s) => Geom::Solid(Solid::hull_all(&s).map_err(mf("hull"))?),
            Kids::Flats(f) => Geom::Flat(Section::hull_all(&f)),
        }),
        Csg::LinearExtrude { height, center, twist_deg, slices, scale, children } => {
            finite("linear_extrude", "height, twist, scale", &[*height, *twist_deg, scale[0], scale[1]])?;
            let Some(profile) = flat_children(children, "linear_extrude")? else { return Ok(Geom::None) };
            if *height <= 0.0 || profile.is_empty() {
                return Ok(Geom::Solid(Solid::empty()));
            }
            let p = sweep::LinearParams { height: *height, center: *center, twist_deg: *twist_deg, slices: *slices, scale: *scale };
            sweep::linear_extrude(&profile, &p).map(Geom::Solid)
        }
        Csg::RotateExtrude { angle_deg, fragments, children } => {
            finite("rotate_extrude", "angle", &[*angle_deg])?;
            let Some(profile) = flat_children(children, "rotate_extrude")? else { return Ok(Geom::None) };
            if profile.is_empty() || *angle_deg == 0.0 {
                return Ok(Geom::Solid(Solid::empty()));
            }
            let n = check_fragments("rotate_extrude", *fragments)?;
            sweep::rotate_extrude(&profile, *angle_deg, n).map(Geom::Solid)
        }
        Csg::Mesh(mesh) => Ok(Geom::Solid(Solid::from_mesh(mesh).map_err(mf("import"))?)),
    }
}

fn check_fragments(node: &'static str, n: u32) -> Result<u32, GeometryError> {
    if n < 3 {
        return Err(invalid(node, format!("{n} fragments; OpenSCAD uses at least 3 (check $fn/$fa/$fs)")));
    }
    if n > 100_000 {
        return Err(invalid(node, format!("{n} fragments is too many; use $fn <= 100000")));
    }
    Ok(n)
}

/// `sin` of degrees, exact at multiples of 90 like OpenSCAD's `sin_degrees`.
pub(crate) fn sind(deg: f64) -> f64 {
    let r = deg.rem_euclid(360.0);
    if r == 0.0 || r == 180.0 {
        0.0
    } else if r == 90.0 {
        1.0
    } else if r == 270.0 {
        -1.0
    } else {
        r.to_radians().sin()
    }
}

/// `cos` of degrees, exact at multiples of 90 like OpenSCAD's `cos_degrees`.
pub(crate) fn cosd(deg: f64) -> f64 {
    sind(deg + 90.0)
}

/// OpenSCAD's circle: `n` points at `360*i/n` degrees.
fn circle_points(r: f64, n: u32) -> Vec<[f64; 2]> {
    (0..n)
        .map(|i| {
            let a = 360.0 * i as f64 / n as f64;
            [r * cosd(a), r * sind(a)]
        })
        .collect()
}

fn sphere(r: f64, fragments: u32) -> Result<Solid, GeometryError> {
    finite("sphere", "r", &[r])?;
    if r <= 0.0 {
        return Ok(Solid::empty());
    }
    let n = check_fragments("sphere", fragments)?;
    let rings = n.div_ceil(2);
    let mut pts = Vec::with_capacity((rings * n) as usize);
    for i in 0..rings {
        let phi = 180.0 * (i as f64 + 0.5) / rings as f64;
        let (rr, z) = (r * sind(phi), r * cosd(phi));
        for p in circle_points(rr, n) {
            pts.push(Point3::new(p[0], p[1], z));
        }
    }
    // Every OpenSCAD sphere face (ring quads, polar caps) lies on its convex hull.
    Solid::hull_points(&pts).map_err(mf("sphere"))?.require_solid("sphere").map_err(mf("sphere"))
}

fn polygon(points: &[[f64; 2]], paths: Option<&[Vec<usize>]>) -> Result<Section, GeometryError> {
    finite("polygon", "points", &points.iter().flatten().copied().collect::<Vec<_>>())?;
    let outlines: Vec<Vec<[f64; 2]>> = match paths {
        None => vec![points.to_vec()],
        Some(paths) => paths
            .iter()
            .map(|path| {
                path.iter()
                    .map(|&i| {
                        points.get(i).copied().ok_or_else(|| {
                            invalid("polygon", format!("path index {i} is out of range: there are {} points", points.len()))
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()
            })
            .collect::<Result<_, _>>()?,
    };
    let outlines: Vec<_> = outlines.into_iter().filter(|o| o.len() >= 3).collect();
    if outlines.is_empty() {
        return Ok(Section::empty());
    }
    Section::from_polygons(&outlines, FillRule::EvenOdd).map_err(mf("polygon"))
}

fn polyhedron(points: &[[f64; 3]], faces: &[Vec<usize>]) -> Result<Solid, GeometryError> {
    const NODE: &str = "polyhedron";
    finite(NODE, "points", &points.iter().flatten().copied().collect::<Vec<_>>())?;
    let vertices: Vec<Point3<f64>> = points.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect();
    let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(faces.len() * 2);
    for (fi, face) in faces.iter().enumerate() {
        if let Some(&i) = face.iter().find(|&&i| i >= points.len()) {
            return Err(invalid(NODE, format!("face {fi} uses point index {i} but there are {} points", points.len())));
        }
        if face.len() < 3 {
            return Err(invalid(NODE, format!("face {fi} has {} points; a face needs at least 3", face.len())));
        }
        // OpenSCAD faces are clockwise seen from outside: reverse them.
        let rev: Vec<usize> = face.iter().rev().copied().collect();
        if rev.len() == 3 {
            triangles.push([rev[0] as u32, rev[1] as u32, rev[2] as u32]);
            continue;
        }
        for t in triangulate_face(&vertices, &rev).map_err(mf(NODE))? {
            triangles.push([rev[t[0]] as u32, rev[t[1]] as u32, rev[t[2]] as u32]);
        }
    }
    let mut mesh = Mesh::new(vertices, triangles);
    if mesh.volume() < 0.0 {
        // Faces given counter-clockwise (a common mistake OpenSCAD's CGAL tolerates): flip.
        mesh.flip();
    }
    let s = Solid::from_mesh(&mesh).map_err(|e| match e {
        ManifoldError::Status { .. } => invalid(
            NODE,
            format!("{e}; the faces must close the surface, each edge shared by exactly two faces in opposite directions"),
        ),
        other => GeometryError::Manifold { node: NODE, source: other },
    })?;
    s.require_solid(NODE).map_err(mf(NODE))
}

/// Triangulates one (counter-clockwise, possibly non-convex) polygon face of a polyhedron by
/// projecting it on the plane of its Newell normal.
fn triangulate_face(vertices: &[Point3<f64>], face: &[usize]) -> Result<Vec<[usize; 3]>, ManifoldError> {
    let mut n = Vector3::zeros();
    for k in 0..face.len() {
        let (a, b) = (vertices[face[k]], vertices[face[(k + 1) % face.len()]]);
        n += Vector3::new((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
    }
    let fan = || (1..face.len() - 1).map(|k| [0, k, k + 1]).collect::<Vec<_>>();
    let len = n.norm();
    if !(len > 0.0) {
        return Ok(fan());
    }
    let n = n / len;
    let (u, v) = crate::geom::perpendicular_pair(&n);
    let proj: Vec<[f64; 2]> = face.iter().map(|&i| [vertices[i].coords.dot(&u), vertices[i].coords.dot(&v)]).collect();
    let tris = crate::manifold::triangulate(&[proj], -1.0)?;
    Ok(if tris.len() == face.len() - 2 { tris } else { fan() })
}

fn flat_children(children: &[Csg], op: &'static str) -> Result<Option<Section>, GeometryError> {
    match eval_children(children, op)? {
        Kids::None => Ok(None),
        Kids::Solids(_) => Err(GeometryError::Expected2d { op }),
        Kids::Flats(f) => Ok(Some(Section::batch(&f, crate::manifold::BoolOp::Union))),
    }
}

fn combine(children: &[Csg], op: &'static str, kind: crate::manifold::BoolOp) -> Result<Geom, GeometryError> {
    Ok(match eval_children(children, op)? {
        Kids::None => Geom::None,
        Kids::Solids(s) => Geom::Solid(Solid::batch(&s, kind).map_err(mf(op))?),
        Kids::Flats(f) => Geom::Flat(Section::batch(&f, kind)),
    })
}

fn matrix4(m: &Matrix) -> Matrix4<f64> {
    Matrix4::from_fn(|r, c| m[r][c])
}

fn transform(m: &Matrix, children: &[Csg]) -> Result<Geom, GeometryError> {
    const NODE: &str = "multmatrix";
    finite(NODE, "matrix", &m.iter().flatten().copied().collect::<Vec<_>>())?;
    Ok(match union_children(children, NODE)? {
        Geom::None => Geom::None,
        Geom::Solid(s) if s.is_empty() => Geom::Solid(s),
        Geom::Solid(s) => {
            let m4 = matrix4(m);
            if m4.fixed_view::<3, 3>(0, 0).determinant().abs() < 1e-12 {
                return Err(invalid(NODE, "the matrix has a zero scale and would flatten a 3-D object; scale by a non-zero factor".into()));
            }
            Geom::Solid(s.transform(&m4).map_err(mf(NODE))?)
        }
        Geom::Flat(f) => {
            // 2-D children take the xy part (OpenSCAD drops z rows/columns).
            let m3 = Matrix3::new(m[0][0], m[0][1], m[0][3], m[1][0], m[1][1], m[1][3], 0.0, 0.0, 1.0);
            Geom::Flat(f.transform(&m3).map_err(mf(NODE))?)
        }
    })
}

fn resize(size: &[f64; 3], auto: &[bool; 3], children: &[Csg]) -> Result<Geom, GeometryError> {
    const NODE: &str = "resize";
    finite(NODE, "newsize", size)?;
    let g = union_children(children, NODE)?;
    let (dims, extent): (usize, [f64; 3]) = match &g {
        Geom::None => return Ok(Geom::None),
        Geom::Solid(s) if s.is_empty() => return Ok(g),
        Geom::Flat(f) if f.is_empty() => return Ok(g),
        Geom::Solid(s) => {
            let e = s.bounds().size();
            (3, [e.x, e.y, e.z])
        }
        Geom::Flat(f) => {
            let (lo, hi) = f.bounds().unwrap_or(([0.0; 2], [0.0; 2]));
            (2, [hi[0] - lo[0], hi[1] - lo[1], 0.0])
        }
    };
    let mut scale = [1.0; 3];
    let mut largest = 0;
    for i in 0..dims {
        if size[i] > 0.0 {
            if extent[i] <= 0.0 {
                return Err(invalid(NODE, "resizing a flat object along its normal is not possible (OpenSCAD does not either)".into()));
            }
            scale[i] = size[i] / extent[i];
            if size[i] > size[largest] {
                largest = i;
            }
        }
    }
    let autoscale = if size[largest] > 0.0 { size[largest] / extent[largest] } else { 1.0 };
    for i in 0..dims {
        if auto[i] && size[i] <= 0.0 {
            scale[i] = autoscale;
        }
    }
    Ok(match g {
        Geom::Solid(s) => Geom::Solid(s.scale(scale).map_err(mf(NODE))?),
        Geom::Flat(f) => {
            let m3 = Matrix3::new(scale[0], 0.0, 0.0, 0.0, scale[1], 0.0, 0.0, 0.0, 1.0);
            Geom::Flat(f.transform(&m3).map_err(mf(NODE))?)
        }
        Geom::None => Geom::None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn tr(v: [f64; 3], children: Vec<Csg>) -> Csg {
        let mut m = [[0.0; 4]; 4];
        for i in 0..4 {
            m[i][i] = 1.0;
        }
        for i in 0..3 {
            m[i][3] = v[i];
        }
        Csg::Transform { matrix: m, children }
    }

    #[test]
    fn the_sphere_has_openscads_rings() {
        let b = build_detailed(&Csg::Sphere { r: 10.0, fragments: 6 }).unwrap();
        // 3 rings of 6 points at phi = 30, 90, 150 degrees.
        assert_eq!(b.mesh.vertices.len(), 18);
        let zs: Vec<f64> = b.mesh.vertices.iter().map(|p| p.z).collect();
        let top = zs.iter().cloned().fold(f64::MIN, f64::max);
        assert!((top - 10.0 * (PI / 6.0).cos()).abs() < 1e-9);
        assert!(b.mesh.vertices.iter().any(|p| (p.x - 10.0).abs() < 1e-9 && p.y.abs() < 1e-12 && p.z.abs() < 1e-12));
        assert_eq!(b.genus, 0);
    }

    #[test]
    fn a_difference_drops_absent_children_and_mixing_dimensions_fails() {
        let d = Csg::Difference(vec![Csg::Empty, Csg::Cube { size: [3.0; 3], center: false }]);
        assert!((build_detailed(&d).unwrap().volume - 27.0).abs() < 1e-9);
        let mixed = Csg::Union(vec![Csg::Cube { size: [1.0; 3], center: false }, Csg::Square { size: [1.0; 2], center: false }]);
        assert_eq!(build(&mixed).unwrap_err(), GeometryError::MixedDimensions { op: "union" });
        assert_eq!(build(&Csg::Circle { r: 1.0, fragments: 8 }).unwrap_err(), GeometryError::TopLevel2d);
        let gone = Csg::Difference(vec![Csg::Cube { size: [1.0; 3], center: false }, Csg::Cube { size: [2.0; 3], center: false }]);
        assert_eq!(build(&gone).unwrap_err(), GeometryError::EmptyResult);
    }

    #[test]
    fn a_quad_faced_clockwise_polyhedron_becomes_an_outward_cube() {
        let points = vec![
            [0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, 0.0], [0.0, 2.0, 0.0],
            [0.0, 0.0, 2.0], [2.0, 0.0, 2.0], [2.0, 2.0, 2.0], [0.0, 2.0, 2.0],
        ];
        // OpenSCAD's cube example faces (clockwise from outside).
        let faces = vec![vec![0, 1, 2, 3], vec![4, 5, 1, 0], vec![7, 6, 5, 4], vec![5, 6, 2, 1], vec![6, 7, 3, 2], vec![7, 4, 0, 3]];
        let b = build_detailed(&Csg::Polyhedron { points: points.clone(), faces }).unwrap();
        assert!((b.volume - 8.0).abs() < 1e-9);
        let bad = Csg::Polyhedron { points, faces: vec![vec![0, 1, 9]] };
        assert!(matches!(build(&bad), Err(GeometryError::InvalidParameter { node: "polyhedron", .. })));
    }

    #[test]
    fn resize_scales_about_the_origin_with_auto_axes() {
        let c = Csg::Resize {
            size: [10.0, 0.0, 0.0],
            auto: [false, true, false],
            children: vec![tr([1.0, 1.0, 1.0], vec![Csg::Cube { size: [2.0, 4.0, 8.0], center: false }])],
        };
        let bb = build(&c).unwrap().bbox();
        assert_eq!((bb.min, bb.max), (Point3::new(5.0, 5.0, 1.0), Point3::new(15.0, 25.0, 9.0)));
    }

    #[test]
    fn a_polygon_with_a_hole_extrudes_to_a_tube() {
        let points = vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [2.0, 2.0], [8.0, 2.0], [8.0, 8.0], [2.0, 8.0]];
        let poly = Csg::Polygon { points, paths: Some(vec![vec![0, 1, 2, 3], vec![4, 5, 6, 7]]) };
        let e = Csg::LinearExtrude { height: 5.0, center: true, twist_deg: 0.0, slices: 1, scale: [1.0, 1.0], children: vec![poly] };
        let b = build_detailed(&e).unwrap();
        assert!((b.volume - 64.0 * 5.0).abs() < 1e-9);
        assert_eq!(b.genus, 1);
        assert!((b.mesh.bbox().min.z + 2.5).abs() < 1e-12);
    }

    #[test]
    fn rotate_extrude_makes_polygonal_rings_full_and_partial() {
        let profile = || vec![tr([5.0, 0.0, 0.0], vec![Csg::Square { size: [1.0, 2.0], center: false }])];
        let full = Csg::RotateExtrude { angle_deg: 360.0, fragments: 4, children: profile() };
        // n/2 * sin(360/n) * (R^2 - r^2) * h with n = 4, R = 6, r = 5, h = 2.
        assert!((build_detailed(&full).unwrap().volume - 44.0).abs() < 1e-9);
        assert_eq!(build_detailed(&full).unwrap().genus, 1);
        let part = Csg::RotateExtrude { angle_deg: 90.0, fragments: 8, children: profile() };
        let expected = 2.0 * 0.5 * (PI / 4.0).sin() * 11.0 * 2.0;
        let b = build_detailed(&part).unwrap();
        assert!((b.volume - expected).abs() < 1e-9, "{} vs {expected}", b.volume);
        let bb = b.mesh.bbox();
        assert!(bb.min.x.abs() < 1e-12 && bb.min.y.abs() < 1e-12 && (bb.max.y - 6.0).abs() < 1e-12);
        let neg = Csg::RotateExtrude { angle_deg: -90.0, fragments: 8, children: profile() };
        assert!((build_detailed(&neg).unwrap().volume - expected).abs() < 1e-9);
        let crossing = Csg::RotateExtrude { angle_deg: 360.0, fragments: 8, children: vec![Csg::Square { size: [2.0, 2.0], center: true }] };
        assert!(matches!(build(&crossing), Err(GeometryError::InvalidParameter { node: "rotate_extrude", .. })));
    }

    #[test]
    fn a_twisted_extrude_turns_clockwise_like_openscad() {
        let e = Csg::LinearExtrude {
            height: 10.0,
            center: false,
            twist_deg: 90.0,
            slices: 1,
            scale: [1.0, 1.0],
            children: vec![Csg::Square { size: [4.0, 1.0], center: false }],
        };
        let m = build(&e).unwrap();
        // The top copy of (4, 0) lands on (0, -4).
        assert!(m.vertices.iter().any(|p| p.x.abs() < 1e-9 && (p.y + 4.0).abs() < 1e-9 && (p.z - 10.0).abs() < 1e-9));
        let cone = Csg::LinearExtrude {
            height: 10.0,
            center: false,
            twist_deg: 0.0,
            slices: 3,
            scale: [0.0, 0.0],
            children: vec![Csg::Square { size: [4.0, 1.0], center: false }],
        };
        let b = build_detailed(&cone).unwrap();
        assert!((b.volume - 4.0 * 10.0 / 3.0).abs() < 1e-9);
    }
}
