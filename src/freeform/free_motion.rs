//! Intrinsic free motions of a target: rigid motions the whole surface does not block.
//!
//! A motion `xi` is unblocked by every triangle when `J_i . xi = 0` for all `i` (a sphere's
//! rotations, a surface of revolution's spin, a prism's slide). Two things make the test
//! well-posed on real meshes:
//!
//! * **Units.** A twist mixes rotation (rad) and translation (length), so the Euclidean twist
//!   norm says nothing about how fast the contacts move: a unit rotation moves a contact at
//!   `|p_i|` (often 0.3 in the unit box) and looks "weakly blocked" just because its lever is
//!   short. Every measure here is relative to the contacts' own speeds `u_i = v + omega x p_i`:
//!   the candidates are the generalised eigenmodes of `M v = lambda N v` with
//!   `M = sum a_i J_i J_i^T` (normal velocities) and `N = sum a_i G_i^T G_i` (speeds), so
//!   `lambda` is the fraction of the contacts' squared speed that goes along their normals
//!   ([`motion_spectrum`]).
//! * **Faceting.** On a tessellated sphere the flat triangles' normals deviate from the smooth
//!   surface's by a fraction of the angle between neighbouring triangles, so a true rotation
//!   still has small normal velocities; a single global tolerance large enough for coarse
//!   spheres also accepts genuinely (if weakly) blocked near-rotations of exact planar
//!   contacts (the previous eigenvalue-ratio test did). Instead each contact gets its own
//!   tolerance `tau_i` ([`facet_tolerances`]): the sine of the largest angle between its
//!   normal and the smooth normals at its corners (averaged over the triangles around the
//!   vertex within [`SMOOTH_EDGE`]; sharp edges such as a cube's are features, not
//!   faceting). The smooth normal at the barycentre lies between the corner normals, so this
//!   bounds the faceting error. Exact planar contacts get 0.
//!
//! A mode is free when its *unexplained* normal speed
//! `sum a_i max(0, |J_i . xi| - tau_i |u_i|) / sum a_i |u_i|` is at most [`MAX_EXCESS`].
//! Measured: a 32 x 16, 24 x 12 or 12 x 6 UV sphere's rotations 0; the decimated peg's
//! spin 0.005 (0.007 on its extrusion; its chamfers are coarse); the mug's spin 0.026 (its
//! handle), a prism's weakly blocked near-rotation 0.034 and a generic six-contact box's
//! near-singular mode 0.026, all rejected. Caveat of barycentre contacts: a 12-triangle box
//! (two triangles per face, contacts on the face diagonals) has an exactly unblocked
//! rotation, so it is reported free; finer tessellations do not. Free motions are free in both
//! senses, so they are returned as an orthonormal subspace basis and excluded (with their
//! cones) from the minimisation; no subset of the surface can block them either.

use super::holdability::{Contacts, Twist};
use crate::mesh::Mesh;
use nalgebra::{Matrix3, Matrix6, SymmetricEigen, Vector3};

/// Triangles around a vertex whose normals differ by this (rad, 35 deg) or more lie across a
/// sharp feature and do not enter each other's smooth corner normals.
pub const SMOOTH_EDGE: f64 = 0.61;
/// Largest unexplained normal speed (relative to the mean contact speed) of a free motion.
pub const MAX_EXCESS: f64 = 0.01;
/// Modes whose normal-energy fraction exceeds this are not even tested.
const CANDIDATE_ENERGY: f64 = 0.1;

/// A candidate motion of [`motion_spectrum`] with its relative measures.
#[derive(Clone, Copy, Debug)]
pub struct MotionMode {
    /// Unit twist (omega first).
    pub twist: Twist,
    /// Mean squared normal velocity over mean squared contact speed (area weighted), in [0, 1].
    pub normal_energy: f64,
    /// Mean absolute normal velocity over mean contact speed (area weighted), in [0, 1].
    pub normal_speed: f64,
}

fn skew(p: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -p.z, p.y, p.z, 0.0, -p.x, -p.y, p.x, 0.0)
}

/// The six generalised eigenmodes `M v = lambda N v` of the contacts (see the module doc),
/// smallest normal energy first. Empty without contacts or when the points are collinear.
pub fn motion_spectrum(contacts: &Contacts) -> Vec<MotionMode> {
    let mut m = Matrix6::zeros();
    let mut n = Matrix6::zeros();
    for ((j, &a), p) in contacts.jac.iter().zip(&contacts.area).zip(&contacts.points) {
        let v = Twist::from_column_slice(j);
        m += v * v.transpose() * a;
        // u = v_lin - [p]x omega, so G = [-[p]x, I].
        let mut g = nalgebra::Matrix3x6::zeros();
        g.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-skew(&Vector3::from(*p))));
        g.fixed_view_mut::<3, 3>(0, 3).copy_from(&Matrix3::identity());
        n += g.transpose() * g * a;
    }
    let Some(chol) = n.cholesky() else { return Vec::new() };
    let Some(linv) = chol.l().try_inverse() else { return Vec::new() };
    let c = linv * m * linv.transpose();
    let eig = SymmetricEigen::new((c + c.transpose()) * 0.5);
    let mut modes: Vec<MotionMode> = (0..6)
        .map(|k| {
            let v: Twist = (linv.transpose() * eig.eigenvectors.column(k)).normalize();
            let (mut nsq, mut usq, mut nabs, mut uabs) = (0.0, 0.0, 0.0, 0.0);
            for i in 0..contacts.len() {
                let a = contacts.area[i];
                let vn = contacts.normal_velocity(i, &v);
                let u = contacts.point_velocity(i, &v).norm();
                nsq += a * vn * vn;
                usq += a * u * u;
                nabs += a * vn.abs();
                uabs += a * u;
            }
            MotionMode {
                twist: v,
                normal_energy: if usq > 0.0 { nsq / usq } else { 1.0 },
                normal_speed: if uabs > 0.0 { nabs / uabs } else { 1.0 },
            }
        })
        .collect();
    modes.sort_by(|a, b| a.normal_energy.total_cmp(&b.normal_energy));
    modes
}

/// Per-triangle faceting tolerances of `mesh` (see the module doc): the sine of the largest
/// angle between the triangle's normal and its corners' smooth normals, where a corner's
/// smooth normal averages (by area) the normals of the triangles around that vertex within
/// `SMOOTH_EDGE` of this triangle's normal. Exact planar regions and sharp features give 0.
pub fn facet_tolerances(mesh: &Mesh) -> Vec<f64> {
    facet_tolerances_with(mesh, SMOOTH_EDGE)
}

fn facet_tolerances_with(mesh: &Mesh, smooth: f64) -> Vec<f64> {
    use crate::hashing::HashMap;
    let n = mesh.triangles.len();
    let normals: Vec<Vector3<f64>> = (0..n).map(|t| mesh.normal(t)).collect();
    let areas: Vec<f64> = (0..n).map(|t| mesh.triangle_area(t)).collect();
    // Vertices keyed by exact position, so unwelded meshes work.
    let key = |v: u32| crate::mesh::position_key(&mesh.vertices[v as usize]);
    let mut around: HashMap<[u64; 3], Vec<usize>> = HashMap::default();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for &v in tri {
            around.entry(key(v)).or_default().push(t);
        }
    }
    let cos_smooth = smooth.cos();
    (0..n)
        .map(|t| {
            let nt = normals[t];
            if nt.norm() == 0.0 {
                return 0.0;
            }
            let mut worst: f64 = 0.0;
            for &v in &mesh.triangles[t] {
                let sum: Vector3<f64> = around[&key(v)]
                    .iter()
                    .filter(|&&u| normals[u].dot(&nt) > cos_smooth)
                    .map(|&u| normals[u] * areas[u])
                    .sum();
                if sum.norm() > 0.0 {
                    worst = worst.max(nt.angle(&sum));
                }
            }
            worst.sin()
        })
        .collect()
}

/// Normal speed of `xi` not explained by the faceting tolerances `tol`, relative to the mean
/// contact speed (0 for an exactly free motion).
pub fn unexplained_normal_speed(contacts: &Contacts, tol: &[f64], xi: &Twist) -> f64 {
    let (mut excess, mut speed) = (0.0, 0.0);
    for i in 0..contacts.len() {
        let a = contacts.area[i];
        let u = contacts.point_velocity(i, xi).norm();
        let tau = tol.get(i).copied().unwrap_or(0.0);
        excess += a * (contacts.normal_velocity(i, xi).abs() - tau * u).max(0.0);
        speed += a * u;
    }
    if speed > 0.0 {
        excess / speed
    } else {
        0.0
    }
}

/// An orthonormal basis of the intrinsic free motions of `contacts` (possibly empty), with
/// per-contact faceting tolerances `tol` (missing entries count as 0: exact contacts).
pub fn intrinsic_free_motions(contacts: &Contacts, tol: &[f64]) -> Vec<Twist> {
    let mut basis: Vec<Twist> = Vec::new();
    for mode in motion_spectrum(contacts) {
        if mode.normal_energy > CANDIDATE_ENERGY || unexplained_normal_speed(contacts, tol, &mode.twist) > MAX_EXCESS {
            continue;
        }
        let mut x = mode.twist;
        for b in &basis {
            x -= b * b.dot(&x);
        }
        if x.norm() > 1e-6 {
            basis.push(x.normalize());
        }
    }
    basis
}

/// [`intrinsic_free_motions`] of a unit-frame target mesh with its contacts
/// ([`Contacts::from_mesh`]) and its own faceting tolerances.
pub fn intrinsic_free_motions_of(mesh: &Mesh, contacts: &Contacts) -> Vec<Twist> {
    intrinsic_free_motions(contacts, &facet_tolerances(mesh))
}

/// Grid subdivisions per cube edge used by [`sample_subspace`] for a free subspace of
/// dimension `k` (index `k`; 1 needs none).
const SAMPLE_GRID: [usize; 7] = [0, 1, 4, 6, 4, 4, 3];

/// Unit samples of the free subspace spanned by the orthonormal `basis`, in both senses: the
/// intrinsic free-motion cones of Eq. 6 are centred on them.
///
/// The coefficient sphere `S^(k-1)` is sampled by the grid points of the faces of the cube
/// `[-1, 1]^k` (`m = SAMPLE_GRID[k]` steps per edge) pushed onto the sphere: a unit
/// coefficient vector `p` meets the cube at `q = p / |p|_inf` on some face, whose nearest grid
/// node `g` is within `sqrt(k - 1) / m` of `q`, so the angle between `p` and its nearest sample
/// is at most `rho = asin(sqrt(k - 1) / m)`: 0 for a spin (2 samples), 14.5 deg for a plane of
/// free motions (16 samples), 13.6 deg for a sphere's rotations (218 samples). Every free
/// motion is therefore within `rho` of a sample and excluded (`cos rho > 0.5`), and every twist
/// within `acos(0.5 / cos rho)` of the subspace (60, 58.9 and 59.0 deg) is too, so no allowed
/// sliver reaches into the free subspace between the cones.
pub fn sample_subspace(basis: &[Twist]) -> Vec<Twist> {
    let k = basis.len();
    if k == 0 {
        return Vec::new();
    }
    let m = SAMPLE_GRID[k.min(6)];
    let mut coefs: Vec<Vec<f64>> = Vec::new();
    let steps = m + 1;
    for axis in 0..k {
        for sign in [1.0, -1.0] {
            let count = steps.pow((k - 1) as u32);
            for idx in 0..count {
                let mut c = vec![0.0; k];
                let mut rest = idx;
                for (d, slot) in c.iter_mut().enumerate() {
                    if d == axis {
                        *slot = sign;
                        continue;
                    }
                    let i = rest % steps;
                    rest /= steps;
                    *slot = if m == 0 { 0.0 } else { -1.0 + 2.0 * i as f64 / m as f64 };
                }
                coefs.push(c);
            }
        }
    }
    let mut out: Vec<Twist> = Vec::new();
    let mut seen: crate::hashing::HashSet<Vec<i64>> = crate::hashing::HashSet::default();
    for c in coefs {
        let n = c.iter().map(|x| x * x).sum::<f64>().sqrt();
        let key: Vec<i64> = c.iter().map(|x| (x / n * 1e9).round() as i64).collect();
        if !seen.insert(key) {
            continue;
        }
        let t: Twist = c.iter().zip(basis).map(|(a, b)| b * (*a / n)).sum();
        out.push(t.normalize());
    }
    out
}

/// Blocking below which (area-fraction units, unit twist) a motion counts as one the
/// coverable part cannot block.
pub const ONE_WAY_TOL: f64 = 1e-6;
/// Most one-way free motions added per target.
const MAX_ONE_WAY: usize = 6;

/// One-way intrinsic free motions: allowed unit twists that the coverable contacts `coverable`
/// cannot block (blocking below [`ONE_WAY_TOL`]; they may still block the opposite sense).
/// Found one at a time by the certified decision "is `H(coverable) >= ONE_WAY_TOL`?" under
/// `excl` plus the motions found so far; each witness is polished by the local search
/// before it is added. Empty when the coverable part blocks every allowed motion.
pub fn one_way_free_motions(coverable: &Contacts, excl: &super::holdability::MotionExclusion) -> Vec<Twist> {
    use super::certify::{decide, CertifyOptions, Decision};
    let mut found: Vec<Twist> = Vec::new();
    if coverable.is_empty() {
        return found;
    }
    let opts = CertifyOptions { max_cells: 1500, ..Default::default() };
    for _ in 0..MAX_ONE_WAY {
        let e = excl.with_rays(&found);
        match decide(coverable, &e, &found, ONE_WAY_TOL, &opts) {
            Decision::Below { twist, .. } => {
                let polished = super::holdability::min_blocking(coverable, &e, &[twist]).map_or(twist, |m| m.twist);
                let t = if coverable.blocking(&polished) < ONE_WAY_TOL { polished } else { twist };
                found.push(t);
            }
            _ => break,
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn contacts_from(normals_points: &[([f64; 3], [f64; 3])]) -> Contacts {
        let normals: Vec<Vector3<f64>> = normals_points.iter().map(|(n, _)| Vector3::from(*n).normalize()).collect();
        let points: Vec<Vector3<f64>> = normals_points.iter().map(|(_, p)| Vector3::from(*p)).collect();
        let k = normals.len();
        Contacts::from_normals(&normals, &points, &vec![1.0 / k as f64; k])
    }

    #[test]
    fn a_square_prism_slides_along_its_axis() {
        let c = contacts_from(&[
            ([1.0, 0.0, 0.0], [0.5, 0.0, 0.0]),
            ([-1.0, 0.0, 0.0], [-0.5, 0.0, 0.0]),
            ([0.0, 1.0, 0.0], [0.0, 0.5, 0.3]),
            ([0.0, -1.0, 0.0], [0.0, -0.5, -0.3]),
            ([1.0, 0.0, 0.0], [0.5, 0.2, 0.4]),
            ([0.0, 1.0, 0.0], [0.1, 0.5, -0.4]),
        ]);
        let f = intrinsic_free_motions(&c, &[]);
        assert_eq!(f.len(), 1, "{f:?}");
        assert!(f[0][5].abs() > 0.999);
    }

    #[test]
    fn subspace_samples_cover_their_sphere_within_the_stated_angle() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for k in 1..=3usize {
            let basis: Vec<Twist> = (0..k).map(|i| Twist::from_fn(|r, _| if r == i + 2 { 1.0 } else { 0.0 })).collect();
            let s = sample_subspace(&basis);
            assert_eq!(s.len(), [0, 2, 16, 218][k]);
            let m = SAMPLE_GRID[k] as f64;
            let rho = if k == 1 { 0.0 } else { ((k as f64 - 1.0).sqrt() / m).asin() };
            for _ in 0..5000 {
                let c: Vec<f64> = (0..k).map(|_| rng.gen::<f64>() - 0.5).collect();
                let t: Twist = c.iter().zip(&basis).map(|(a, b)| b * *a).sum::<Twist>().normalize();
                let best = s.iter().map(|x| x.dot(&t)).fold(-1.0, f64::max);
                assert!(best >= rho.cos() - 1e-12, "k={k}: nearest sample at {} deg", best.acos().to_degrees());
            }
        }
    }

    #[test]
    fn a_generic_closed_box_has_no_free_motion() {
        let c = contacts_from(&[
            ([1.0, 0.0, 0.0], [0.5, 0.1, 0.0]),
            ([-1.0, 0.0, 0.0], [-0.5, 0.0, 0.2]),
            ([0.0, 1.0, 0.0], [0.0, 0.5, 0.3]),
            ([0.0, -1.0, 0.0], [0.3, -0.5, -0.3]),
            ([0.0, 0.0, 1.0], [0.2, 0.1, 0.5]),
            ([0.0, 0.0, -1.0], [0.0, -0.3, -0.5]),
        ]);
        assert!(intrinsic_free_motions(&c, &[]).is_empty());
    }
}
