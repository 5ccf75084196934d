//! The geometry tree: what evaluating OpenSCAD source produces and what the geometry backend
//! turns into a mesh. It is the contract between [`crate::render::lang`] (language) and
//! [`crate::render::geometry`] (manifold3d).
//!
//! Conventions: lengths in mm; angles in degrees; `fragments` already computed with OpenSCAD's
//! fragment rule from `$fn/$fa/$fs`; a node with several children unions them implicitly;
//! `Polyhedron` faces keep OpenSCAD's winding (clockwise seen from outside).

use crate::mesh::Mesh;
use std::sync::Arc;

/// A 4x4 homogeneous transform, row-major (`m[row][col]`), as OpenSCAD's `multmatrix`.
pub type Matrix = [[f64; 4]; 4];

/// One node of an evaluated geometry tree.
#[derive(Clone, Debug, PartialEq)]
pub enum Csg {
    /// Nothing (e.g. an `if` whose branch was not taken).
    Empty,
    /// `cube(size, center)`.
    Cube {
        /// Edge lengths.
        size: [f64; 3],
        /// Centred on the origin instead of touching it with its min corner.
        center: bool,
    },
    /// `sphere(r)` with OpenSCAD's ring layout.
    Sphere {
        /// Radius.
        r: f64,
        /// Fragments around the equator.
        fragments: u32,
    },
    /// `cylinder(h, r1, r2, center)`.
    Cylinder {
        /// Height.
        h: f64,
        /// Bottom radius.
        r1: f64,
        /// Top radius.
        r2: f64,
        /// Centred on z = 0.
        center: bool,
        /// Fragments around.
        fragments: u32,
    },
    /// `polyhedron(points, faces)`; faces clockwise seen from outside (OpenSCAD's rule).
    Polyhedron {
        /// Vertex positions.
        points: Vec<[f64; 3]>,
        /// Polygons as indices into `points`.
        faces: Vec<Vec<usize>>,
    },
    /// `square(size, center)` (2-D).
    Square {
        /// Side lengths.
        size: [f64; 2],
        /// Centred on the origin.
        center: bool,
    },
    /// `circle(r)` (2-D).
    Circle {
        /// Radius.
        r: f64,
        /// Fragments around.
        fragments: u32,
    },
    /// `polygon(points, paths)` (2-D); `paths = None` means one outline through all points.
    Polygon {
        /// Vertex positions.
        points: Vec<[f64; 2]>,
        /// Outlines (the first outer, the rest holes, by even-odd rule).
        paths: Option<Vec<Vec<usize>>>,
    },
    /// `multmatrix` and everything that reduces to it (translate, rotate, scale, mirror).
    Transform {
        /// The transform.
        matrix: Matrix,
        /// Children (unioned).
        children: Vec<Csg>,
    },
    /// `resize(newsize, auto)`: scales children so their bounding box gets these sizes.
    Resize {
        /// Target sizes (0 = keep, unless `auto`).
        size: [f64; 3],
        /// Per axis: scale a zero-size axis proportionally.
        auto: [bool; 3],
        /// Children (unioned).
        children: Vec<Csg>,
    },
    /// `union()` (also the implicit union of a module's children).
    Union(Vec<Csg>),
    /// `difference()`: the first child minus the others.
    Difference(Vec<Csg>),
    /// `intersection()`.
    Intersection(Vec<Csg>),
    /// `hull()`.
    Hull(Vec<Csg>),
    /// `linear_extrude(height, center, twist, slices, scale)` of 2-D children.
    LinearExtrude {
        /// Height.
        height: f64,
        /// Centred on z = 0.
        center: bool,
        /// Twist in degrees over the height.
        twist_deg: f64,
        /// Number of slices (>= 1).
        slices: u32,
        /// Top scale factors.
        scale: [f64; 2],
        /// 2-D children (unioned).
        children: Vec<Csg>,
    },
    /// `rotate_extrude(angle)` of 2-D children (x >= 0 half-plane) about the z axis.
    RotateExtrude {
        /// Sweep angle in degrees (360 = full).
        angle_deg: f64,
        /// Fragments for the full circle.
        fragments: u32,
        /// 2-D children (unioned).
        children: Vec<Csg>,
    },
    /// An imported or embedded mesh (already loaded, in mm, outward counter-clockwise winding).
    Mesh(Arc<Mesh>),
}

impl Csg {
    /// True for nodes that are 2-D (square, circle, polygon, or operators over 2-D children).
    pub fn is_2d(&self) -> bool {
        match self {
            Csg::Square { .. } | Csg::Circle { .. } | Csg::Polygon { .. } => true,
            Csg::Transform { children, .. }
            | Csg::Resize { children, .. }
            | Csg::Union(children)
            | Csg::Difference(children)
            | Csg::Intersection(children)
            | Csg::Hull(children) => children.iter().find(|c| **c != Csg::Empty).is_some_and(|c| c.is_2d()),
            _ => false,
        }
    }
}
