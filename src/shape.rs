//! Standard shapes in the world frame (mm) with orthonormal frames: what a mechanical holder
//! grips. Labelled in a job (`src/job.rs`, placed by `src/scene.rs`) or found on a mesh
//! (`src/detect/`); both use this one type.

use crate::mesh::Mesh;
use nalgebra::{Point3, Vector3};

/// A labelled attachment shape in world mm with an orthonormal frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Round pipe: axis through `point` along unit `axis`.
    Cylinder {
        /// Point on the axis.
        point: Point3<f64>,
        /// Unit axis.
        axis: Vector3<f64>,
        /// Diameter (mm).
        diameter: f64,
    },
    /// Rectangular bar.
    RectPrism {
        /// Centre of the cross-section.
        point: Point3<f64>,
        /// Unit axis.
        axis: Vector3<f64>,
        /// Unit width direction (orthogonal to axis).
        width_dir: Vector3<f64>,
        /// Size along `width_dir` (mm).
        width: f64,
        /// Size along `axis x width_dir` (mm).
        height: f64,
    },
    /// Board edge.
    BoxEdge {
        /// Point on the edge, mid-thickness.
        point: Point3<f64>,
        /// Unit edge direction.
        edge: Vector3<f64>,
        /// Unit direction out of the board (orthogonal to edge).
        outward: Vector3<f64>,
        /// Unit board normal (edge x outward, sign kept as given).
        up: Vector3<f64>,
        /// Thickness (mm).
        thickness: f64,
    },
    /// Flat surface.
    Plane {
        /// Point on it.
        point: Point3<f64>,
        /// Unit outward normal.
        normal: Vector3<f64>,
    },
}

impl Shape {
    /// The job-file type name.
    pub fn type_name(&self) -> &'static str {
        match self {
            Shape::Cylinder { .. } => "cylinder",
            Shape::RectPrism { .. } => "rect_prism",
            Shape::BoxEdge { .. } => "box_edge",
            Shape::Plane { .. } => "plane",
        }
    }

    /// The reference point of the shape.
    pub fn point(&self) -> Point3<f64> {
        match self {
            Shape::Cylinder { point, .. }
            | Shape::RectPrism { point, .. }
            | Shape::BoxEdge { point, .. }
            | Shape::Plane { point, .. } => *point,
        }
    }

    /// Signed distance from `p` to the shape's solid (negative inside). Cylinders and prisms are
    /// infinitely long, an edge is a half-infinite slab, a plane bounds a half-space behind it.
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        match self {
            Shape::Cylinder { point, axis, diameter } => {
                let d = p - point;
                (d - axis * d.dot(axis)).norm() - diameter / 2.0
            }
            Shape::RectPrism { point, axis, width_dir, width, height } => {
                let d = p - point;
                let hdir = axis.cross(width_dir);
                box2_sd(d.dot(width_dir), d.dot(&hdir), width / 2.0, height / 2.0)
            }
            Shape::BoxEdge { point, outward, up, thickness, .. } => {
                let d = p - point;
                // Slab |up.d| <= t/2, extending towards -outward.
                let across = d.dot(up).abs() - thickness / 2.0;
                let along = d.dot(outward);
                if along <= 0.0 {
                    across
                } else if across <= 0.0 {
                    along
                } else {
                    (along * along + across * across).sqrt()
                }
            }
            Shape::Plane { point, normal } => (p - point).dot(normal),
        }
    }

    /// A finite mesh standing for the shape (for previews, intersection tests and fused
    /// objects): `extent_mm` long along an axis, or square for a plane/edge.
    pub fn proxy_mesh(&self, extent_mm: f64, fragments: u32) -> Mesh {
        let n = fragments.max(8) as usize;
        match self {
            Shape::Cylinder { point, axis, diameter } => {
                let (u, v) = perpendicular_pair(axis);
                prism_mesh(point, axis, extent_mm, &(0..n)
                    .map(|i| {
                        let a = std::f64::consts::TAU * i as f64 / n as f64;
                        u * (diameter / 2.0 * a.cos()) + v * (diameter / 2.0 * a.sin())
                    })
                    .collect::<Vec<_>>())
            }
            Shape::RectPrism { point, axis, width_dir, width, height } => {
                let h = axis.cross(width_dir);
                let (a, b) = (width_dir * (width / 2.0), h * (height / 2.0));
                prism_mesh(point, axis, extent_mm, &[-a - b, a - b, a + b, -a + b])
            }
            Shape::BoxEdge { point, edge, outward, up, thickness } => {
                let centre = point - outward * (extent_mm / 2.0);
                let (a, b) = (outward * (extent_mm / 2.0), up * (thickness / 2.0));
                let mut m = prism_mesh(&centre, edge, extent_mm, &[-a - b, a - b, a + b, -a + b]);
                if edge.dot(&outward.cross(up)) < 0.0 {
                    m.flip();
                }
                m
            }
            Shape::Plane { point, normal } => {
                let (u, v) = perpendicular_pair(normal);
                let t = (extent_mm * 0.02).max(1.0);
                let centre = point - normal * (t / 2.0);
                let (a, b) = (u * (extent_mm / 2.0), v * (extent_mm / 2.0));
                prism_mesh(&centre, normal, t, &[-a - b, a - b, a + b, -a + b])
            }
        }
    }
}

fn box2_sd(x: f64, y: f64, hx: f64, hy: f64) -> f64 {
    let (dx, dy) = (x.abs() - hx, y.abs() - hy);
    let outside = (dx.max(0.0).powi(2) + dy.max(0.0).powi(2)).sqrt();
    outside + dx.max(dy).min(0.0)
}

/// Two unit vectors completing `axis` to a right-handed orthonormal frame (u, v, axis).
pub fn perpendicular_pair(axis: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = axis.normalize();
    let helper = if a.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let u = (helper - a * helper.dot(&a)).normalize();
    let v = a.cross(&u);
    (u, v)
}

/// A closed prism: the CCW (seen from +axis) outline `ring` swept along `axis` by `length`,
/// centred on `centre`.
fn prism_mesh(centre: &Point3<f64>, axis: &Vector3<f64>, length: f64, ring: &[Vector3<f64>]) -> Mesh {
    let n = ring.len() as u32;
    let a = axis.normalize() * (length / 2.0);
    let mut m = Mesh::default();
    for r in ring {
        m.vertices.push(centre + r - a);
    }
    for r in ring {
        m.vertices.push(centre + r + a);
    }
    let (bot_c, top_c) = (2 * n, 2 * n + 1);
    m.vertices.push(centre - a);
    m.vertices.push(centre + a);
    for i in 0..n {
        let j = (i + 1) % n;
        m.triangles.push([i, j, n + j]);
        m.triangles.push([i, n + j, n + i]);
        m.triangles.push([bot_c, j, i]);
        m.triangles.push([top_c, n + i, n + j]);
    }
    // Orientation depends on the ring's handedness about the axis: make the volume positive.
    if m.volume() < 0.0 {
        m.flip();
    }
    m
}
