//! Element normals that survive scan noise.
//!
//! A noisy scan's face normals scatter by tens of degrees, which would defeat RANSAC's normal
//! test. The smoothed normal of an element is the area-weighted sum of the face normals of the
//! elements whose centroids lie within `radius` of its centroid: that sum is the vector area of
//! the patch, which depends only on the patch's boundary, so interior noise cancels. On clean
//! meshes (radius 0) the face normals are used as they are.

use super::grid::PointGrid;
use super::surface::Surface;
use nalgebra::Vector3;
use rayon::prelude::*;

/// Smoothing radius (mm) for a surface of noise `sigma_mm`: none on clean meshes, else the
/// larger of 1.5 edge lengths and 6 sigma, at most 5% of the diagonal.
pub fn smoothing_radius(s: &Surface, sigma_mm: f64) -> f64 {
    if sigma_mm < 0.05 * s.median_edge {
        return 0.0;
    }
    (1.5 * s.median_edge).max(6.0 * sigma_mm).min(0.05 * s.diagonal)
}

/// Unit normals of every element of `s`, smoothed over `radius` (see the module doc).
pub fn smoothed_normals(s: &Surface, radius: f64) -> Vec<Vector3<f64>> {
    if radius <= 0.0 {
        return s.face_normal.clone();
    }
    let grid = PointGrid::new(&s.centroid, radius);
    (0..s.len())
        .into_par_iter()
        .map(|t| {
            let mut near = Vec::new();
            grid.within(&s.centroid[t], radius, &mut near);
            let sum: Vector3<f64> = near.iter().map(|&u| s.face_normal[u as usize] * s.area[u as usize]).sum();
            match sum.try_normalize(1e-12) {
                Some(n) if n.dot(&s.face_normal[t]) > -0.2 => n,
                _ => s.face_normal[t],
            }
        })
        .collect()
}
