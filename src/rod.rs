//! The rod between the two holders: radius from the bending-stress formula, end points.
//!
//! A solid round rod of radius r cantilevered at the base carries the bending moment
//! M = s * |l| * |m g| (l from the rod's base end to the held centre of mass). With
//! sigma = 4 M / (pi r^3) <= sigma_max this gives the method's
//! r = (4/pi * s*|l|*|mg| / sigma_max)^(1/3), in mm with l in mm, mg in N, sigma in MPa.

use crate::units::STANDARD_GRAVITY;
use nalgebra::Point3;
use serde::Serialize;

/// Smallest rod radius we print regardless of load (mm): four 0.4 mm perimeters across.
pub const MIN_PRINTABLE_RADIUS_MM: f64 = 2.0;

/// Required rod radius in mm for safety factor `s`, lever `lever_mm`, mass `mass_kg` and
/// allowable stress `sigma_max_mpa`.
pub fn required_radius_mm(s: f64, lever_mm: f64, mass_kg: f64, sigma_max_mpa: f64) -> f64 {
    let moment_nmm = s * lever_mm.abs() * mass_kg * STANDARD_GRAVITY;
    (4.0 / std::f64::consts::PI * moment_nmm / sigma_max_mpa).cbrt()
}

/// A rod as reported: end points in world mm and radii.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Rod {
    /// Start (on holder A / the held side), world mm.
    pub from: [f64; 3],
    /// End (on holder B / the base side), world mm.
    pub to: [f64; 3],
    /// Radius used (mm).
    pub radius_mm: f64,
    /// Radius required by the formula (mm).
    pub required_radius_mm: f64,
    /// Length between the end points (mm).
    pub length_mm: f64,
}

impl Rod {
    /// A rod between two points, sized for the load, never thinner than `min_radius_mm`.
    pub fn between(from: Point3<f64>, to: Point3<f64>, required_radius_mm: f64, min_radius_mm: f64) -> Rod {
        Rod {
            from: from.coords.into(),
            to: to.coords.into(),
            radius_mm: required_radius_mm.max(min_radius_mm).max(MIN_PRINTABLE_RADIUS_MM),
            required_radius_mm,
            length_mm: (to - from).norm(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radius_follows_the_cube_root_of_the_moment() {
        // 1 kg at 100 mm, s = 1, sigma = 25 MPa: M = 980.665 N mm.
        let r = required_radius_mm(1.0, 100.0, 1.0, 25.0);
        let expect = (4.0 / std::f64::consts::PI * 980.665 / 25.0_f64).cbrt();
        assert!((r - expect).abs() < 1e-12);
        // Eight times the moment doubles the radius.
        assert!((required_radius_mm(8.0, 100.0, 1.0, 25.0) / r - 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_used_radius_is_never_below_printable() {
        let rod = Rod::between(Point3::origin(), Point3::new(0.0, 0.0, 10.0), 0.1, 0.0);
        assert_eq!(rod.radius_mm, MIN_PRINTABLE_RADIUS_MM);
        assert_eq!(rod.length_mm, 10.0);
    }
}
