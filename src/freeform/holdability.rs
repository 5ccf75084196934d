//! Holdability: how strongly a set of covered triangles blocks every rigid motion of the object.
//!
//! Frame: the target mesh centred and scaled into the unit box (see [`super::UnitFrame`]).
//! Contact `i` is the barycentre `p_i` of triangle `i` with the object's **outward** unit normal
//! `n_i`. A rigid motion is a twist `xi = (omega, v)` (omega first); contact `i` moves with
//! `u_i = v + omega x p_i`. The shell sits outside the surface, so it blocks the object when the
//! object moves *into* it, i.e. along its outward normal:
//!
//! ```text
//! b_i(xi) = a_i * max(0, n_i . u_i) = a_i * max(0, J_i . xi),   J_i = (p_i x n_i ; n_i)
//! ```
//!
//! with `a_i` the triangle's area (as a fraction of the whole target's area). The blocking
//! function `f_T(xi) = sum_{i in T} b_i(xi)` is convex and positively homogeneous; it is the
//! support function of the zonotope `sum_i [0, a_i J_i]`, so its minimum over unit twists is
//! the distance from the origin to that zonotope's boundary. The holdability
//! `H(T) = min f_T(xi)` over unit twists outside the excluded free-motion cones
//! ([`MotionExclusion`]).
//!
//! The certified value (a bracket from a global branch and bound) is [`super::certify`]'s; the
//! local minimiser here is its warm start and the growth's quick witness of failing prefixes.
//!
//! The minimiser ([`min_blocking`]) is a multi-start projected descent on the sphere: seeds are
//! the 12 signed axes, the 12 signed eigenvectors of `sum a_i J_i J_i^T` and 40 fixed
//! quasi-random twists (all pushed out of the excluded cones); the best 6 are refined by
//! Riemannian gradient descent on a Huber-smoothed `f` with shrinking smoothing (0.05 -> 0.0004)
//! and backtracking steps, each iterate projected back out of the excluded cones. The returned
//! value is the exact `f` at the best feasible twist visited, hence always an upper bound of the
//! true minimum; tests compare it with brute-force sampling.

use crate::mesh::Mesh;
use nalgebra::{Matrix6, SymmetricEigen, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A twist `(omega_x, omega_y, omega_z, v_x, v_y, v_z)` in the unit-box frame.
pub type Twist = Vector6<f64>;

/// Per-triangle contact data of a target surface (unit-box frame).
#[derive(Clone, Debug)]
pub struct Contacts {
    /// `J_i = (p_i x n_i ; n_i)` per triangle (zero for a degenerate triangle).
    pub jac: Vec<[f64; 6]>,
    /// Triangle area divided by the total area of the target (sums to 1).
    pub area: Vec<f64>,
    /// Contact points `p_i` (triangle barycentres, unit-box frame).
    pub points: Vec<[f64; 3]>,
}

impl Contacts {
    /// Contact data of every triangle of `unit_mesh` (a mesh already in the unit-box frame).
    pub fn from_mesh(unit_mesh: &Mesh) -> Self {
        let n = unit_mesh.triangles.len();
        let mut jac = Vec::with_capacity(n);
        let mut area = Vec::with_capacity(n);
        let mut points = Vec::with_capacity(n);
        for t in 0..n {
            let nrm = unit_mesh.normal(t);
            let p = unit_mesh.barycentre(t).coords;
            let m = p.cross(&nrm);
            jac.push([m.x, m.y, m.z, nrm.x, nrm.y, nrm.z]);
            area.push(unit_mesh.triangle_area(t));
            points.push([p.x, p.y, p.z]);
        }
        let total: f64 = area.iter().sum();
        if total > 0.0 {
            area.iter_mut().for_each(|a| *a /= total);
        }
        Contacts { jac, area, points }
    }

    /// Contacts from outward unit normals `n_i`, points `p_i` and weights `a_i` (any scale).
    pub fn from_normals(normals: &[Vector3<f64>], points: &[Vector3<f64>], area: &[f64]) -> Self {
        let jac = normals
            .iter()
            .zip(points)
            .map(|(n, p)| {
                let m = p.cross(n);
                [m.x, m.y, m.z, n.x, n.y, n.z]
            })
            .collect();
        Contacts { jac, area: area.to_vec(), points: points.iter().map(|p| [p.x, p.y, p.z]).collect() }
    }

    /// The rows of the listed triangles, gathered for fast evaluation.
    pub fn gather(&self, tris: &[usize]) -> Contacts {
        Contacts {
            jac: tris.iter().map(|&t| self.jac[t]).collect(),
            area: tris.iter().map(|&t| self.area[t]).collect(),
            points: tris.iter().map(|&t| self.points[t]).collect(),
        }
    }

    /// Number of contacts.
    pub fn len(&self) -> usize {
        self.jac.len()
    }

    /// True without contacts.
    pub fn is_empty(&self) -> bool {
        self.jac.is_empty()
    }

    /// `n_i . u_i(xi)` for triangle `i`: positive when the motion pushes the object into a shell
    /// covering triangle `i` (the triangle blocks it).
    pub fn normal_velocity(&self, i: usize, xi: &Twist) -> f64 {
        dot(&self.jac[i], xi)
    }

    /// Velocity `u_i = v + omega x p_i` of contact `i` under `xi`.
    pub fn point_velocity(&self, i: usize, xi: &Twist) -> Vector3<f64> {
        let p = Vector3::from(self.points[i]);
        Vector3::new(xi[3], xi[4], xi[5]) + Vector3::new(xi[0], xi[1], xi[2]).cross(&p)
    }

    /// The blocking sum `f(xi) = sum_i a_i max(0, J_i . xi)` over all contacts.
    pub fn blocking(&self, xi: &Twist) -> f64 {
        self.jac.iter().zip(&self.area).map(|(j, a)| a * dot(j, xi).max(0.0)).sum()
    }
}

#[inline]
fn dot(j: &[f64; 6], x: &Twist) -> f64 {
    j[0] * x[0] + j[1] * x[1] + j[2] * x[2] + j[3] * x[3] + j[4] * x[4] + j[5] * x[5]
}

/// The twists excluded from the minimisation (the paper's Eq. 6): a unit twist `u` is
/// excluded when `psi . u > cos` for some cone axis `psi` (unit), i.e. when it lies within the
/// cone of half-angle `acos(cos)` (60 degrees for `cos = 0.5`) around a free motion.
///
/// The axes are the user's free rays (free in one sense only: a lift direction, which a shell
/// below the object must still resist in the opposite sense), one-way intrinsic free motions,
/// and unit samples of the intrinsic free subspace in both senses
/// ([`super::free_motion::sample_subspace`]: a sphere's rotations, a cylinder's spin).
#[derive(Clone, Debug)]
pub struct MotionExclusion {
    axes: Vec<Twist>,
    cosine: f64,
    basis: Vec<Twist>,
    rays: Vec<Twist>,
    samples: usize,
}

impl MotionExclusion {
    /// Builds the exclusion: `subspace` vectors are orthonormalised (dependent ones dropped)
    /// and sampled in both senses, `rays` normalised (components in the subspace removed; a
    /// ray inside it adds nothing). `cosine` is Eq. 6's alpha (0.5: a 60 degree half-angle).
    pub fn new(subspace: &[Twist], rays: &[Twist], cosine: f64) -> Self {
        let basis = orthonormalise(subspace);
        let mut axes = super::free_motion::sample_subspace(&basis);
        let samples = axes.len();
        let mut out = Vec::new();
        for r in rays {
            let n = r.norm();
            if !(n > 1e-12) {
                continue;
            }
            let mut perp = *r;
            for b in &basis {
                perp -= b * b.dot(&perp);
            }
            if perp.norm() > 1e-9 * n {
                out.push(r / n);
                axes.push(r / n);
            }
        }
        MotionExclusion { axes, cosine, basis, rays: out, samples }
    }

    /// Nothing excluded.
    pub fn none() -> Self {
        MotionExclusion { axes: Vec::new(), cosine: 1.0, basis: Vec::new(), rays: Vec::new(), samples: 0 }
    }

    /// The same exclusion with further one-way free motions `rays` (unit or any length).
    pub fn with_rays(&self, rays: &[Twist]) -> Self {
        let mut all = self.rays.clone();
        all.extend_from_slice(rays);
        MotionExclusion::new(&self.basis, &all, self.cosine)
    }

    /// Every cone axis (unit): subspace samples first, then the rays.
    pub fn axes(&self) -> &[Twist] {
        &self.axes
    }

    /// Eq. 6's alpha: the cosine of the cones' half-angle.
    pub fn cosine(&self) -> f64 {
        self.cosine
    }

    /// The orthonormal basis of the intrinsic free subspace.
    pub fn subspace(&self) -> &[Twist] {
        &self.basis
    }

    /// Number of axes sampled from the subspace.
    pub fn subspace_samples(&self) -> usize {
        self.samples
    }

    /// The one-way free rays (unit).
    pub fn rays(&self) -> &[Twist] {
        &self.rays
    }

    /// True when nothing is excluded.
    pub fn is_empty(&self) -> bool {
        self.axes.is_empty()
    }

    /// The largest `psi . x / |x|` over the axes (-1 without axes).
    pub fn max_cosine(&self, x: &Twist) -> f64 {
        let n = x.norm();
        self.axes.iter().map(|a| a.dot(x) / n).fold(-1.0, f64::max)
    }

    /// True when the twist `x` (any length) is not excluded.
    pub fn allows(&self, x: &Twist) -> bool {
        self.axes.is_empty() || self.max_cosine(x) <= self.cosine
    }

    /// An allowed unit twist near `x` (each violated cone left across its boundary, the
    /// sampled subspace's cones all at once), or `None` when none was reached.
    pub fn push_out(&self, x: &Twist) -> Option<Twist> {
        let n = x.norm();
        if !(n > 0.0) {
            return None;
        }
        let mut u = x / n;
        if self.axes.is_empty() {
            return Some(u);
        }
        let target = self.cosine - 1e-9;
        let leave = |u: &Twist, psi: &Twist| -> Option<Twist> {
            let mut r = u - psi * psi.dot(u);
            if r.norm() < 1e-9 {
                r = (0..6)
                    .map(|k| {
                        let e = Twist::from_fn(|i, _| if i == k { 1.0 } else { 0.0 });
                        e - psi * psi[k]
                    })
                    .max_by(|a, b| a.norm().total_cmp(&b.norm()))?;
            }
            Some(psi * target + r.normalize() * (1.0 - target * target).max(0.0).sqrt())
        };
        // Directions met while leaving cones; when single moves cycle between cones (two
        // orthogonal free motions), leave all of them at once by projecting them out.
        let mut hit: Vec<Twist> = Vec::new();
        for round in 0..60 {
            let worst = self.axes.iter().enumerate().map(|(k, a)| (k, a.dot(&u))).max_by(|a, b| a.1.total_cmp(&b.1))?;
            if worst.1 <= self.cosine {
                return Some(u);
            }
            if worst.0 < self.samples {
                hit.extend_from_slice(&self.basis);
            } else {
                hit.push(self.axes[worst.0]);
            }
            if round >= 8 {
                let span = orthonormalise(&hit);
                let project = |x: &Twist| -> Twist {
                    let mut p = *x;
                    for b in &span {
                        p -= b * b.dot(&p);
                    }
                    p
                };
                let mut r = project(&u);
                if r.norm() < 1e-9 {
                    r = (0..6)
                        .map(|k| project(&Twist::from_fn(|i, _| if i == k { 1.0 } else { 0.0 })))
                        .max_by(|a, b| a.norm().total_cmp(&b.norm()))?;
                    if r.norm() < 1e-9 {
                        return None;
                    }
                }
                u = r.normalize();
                continue;
            }
            if worst.0 < self.samples {
                // Leave the sampled subspace's tube at once: at angle acos(target) from the
                // subspace every sample's cosine is at most `target`.
                let mut s = Twist::zeros();
                for b in &self.basis {
                    s += b * b.dot(&u);
                }
                let mut rest = u - s;
                if rest.norm() < 1e-9 {
                    rest = (0..6)
                        .map(|k| {
                            let e = Twist::from_fn(|i, _| if i == k { 1.0 } else { 0.0 });
                            let mut p = e;
                            for b in &self.basis {
                                p -= b * b.dot(&e);
                            }
                            p
                        })
                        .max_by(|a, b| a.norm().total_cmp(&b.norm()))?;
                    if rest.norm() < 1e-9 {
                        return None;
                    }
                }
                let s = if s.norm() > 1e-12 { s.normalize() } else { return None };
                u = s * target + rest.normalize() * (1.0 - target * target).max(0.0).sqrt();
            } else {
                u = leave(&u, &self.axes[worst.0])?;
            }
        }
        None
    }
}

fn orthonormalise(v: &[Twist]) -> Vec<Twist> {
    let mut basis: Vec<Twist> = Vec::new();
    for x in v {
        let mut x = *x;
        for b in &basis {
            x -= b * b.dot(&x);
        }
        if x.norm() > 1e-6 {
            basis.push(x.normalize());
        }
    }
    basis
}

/// The result of [`min_blocking`].
#[derive(Clone, Copy, Debug)]
pub struct MinBlocking {
    /// The minimum blocking sum found (exact value at `twist`).
    pub value: f64,
    /// The allowed unit twist reaching it (the weakest motion).
    pub twist: Twist,
}

/// Exact value, Huber-smoothed value and its gradient at `x`.
fn evaluate(c: &Contacts, x: &Twist, mu: f64) -> (f64, f64, Twist) {
    let mut exact = 0.0;
    let mut smooth = 0.0;
    let mut g = [0.0f64; 6];
    for (j, &a) in c.jac.iter().zip(&c.area) {
        let t = dot(j, x);
        if t <= 0.0 {
            continue;
        }
        exact += a * t;
        let w = if t >= mu {
            smooth += a * (t - 0.5 * mu);
            a
        } else {
            smooth += a * t * t / (2.0 * mu);
            a * t / mu
        };
        for k in 0..6 {
            g[k] += w * j[k];
        }
    }
    (exact, smooth, Twist::from_column_slice(&g))
}

fn fixed_seeds() -> &'static [Twist] {
    use std::sync::OnceLock;
    static SEEDS: OnceLock<Vec<Twist>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let mut v = Vec::new();
        for k in 0..6 {
            for s in [1.0, -1.0] {
                v.push(Twist::from_fn(|i, _| if i == k { s } else { 0.0 }));
            }
        }
        let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_b10c);
        for _ in 0..60 {
            let x = Twist::from_fn(|_, _| rng.gen::<f64>() * 2.0 - 1.0);
            v.push(x.normalize());
        }
        v
    })
}

/// Minimum of the blocking sum of `contacts` over allowed unit twists (see the module doc).
/// `extra_seeds` (e.g. the weakest twist of a previous, smaller shell) are added to the starts.
/// Returns `None` when the exclusion leaves no allowed twist.
pub fn min_blocking(contacts: &Contacts, excl: &MotionExclusion, extra_seeds: &[Twist]) -> Option<MinBlocking> {
    min_blocking_until(contacts, excl, extra_seeds, f64::NEG_INFINITY)
}

/// [`min_blocking`] that may stop early, as soon as an allowed twist with blocking below
/// `stop_below` is found (then `value < stop_below` is a witness, not the minimum). A result
/// with `value >= stop_below` is the full minimisation. Used to decide `H >= threshold` in the
/// growth bisection, where a weak twist of a smaller prefix (in `extra_seeds`) usually
/// settles a failing prefix at once.
pub fn min_blocking_until(contacts: &Contacts, excl: &MotionExclusion, extra_seeds: &[Twist], stop_below: f64) -> Option<MinBlocking> {
    if !extra_seeds.is_empty() && stop_below > f64::NEG_INFINITY {
        for s in extra_seeds {
            if let Some(x) = excl.push_out(s) {
                let v = contacts.blocking(&x);
                if v < stop_below {
                    return Some(MinBlocking { value: v, twist: x });
                }
            }
        }
    }
    let mut starts: Vec<Twist> = fixed_seeds().to_vec();
    let mut m = Matrix6::zeros();
    for (j, &a) in contacts.jac.iter().zip(&contacts.area) {
        let v = Twist::from_column_slice(j);
        m += v * v.transpose() * a;
    }
    let eig = SymmetricEigen::new(m);
    for k in 0..6 {
        let v: Twist = eig.eigenvectors.column(k).into_owned();
        starts.push(v);
        starts.push(-v);
    }
    starts.extend_from_slice(extra_seeds);
    let mut scored: Vec<(f64, Twist)> = starts
        .iter()
        .filter_map(|s| excl.push_out(s))
        .map(|x| (contacts.blocking(&x), x))
        .collect();
    if scored.is_empty() {
        return None;
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut chosen: Vec<(f64, Twist)> = Vec::new();
    for s in &scored {
        if chosen.iter().all(|c| c.1.dot(&s.1) < 0.98) {
            chosen.push(*s);
        }
        if chosen.len() == 6 {
            break;
        }
    }
    let mut best = MinBlocking { value: scored[0].0, twist: scored[0].1 };
    if best.value < stop_below {
        return Some(best);
    }
    for (_, x0) in chosen {
        let r = descend(contacts, excl, x0, stop_below);
        if r.value < best.value {
            best = r;
        }
        if best.value < stop_below {
            break;
        }
    }
    Some(best)
}

fn descend(c: &Contacts, excl: &MotionExclusion, x0: Twist, stop_below: f64) -> MinBlocking {
    let mut x = x0;
    let mut best = MinBlocking { value: c.blocking(&x), twist: x };
    for &mu in &[0.05, 0.01, 0.002, 0.0004] {
        let (_, mut fx, mut g) = evaluate(c, &x, mu);
        let mut step: f64 = 0.2;
        for _ in 0..60 {
            let gt = g - x * g.dot(&x);
            let gn = gt.norm();
            if gn < 1e-14 {
                break;
            }
            let Some(y) = excl.push_out(&(x - gt * (step / gn))) else { break };
            let (ey, fy, gy) = evaluate(c, &y, mu);
            if ey < best.value {
                best = MinBlocking { value: ey, twist: y };
                if ey < stop_below {
                    return best;
                }
            }
            if fy < fx {
                x = y;
                fx = fy;
                g = gy;
                step = (step * 1.5).min(0.5);
            } else {
                step *= 0.4;
                if step < 1e-5 {
                    break;
                }
            }
        }
    }
    refine_on_face(c, excl, best)
}

/// Active-set polishing of a near-minimiser `x`: with `P` the contacts pushing (`J_i . x >
/// 1e-3`) and `Z` those near zero, `f` near `x` is `g_P . y` on the cone `K = {y : J_Z y <= 0}`,
/// whose minimum over unit twists is along `proj_K(-g_P)` (computed as `-g_P` minus its
/// non-negative least-squares projection onto `cone(J_Z)`). The step is taken with halving
/// until the exact `f` drops; repeated while it helps.
fn refine_on_face(c: &Contacts, excl: &MotionExclusion, start: MinBlocking) -> MinBlocking {
    let mut best = start;
    for _ in 0..12 {
        let x = best.twist;
        let mut g = Twist::zeros();
        let mut zero = Vec::new();
        for (j, &a) in c.jac.iter().zip(&c.area) {
            let t = dot(j, &x);
            if t > 1e-3 {
                g += Twist::from_column_slice(j) * a;
            } else if t > -1e-3 {
                zero.push(Twist::from_column_slice(j));
            }
        }
        let w = -g - nnls_projection(&zero, &-g);
        if w.norm() < 1e-12 {
            break;
        }
        let target = w.normalize();
        let mut improved = false;
        let mut t = 1.0;
        for _ in 0..8 {
            let y = x * (1.0 - t) + target * t;
            if let Some(y) = excl.push_out(&y) {
                let fy = c.blocking(&y);
                if fy < best.value * (1.0 - 1e-9) - 1e-15 {
                    best = MinBlocking { value: fy, twist: y };
                    improved = true;
                    break;
                }
            }
            t *= 0.5;
        }
        if !improved {
            break;
        }
    }
    best
}

/// Projection of `v` onto `cone(cols)` by Lawson-Hanson non-negative least squares.
fn nnls_projection(cols: &[Twist], v: &Twist) -> Twist {
    let m = cols.len();
    if m == 0 {
        return Twist::zeros();
    }
    let mut lambda = vec![0.0; m];
    let mut passive: Vec<usize> = Vec::new();
    let combine = |lam: &[f64]| -> Twist { cols.iter().zip(lam).map(|(c, l)| c * *l).sum() };
    let solve = |set: &[usize]| -> Vec<f64> {
        let a = nalgebra::DMatrix::from_fn(6, set.len(), |r, k| cols[set[k]][r]);
        let b = nalgebra::DVector::from_column_slice(v.as_slice());
        let svd = a.svd(true, true);
        svd.solve(&b, 1e-12).map(|s| s.iter().copied().collect()).unwrap_or_else(|_| vec![0.0; set.len()])
    };
    for _ in 0..(3 * m + 30) {
        let r = v - combine(&lambda);
        let cand = (0..m)
            .filter(|j| !passive.contains(j))
            .map(|j| (j, cols[j].dot(&r)))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match cand {
            Some((j, w)) if w > 1e-12 => passive.push(j),
            _ => break,
        }
        for _ in 0..(m + 10) {
            let s = solve(&passive);
            if s.iter().all(|&x| x > 1e-15) {
                for (k, &j) in passive.iter().enumerate() {
                    lambda[j] = s[k];
                }
                break;
            }
            let mut alpha = 1.0f64;
            for (k, &j) in passive.iter().enumerate() {
                if s[k] <= 1e-15 {
                    let d = lambda[j] - s[k];
                    if d > 0.0 {
                        alpha = alpha.min(lambda[j] / d);
                    }
                }
            }
            for (k, &j) in passive.iter().enumerate() {
                lambda[j] += alpha * (s[k] - lambda[j]);
            }
            passive.retain(|&j| lambda[j] > 1e-15);
            for j in 0..m {
                if !passive.contains(&j) {
                    lambda[j] = 0.0;
                }
            }
            if passive.is_empty() {
                break;
            }
        }
    }
    combine(&lambda)
}

/// Certified holdability `H(T)` of the listed triangles of `contacts`: the lower end of a 5%
/// bracket of the minimum blocking sum over allowed unit twists ([`super::certify::certify`];
/// 0 when the exclusion leaves nothing to block).
pub fn holdability(contacts: &Contacts, tris: &[usize], excl: &MotionExclusion) -> f64 {
    super::certify::certify(&contacts.gather(tris), excl, &[], &super::certify::CertifyOptions::default()).map_or(0.0, |b| b.lower)
}

/// The twist of a pure translation along `d` (unit-box frame).
pub fn translation(d: &Vector3<f64>) -> Twist {
    Twist::new(0.0, 0.0, 0.0, d.x, d.y, d.z)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// `n` random contacts in the unit box (seeded).
    pub(crate) fn random_contacts(n: usize, seed: u64) -> Contacts {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut normals = Vec::new();
        let mut points = Vec::new();
        let mut area = Vec::new();
        for _ in 0..n {
            normals.push(Vector3::from_fn(|_, _| rng.gen::<f64>() - 0.5).normalize());
            points.push(Vector3::from_fn(|_, _| rng.gen::<f64>() - 0.5));
            area.push(rng.gen::<f64>() + 0.1);
        }
        Contacts::from_normals(&normals, &points, &area)
    }

    fn brute_force(c: &Contacts, excl: &MotionExclusion, samples: usize) -> f64 {
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        let mut best = f64::INFINITY;
        for _ in 0..samples {
            // Gaussian-ish direction via sum of uniforms.
            let x = Twist::from_fn(|_, _| (0..4).map(|_| rng.gen::<f64>() - 0.5).sum::<f64>());
            let x = x.normalize();
            if excl.allows(&x) {
                best = best.min(c.blocking(&x));
            }
        }
        best
    }

    #[test]
    fn minimiser_is_never_worse_than_brute_force_sampling() {
        for (n, seed) in [(8, 1), (14, 2), (25, 3), (40, 4)] {
            let c = random_contacts(n, seed);
            let ours = min_blocking(&c, &MotionExclusion::none(), &[]).unwrap().value;
            let brute = brute_force(&c, &MotionExclusion::none(), 200_000);
            assert!(ours <= brute * 1.0001 + 1e-12, "n={n}: ours {ours} brute {brute}");
            assert!(ours >= 0.0);
        }
    }

    #[test]
    fn minimiser_respects_excluded_cones_and_beats_sampling_outside_them() {
        let c = random_contacts(30, 7);
        let excl = MotionExclusion::new(&[], &[translation(&Vector3::z())], 0.5);
        let r = min_blocking(&c, &excl, &[]).unwrap();
        assert!(excl.allows(&r.twist));
        let brute = brute_force(&c, &excl, 200_000);
        assert!(r.value <= brute * 1.0001 + 1e-12, "ours {} brute {}", r.value, brute);
    }

    #[test]
    fn push_out_leaves_every_cone() {
        let excl = MotionExclusion::new(&[translation(&Vector3::x())], &[translation(&Vector3::z())], 0.5);
        // Two subspace samples (+x, -x) and the ray.
        assert_eq!(excl.axes().len(), 3);
        for x in [Twist::new(0.0, 0.01, 0.0, 1.0, 0.0, 1.0), Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0), Twist::new(0.0, 0.0, 0.0, -1.0, 0.0, 0.0)] {
            let y = excl.push_out(&x).unwrap();
            assert!(excl.allows(&y), "{y}");
            assert!((y.norm() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn nnls_projects_onto_a_cone() {
        let cols = vec![Twist::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0), Twist::new(1.0, 1.0, 0.0, 0.0, 0.0, 0.0)];
        let p = nnls_projection(&cols, &Twist::new(0.0, 2.0, 1.0, 0.0, 0.0, 0.0));
        assert!((p - Twist::new(1.0, 1.0, 0.0, 0.0, 0.0, 0.0)).norm() < 1e-9, "{p}");
        let q = nnls_projection(&cols, &Twist::new(-1.0, -1.0, 0.0, 0.0, 0.0, 0.0));
        assert!(q.norm() < 1e-12);
    }

    #[test]
    fn a_single_half_space_of_contacts_cannot_hold() {
        // All normals point down: lifting is unblocked, so H = 0.
        let pts: Vec<Vector3<f64>> = (0..5).map(|k| Vector3::new(0.1 * k as f64, 0.0, -0.5)).collect();
        let c = Contacts::from_normals(&[-Vector3::z(); 5], &pts, &[0.2; 5]);
        let h = min_blocking(&c, &MotionExclusion::none(), &[]).unwrap().value;
        assert!(h.abs() < 1e-12);
    }
}
