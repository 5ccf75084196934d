//! Efficient RANSAC with normals (Schnabel, Wahl and Klein, "Efficient RANSAC for point-cloud
//! shape detection", Computer Graphics Forum 26(2), 2007), on mesh elements.
//!
//! Per round, on the elements no shape has taken yet:
//! 1. a score subset of up to [`SUBSET`] elements is drawn with probability proportional to
//!    area (so a count estimates an area);
//! 2. [`CANDIDATES`] candidates are built from minimal sets drawn *locally* (the paper's octree
//!    sampling: the second element comes from a ball of random size 2^-k of the diagonal around
//!    the first): planes from one oriented element, cylinders from two;
//! 3. each candidate is scored on the subset (area of compatible elements), in parallel; each
//!    candidate's random stream is derived from (seed, round, index), so the result does not
//!    depend on the thread count;
//! 4. the best few distinct candidates are evaluated on all remaining elements: compatible
//!    elements, the largest edge-connected component of them (the paper's connectivity rule,
//!    with the mesh's own adjacency instead of a bitmap), a least-squares refit on it, twice;
//! 5. the largest one the caller accepts is extracted, and every other one that taking it left
//!    (nearly) whole; one the caller rejects is remembered (with the reason) and never
//!    evaluated again.
//!
//! The search stops when [`FAILED_ROUNDS`] rounds in a row extract nothing: with
//! [`CANDIDATES`] local draws per round, a shape of 1% of the remaining area is then missed
//! with probability below 1e-4 (each draw hits it with probability about 1% x 1/2).

use crate::hashing::HashMap;
use super::cylinder_fit::fit_cylinder;
use super::plane_fit::fit_plane;
use super::primitive::Primitive;
use super::surface::Surface;
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Elements a candidate is scored on per round.
pub const SUBSET: usize = 1500;
/// Candidates drawn per round.
pub const CANDIDATES: usize = 300;
/// Candidates evaluated on the whole remaining surface per round.
pub const EVALUATED: usize = 8;
/// Rounds in a row without an extracted shape before the search stops.
pub const FAILED_ROUNDS: usize = 4;
/// Levels of the local sampling (ball radii diagonal / 2^1 .. 2^LEVELS).
const LEVELS: i32 = 6;

/// The search's tolerances and limits.
#[derive(Clone, Debug)]
pub struct RansacParams {
    /// Distance tolerance epsilon (mm).
    pub epsilon: f64,
    /// Cosine of the normal tolerance alpha.
    pub cos_alpha: f64,
    /// Smallest shape area extracted (mm^2).
    pub min_area: f64,
    /// Most shapes extracted.
    pub max_shapes: usize,
    /// Seed of every random choice.
    pub seed: u64,
}

/// A shape taken from the surface.
#[derive(Clone, Debug)]
pub struct Extracted {
    /// The refined primitive.
    pub primitive: Primitive,
    /// Its elements (sorted indices into the surface).
    pub inliers: Vec<u32>,
    /// Their area (mm^2).
    pub area: f64,
}

/// What the caller makes of a found shape.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// Keep it: its elements are taken.
    Keep,
    /// Not a shape to report, but its surface is that primitive (a fillet: a cylinder covering
    /// too little of its circumference): its elements are taken, so no other primitive is
    /// forced onto them.
    Claim(String),
    /// Not that primitive: its elements stay for others.
    Refuse(String),
}

/// A shape that was found but refused by the caller.
#[derive(Clone, Debug)]
pub struct Refused {
    /// The refined primitive.
    pub primitive: Primitive,
    /// Area of its compatible component (mm^2).
    pub area: f64,
    /// Why it was refused.
    pub reason: String,
    /// True when its elements were taken anyway ([`Verdict::Claim`]).
    pub claimed: bool,
}

/// Corner positions of `elements`, each weighted by a third of the area of every element of
/// the set using it (duplicates merged), for least-squares refits.
pub fn corner_points(s: &Surface, elements: &[u32]) -> Vec<(Point3<f64>, f64)> {
    let mut weight: HashMap<u32, f64> = HashMap::with_capacity_and_hasher(elements.len() * 2, Default::default());
    for &t in elements {
        for &c in &s.corners[t as usize] {
            *weight.entry(c).or_insert(0.0) += s.area[t as usize] / 3.0;
        }
    }
    let mut ids: Vec<(u32, f64)> = weight.into_iter().collect();
    ids.sort_by_key(|e| e.0);
    ids.into_iter().map(|(c, w)| (s.positions[c as usize], w)).collect()
}

/// The least-squares refit of `p` to `elements`.
pub fn refit(s: &Surface, elements: &[u32], p: &Primitive) -> Option<Primitive> {
    let pts = corner_points(s, elements);
    match p {
        Primitive::Plane { normal, .. } => fit_plane(&pts, normal),
        Primitive::Cylinder { .. } => fit_cylinder(&pts, p),
    }
}

fn stream(seed: u64, round: usize, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x005E_EDDE_7EC7_u64.wrapping_mul(round as u64 + 1));
    rng.set_stream(index as u64);
    rng
}

/// The candidate a minimal set drawn with `rng` gives: even indices planes, odd cylinders.
fn draw_candidate(
    s: &Surface,
    normals: &[Vector3<f64>],
    subset: &[u32],
    index: usize,
    rng: &mut ChaCha8Rng,
    epsilon: f64,
) -> Option<Primitive> {
    let t0 = subset[rng.gen_range(0..subset.len())] as usize;
    if index.is_multiple_of(2) {
        return Some(Primitive::plane_through(&s.centroid[t0], &normals[t0]));
    }
    let level = rng.gen_range(1..=LEVELS);
    let r = s.diagonal * 0.5f64.powi(level);
    let c0 = s.centroid[t0];
    // A random element of the subset in the ball (reservoir choice, one pass).
    let mut chosen = None;
    let mut seen = 0u32;
    for &t in subset {
        if t as usize != t0 && (s.centroid[t as usize] - c0).norm_squared() <= r * r {
            seen += 1;
            if rng.gen_range(0..seen) == 0 {
                chosen = Some(t as usize);
            }
        }
    }
    let t1 = chosen?;
    let c = Primitive::cylinder_through(&c0, &normals[t0], &s.centroid[t1], &normals[t1], epsilon)?;
    match c {
        Primitive::Cylinder { radius, .. } if radius > epsilon && radius < s.diagonal => Some(c),
        _ => None,
    }
}

/// Area-weighted draw of up to [`SUBSET`] remaining elements (with replacement).
fn score_subset(s: &Surface, remaining: &[u32], rng: &mut ChaCha8Rng) -> Vec<u32> {
    let mut cum = Vec::with_capacity(remaining.len());
    let mut acc = 0.0;
    for &t in remaining {
        acc += s.area[t as usize];
        cum.push(acc);
    }
    let n = SUBSET.min(remaining.len().max(1) * 2);
    (0..n)
        .map(|_| {
            let x = rng.gen_range(0.0..acc);
            let i = cum.partition_point(|&c| c <= x).min(remaining.len() - 1);
            remaining[i]
        })
        .collect()
}

/// The compatible elements of `p` among `alive`, their largest edge-connected component, its
/// refit; twice. Returns the final primitive, component and area.
pub fn evaluate(s: &Surface, normals: &[Vector3<f64>], alive: &[bool], p: &Primitive, params: &RansacParams) -> Option<Extracted> {
    let mut prim = *p;
    let mut best: Option<Extracted> = None;
    for _ in 0..3 {
        let keep: Vec<bool> = (0..s.len())
            .map(|t| alive[t] && prim.compatible(&s.centroid[t], &normals[t], params.epsilon, params.cos_alpha))
            .collect();
        let comp = s.largest_component(&keep);
        let area: f64 = comp.iter().map(|&t| s.area[t as usize]).sum();
        if comp.len() < 3 {
            break;
        }
        if best.as_ref().is_some_and(|b| area < b.area * 0.999) {
            break;
        }
        // Refit on the core: elements whose normal agrees within half the tolerance angle. At
        // a blurred edge the neighbours' normals turn gradually, and those within the distance
        // band would tilt the fit.
        let half_cos = (0.5 * params.cos_alpha.clamp(-1.0, 1.0).acos()).cos();
        let core: Vec<u32> =
            comp.iter().copied().filter(|&t| normals[t as usize].dot(&prim.normal_at(&s.centroid[t as usize])) >= half_cos).collect();
        let core_area: f64 = core.iter().map(|&t| s.area[t as usize]).sum();
        let refined = refit(s, if core_area >= 0.5 * area { &core } else { &comp }, &prim);
        best = Some(Extracted { primitive: prim, inliers: comp, area });
        match refined {
            Some(r) => prim = r,
            None => break,
        }
    }
    best
}

/// Extracts shapes from `s` (see the module doc). `judge` decides what becomes of each found
/// shape ([`Verdict`]).
pub fn extract(
    s: &Surface,
    normals: &[Vector3<f64>],
    params: &RansacParams,
    judge: &(dyn Fn(&Extracted) -> Verdict + Sync),
) -> (Vec<Extracted>, Vec<Refused>) {
    let mut alive = vec![true; s.len()];
    let mut kept: Vec<Extracted> = Vec::new();
    let mut refused: Vec<Refused> = Vec::new();
    let mut failed = 0;
    let (angle_cos, near) = (params.cos_alpha.max(0.9), 3.0 * params.epsilon);
    let similar = |a: &Primitive, b: &Primitive| {
        let d = match b {
            Primitive::Cylinder { radius, .. } => near.max(0.1 * radius),
            _ => near,
        };
        a.similar(b, angle_cos, d)
    };
    for round in 0.. {
        if kept.len() >= params.max_shapes || failed >= FAILED_ROUNDS || round > params.max_shapes + 2 * FAILED_ROUNDS + 8 {
            break;
        }
        let remaining: Vec<u32> = (0..s.len() as u32).filter(|&t| alive[t as usize]).collect();
        let rem_area: f64 = remaining.iter().map(|&t| s.area[t as usize]).sum();
        if remaining.len() < 3 || rem_area < params.min_area {
            break;
        }
        let mut rng = stream(params.seed, round, usize::MAX >> 1);
        let subset = score_subset(s, &remaining, &mut rng);
        let per = rem_area / subset.len() as f64;
        let mut scored: Vec<(f64, usize, Primitive)> = (0..CANDIDATES)
            .into_par_iter()
            .filter_map(|i| {
                let mut rng = stream(params.seed, round, i);
                let p = draw_candidate(s, normals, &subset, i, &mut rng, params.epsilon)?;
                let hits = subset
                    .iter()
                    .filter(|&&t| p.compatible(&s.centroid[t as usize], &normals[t as usize], params.epsilon, params.cos_alpha))
                    .count();
                Some((hits as f64 * per, i, p))
            })
            .collect();
        scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        // The best distinct candidates not already refused.
        let mut picks: Vec<Primitive> = Vec::new();
        for (score, _, p) in &scored {
            if picks.len() >= EVALUATED || *score < params.min_area * 0.5 {
                break;
            }
            if picks.iter().any(|q| similar(q, p)) || refused.iter().any(|r| similar(&r.primitive, p)) {
                continue;
            }
            picks.push(*p);
        }
        let mut found: Vec<Extracted> = picks.par_iter().filter_map(|p| evaluate(s, normals, &alive, p, params)).collect();
        found.sort_by(|a, b| b.area.total_cmp(&a.area));
        // The largest the caller accepts is extracted; the others too when taking it left them
        // (nearly) whole: they are other shapes, found in the same round.
        let mut took = false;
        for f in found {
            if f.area < params.min_area || kept.len() >= params.max_shapes {
                break;
            }
            if refused.iter().any(|r| similar(&r.primitive, &f.primitive)) || kept.iter().any(|k| similar(&k.primitive, &f.primitive)) {
                continue;
            }
            let f = if took {
                let whole = f.area;
                match evaluate(s, normals, &alive, &f.primitive, params) {
                    Some(g) if g.area >= 0.9 * whole && g.area >= params.min_area => g,
                    _ => continue,
                }
            } else {
                f
            };
            match judge(&f) {
                Verdict::Keep => {
                    for &t in &f.inliers {
                        alive[t as usize] = false;
                    }
                    kept.push(f);
                    took = true;
                }
                Verdict::Claim(reason) => {
                    for &t in &f.inliers {
                        alive[t as usize] = false;
                    }
                    refused.push(Refused { primitive: f.primitive, area: f.area, reason, claimed: true });
                    took = true;
                }
                Verdict::Refuse(reason) => refused.push(Refused { primitive: f.primitive, area: f.area, reason, claimed: false }),
            }
        }
        failed = if took { 0 } else { failed + 1 };
    }
    (kept, refused)
}
