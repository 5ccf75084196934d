//! How rough the surface is: the scan noise, estimated from local quadric fits.
//!
//! Around up to [`NOISE_SAMPLES`] vertices (seeded choice) the nearest welded vertices are fitted by a height-field quadric `w = a u^2 + b uv + c v^2 + d u + e v + f`
//! in the frame of their principal plane; the RMS residual (corrected for the six fitted
//! parameters) is that vertex's roughness. Curvature is absorbed by the quadric, so a smooth
//! curved surface reads as smooth; creases give large residuals at few vertices, which the
//! median ignores. The estimate is the median over the sampled vertices (mm).

use super::grid::PointGrid;
use super::surface::Surface;
use nalgebra::{Matrix3, Point3, SMatrix, SVector, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Most vertices examined.
pub const NOISE_SAMPLES: usize = 800;
/// Fewest neighbours a local fit needs (6 parameters and some redundancy).
const MIN_NEIGHBOURS: usize = 12;
/// Neighbours a local fit uses.
pub const NEIGHBOURS: usize = 16;

/// The surface roughness found.
#[derive(Clone, Copy, Debug)]
pub struct NoiseEstimate {
    /// Median local RMS deviation from a smooth quadric (mm); 0 when no vertex had enough
    /// neighbours (a coarse CAD mesh whose vertices lie on its surfaces).
    pub sigma_mm: f64,
    /// How many vertices gave a fit.
    pub samples: usize,
}

/// Principal frame of points around `centre`: (u, v, w) with w the direction of least spread,
/// and the ratio of the middle to the largest spread (near 0 for points along a line).
pub fn principal_frame(points: &[Point3<f64>], centre: &Point3<f64>) -> (Matrix3<f64>, f64) {
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p - centre;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let u: Vector3<f64> = eig.eigenvectors.column(order[0]).into();
    let v: Vector3<f64> = eig.eigenvectors.column(order[1]).into();
    let w = u.cross(&v);
    let spread = if eig.eigenvalues[order[0]] > 0.0 { eig.eigenvalues[order[1]] / eig.eigenvalues[order[0]] } else { 0.0 };
    (Matrix3::from_columns(&[u, v, w]), spread)
}

/// RMS residual of the height-field quadric through `points` in `frame` about `centre`, or
/// `None` when the fit is ill-posed.
fn quadric_residual(points: &[Point3<f64>], centre: &Point3<f64>, frame: &Matrix3<f64>) -> Option<f64> {
    let mut ata = SMatrix::<f64, 6, 6>::zeros();
    let mut atb = SVector::<f64, 6>::zeros();
    let local: Vec<Vector3<f64>> = points.iter().map(|p| frame.transpose() * (p - centre)).collect();
    let scale = local.iter().map(|l| l.x.abs().max(l.y.abs())).fold(0.0, f64::max).max(1e-12);
    for l in &local {
        let (u, v) = (l.x / scale, l.y / scale);
        let row = SVector::<f64, 6>::from([u * u, u * v, v * v, u, v, 1.0]);
        ata += row * row.transpose();
        atb += row * l.z;
    }
    let sol = ata.cholesky()?.solve(&atb);
    let mut ss = 0.0;
    for l in &local {
        let (u, v) = (l.x / scale, l.y / scale);
        let row = SVector::<f64, 6>::from([u * u, u * v, v * v, u, v, 1.0]);
        let r = l.z - row.dot(&sol);
        ss += r * r;
    }
    let dof = points.len().saturating_sub(6).max(1) as f64;
    Some((ss / dof).sqrt())
}

/// Estimates the surface noise of `s` (see the module doc), choosing vertices with `rng`.
/// Each fit uses the [`NEIGHBOURS`] nearest welded vertices, so the patch stays small against
/// the surface's curvature even on coarse meshes.
pub fn estimate_noise(s: &Surface, rng: &mut ChaCha8Rng) -> NoiseEstimate {
    let grid = PointGrid::new(&s.positions, s.median_edge.max(1e-9));
    let n = s.positions.len();
    let picks: Vec<usize> = if n <= NOISE_SAMPLES { (0..n).collect() } else { (0..NOISE_SAMPLES).map(|_| rng.gen_range(0..n)).collect() };
    use rayon::prelude::*;
    let mut found: Vec<f64> = picks
        .par_iter()
        .filter_map(|&i| {
            let c = s.positions[i];
            let mut near = Vec::new();
            let mut r = s.median_edge;
            for _ in 0..6 {
                near.clear();
                grid.within(&c, r, &mut near);
                if near.len() >= NEIGHBOURS {
                    break;
                }
                r *= 1.5;
            }
            if near.len() < MIN_NEIGHBOURS {
                return None;
            }
            near.sort_by(|&a, &b| (s.positions[a as usize] - c).norm_squared().total_cmp(&(s.positions[b as usize] - c).norm_squared()));
            near.truncate(NEIGHBOURS);
            let pts: Vec<Point3<f64>> = near.iter().map(|&j| s.positions[j as usize]).collect();
            let (frame, spread) = principal_frame(&pts, &c);
            if spread < 0.05 {
                return None;
            }
            quadric_residual(&pts, &c, &frame)
        })
        .collect();
    if found.is_empty() {
        return NoiseEstimate { sigma_mm: 0.0, samples: 0 };
    }
    found.sort_by(f64::total_cmp);
    NoiseEstimate { sigma_mm: found[found.len() / 2], samples: found.len() }
}
