//! Detected shapes in words, TOML and JSON: job-file `shape = {...}` lines a user can paste,
//! and the `detected_shapes` entries of `report.json` and `autoconnect detect --json`.
//!
//! All lengths mm, world frame (for `autoconnect detect`: the mesh's own frame after its units).

use super::area::AttachmentArea;
use super::primitive::Primitive;
use super::{DetectedShape, Detection, Extent};
use crate::holders::HolderKind;
use crate::job::ShapeSpec;
use crate::scene::Shape;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// `x` rounded to `digits` decimals, without a negative zero.
fn round(x: f64, digits: i32) -> f64 {
    let f = 10f64.powi(digits);
    let r = (x * f).round() / f;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

fn pos(p: &nalgebra::Point3<f64>) -> [f64; 3] {
    [round(p.x, 3), round(p.y, 3), round(p.z, 3)]
}

fn dir(v: &Vector3<f64>) -> [f64; 3] {
    [round(v.x, 5), round(v.y, 5), round(v.z, 5)]
}

/// An axis with its largest component positive (a cylinder's or bar's axis has no sign).
fn canonical_axis(v: &Vector3<f64>) -> Vector3<f64> {
    let k = v.iamax();
    if v[k] < 0.0 {
        -v
    } else {
        *v
    }
}

/// The shape as a job-file shape (mm), rounded to 0.001 mm and 1e-5 in directions.
pub fn spec_of(shape: &Shape) -> ShapeSpec {
    match shape {
        Shape::Cylinder { point, axis, diameter } => {
            ShapeSpec::Cylinder { point: pos(point), axis: dir(&canonical_axis(axis)), diameter: round(*diameter, 3) }
        }
        Shape::RectPrism { point, axis, width_dir, width, height } => ShapeSpec::RectPrism {
            point: pos(point),
            axis: dir(&canonical_axis(axis)),
            width_dir: dir(&canonical_axis(width_dir)),
            width: round(*width, 3),
            height: round(*height, 3),
        },
        Shape::BoxEdge { point, edge, outward, up, thickness } => {
            ShapeSpec::BoxEdge { point: pos(point), edge: dir(edge), outward: dir(outward), up: dir(up), thickness: round(*thickness, 3) }
        }
        Shape::Plane { point, normal } => ShapeSpec::Plane { point: pos(point), normal: dir(normal) },
    }
}

fn list(v: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

/// The `shape = { ... }` line of a job file for `shape`.
pub fn toml_line(shape: &Shape) -> String {
    match spec_of(shape) {
        ShapeSpec::Cylinder { point, axis, diameter } => {
            format!("shape = {{ type = \"cylinder\", point = {}, axis = {}, diameter = {diameter} }}", list(&point), list(&axis))
        }
        ShapeSpec::RectPrism { point, axis, width_dir, width, height } => format!(
            "shape = {{ type = \"rect_prism\", point = {}, axis = {}, width_dir = {}, width = {width}, height = {height} }}",
            list(&point),
            list(&axis),
            list(&width_dir)
        ),
        ShapeSpec::BoxEdge { point, edge, outward, up, thickness } => format!(
            "shape = {{ type = \"box_edge\", point = {}, edge = {}, outward = {}, up = {}, thickness = {thickness} }}",
            list(&point),
            list(&edge),
            list(&outward),
            list(&up)
        ),
        ShapeSpec::Plane { point, normal } => format!("shape = {{ type = \"plane\", point = {}, normal = {} }}", list(&point), list(&normal)),
    }
}

/// A one-line summary of a primitive, e.g. `cylinder D49.80 mm, axis [0.000, 0.000, 1.000]`.
pub fn primitive_text(p: &Primitive) -> String {
    match p {
        Primitive::Plane { normal, .. } => format!("plane with normal [{:.3}, {:.3}, {:.3}]", normal.x, normal.y, normal.z),
        Primitive::Cylinder { axis, radius, .. } => {
            let a = canonical_axis(axis);
            format!("cylinder D{:.2} mm, axis [{:.3}, {:.3}, {:.3}]", 2.0 * radius, a.x, a.y, a.z)
        }
    }
}

/// A short label for pictures and text, e.g. `d1 cylinder D22.0 L88`.
pub fn label(d: &DetectedShape) -> String {
    let size = match (&d.shape, &d.extent) {
        (Shape::Cylinder { diameter, .. }, Extent::Axial { length_mm, .. }) => format!("D{diameter:.1} L{length_mm:.0}"),
        (Shape::RectPrism { width, height, .. }, Extent::Axial { length_mm, .. }) => format!("{width:.0}x{height:.0} L{length_mm:.0}"),
        (Shape::BoxEdge { thickness, .. }, Extent::Axial { length_mm, .. }) => format!("t{thickness:.1} L{length_mm:.0}"),
        (_, Extent::Planar { size_mm, .. }) => format!("{:.0}x{:.0}", size_mm[0], size_mm[1]),
        _ => String::new(),
    };
    format!("{} {} {size}", d.id, d.shape.type_name())
}

/// One entry of `detected_shapes` (report.json) and of `autoconnect detect --json`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ShapeEntry {
    /// `d1`, `d2`, ...
    pub id: String,
    /// `cylinder`, `rect_prism`, `box_edge` or `plane`.
    #[serde(rename = "type")]
    pub kind: String,
    /// The shape as a job file writes it (mm, world frame).
    pub shape: ShapeSpec,
    /// The same as a job-file line.
    pub toml: String,
    /// Surface area that fits (mm^2).
    pub area_mm2: f64,
    /// RMS distance of its surface points to the shape (mm).
    pub residual_rms_mm: f64,
    /// Largest such distance (mm).
    pub residual_max_mm: f64,
    /// Fraction of the surface in the shape's region that fits it.
    pub fit_fraction: f64,
    /// Where it is that shape and what a holder can use of it.
    #[serde(flatten)]
    pub extent: ExtentEntry,
    /// Ids of the planes a prism or edge is made of.
    #[serde(default)]
    pub faces: Vec<String>,
    /// Holder types that fit this area.
    pub holders: Vec<String>,
    /// Why the other holder types of its shape do not fit.
    #[serde(default)]
    pub too_small: Vec<String>,
}

/// The extent fields of a [`ShapeEntry`] (written inline, rounded): an axis or edge shape's
/// length, usable stretch, arc and depth, or a plane's footprint and free disc.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum ExtentEntry {
    /// A cylinder, bar or board edge.
    Axial {
        /// Length where it is that shape, centred on `point` (mm).
        length_mm: f64,
        /// The stretch a holder can reach, as offsets from `point` along the axis or edge (mm).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        usable_mm: Option<[f64; 2]>,
        /// Arc a cylinder covers (degrees).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        arc_deg: Option<f64>,
        /// How far a board reaches back from its edge (mm).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        depth_mm: Option<f64>,
    },
    /// A plane.
    Planar {
        /// Its footprint (mm).
        size_mm: [f64; 2],
        /// Its largest free disc, centred on `point` (mm).
        usable_diameter_mm: f64,
    },
}

/// The report entry of a detected shape; `kinds` are the holder types the object may use.
pub fn entry(d: &DetectedShape, kinds: &[HolderKind]) -> ShapeEntry {
    let (holders, too_small) = match AttachmentArea::detected(d) {
        Some(a) => {
            let (ok, why) = a.fitting(kinds);
            (ok.into_iter().map(|k| k.name().to_string()).collect(), why.iter().map(ToString::to_string).collect())
        }
        None => (Vec::new(), vec![format!("the object's own surface stands in the way of a holder all along {}", d.id)]),
    };
    let extent = match &d.extent {
        Extent::Axial { length_mm, usable_mm, arc_deg, depth_mm } => ExtentEntry::Axial {
            length_mm: round(*length_mm, 3),
            // Rounded inwards: a holder sized to the printed numbers fits.
            usable_mm: usable_mm.map(|[x, y]| [(x * 1e3).ceil() / 1e3, (y * 1e3).floor() / 1e3]),
            arc_deg: arc_deg.map(|x| round(x, 1)),
            depth_mm: depth_mm.map(|x| round(x, 3)),
        },
        Extent::Planar { size_mm, usable_diameter_mm } => {
            ExtentEntry::Planar { size_mm: [round(size_mm[0], 3), round(size_mm[1], 3)], usable_diameter_mm: (usable_diameter_mm * 1e3).floor() / 1e3 }
        }
    };
    ShapeEntry {
        id: d.id.clone(),
        kind: d.shape.type_name().to_string(),
        shape: spec_of(&d.shape),
        toml: toml_line(&d.shape),
        area_mm2: round(d.area_mm2, 1),
        residual_rms_mm: round(d.residual_rms_mm, 4),
        residual_max_mm: round(d.residual_max_mm, 4),
        fit_fraction: round(d.fit_fraction, 4),
        extent,
        faces: d.faces.clone(),
        holders,
        too_small,
    }
}

/// Every detected shape's entry.
pub fn entries(det: &Detection, kinds: &[HolderKind]) -> Vec<ShapeEntry> {
    det.shapes.iter().map(|d| entry(d, kinds)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The extent is written inline as before it had a type of its own: an axial shape's keys
    /// without a plane's, absent options left out, and read back to the same entry.
    #[test]
    fn extent_fields_are_written_inline_and_read_back() {
        let axial = ExtentEntry::Axial { length_mm: 88.0, usable_mm: Some([-40.0, 40.0]), arc_deg: None, depth_mm: None };
        let planar = ExtentEntry::Planar { size_mm: [120.0, 80.0], usable_diameter_mm: 64.5 };
        for (extent, keys) in [(axial, vec!["length_mm", "usable_mm"]), (planar, vec!["size_mm", "usable_diameter_mm"])] {
            let entry = ShapeEntry {
                id: "d1".into(),
                kind: "cylinder".into(),
                shape: spec_of(&Shape::Cylinder { point: nalgebra::Point3::origin(), axis: nalgebra::Vector3::z(), diameter: 22.0 }),
                toml: String::new(),
                area_mm2: 1.0,
                residual_rms_mm: 0.0,
                residual_max_mm: 0.0,
                fit_fraction: 1.0,
                extent,
                faces: Vec::new(),
                holders: Vec::new(),
                too_small: Vec::new(),
            };
            let v = serde_json::to_value(&entry).unwrap();
            let o = v.as_object().unwrap();
            let extent_keys: Vec<&str> =
                ["length_mm", "usable_mm", "arc_deg", "depth_mm", "size_mm", "usable_diameter_mm"].into_iter().filter(|k| o.contains_key(*k)).collect();
            assert_eq!(extent_keys, keys, "{v}");
            assert!(!o.contains_key("extent"), "{v}");
            assert_eq!(serde_json::from_value::<ShapeEntry>(v).unwrap(), entry);
        }
    }
}
