//! Evenly spread points on mesh elements, for measuring extents and coverage.
//!
//! Element `t` is cut into k x k similar sub-triangles (k the smallest count that makes each
//! sub-edge at most `spacing`); their centroids, each carrying area / k^2, stand for it.
//! Deterministic (no random choice), so extents do not depend on the seed.

use super::surface::Surface;
use nalgebra::Point3;

/// Most sub-triangles per side (keeps a huge element from producing millions of points).
const MAX_SPLIT: usize = 64;

/// Appends the sample points of element `t` with their areas to `out`.
pub fn element_samples(s: &Surface, t: usize, spacing: f64, out: &mut Vec<(Point3<f64>, f64)>) {
    let [a, b, c] = s.corner_points(t);
    let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
    let k = ((longest / spacing.max(1e-9)).ceil() as usize).clamp(1, MAX_SPLIT);
    let w = s.area[t] / (k * k) as f64;
    let (e1, e2) = ((b - a) / k as f64, (c - a) / k as f64);
    for i in 0..k {
        for j in 0..k - i {
            // Upright sub-triangle (i, j), (i+1, j), (i, j+1).
            let base = a + e1 * i as f64 + e2 * j as f64;
            out.push((base + (e1 + e2) / 3.0, w));
            // Inverted one (i+1, j), (i+1, j+1)... exists when i + j + 1 < k.
            if i + j + 1 < k {
                out.push((base + (e1 * 2.0 + e2 * 2.0) / 3.0, w));
            }
        }
    }
}

/// Sample points of every listed element.
pub fn samples(s: &Surface, elements: &[u32], spacing: f64) -> Vec<(Point3<f64>, f64)> {
    let mut out = Vec::new();
    for &t in elements {
        element_samples(s, t as usize, spacing, &mut out);
    }
    out
}

/// The weighted `trim`-quantile and (1 - `trim`)-quantile of `(x - origin) . dir` over the
/// weighted points: a range that ignores the few stray samples at the ends.
pub fn range_along(points: &[(Point3<f64>, f64)], origin: &Point3<f64>, dir: &nalgebra::Vector3<f64>, trim: f64) -> (f64, f64) {
    let mut v: Vec<(f64, f64)> = points.iter().map(|(p, w)| ((p - origin).dot(dir), *w)).collect();
    if v.is_empty() {
        return (0.0, 0.0);
    }
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = v.iter().map(|x| x.1).sum();
    let quantile = |q: f64| {
        let target = q * total;
        let mut acc = 0.0;
        for &(x, w) in &v {
            acc += w;
            if acc >= target {
                return x;
            }
        }
        v[v.len() - 1].0
    };
    (quantile(trim), quantile(1.0 - trim))
}

/// The weighted mean of `(x - origin) . dir` over the weighted points.
pub fn mean_along(points: &[(Point3<f64>, f64)], origin: &Point3<f64>, dir: &nalgebra::Vector3<f64>) -> f64 {
    let w: f64 = points.iter().map(|p| p.1).sum();
    points.iter().map(|(p, k)| (p - origin).dot(dir) * k).sum::<f64>() / w.max(1e-300)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;

    #[test]
    fn samples_carry_the_whole_area_and_stay_inside() {
        let m = Mesh::new(vec![Point3::new(0.0, 0.0, 0.0), Point3::new(10.0, 0.0, 0.0), Point3::new(0.0, 4.0, 0.0)], vec![[0, 1, 2]]);
        let s = Surface::new(&m).unwrap();
        let mut out = Vec::new();
        element_samples(&s, 0, 1.0, &mut out);
        // The longest edge (the hypotenuse, sqrt(116) = 10.8 mm) is cut into 11: 11^2 pieces.
        assert_eq!(out.len(), 121);
        assert!((out.iter().map(|p| p.1).sum::<f64>() - 20.0).abs() < 1e-9);
        assert!(out.iter().all(|(p, _)| p.x >= 0.0 && p.y >= 0.0 && p.x / 10.0 + p.y / 4.0 <= 1.0));
    }
}
