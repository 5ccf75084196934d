//! Orthographic cameras for the standard views (world +Z is up) and auto-fitting to a scene.

use nalgebra::{Point3, Vector3};

/// A standard orthographic view direction. The world frame has +Z up, as in OpenSCAD.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum View {
    /// Seen from -Y looking along +Y: screen right = +X, up = +Z.
    Front,
    /// Seen from +X looking along -X (the right-hand side): screen right = +Y, up = +Z.
    Side,
    /// Seen from +Z looking down: screen right = +X, up = +Y.
    Top,
    /// Isometric, seen from (+1, -1, +1) (front, right, above).
    Iso,
}

impl View {
    /// All four views in display order.
    pub const ALL: [View; 4] = [View::Front, View::Side, View::Top, View::Iso];

    /// The name written on a tile.
    pub fn name(self) -> &'static str {
        match self {
            View::Front => "Front",
            View::Side => "Side",
            View::Top => "Top",
            View::Iso => "Iso",
        }
    }

    /// Unit vector from the scene towards the viewer.
    pub fn back(self) -> Vector3<f64> {
        match self {
            View::Front => -Vector3::y(),
            View::Side => Vector3::x(),
            View::Top => Vector3::z(),
            View::Iso => Vector3::new(1.0, -1.0, 1.0).normalize(),
        }
    }

    /// Screen axes `(right, up, back)` in world coordinates (orthonormal, right-handed).
    pub fn basis(self) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let back = self.back();
        let right = match self {
            View::Top => Vector3::x(),
            _ => Vector3::z().cross(&back).normalize(),
        };
        let up = back.cross(&right);
        (right, up, back)
    }
}

/// An orthographic camera mapping world millimetres to tile pixels (y grows downwards).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Screen right in world coordinates.
    pub right: Vector3<f64>,
    /// Screen up in world coordinates.
    pub up: Vector3<f64>,
    /// Towards the viewer in world coordinates.
    pub back: Vector3<f64>,
    /// Pixels per millimetre.
    pub px_per_mm: f64,
    /// World point shown at the viewport centre.
    pub look_at: Point3<f64>,
    /// Viewport centre in pixels.
    pub center_px: (f64, f64),
}

/// A projected point: pixel coordinates and depth in mm (smaller = nearer the viewer).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projected {
    /// Pixel column (fractional).
    pub x: f64,
    /// Pixel row (fractional, downwards).
    pub y: f64,
    /// Distance along the viewing direction, mm (smaller is nearer).
    pub depth: f64,
}

impl Camera {
    /// A camera for `view` that fits every finite point of `points` into the rectangle
    /// `(x, y, w, h)` (pixels) with the scene centred. With no finite point, it looks at the
    /// origin at 1 px/mm.
    pub fn fit<'a>(view: View, points: impl Iterator<Item = &'a Point3<f64>>, rect: (f64, f64, f64, f64)) -> Camera {
        let (right, up, back) = view.basis();
        let (mut u0, mut u1, mut v0, mut v1, mut d0, mut d1) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in points {
            if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
                continue;
            }
            let (u, v, d) = (p.coords.dot(&right), p.coords.dot(&up), p.coords.dot(&back));
            u0 = u0.min(u);
            u1 = u1.max(u);
            v0 = v0.min(v);
            v1 = v1.max(v);
            d0 = d0.min(d);
            d1 = d1.max(d);
        }
        let (x, y, w, h) = rect;
        let center_px = (x + 0.5 * w, y + 0.5 * h);
        if !(u0 <= u1) {
            return Camera { right, up, back, px_per_mm: 1.0, look_at: Point3::origin(), center_px };
        }
        let (du, dv) = ((u1 - u0).max(1e-9), (v1 - v0).max(1e-9));
        let mut px_per_mm = (w.max(1.0) / du).min(h.max(1.0) / dv);
        if !px_per_mm.is_finite() || px_per_mm <= 0.0 {
            px_per_mm = 1.0;
        }
        // A single point (or a flat line seen edge-on on both axes) gets a sane zoom.
        if du <= 1e-9 && dv <= 1e-9 {
            px_per_mm = 1.0;
        }
        let look = right * (0.5 * (u0 + u1)) + up * (0.5 * (v0 + v1)) + back * (0.5 * (d0 + d1));
        Camera { right, up, back, px_per_mm, look_at: Point3::from(look), center_px }
    }

    /// Projects a world point to pixels and depth.
    pub fn project(&self, p: &Point3<f64>) -> Projected {
        let d = p - self.look_at;
        Projected {
            x: self.center_px.0 + self.px_per_mm * d.dot(&self.right),
            y: self.center_px.1 - self.px_per_mm * d.dot(&self.up),
            depth: -d.dot(&self.back),
        }
    }

    /// Projects a world direction to a screen direction (pixels per mm, y downwards).
    pub fn project_dir(&self, v: &Vector3<f64>) -> (f64, f64) {
        (self.px_per_mm * v.dot(&self.right), -self.px_per_mm * v.dot(&self.up))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_bases_are_right_handed_and_orthonormal() {
        for v in View::ALL {
            let (r, u, b) = v.basis();
            assert!((r.norm() - 1.0).abs() < 1e-12 && (u.norm() - 1.0).abs() < 1e-12);
            assert!(r.dot(&u).abs() < 1e-12 && r.dot(&b).abs() < 1e-12);
            assert!((r.cross(&u) - b).norm() < 1e-12, "{v:?}");
        }
        let (r, u, _) = View::Front.basis();
        assert!((r - Vector3::x()).norm() < 1e-12 && (u - Vector3::z()).norm() < 1e-12);
        let (_, u, _) = View::Iso.basis();
        assert!(u.z > 0.5, "iso keeps +Z pointing up on screen");
    }

    #[test]
    fn fitted_camera_maps_the_extremes_onto_the_rectangle() {
        let pts = [Point3::new(-10.0, 0.0, 0.0), Point3::new(30.0, 5.0, 20.0)];
        let cam = Camera::fit(View::Front, pts.iter(), (10.0, 20.0, 200.0, 100.0));
        // 40 mm wide into 200 px, 20 mm tall into 100 px: 5 px/mm either way.
        assert!((cam.px_per_mm - 5.0).abs() < 1e-9);
        let a = cam.project(&pts[0]);
        let b = cam.project(&pts[1]);
        assert!((a.x - 10.0).abs() < 1e-9 && (b.x - 210.0).abs() < 1e-9);
        assert!((a.y - 120.0).abs() < 1e-9 && (b.y - 20.0).abs() < 1e-9);
        // The point further along +Y is further from a front viewer.
        assert!(b.depth > a.depth);
    }
}
