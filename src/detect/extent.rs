//! Where a found primitive really is that shape: a cylinder's axial extent, arc and taper; a
//! plane's footprint and the largest disc that fits on it.
//!
//! * Cylinder ([`cylinder_profile`]): inlier samples binned along the axis and into 10-degree
//!   sectors around it; a bin is cylindrical when it covers at least 60 degrees and half of
//!   what the well-covered bins (90th percentile) cover; the extent is the longest run of such
//!   bins (one-bin gaps bridged). Over that extent the radial residual is fitted by a quadratic
//!   in the axial position: its peak-to-peak swing is the *taper* (a cone's slope, a sphere's or
//!   a torus's bulge), which a cylinder must not have.
//! * Plane ([`PlaneRegion`]): inlier samples rasterised into a grid in the plane; cells can be
//!   blocked (something stands in front of them); the largest inscribed disc of the free cells
//!   comes from an exact Euclidean distance transform (Felzenszwalb and Huttenlocher, "Distance
//!   transforms of sampled functions", Theory of Computing 8, 2012).

use super::sampling::samples;
use super::surface::Surface;
use crate::geom::perpendicular_pair;
use nalgebra::{Point3, SMatrix, SVector, Vector3};

/// Angular sectors around a cylinder's axis.
pub const SECTORS: usize = 36;
/// Fewest sectors a cylindrical bin covers (60 degrees).
const MIN_SECTORS: usize = 6;

/// How a cylinder's inliers spread along and around its axis.
#[derive(Clone, Copy, Debug)]
pub struct AxialProfile {
    /// Start of the cylindrical extent along the axis (mm from the cylinder's point).
    pub start: f64,
    /// End of it.
    pub end: f64,
    /// Median angle covered around the axis over the extent (degrees).
    pub arc_deg: f64,
    /// Peak-to-peak swing of the radial residual's quadratic trend over the extent (mm).
    pub taper_mm: f64,
    /// Peak-to-peak swing of the radial residual's second harmonic around the axis (mm): how
    /// far the section is out of round (an oval, a flattened tube).
    pub ovality_mm: f64,
    /// Inlier area inside the extent (mm^2).
    pub area: f64,
    /// The 10-degree sectors around the axis (from `perpendicular_pair(axis).0`, counter-
    /// clockwise about the axis) that inliers inside the extent cover.
    pub sectors: [bool; SECTORS],
}

impl AxialProfile {
    /// True when `p` lies in one of the covered sectors around the axis through `point`.
    pub fn in_sectors(&self, point: &Point3<f64>, axis: &Vector3<f64>, p: &Point3<f64>) -> bool {
        self.sectors[sector_of(point, axis, p)]
    }
}

/// The 10-degree sector around the axis through `point` that `p` lies in.
pub fn sector_of(point: &Point3<f64>, axis: &Vector3<f64>, p: &Point3<f64>) -> usize {
    let (u, v) = perpendicular_pair(axis);
    let d = p - point;
    let phi = d.dot(&v).atan2(d.dot(&u));
    (((phi + std::f64::consts::PI) / std::f64::consts::TAU * SECTORS as f64) as usize).min(SECTORS - 1)
}

/// Spacing (mm) of sample points on `area` mm^2 of surface, no finer than `finest`, with at
/// most about `budget` points.
pub fn sample_spacing(finest: f64, area: f64, budget: f64) -> f64 {
    finest.max((area / budget).sqrt())
}

/// The axial profile of the cylinder (`point`, unit `axis`, `radius`) over `elements`.
pub fn cylinder_profile(s: &Surface, elements: &[u32], point: &Point3<f64>, axis: &Vector3<f64>, radius: f64, epsilon: f64) -> AxialProfile {
    let (u, v) = perpendicular_pair(axis);
    let area: f64 = elements.iter().map(|&t| s.area[t as usize]).sum();
    let arc_step = radius * std::f64::consts::TAU / SECTORS as f64;
    let spacing = sample_spacing((0.5 * s.median_edge).max(epsilon).min(arc_step), area, 30_000.0);
    let pts = samples(s, elements, spacing);
    let coords: Vec<(f64, usize, f64)> = pts
        .iter()
        .map(|(p, w)| {
            let d = p - point;
            let phi = d.dot(&v).atan2(d.dot(&u));
            let k = (((phi + std::f64::consts::PI) / std::f64::consts::TAU * SECTORS as f64) as usize).min(SECTORS - 1);
            (d.dot(axis), k, *w)
        })
        .collect();
    let (lo, hi) = coords.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| (a.min(c.0), b.max(c.0)));
    if !(hi > lo) {
        return AxialProfile { start: 0.0, end: 0.0, arc_deg: 0.0, taper_mm: 0.0, area: 0.0, sectors: [false; SECTORS], ovality_mm: 0.0 };
    }
    let bin = (2.0 * spacing).max((hi - lo) / 400.0);
    let nb = (((hi - lo) / bin).ceil() as usize).max(1);
    let mut cover = vec![[false; SECTORS]; nb];
    for &(t, k, _) in &coords {
        let b = (((t - lo) / bin) as usize).min(nb - 1);
        cover[b][k] = true;
    }
    let counts: Vec<usize> = cover.iter().map(|c| c.iter().filter(|&&x| x).count()).collect();
    let mut occupied: Vec<usize> = counts.iter().copied().filter(|&c| c > 0).collect();
    occupied.sort_unstable();
    let p90 = occupied.get(occupied.len() * 9 / 10).copied().unwrap_or(0);
    let need = MIN_SECTORS.max(p90.div_ceil(2));
    // Longest run of good bins, bridging single-bin gaps.
    let good: Vec<bool> = counts.iter().map(|&c| c >= need).collect();
    let (mut best, mut cur_start, mut gap) = ((0usize, 0usize), None::<usize>, 0usize);
    for b in 0..=nb {
        let ok = b < nb && good[b];
        match (ok, cur_start) {
            (true, None) => {
                cur_start = Some(b);
                gap = 0;
            }
            (true, Some(_)) => gap = 0,
            (false, Some(st)) => {
                gap += 1;
                let bridge = b + 1 < nb && good[b + 1] && gap == 1;
                if !bridge {
                    let end = b - gap + 1; // one past the last good bin
                    if end - st > best.1 - best.0 {
                        best = (st, end);
                    }
                    cur_start = None;
                }
            }
            (false, None) => {}
        }
    }
    if best.1 <= best.0 {
        return AxialProfile { start: lo, end: lo, arc_deg: 0.0, taper_mm: 0.0, area: 0.0, sectors: [false; SECTORS], ovality_mm: 0.0 };
    }
    let (start, end) = (lo + best.0 as f64 * bin, (lo + best.1 as f64 * bin).min(hi));
    let mut arcs: Vec<usize> = counts[best.0..best.1].iter().copied().filter(|&c| c > 0).collect();
    arcs.sort_unstable();
    let arc_deg = arcs.get(arcs.len() / 2).copied().unwrap_or(0) as f64 * 360.0 / SECTORS as f64;
    let inside: f64 = coords.iter().filter(|c| c.0 >= start && c.0 <= end).map(|c| c.2).sum();
    let mut sectors = [false; SECTORS];
    for row in &cover[best.0..best.1] {
        for (k, &c) in row.iter().enumerate() {
            sectors[k] |= c;
        }
    }
    // The radial residual's quadratic trend along the axis, over the extent.
    let half = 0.5 * (end - start);
    let mid = 0.5 * (start + end);
    let (ata, atb) = axial_normal_equations(s, elements, point, axis, (start, end), |q, ta| {
        let x = (ta - mid) / half.max(1e-9);
        (Vector3::new(1.0, x, x * x), q.norm() - radius)
    });
    let taper_mm = match ata.cholesky() {
        Some(ch) => {
            let c = ch.solve(&atb);
            let f = |x: f64| c[1] * x + c[2] * x * x;
            let mut vals = vec![f(-1.0), f(1.0)];
            if c[2].abs() > 1e-15 {
                let xs = -c[1] / (2.0 * c[2]);
                if xs.abs() < 1.0 {
                    vals.push(f(xs));
                }
            }
            let (mn, mx) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
            mx - mn
        }
        None => 0.0,
    };
    // Out of round: the residual's harmonics around the axis (the first absorbs an off-centre
    // axis, the second is the oval).
    let (u, v) = perpendicular_pair(axis);
    let (ata6, atb6) = axial_normal_equations(s, elements, point, axis, (start, end), |q, _| {
        let phi = q.dot(&v).atan2(q.dot(&u));
        (SVector::<f64, 5>::from([1.0, phi.cos(), phi.sin(), (2.0 * phi).cos(), (2.0 * phi).sin()]), q.norm() - radius)
    });
    let ovality_mm = match ata6.cholesky() {
        Some(ch) => {
            let c = ch.solve(&atb6);
            2.0 * (c[3] * c[3] + c[4] * c[4]).sqrt()
        }
        None => 0.0,
    };
    AxialProfile { start, end, arc_deg, taper_mm, area: inside, sectors, ovality_mm }
}

/// Least-squares normal equations `(A^T A, A^T b)` over the corner points of `elements` whose
/// coordinate along unit `axis` from `point` lies in `start..=end`: `row(q, ta)` gives a corner's
/// row of `A` and its entry of `b` from its offset `q` off the axis and its axial coordinate `ta`.
fn axial_normal_equations<const N: usize>(
    s: &Surface,
    elements: &[u32],
    point: &Point3<f64>,
    axis: &Vector3<f64>,
    (start, end): (f64, f64),
    row: impl Fn(&Vector3<f64>, f64) -> (SVector<f64, N>, f64),
) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
    let mut ata = SMatrix::<f64, N, N>::zeros();
    let mut atb = SVector::<f64, N>::zeros();
    for &t in elements {
        for c in s.corner_points(t as usize) {
            let d = c - point;
            let ta = d.dot(axis);
            if ta < start || ta > end {
                continue;
            }
            let (r, b) = row(&(d - axis * ta), ta);
            ata += r * r.transpose();
            atb += r * b;
        }
    }
    (ata, atb)
}

/// How much a plane's surface bulges: the peak-to-peak swing, over its own corner points, of the
/// least-squares quadric `h = a u^2 + b uv + c v^2 + d u + e v + f` of their heights above the
/// plane (`point`, unit `normal`), constant left out (mm). A flat face, however noisy, swings
/// by almost nothing; a curved patch that only fits within the tolerance swings by about it.
pub fn plane_bulge(s: &Surface, elements: &[u32], point: &Point3<f64>, normal: &Vector3<f64>) -> f64 {
    use nalgebra::{SMatrix, SVector};
    let (a, b) = perpendicular_pair(normal);
    let mut local = Vec::with_capacity(elements.len() * 3);
    for &t in elements {
        for c in s.corner_points(t as usize) {
            let d = c - point;
            local.push((d.dot(&a), d.dot(&b), d.dot(normal)));
        }
    }
    let scale = local.iter().map(|l| l.0.abs().max(l.1.abs())).fold(0.0, f64::max).max(1e-9);
    let row = |u: f64, v: f64| SVector::<f64, 6>::from([u * u, u * v, v * v, u, v, 1.0]);
    let mut ata = SMatrix::<f64, 6, 6>::zeros();
    let mut atb = SVector::<f64, 6>::zeros();
    for &(u, v, h) in &local {
        let r = row(u / scale, v / scale);
        ata += r * r.transpose();
        atb += r * h;
    }
    let Some(ch) = ata.cholesky() else { return 0.0 };
    let c = ch.solve(&atb);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &(u, v, _) in &local {
        let q = row(u / scale, v / scale).dot(&c) - c[5];
        lo = lo.min(q);
        hi = hi.max(q);
    }
    if hi >= lo {
        hi - lo
    } else {
        0.0
    }
}

/// A plane's footprint as a grid of cells in the plane (u, v): covered by its inliers, and
/// free (nothing of the object in front of it).
#[derive(Clone, Debug)]
pub struct PlaneRegion {
    /// Unit in-plane direction of the footprint's longest spread.
    pub u: Vector3<f64>,
    /// `normal x u`.
    pub v: Vector3<f64>,
    /// Unit plane normal.
    pub normal: Vector3<f64>,
    /// World position of the grid's corner (cell (0, 0)'s lower corner), on the plane.
    pub origin: Point3<f64>,
    /// Cell side (mm).
    pub cell: f64,
    /// Cells along u and v.
    pub dims: (usize, usize),
    /// Cells covered by inliers (row-major, u fastest).
    pub covered: Vec<bool>,
    /// Cells something stands in front of.
    pub blocked: Vec<bool>,
}

impl PlaneRegion {
    /// The footprint of `elements` on the plane (`point`, unit `normal`).
    pub fn new(s: &Surface, elements: &[u32], point: &Point3<f64>, normal: &Vector3<f64>) -> PlaneRegion {
        let area: f64 = elements.iter().map(|&t| s.area[t as usize]).sum();
        let cell0 = (0.5 * s.median_edge).max(area.sqrt() / 200.0).max(1e-3);
        let pts = samples(s, elements, 0.5 * cell0);
        // In-plane principal direction.
        let (a, b) = perpendicular_pair(normal);
        let w: f64 = pts.iter().map(|p| p.1).sum::<f64>().max(1e-300);
        let c = pts.iter().fold(Vector3::zeros(), |acc, (p, k)| acc + (p - point) * *k) / w;
        let (mut saa, mut sab, mut sbb) = (0.0, 0.0, 0.0);
        for (p, k) in &pts {
            let d = p - point - c;
            let (x, y) = (d.dot(&a), d.dot(&b));
            saa += k * x * x;
            sab += k * x * y;
            sbb += k * y * y;
        }
        let theta = 0.5 * (2.0 * sab).atan2(saa - sbb);
        let u = a * theta.cos() + b * theta.sin();
        let v = normal.cross(&u);
        let (mut ulo, mut uhi, mut vlo, mut vhi) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for (p, _) in &pts {
            let d = p - point;
            ulo = ulo.min(d.dot(&u));
            uhi = uhi.max(d.dot(&u));
            vlo = vlo.min(d.dot(&v));
            vhi = vhi.max(d.dot(&v));
        }
        if pts.is_empty() {
            (ulo, uhi, vlo, vhi) = (0.0, 0.0, 0.0, 0.0);
        }
        // At most 512 cells a side.
        let cell = cell0.max((uhi - ulo).max(vhi - vlo) / 510.0);
        let origin = point + u * (ulo - cell) + v * (vlo - cell);
        let dims = ((((uhi - ulo) / cell).ceil() as usize) + 3, (((vhi - vlo) / cell).ceil() as usize) + 3);
        let mut covered = vec![false; dims.0 * dims.1];
        let fine = samples(s, elements, 0.5 * cell);
        for (p, _) in &fine {
            if let Some(i) = cell_of(&origin, &u, &v, cell, dims, p) {
                covered[i] = true;
            }
        }
        let blocked = vec![false; covered.len()];
        PlaneRegion { u, v, normal: *normal, origin, cell, dims, covered, blocked }
    }

    /// The grid cell `p` projects into, if inside the grid.
    pub fn cell_index(&self, p: &Point3<f64>) -> Option<usize> {
        cell_of(&self.origin, &self.u, &self.v, self.cell, self.dims, p)
    }

    /// Size of the covered footprint along u and v (mm).
    pub fn size_mm(&self) -> [f64; 2] {
        let (mut ilo, mut ihi, mut jlo, mut jhi) = (usize::MAX, 0, usize::MAX, 0);
        for j in 0..self.dims.1 {
            for i in 0..self.dims.0 {
                if self.covered[j * self.dims.0 + i] {
                    ilo = ilo.min(i);
                    ihi = ihi.max(i);
                    jlo = jlo.min(j);
                    jhi = jhi.max(j);
                }
            }
        }
        if ilo == usize::MAX {
            return [0.0, 0.0];
        }
        [(ihi - ilo + 1) as f64 * self.cell, (jhi - jlo + 1) as f64 * self.cell]
    }

    /// The largest disc of covered, unblocked cells: its centre (on the plane) and radius
    /// (mm; conservative by one cell, since a covered cell may be only partly covered).
    pub fn inscribed_disc(&self) -> (Point3<f64>, f64) {
        let (nu, nv) = self.dims;
        // Larger than any squared distance in the grid, small enough to keep q^2 exact.
        let far = (4 * (nu + nv) * (nu + nv)) as f64;
        let mut f: Vec<f64> = (0..nu * nv).map(|i| if self.covered[i] && !self.blocked[i] { far } else { 0.0 }).collect();
        // Rows then columns: exact squared distances (in cells) to the nearest unusable cell.
        for j in 0..nv {
            let row: Vec<f64> = f[j * nu..(j + 1) * nu].to_vec();
            f[j * nu..(j + 1) * nu].copy_from_slice(&distance_transform_1d(&row));
        }
        for i in 0..nu {
            let col: Vec<f64> = (0..nv).map(|j| f[j * nu + i]).collect();
            for (j, d) in distance_transform_1d(&col).into_iter().enumerate() {
                f[j * nu + i] = d;
            }
        }
        let (mut best, mut at) = (0.0, 0usize);
        for (k, &d) in f.iter().enumerate() {
            if d > best {
                best = d;
                at = k;
            }
        }
        let (i, j) = (at % nu, at / nu);
        let centre = self.origin + self.u * ((i as f64 + 0.5) * self.cell) + self.v * ((j as f64 + 0.5) * self.cell);
        let radius = ((best.sqrt() - 1.0) * self.cell).max(0.0);
        (centre, radius)
    }
}

fn cell_of(origin: &Point3<f64>, u: &Vector3<f64>, v: &Vector3<f64>, cell: f64, dims: (usize, usize), p: &Point3<f64>) -> Option<usize> {
    let d = p - origin;
    let (x, y) = (d.dot(u) / cell, d.dot(v) / cell);
    if x < 0.0 || y < 0.0 {
        return None;
    }
    let (i, j) = (x as usize, y as usize);
    (i < dims.0 && j < dims.1).then_some(j * dims.0 + i)
}

/// Exact 1-D squared Euclidean distance transform of the sampled function `f` (lower envelope
/// of the parabolas rooted at each sample).
pub fn distance_transform_1d(f: &[f64]) -> Vec<f64> {
    let n = f.len();
    if n == 0 {
        return Vec::new();
    }
    let mut d = vec![0.0; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0.0f64; n + 1];
    let mut k = 0usize;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        loop {
            let p = v[k];
            let s = ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            // z[0] is minus infinity, so k never drops below 0.
            if s <= z[k] {
                k -= 1;
                continue;
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f64::INFINITY;
            break;
        }
    }
    let mut k = 0usize;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        *dq = (q as f64 - p as f64).powi(2) + f[p];
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_1d_transform_gives_squared_distances_to_the_zeros() {
        let far = 1e6;
        let f = [far, 0.0, far, far, far, 0.0, far];
        let d = distance_transform_1d(&f);
        assert_eq!(d, vec![1.0, 0.0, 1.0, 4.0, 1.0, 0.0, 1.0]);
    }
}
