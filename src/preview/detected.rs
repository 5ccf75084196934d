//! Detected standard shapes drawn over their mesh: each as a translucent primitive over its
//! extent, a little proud of the surface so it shows, labelled with its id, type and size (the
//! same label as `autoconnect detect` prints).
//!
//! Cylinders and prisms span their really-cylindrical (prismatic) length; a box edge is a slab
//! of the board's thickness, as long as the edge and as deep as its faces; a plane is the
//! largest free disc on it (where a suction cup fits).

use super::primitives::cylinder;
use super::scene::Item;
use crate::detect::{describe, DetectedShape, Detection, Extent};
use crate::mesh::Mesh;
use crate::scene::Shape;

/// Opacity of detected shapes.
pub const DETECTED_ALPHA: f32 = 0.4;
/// How far a drawn shape stands off the surface: this much, or 2% of its size (mm).
const PROUD_MM: f64 = 0.4;

/// The mesh standing for one detected shape (world mm).
pub fn shape_mesh(d: &DetectedShape) -> Mesh {
    let length = match &d.extent {
        Extent::Axial { length_mm, .. } => length_mm.max(1.0),
        Extent::Planar { usable_diameter_mm, .. } => usable_diameter_mm.max(1.0),
    };
    match (&d.shape, &d.extent) {
        (Shape::Cylinder { point, axis, diameter }, _) => {
            let r = 0.5 * diameter + PROUD_MM.max(0.02 * diameter);
            cylinder(&(point - axis * (0.5 * length)), &(point + axis * (0.5 * length)), r, 48)
        }
        (Shape::RectPrism { point, axis, width_dir, width, height }, _) => {
            let grow = 2.0 * PROUD_MM.max(0.02 * width.min(*height));
            Shape::RectPrism { point: *point, axis: *axis, width_dir: *width_dir, width: width + grow, height: height + grow }.proxy_mesh(length, 4)
        }
        (Shape::BoxEdge { point, edge, outward, thickness, .. }, Extent::Axial { depth_mm, .. }) => {
            let depth = depth_mm.unwrap_or(*thickness).max(1.0);
            let grow = 2.0 * PROUD_MM.max(0.02 * thickness);
            let centre = point - outward * (0.5 * depth - 0.5 * grow);
            let slab = Shape::RectPrism { point: centre, axis: *edge, width_dir: *outward, width: depth + grow, height: thickness + grow };
            slab.proxy_mesh(length, 4)
        }
        (Shape::Plane { point, normal }, _) => {
            let lift = PROUD_MM.max(0.01 * length);
            cylinder(&(point + normal * (0.5 * lift)), &(point + normal * (1.5 * lift)), 0.5 * length, 48)
        }
        (Shape::BoxEdge { .. }, Extent::Planar { .. }) => Mesh::default(),
    }
}

/// Items for every shape of `det`, the `k`-th coloured `color(k)`, labelled.
pub fn detected_items(det: &Detection, color: impl Fn(usize) -> [u8; 3]) -> Vec<Item> {
    det.shapes
        .iter()
        .enumerate()
        .map(|(k, d)| Item::Mesh { mesh: shape_mesh(d), color: color(k), alpha: DETECTED_ALPHA, label: Some(describe::label(d)) })
        .collect()
}
