//! The geometric truth of a candidate: do its parts sit where they should against the real
//! objects? A placed mechanical holder must touch the object it grips without cutting into it
//! (beyond [`GRIP_CONTACT_MM`]) and must not touch the other object; a rod must not pass
//! through either object; the final connector is checked the same way.
//!
//! An object is represented by its mesh when it has a closed one, else by its labelled shape
//! (an infinite cylinder, bar, board or half-space), so a pure shape still counts.

use crate::mesh::bvh::TriangleBvh;
use crate::mesh::check::inspect;
use crate::mesh::Mesh;
use crate::rod::Rod;
use crate::scene::{PlacedObject, Shape};
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

/// How deep (mm) a holder may press into the object it grips: faceting of round parts, scan
/// noise and the labelled dimension's tolerance.
pub const GRIP_CONTACT_MM: f64 = 1.0;
/// How deep (mm) anything may reach into an object it must not touch (rounding only).
pub const NO_CONTACT_MM: f64 = 0.05;

/// An object as a body points can be inside of.
pub enum Body<'a> {
    /// A closed mesh with its tree (robust inside/outside signs).
    Mesh(&'a Mesh, Box<TriangleBvh>),
    /// A labelled shape (infinite).
    Shape(&'a Shape),
}

impl<'a> Body<'a> {
    /// The body of a placed object: its mesh when closed, else its shape, else its (open) mesh.
    pub fn of(o: &'a PlacedObject) -> Option<Body<'a>> {
        match (&o.mesh, &o.shape) {
            (Some(m), Some(s)) if inspect(m).problems().is_some() => Some(Body::Shape(s)),
            (Some(m), _) => Some(Body::Mesh(m, Box::new(TriangleBvh::with_robust_signs(m)))),
            (None, Some(s)) => Some(Body::Shape(s)),
            (None, None) => None,
        }
    }

    /// Signed distance (mm) from `p` to the body's surface, negative inside.
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        match self {
            Body::Mesh(_, tree) => tree.signed_distance(p, f64::INFINITY).unwrap_or(f64::INFINITY),
            Body::Shape(s) => s.signed_distance(p),
        }
    }

    /// The body's own surface points (mesh vertices and triangle centres; none for a shape).
    fn surface_points(&self) -> Vec<Point3<f64>> {
        match self {
            Body::Mesh(m, _) => points_of(m),
            Body::Shape(_) => Vec::new(),
        }
    }
}

/// Vertices and triangle centres of a mesh.
fn points_of(m: &Mesh) -> Vec<Point3<f64>> {
    let mut p = m.vertices.clone();
    p.extend((0..m.triangles.len()).map(|t| m.barycentre(t)));
    p
}

/// How two bodies sit against each other.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Deepest penetration (mm) of either into the other (0 when apart or touching).
    pub depth_mm: f64,
    /// Smallest gap (mm) between the part's surface points and the body (0 when they overlap).
    pub gap_mm: f64,
}

/// How a closed `part` (a holder, a connector) sits against `body`: the deepest of the part's
/// surface points inside the body and of the body's surface points inside the part, and the
/// smallest gap from the part's points to the body.
pub fn contact(part: &Mesh, body: &Body) -> Contact {
    let pts = points_of(part);
    let (depth_in, gap) = pts
        .par_iter()
        .map(|p| {
            let d = body.signed_distance(p);
            ((-d).max(0.0), d.max(0.0))
        })
        .reduce(|| (0.0, f64::INFINITY), |a, b| (a.0.max(b.0), a.1.min(b.1)));
    let body_pts = body.surface_points();
    let depth_out = if body_pts.is_empty() {
        0.0
    } else {
        let tree = TriangleBvh::with_robust_signs(part);
        body_pts.par_iter().map(|q| tree.signed_distance(q, f64::INFINITY).map_or(0.0, |d| (-d).max(0.0))).reduce(|| 0.0, f64::max)
    };
    Contact { depth_mm: depth_in.max(depth_out), gap_mm: if depth_in > 0.0 { 0.0 } else { gap } }
}

/// A failed geometric check, for the candidate's verdict.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CheckFailure {
    /// The mesh does not carry the labelled shape where the holder sits.
    #[error("holder on '{object}': {problem}")]
    Fit {
        /// The gripped object.
        object: String,
        /// What the measurement found.
        problem: super::fit::FitError,
    },
    /// A part cuts into an object.
    #[error("{part} cuts {depth_mm:.2} mm into '{object}'")]
    Overlap {
        /// What (the holder on X, the connector, the rod).
        part: String,
        /// The object.
        object: String,
        /// How deep.
        depth_mm: f64,
    },
    /// A holder does not reach the surface it should grip.
    #[error("the holder does not touch '{object}' (gap {gap_mm:.2} mm)")]
    NoContact {
        /// The gripped object.
        object: String,
        /// The gap.
        gap_mm: f64,
    },
    /// Two holders overlap and neither may move along its surface to make room.
    #[error("{0}")]
    Placement(String),
    /// The fused connector fails against an object a shell holds.
    #[error("the fused connector fails against '{object}': {detail}")]
    ShellObject {
        /// The object.
        object: String,
        /// What failed.
        detail: String,
    },
    /// The final mesh is not printable or was not made.
    #[error("{0}")]
    Mesh(String),
}

impl CheckFailure {
    /// A short stable name of the check that failed (`fits_labelled_shape`, ...).
    pub fn check(&self) -> &'static str {
        match self {
            CheckFailure::Fit { .. } => "fits_labelled_shape",
            CheckFailure::Overlap { .. } => "clear_of_objects",
            CheckFailure::NoContact { .. } => "touches_gripped_surface",
            CheckFailure::Placement(_) => "holders_placed",
            CheckFailure::ShellObject { .. } => "clear_of_shell_objects",
            CheckFailure::Mesh(_) => "final_mesh",
        }
    }
}

/// Checks a placed holder (`part`, world mm) against the object it grips (`gripped`, which it
/// must touch and may press into by [`GRIP_CONTACT_MM`]) and the other one (`other`, which it
/// must not touch).
pub fn check_holder(part: &Mesh, gripped: (&str, &Body), other: Option<(&str, &Body)>) -> Vec<CheckFailure> {
    let mut out = Vec::new();
    let c = contact(part, gripped.1);
    if c.depth_mm > GRIP_CONTACT_MM {
        out.push(CheckFailure::Overlap { part: format!("the holder on '{}'", gripped.0), object: gripped.0.to_string(), depth_mm: c.depth_mm });
    }
    if c.gap_mm > GRIP_CONTACT_MM {
        out.push(CheckFailure::NoContact { object: gripped.0.to_string(), gap_mm: c.gap_mm });
    }
    if let Some((name, body)) = other {
        let c = contact(part, body);
        if c.depth_mm > NO_CONTACT_MM {
            out.push(CheckFailure::Overlap { part: format!("the holder on '{}'", gripped.0), object: name.to_string(), depth_mm: c.depth_mm });
        }
    }
    out
}

/// Points on a rod's surface and axis (rings of 16 every half radius), for clearance tests.
pub fn rod_points(rod: &Rod) -> Vec<Point3<f64>> {
    let (a, b) = (Point3::from(rod.from), Point3::from(rod.to));
    let Some(axis) = (b - a).try_normalize(1e-12) else { return vec![a] };
    let (u, v) = crate::geom::perpendicular_pair(&axis);
    let r = rod.radius_mm;
    let step = 0.5 * r.max(0.5);
    let mut pts = Vec::new();
    let mut t = 0.0;
    while t <= rod.length_mm {
        let c = a + axis * t;
        pts.push(c);
        pts.extend((0..16).map(|k| {
            let phi = k as f64 * std::f64::consts::TAU / 16.0;
            c + (u * phi.cos() + v * phi.sin()) * r
        }));
        t += step;
    }
    pts
}

/// The deepest point of a rod inside `body` (mm; 0 when clear).
pub fn rod_depth(rod: &Rod, body: &Body) -> f64 {
    rod_points(rod).par_iter().map(|p| (-body.signed_distance(p)).max(0.0)).reduce(|| 0.0, f64::max)
}

/// The unit direction a holder on `shape` may slide along without leaving it: the pipe or bar
/// axis, the board edge, or (on a plane) `preferred` made parallel to the plane.
pub fn slide_direction(shape: &Shape, preferred: &Vector3<f64>) -> Vector3<f64> {
    match shape {
        Shape::Cylinder { axis, .. } | Shape::RectPrism { axis, .. } => *axis,
        Shape::BoxEdge { edge, .. } => *edge,
        Shape::Plane { normal, .. } => {
            let p = preferred - normal * preferred.dot(normal);
            p.try_normalize(1e-9).unwrap_or_else(|| crate::geom::perpendicular_pair(normal).0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(min: f64, max: f64) -> Mesh {
        crate::preview::primitives::cuboid(&Point3::new(min, min, min), &Point3::new(max, max, max))
    }

    #[test]
    fn contact_measures_depth_and_gap_both_ways() {
        let body_mesh = cube(0.0, 10.0);
        let body = Body::Mesh(&body_mesh, Box::new(TriangleBvh::with_robust_signs(&body_mesh)));
        let apart = contact(&cube(12.0, 14.0), &body);
        assert_eq!(apart.depth_mm, 0.0);
        assert!((apart.gap_mm - 2.0 * 3f64.sqrt()).abs() < 1e-9, "{apart:?}");
        let into = contact(&cube(9.0, 14.0), &body);
        assert!((into.depth_mm - 1.0).abs() < 1e-9 && into.gap_mm == 0.0, "{into:?}");
        // A big part swallowing the body's corner: the body's points inside the part count.
        let swallow = contact(&cube(8.0, 30.0), &body);
        assert!(swallow.depth_mm >= 2.0 - 1e-9, "{swallow:?}");
    }

    #[test]
    fn a_rod_through_a_pipe_is_found_and_one_beside_it_is_not() {
        let pipe = Shape::Cylinder { point: Point3::origin(), axis: Vector3::z(), diameter: 20.0 };
        let body = Body::Shape(&pipe);
        let through = Rod::between(Point3::new(-30.0, 0.0, 0.0), Point3::new(30.0, 0.0, 0.0), 3.0, 0.0);
        assert!(rod_depth(&through, &body) > 9.0);
        let beside = Rod::between(Point3::new(-30.0, 20.0, 0.0), Point3::new(30.0, 20.0, 0.0), 3.0, 0.0);
        assert_eq!(rod_depth(&beside, &body), 0.0);
    }

    #[test]
    fn a_cup_slides_within_its_plane_and_a_clamp_along_its_axis() {
        let wall = Shape::Plane { point: Point3::origin(), normal: Vector3::y() };
        let d = slide_direction(&wall, &Vector3::new(1.0, 5.0, 0.0));
        assert!((d - Vector3::x()).norm() < 1e-12, "{d}");
        let bar = Shape::Cylinder { point: Point3::origin(), axis: Vector3::z(), diameter: 20.0 };
        assert_eq!(slide_direction(&bar, &Vector3::x()), Vector3::z());
    }
}
