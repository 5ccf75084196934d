//! Translational snap-fits joining the two parts of a split shell at their cut plane.
//!
//! Each joint is a cantilever arm on the first part (the plane normal's side) that reaches
//! across the cut and hugs the second part's outer wall with the clearance, ending in a hook
//! that points inward; the second part gets a matching slot (the hook plus the clearance on
//! every side) cut into its outer wall. Pushing the parts together along the normal the arm
//! bends outward until the hook drops into the slot. All features are boxes placed in a local
//! frame at the outer wall (radial `d`, tangent `e`, normal `n`) and joined with manifold
//! booleans, so the parts stay watertight.

use crate::manifold::{ManifoldError, Solid};
use nalgebra::{Matrix4, Point3, Vector3};

/// Sizes of the snap-fit features (mm).
#[derive(Clone, Debug, PartialEq)]
pub struct SnapFitSize {
    /// Arm width along the cut.
    pub width: f64,
    /// Arm thickness (radial).
    pub thickness: f64,
    /// Arm length below the cut plane.
    pub length: f64,
    /// How far the hook reaches into the other part's wall.
    pub hook_depth: f64,
    /// Hook height along the normal.
    pub hook_height: f64,
}

impl Default for SnapFitSize {
    fn default() -> Self {
        SnapFitSize { width: 6.0, thickness: 1.2, length: 6.0, hook_depth: 1.0, hook_height: 1.5 }
    }
}

/// Where one joint sits: a point on the cut plane at the outside of the wall, and the outward
/// radial direction there (in the plane).
#[derive(Clone, Debug)]
pub struct SnapSite {
    /// Point on the cut plane at the wall's outer face.
    pub point: Point3<f64>,
    /// Unit outward direction in the plane.
    pub radial: Vector3<f64>,
    /// How far inward (along `-radial`) the second part's outer wall lies at the hook's level
    /// than at the site (a curved wall: a sphere below its equator); the arm hangs there.
    pub inset: f64,
}

/// A box `[lo, hi]` given in the local frame `(radial, tangent, normal)` at `origin`.
fn local_box(origin: &Point3<f64>, d: &Vector3<f64>, e: &Vector3<f64>, n: &Vector3<f64>, lo: [f64; 3], hi: [f64; 3]) -> Result<Solid, ManifoldError> {
    let size = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let b = Solid::cube(size, false)?.translate(lo)?;
    let mut m = Matrix4::identity();
    for r in 0..3 {
        m[(r, 0)] = d[r];
        m[(r, 1)] = e[r];
        m[(r, 2)] = n[r];
        m[(r, 3)] = origin[r];
    }
    b.transform(&m)
}

/// The local frame and sizes of one joint: radial `d`, tangent `e`, normal `n` at `o`; half
/// width, arm thickness and length, hook depth and height, and the arm's radial offset `a`
/// (the second part's outer face at the hook's level).
struct Frame {
    o: Point3<f64>,
    d: Vector3<f64>,
    e: Vector3<f64>,
    n: Vector3<f64>,
    w: f64,
    t: f64,
    l: f64,
    hd: f64,
    hh: f64,
    a: f64,
}

impl Frame {
    fn new(site: &SnapSite, normal: &Vector3<f64>, wall: f64, size: &SnapFitSize) -> Self {
        let n = normal.normalize();
        let d = (site.radial - n * n.dot(&site.radial)).normalize();
        Frame {
            o: site.point,
            d,
            e: n.cross(&d),
            n,
            w: 0.5 * size.width,
            t: size.thickness,
            l: size.length,
            hd: size.hook_depth.min(0.5 * wall),
            hh: size.hook_height,
            a: -site.inset,
        }
    }

    fn local_box(&self, lo: [f64; 3], hi: [f64; 3]) -> Result<Solid, ManifoldError> {
        local_box(&self.o, &self.d, &self.e, &self.n, lo, hi)
    }
}

/// The arm-and-hook solid (to add to the first part) and the slot solid (to subtract from the
/// second part) of one joint. `wall` is the shell's wall thickness, `clearance` the gap
/// between moving features.
pub fn joint(site: &SnapSite, normal: &Vector3<f64>, wall: f64, clearance: f64, size: &SnapFitSize) -> Result<(Solid, Solid), ManifoldError> {
    let f = Frame::new(site, normal, wall, size);
    let (w, t, l, hd, hh, a, c) = (f.w, f.t, f.l, f.hd, f.hh, f.a, clearance);
    // Base: overlaps the first part's wall above the plane and carries the arm.
    let base = f.local_box([(-0.5 * wall).min(a + c), -w, 0.0], [a.max(0.0) + c + t, w, l.min(2.0 * t + 2.0)])?;
    // Arm: outside the second part's wall, with the clearance.
    let arm = f.local_box([a + c, -w, -l], [a + c + t, w, 0.0])?;
    // Hook at the tip, pointing inward into the slot.
    let hook = f.local_box([a - hd, -w, -l], [a + c + t, w, -l + hh])?;
    let add = Solid::union_all(&[base, arm, hook])?;
    // Slot: the hook plus the clearance on every side, open to the outside; and the gap the
    // arm needs from the hook up to the plane (through the second part's wall where it bulges
    // out above the hook's level).
    let slot = f.local_box([a - hd - c, -w - c, -l - c], [a.max(0.0) + c + t + 1.0, w + c, -l + hh + c])?;
    let relief = f.local_box([a, -w - c, -l - c], [a.max(0.0) + c + t + 1.0, w + c, 0.0])?;
    let cut = slot.union(&relief)?;
    Ok((add, cut))
}

/// The parts of one joint that must lie in the parts' walls for it to work: the base's inner
/// half, inside the first part's wall (it carries the arm), and the hook's tip, inside the
/// second part's wall (it catches there). With their nominal volumes, for
/// [`super::split`]'s engagement check on real, uneven walls.
pub fn engagement_probes(site: &SnapSite, normal: &Vector3<f64>, wall: f64, size: &SnapFitSize) -> Result<[(Solid, f64); 2], ManifoldError> {
    let f = Frame::new(site, normal, wall, size);
    let top = f.l.min(2.0 * f.t + 2.0);
    let base = f.local_box([-0.5 * wall, -f.w, 0.0], [0.0, f.w, top])?;
    let hook = f.local_box([f.a - f.hd, -f.w, -f.l], [f.a, f.w, -f.l + f.hh])?;
    Ok([(base, 0.5 * wall * 2.0 * f.w * top), (hook, f.hd * 2.0 * f.w * f.hh)])
}
