//! Attachment areas: a shape a mechanical holder grips, with how much of it a holder can use.
//!
//! A labelled shape (typed in the job) is taken at its word: unlimited. A detected shape is
//! limited to what was found: along a cylinder, prism or edge the holder must sit inside the
//! usable stretch, a toggle clamp's jaws must not reach further back than the board goes, and a
//! suction cup must fit the largest free disc of a plane. [`AttachmentArea::plan`] turns those
//! limits into upper bounds of the holder's own parameters (the optimiser then never makes a
//! holder wider than its area) and an aim point inside the area; an area too small for even the
//! smallest holder of a kind is refused with the numbers.
//!
//! How far each holder extends is read from its module in `scad/holders/` (a test renders them):
//! along the axis `width` (snap and cam pipe clamps, snap box clamp, toggle clamp) or
//! `strap_w + 6` (strap pipe clamp); into the board `reach` (toggle clamp); on the plane
//! `cup_d` (suction cup).

use super::{DetectedShape, Extent};
use crate::holders::optimize::HolderDesign;
use crate::holders::{table, HolderKind};
use crate::geom::perpendicular_pair;
use crate::scene::Shape;
use nalgebra::{Point3, Vector3};

/// Extra length of the strap pipe clamp's saddle beyond its strap (two 3 mm walls).
const STRAP_WALLS_MM: f64 = 6.0;

/// How much of a shape a holder can use.
#[derive(Clone, Debug, PartialEq)]
pub enum Reach {
    /// A labelled shape: no limit.
    Unlimited,
    /// Along the axis (or edge) between offsets `lo` and `hi` (mm from the shape's point);
    /// `depth` limits how far a toggle clamp reaches into a board.
    Axial {
        /// Start of the usable stretch.
        lo: f64,
        /// End of it.
        hi: f64,
        /// Board depth behind the edge (mm), for box edges.
        depth: Option<f64>,
    },
    /// A disc of `radius` (mm) around the shape's point, on a plane.
    Disc {
        /// Radius of the largest free disc.
        radius: f64,
    },
}

/// A place a mechanical holder can grip.
#[derive(Clone, Debug, PartialEq)]
pub struct AttachmentArea {
    /// `shape` for the labelled shape, else the detected shape's id (`d1`, ...).
    pub id: String,
    /// The shape (world mm).
    pub shape: Shape,
    /// What a holder can use of it.
    pub reach: Reach,
}

/// Limits and aim for one holder on one area.
#[derive(Clone, Debug, PartialEq)]
pub struct HolderPlan {
    /// Upper bounds of design parameters (name, mm), below the table's own maxima.
    pub caps: Vec<(&'static str, f64)>,
    /// The point the holder should face and sit nearest (inside the area).
    pub aim: Point3<f64>,
}

/// Why a holder of some kind does not fit an attachment area.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AreaError {
    /// The holder type grips another kind of shape.
    #[error("{holder} does not fit a {shape}")]
    WrongShape {
        /// The holder type.
        holder: &'static str,
        /// The area's shape type.
        shape: &'static str,
    },
    /// The usable stretch along the axis or edge is shorter than the shortest holder.
    #[error("area {area} offers {room:.1} mm along its {along}, less than the shortest {holder} ({shortest:.1} mm)")]
    TooShort {
        /// The area's id.
        area: String,
        /// Its usable length (mm).
        room: f64,
        /// `axis` or `edge`.
        along: &'static str,
        /// The holder type.
        holder: &'static str,
        /// The shortest holder of that type (mm).
        shortest: f64,
    },
    /// The board behind the edge is shallower than the toggle clamp's shortest reach.
    #[error("area {area} is {depth:.1} mm deep, less than the toggle clamp's shortest reach ({reach:.1} mm)")]
    TooShallow {
        /// The area's id.
        area: String,
        /// The board's depth behind the edge (mm).
        depth: f64,
        /// The shortest reach (mm).
        reach: f64,
    },
    /// The largest free disc of a plane is smaller than the smallest holder.
    #[error("area {area}'s largest free disc is {room:.1} mm across, less than the smallest {holder} ({smallest:.1} mm)")]
    DiscTooSmall {
        /// The area's id.
        area: String,
        /// The disc's diameter (mm).
        room: f64,
        /// The holder type.
        holder: &'static str,
        /// The smallest holder of that type (mm).
        smallest: f64,
    },
}

/// The axis a holder slides along on `shape` (none for planes).
fn slide_axis(shape: &Shape) -> Option<Vector3<f64>> {
    match shape {
        Shape::Cylinder { axis, .. } | Shape::RectPrism { axis, .. } => Some(*axis),
        Shape::BoxEdge { edge, .. } => Some(*edge),
        Shape::Plane { .. } => None,
    }
}

fn param_bounds(kind: HolderKind, name: &str) -> Option<(f64, f64)> {
    table::spec(kind).params.iter().find(|p| p.name == name).map(|p| (p.min, p.max))
}

/// The parameter that sets a holder's length along its area, and that length for a value.
fn length_param(kind: HolderKind) -> (&'static str, fn(f64) -> f64) {
    match kind {
        HolderKind::StrapPipeClamp => ("strap_w", |w| w + STRAP_WALLS_MM),
        HolderKind::SuctionCup => ("cup_d", |d| d),
        _ => ("width", |w| w),
    }
}

/// The holder's length along its area (mm) for the design's parameters.
pub fn holder_length(design: &HolderDesign) -> f64 {
    let (name, len) = length_param(design.kind);
    design.params.iter().find(|(n, _)| n == name).map(|(_, v)| len(*v)).unwrap_or(0.0)
}

impl AttachmentArea {
    /// The id of a labelled shape's area.
    pub const LABELLED_ID: &'static str = "shape";

    /// A labelled shape, unlimited.
    pub fn labelled(shape: Shape) -> AttachmentArea {
        AttachmentArea { id: Self::LABELLED_ID.into(), shape, reach: Reach::Unlimited }
    }

    /// The shape with its point moved along its axis (or edge) to the foot of `aim`, where a
    /// holder aimed there sits; a labelled shape and a plane are returned as they are (a
    /// labelled holder sits at the labelled point; on a plane the holder frame takes the foot
    /// of its aim itself).
    pub fn shape_at(&self, aim: &Point3<f64>) -> Shape {
        let (Reach::Axial { .. }, Some(axis)) = (&self.reach, slide_axis(&self.shape)) else { return self.shape.clone() };
        let shift = axis * (aim - self.shape.point()).dot(&axis);
        let mut s = self.shape.clone();
        match &mut s {
            Shape::Cylinder { point, .. } | Shape::RectPrism { point, .. } | Shape::BoxEdge { point, .. } | Shape::Plane { point, .. } => *point += shift,
        }
        s
    }

    /// A detected shape, limited to what a holder can reach of it; `None` when nothing of it
    /// is reachable.
    pub fn detected(d: &DetectedShape) -> Option<AttachmentArea> {
        let reach = match &d.extent {
            Extent::Axial { usable_mm: Some([lo, hi]), depth_mm, .. } => Reach::Axial { lo: *lo, hi: *hi, depth: *depth_mm },
            Extent::Axial { usable_mm: None, .. } => return None,
            Extent::Planar { usable_diameter_mm, .. } => Reach::Disc { radius: 0.5 * usable_diameter_mm },
        };
        Some(AttachmentArea { id: d.id.clone(), shape: d.shape.clone(), reach })
    }

    /// Bounds and aim for a holder of `kind` facing `toward`, or why the area is too small.
    pub fn plan(&self, kind: HolderKind, toward: &Point3<f64>) -> Result<HolderPlan, AreaError> {
        if !crate::holders::applies_to(kind, self.shape.type_name()) {
            return Err(AreaError::WrongShape { holder: kind.name(), shape: self.shape.type_name() });
        }
        let (name, len) = length_param(kind);
        let Some((pmin, pmax)) = param_bounds(kind, name) else {
            return Ok(HolderPlan { caps: vec![], aim: *toward });
        };
        let mut caps = Vec::new();
        let aim = match (&self.reach, slide_axis(&self.shape)) {
            (Reach::Unlimited, _) => *toward,
            (Reach::Axial { lo, hi, depth }, Some(axis)) => {
                let room = hi - lo;
                // The largest parameter value whose length fits the room.
                let fit = pmax.min(pmin + (room - len(pmin)));
                if len(pmin) > room + 1e-9 {
                    return Err(AreaError::TooShort {
                        area: self.id.clone(),
                        room,
                        along: if matches!(self.shape, Shape::BoxEdge { .. }) { "edge" } else { "axis" },
                        holder: kind.name(),
                        shortest: len(pmin),
                    });
                }
                if fit < pmax {
                    caps.push((name, fit));
                }
                if kind == HolderKind::ToggleClamp {
                    let back = match (&self.shape, depth) {
                        (_, Some(d)) => *d,
                        (Shape::RectPrism { point, axis, width_dir, width, height }, None) => {
                            along_out(point, axis, width_dir, *width, *height, toward)
                        }
                        _ => f64::INFINITY,
                    };
                    if let Some((rmin, rmax)) = param_bounds(kind, "reach") {
                        if back < rmin {
                            return Err(AreaError::TooShallow { area: self.id.clone(), depth: back, reach: rmin });
                        }
                        if back < rmax {
                            caps.push(("reach", back));
                        }
                    }
                }
                slide_within(&self.shape.point(), &axis, *lo, *hi, len(pmin), toward)
            }
            (Reach::Disc { radius }, None) => {
                let room = 2.0 * radius;
                if len(pmin) > room + 1e-9 {
                    return Err(AreaError::DiscTooSmall { area: self.id.clone(), room, holder: kind.name(), smallest: len(pmin) });
                }
                let cap = pmax.min(room);
                if cap < pmax {
                    caps.push((name, cap));
                }
                disc_within(&self.shape, radius - 0.5 * cap, toward)
            }
            _ => *toward,
        };
        Ok(HolderPlan { caps, aim })
    }

    /// Where the optimised `design`, planned as `plan` towards `toward`, sits: the aim for its
    /// actual length (a holder shorter than the area slides towards `toward`; only along the
    /// axis, so its lever arm is unchanged); off an axis, the plan's aim.
    pub fn settle(&self, design: &HolderDesign, plan: &HolderPlan, toward: &Point3<f64>) -> Point3<f64> {
        match (&self.reach, slide_axis(&self.shape)) {
            (Reach::Axial { lo, hi, .. }, Some(axis)) => slide_within(&self.shape.point(), &axis, *lo, *hi, holder_length(design), toward),
            _ => plan.aim,
        }
    }

    /// True when a holder of `design` whose frame origin is at `origin` (world) lies inside
    /// the area's usable stretch (always true for unlimited areas and planes).
    pub fn holds_at(&self, design: &HolderDesign, origin: &Point3<f64>) -> bool {
        match (&self.reach, slide_axis(&self.shape)) {
            (Reach::Axial { lo, hi, .. }, Some(axis)) => {
                let t = (origin - self.shape.point()).dot(&axis);
                let half = 0.5 * holder_length(design);
                t - half >= lo - 1e-6 && t + half <= hi + 1e-6
            }
            _ => true,
        }
    }

    /// The holder kinds of `kinds` that fit this area whatever the other object's position
    /// (the length check; a toggle clamp's depth check needs the direction and is done in
    /// [`plan`](Self::plan)), and the reasons for the others that apply to its shape.
    pub fn fitting(&self, kinds: &[HolderKind]) -> (Vec<HolderKind>, Vec<AreaError>) {
        let mut ok = Vec::new();
        let mut why = Vec::new();
        let far = self.shape.point() + slide_axis(&self.shape).map(|a| perpendicular_pair(&a).0).unwrap_or_else(Vector3::zeros) * 1e3;
        for &k in kinds {
            if !crate::holders::applies_to(k, self.shape.type_name()) {
                continue;
            }
            match self.plan(k, &far) {
                Ok(_) => ok.push(k),
                Err(e) => why.push(e),
            }
        }
        (ok, why)
    }
}

/// `toward` moved along `axis` so that a holder of `length` centred at its foot stays within
/// `[lo, hi]` from `point`.
fn slide_within(point: &Point3<f64>, axis: &Vector3<f64>, lo: f64, hi: f64, length: f64, toward: &Point3<f64>) -> Point3<f64> {
    let t = (toward - point).dot(axis);
    let (a, b) = (lo + 0.5 * length, hi - 0.5 * length);
    let clamped = if a <= b { t.clamp(a, b) } else { 0.5 * (lo + hi) };
    toward + axis * (clamped - t)
}

/// `toward` moved within the plane of `shape` so its foot lies within `radius` of the shape's
/// point.
fn disc_within(shape: &Shape, radius: f64, toward: &Point3<f64>) -> Point3<f64> {
    let Shape::Plane { point, normal } = shape else { return *toward };
    let d = toward - point;
    let inplane = d - normal * d.dot(normal);
    let r = radius.max(0.0);
    if inplane.norm() <= r {
        return *toward;
    }
    toward - inplane + inplane.normalize() * r
}

/// The bar's size along the face a holder facing `toward` sits on (as the pipeline's holder
/// frame chooses it: the face whose normal points most towards `toward`).
fn along_out(point: &Point3<f64>, axis: &Vector3<f64>, width_dir: &Vector3<f64>, width: f64, height: f64, toward: &Point3<f64>) -> f64 {
    let hdir = axis.cross(width_dir);
    let d = toward - point;
    let want = d - axis * d.dot(axis);
    if want.dot(&hdir).abs() >= want.dot(width_dir).abs() {
        height
    } else {
        width
    }
}
