//! Nearest-point queries on a uniform grid (for symmetry tests and target-to-object maps).

use nalgebra::Point3;
use crate::hashing::HashMap;

/// A uniform hash grid over a point set.
#[derive(Clone, Debug)]
pub struct PointGrid {
    points: Vec<Point3<f64>>,
    cell: f64,
    cells: HashMap<(i64, i64, i64), Vec<u32>>,
}

impl PointGrid {
    /// Indexes `points` with cubic cells of edge `cell` (> 0).
    pub fn new(points: Vec<Point3<f64>>, cell: f64) -> Self {
        let cell = if cell > 0.0 { cell } else { 1.0 };
        let mut cells: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::default();
        for (i, p) in points.iter().enumerate() {
            cells.entry(Self::key(p, cell)).or_default().push(i as u32);
        }
        PointGrid { points, cell, cells }
    }

    fn key(p: &Point3<f64>, cell: f64) -> (i64, i64, i64) {
        ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64)
    }

    /// Index of and distance to the nearest point (`None` for an empty set).
    pub fn nearest(&self, q: &Point3<f64>) -> Option<(usize, f64)> {
        if self.points.is_empty() {
            return None;
        }
        let k = Self::key(q, self.cell);
        let mut best: Option<(usize, f64)> = None;
        let mut r: i64 = 0;
        loop {
            for dx in -r..=r {
                for dy in -r..=r {
                    for dz in -r..=r {
                        if dx.abs().max(dy.abs()).max(dz.abs()) != r {
                            continue;
                        }
                        if let Some(list) = self.cells.get(&(k.0 + dx, k.1 + dy, k.2 + dz)) {
                            for &i in list {
                                let d = (self.points[i as usize] - q).norm();
                                if best.is_none_or(|b| d < b.1) {
                                    best = Some((i as usize, d));
                                }
                            }
                        }
                    }
                }
            }
            // Every point within r * cell of q has been seen once ring r is done.
            if let Some(b) = best {
                if b.1 <= r as f64 * self.cell {
                    return best;
                }
            }
            r += 1;
            if r > 4096 {
                return best;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_nearest_matches_a_linear_scan() {
        let pts: Vec<Point3<f64>> =
            (0..200).map(|i| Point3::new((i as f64 * 0.37).sin(), (i as f64 * 0.91).cos(), (i as f64 * 0.13).sin())).collect();
        let g = PointGrid::new(pts.clone(), 0.1);
        for q in [Point3::new(0.3, -0.2, 0.1), Point3::new(2.0, 2.0, 2.0)] {
            let lin = pts.iter().map(|p| (p - q).norm()).fold(f64::INFINITY, f64::min);
            assert!((g.nearest(&q).unwrap().1 - lin).abs() < 1e-12);
        }
    }
}
