//! A uniform hash grid over points for fixed-radius neighbour queries.
//!
//! Points (#P, world mm) are bucketed into cubes of side `cell`; [`PointGrid::within`] visits
//! only the cubes a query ball overlaps, so a query costs about the number of points near it.

use nalgebra::Point3;
use crate::hashing::HashMap;

/// Points bucketed by cube.
pub struct PointGrid {
    cell: f64,
    buckets: HashMap<(i64, i64, i64), Vec<u32>>,
    points: Vec<Point3<f64>>,
}

impl PointGrid {
    /// Buckets `points` into cubes of side `cell` (mm, > 0).
    pub fn new(points: &[Point3<f64>], cell: f64) -> Self {
        let cell = if cell.is_finite() && cell > 0.0 { cell } else { 1.0 };
        let mut buckets: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::default();
        for (i, p) in points.iter().enumerate() {
            buckets.entry(key(p, cell)).or_default().push(i as u32);
        }
        PointGrid { cell, buckets, points: points.to_vec() }
    }

    /// Indices of the points within `radius` of `p` (inclusive), appended to `out` in a fixed
    /// order (cube by cube, insertion order inside a cube).
    pub fn within(&self, p: &Point3<f64>, radius: f64, out: &mut Vec<u32>) {
        let r2 = radius * radius;
        let lo = key(&(p - nalgebra::Vector3::repeat(radius)), self.cell);
        let hi = key(&(p + nalgebra::Vector3::repeat(radius)), self.cell);
        for x in lo.0..=hi.0 {
            for y in lo.1..=hi.1 {
                for z in lo.2..=hi.2 {
                    if let Some(list) = self.buckets.get(&(x, y, z)) {
                        out.extend(list.iter().copied().filter(|&i| (self.points[i as usize] - p).norm_squared() <= r2));
                    }
                }
            }
        }
    }
}

fn key(p: &Point3<f64>, cell: f64) -> (i64, i64, i64) {
    ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_radius_query_finds_exactly_the_points_inside() {
        let pts: Vec<Point3<f64>> = (0..1000).map(|i| Point3::new((i % 10) as f64, ((i / 10) % 10) as f64, (i / 100) as f64)).collect();
        let g = PointGrid::new(&pts, 1.5);
        let q = Point3::new(4.2, 5.1, 3.3);
        let mut got = Vec::new();
        g.within(&q, 2.0, &mut got);
        got.sort();
        let want: Vec<u32> = (0..1000u32).filter(|&i| (pts[i as usize] - q).norm() <= 2.0).collect();
        assert_eq!(got, want);
    }
}
