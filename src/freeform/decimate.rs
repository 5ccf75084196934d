//! Decimation of a meshed shell solid to print resolution, with its deviation measured.
//!
//! The level-set mesher leaves triangles at grid size (a few hundred thousand per shell). Edge
//! collapses by meshoptimizer's quadric simplifier (`meshopt`, error bound in mm, run in 16 mm
//! cubes: see [`simplify_tiled`] for why) remove the ones a print does not need; each remaining
//! vertex is one of the level-set mesh's vertices, so only chords move. The deviation is then
//! *measured*, not taken from the simplifier's estimate, against the level-set mesh exactly as
//! [`decimate_clear_of`] receives it (the mesher's triangles, whose vertices lie within the root
//! finding's tolerance of the exact surface): every one of its vertices against the decimated
//! surface, and the centre and edge midpoints of every decimated triangle against its surface
//! (two-sided, sampled Hausdorff distance). Where the level-set mesh held zero-volume folded
//! spikes that are removed before decimating, their tips are not compared (they hold no
//! material), and the decimated triangles are measured against the repaired surface (the same
//! material; needles shorter than 2.5 um collapsed). Where the deviation exceeds the limit at a few
//! places, the nearest level-set vertex to each that is not yet kept is locked and the
//! simplification rerun, for a few rounds (then, where that is not enough, the level-set
//! vertices in a ball around it, wider each round);
//! where it does all over, the bound is tightened. A result that is not watertight, oriented and manifold, or
//! that has folds or self-intersections, is retried likewise. The triangle limit comes second:
//! a passing mesh over it is simplified again with a looser bound, and when nothing looser
//! passes, the finer mesh is kept and reported (`within_triangle_limit` false); when nothing
//! passes at all, the level-set mesh is kept and the caller is told.

use crate::hashing::{HashMap, HashSet};
use crate::mesh::bvh::TriangleBvh;
use crate::mesh::Mesh;
use nalgebra::Point3;
use rayon::prelude::*;

/// What [`decimate`] aims for.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DecimateOptions {
    /// Largest allowed deviation from the level-set mesh, mm (measured, never exceeded).
    pub max_deviation_mm: f64,
    /// Upper bound on the triangle count: met when the deviation allows it; otherwise the finer
    /// mesh that keeps the deviation is returned and flagged (see [`Decimated`]).
    pub max_triangles: usize,
}

impl Default for DecimateOptions {
    fn default() -> Self {
        DecimateOptions { max_deviation_mm: 0.05, max_triangles: 60_000 }
    }
}

/// A decimated mesh and how far it lies from the mesh it came from.
#[derive(Clone, Debug)]
pub struct Decimated {
    /// The decimated mesh (only the vertices it uses, in their original f64 positions).
    pub mesh: Mesh,
    /// Triangles of the input.
    pub fine_triangles: usize,
    /// Measured two-sided deviation from the input surface, mm (0 when the input was kept):
    /// every input vertex to this mesh's surface, and the centre and edge midpoints of every
    /// triangle of this mesh to the input's surface.
    pub deviation_mm: f64,
    /// False when no decimation passed the checks and the input was kept unchanged.
    pub decimated: bool,
    /// True when `mesh` has at most [`DecimateOptions::max_triangles`] triangles; false when
    /// the deviation could not be kept with fewer (the finer mesh is returned, or the input).
    pub within_triangle_limit: bool,
}

/// Decimates a closed, oriented, manifold `mesh` within `opts` (see the module doc), with no
/// keep-out: [`decimate_clear_of`] with nothing to keep clear of.
pub fn decimate(mesh: &Mesh, opts: &DecimateOptions) -> Decimated {
    decimate_clear_of(mesh, opts, &|m: &Mesh, _: &TriangleBvh| vec![false; m.triangles.len()])
}

/// Cosine of the largest angle between a decimated triangle's normal and the fine surface's
/// normal at the point nearest its centre (60 degrees): a triangle tilted further is folded
/// over (a collapse flipped it) or stands across the surface, whatever its distance.
const MAX_TILT_COS: f64 = 0.5;

/// Edges shorter than this (mm) left where a folded spike was removed are collapsed (pinched
/// sheets are parted by 1e-3 mm, so their needles are shorter).
const NEEDLE_EDGE_MM: f64 = 2.5e-3;

/// Simplifier runs before giving up (keeping the best passing mesh, else the input).
const MAX_RUNS: usize = 16;

/// The first error bound handed to the simplifier, as a fraction of the deviation asked: its
/// error is a mean over the planes a vertex has gathered, and the largest measured distance
/// comes out several times it at a few hundred places (mug shells at a 0.035 mm bound:
/// 0.13-0.7 mm at 1-2 % of the triangles), which locks then fix. Measured on the nine mug
/// shells: 0.7 gives the fewest triangles (301k in all; 0.6: 324k; 0.8: 341k, where more
/// places than [`LOCAL_FRACTION`] tighten the bound for every triangle).
const FIRST_BOUND: f64 = 0.7;

/// Places over the limit (or defects) above this fraction of the triangles mean the bound is
/// what is too loose (it is tightened), not a few collapses (they are locked).
const LOCAL_FRACTION: f64 = 0.02;

/// Rounds of locks that keep one more fine vertex at each place too far (see
/// [`decimate_clear_of`]) before balls of them, wider each round, are locked there instead.
const FREE_LOCK_ROUNDS: usize = 6;

/// Factor on the bound when a passing mesh has more triangles than asked.
const LOOSEN: f64 = 1.2;

/// Flags, per triangle of a mesh (given with its tree), where it comes closer to an object than
/// a caller's checks allow (see [`decimate_clear_of`]).
pub type KeepOut<'a> = dyn Fn(&Mesh, &TriangleBvh) -> Vec<bool> + Sync + 'a;

/// Decimates a closed, oriented, manifold `mesh` within `opts` and keeps it clear of an object:
/// `keep_out(m, tree of m)` flags, per triangle of a mesh `m`, where it comes closer to the object than the
/// caller's checks allow. Besides the measured deviation (module doc: against `mesh` as given),
/// a decimation is accepted only when it is watertight, oriented and manifold, has no
/// self-intersection ([`TriangleBvh::self_intersecting`]) where the repaired fine mesh has
/// none nearby (those it inherits cannot be undone by locks), no triangle tilted more than
/// 60 degrees from the fine surface (folds), and no keep-out violation where the fine mesh had
/// none nearby (those are the caller's to cut). At each place that deviates too far the nearest fine
/// vertex is locked first, then the fine vertices in a ball around it; around each defect, a ball
/// of them; and the simplification is rerun, so the rest of the mesh stays decimated. The result has at most `opts.max_triangles` triangles when some passing
/// decimation has; otherwise the passing one with the fewest, flagged.
pub fn decimate_clear_of(mesh: &Mesh, opts: &DecimateOptions, keep_out: &KeepOut<'_>) -> Decimated {
    let fine_triangles = mesh.triangles.len();
    let input = mesh;
    let keep = || Decimated {
        mesh: input.clone(),
        fine_triangles,
        deviation_mm: 0.0,
        decimated: false,
        within_triangle_limit: fine_triangles <= opts.max_triangles,
    };
    let limit = opts.max_deviation_mm;
    if fine_triangles == 0 || !(limit > 0.0) {
        return keep();
    }
    let trace = std::env::var_os("AUTOCONNECT_TRACE").is_some();
    // The level-set mesh itself may hold zero-volume folded spikes (root-found vertices that
    // crossed, sheets parted by `unpinch`): those are removed first, and the needles left where
    // they stood collapsed, so that the decimation starts from a surface without them. Every
    // vertex of the level-set mesh as given is measured against the decimated surface, except
    // the spikes' tips (within 2 um of the repaired surface on the mug shells, up to 1 mm on the
    // boot's); the decimated triangles are measured against the repaired surface, which holds
    // the same material.
    // Only one fine tree is held at a time: they are the largest things a decimation holds
    // (about 200 bytes per triangle), and two shells are decimated at once.
    let prologue = std::time::Instant::now();
    let input_tree = TriangleBvh::new(input);
    let input_crossing = input_tree.self_intersecting();
    let before = input_crossing.iter().filter(|&&x| x).count();
    let (repaired, tree): (Option<Mesh>, TriangleBvh) = if before == 0 {
        (None, input_tree)
    } else {
        drop(input_tree);
        let (m, spikes) = crate::mesh::clean::remove_folded_spikes(input, &input_crossing);
        let (m, collapsed) = crate::mesh::clean::collapse_short_edges(&m, NEEDLE_EDGE_MM);
        if trace {
            eprintln!("[decimate] level-set mesh: {before} self-intersecting triangles; {spikes} folded spikes removed, {collapsed} needle edges collapsed");
        }
        let tree = TriangleBvh::new(&m);
        (Some(m), tree)
    };
    // The mesh decimated (the level-set mesh, repaired) and its tree.
    let (mesh, tree) = (repaired.as_ref().unwrap_or(input), &tree);
    // Positions relative to the box centre, so f32 keeps about 1e-5 mm on objects of a metre.
    let centre = mesh.bbox().center();
    let positions: Vec<[f32; 3]> =
        mesh.vertices.iter().map(|p| [(p.x - centre.x) as f32, (p.y - centre.y) as f32, (p.z - centre.z) as f32]).collect();
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    // The tips of the zero-volume spikes the repair removed lie off the repaired surface (up to
    // 1 mm on the boot's shells) and hold no material: they are not compared, or no decimation
    // could ever pass (locks cannot bring back what the repair took away). Every other vertex
    // of the level-set mesh is.
    let spike_tips: Vec<bool> = if repaired.is_none() {
        Vec::new()
    } else {
        input.vertices.par_iter().map(|p| tree.nearest(p, f64::INFINITY).is_none_or(|n| n.distance > limit)).collect()
    };
    if trace && !spike_tips.is_empty() {
        eprintln!("[decimate] {} level-set vertices are spike tips the repair removed (not compared)", spike_tips.iter().filter(|&&x| x).count());
    }
    if trace {
        eprintln!("[decimate] fine trees and checks made in {:.0} ms", prologue.elapsed().as_secs_f64() * 1e3);
    }
    // Where the mesh decimated comes too close to the object, and where it crosses itself:
    // found only near the decimated triangles a check flags (a full check of the fine mesh
    // took 1.5-3 s per mug shell, for the few hundred triangles compared). It crosses itself
    // nowhere when it is the level-set mesh as given (it would have been repaired).
    let mut fine_close = FineFlags::unknown(mesh.triangles.len());
    let mut fine_crossing = if repaired.is_none() { FineFlags::known(&input_crossing) } else { FineFlags::unknown(mesh.triangles.len()) };
    drop(input_crossing);
    let (weld, _) = mesh.position_ids();
    let mut ring: Vec<Vec<u32>> = vec![Vec::new(); mesh.vertices.len()];
    for t in &mesh.triangles {
        for k in 0..3 {
            ring[t[k] as usize].push(t[(k + 1) % 3]);
            ring[t[(k + 1) % 3] as usize].push(t[k]);
        }
    }
    let mut bound = FIRST_BOUND * limit;
    // Locks only accumulate: each one marks a place where a collapse broke the mesh, went too
    // far from the surface or too close to the object.
    let mut lock = vec![false; mesh.vertices.len()];
    let (mut manifold_rounds, mut far_rounds, mut defect_rounds) = (0, 0, 0);
    // The passing decimation with the fewest triangles, when every one so far is over the limit.
    let mut best: Option<Decimated> = None;
    // What the measurements so far found, reused where a rerun leaves the mesh as it was.
    let mut memo = MeasureMemo::default();
    for _ in 0..MAX_RUNS {
        let run_start = std::time::Instant::now();
        let out = simplify_tiled(mesh, &indices, &positions, &lock, bound);
        let simplify_ms = run_start.elapsed().as_secs_f64() * 1e3;
        if out.len() / 3 >= mesh.triangles.len() {
            break;
        }
        // Its collapses do not always keep the surface manifold (two sheets brought onto one
        // edge): the vertices around such an edge are locked and the simplification rerun.
        let bad = non_manifold_vertices(&out, &weld);
        if !bad.is_empty() {
            if trace {
                eprintln!("[decimate] bound {bound:.4} mm, lock round {manifold_rounds}: {} non-manifold vertices", bad.len());
            }
            manifold_rounds += 1;
            if manifold_rounds % 4 == 0 {
                bound *= 0.5;
            }
            for &v in &out {
                if bad.contains(&weld[v as usize]) {
                    lock[v as usize] = true;
                    ring[v as usize].iter().for_each(|&n| lock[n as usize] = true);
                }
            }
            continue;
        }
        let (mut candidate, used) = compact(mesh, &out);
        if let Some(p) = crate::mesh::check::inspect(&candidate).problems() {
            if trace {
                eprintln!("[decimate] bound {bound:.4} mm: {} tris, {p}", candidate.triangles.len());
            }
            bound *= 0.5;
            continue;
        }
        // Thin triangles standing across the surface (three corners nearly on one line, left
        // by collapses along a straight row of level-set vertices) are flipped away: that keeps
        // the surface where it was, so only what is left is locked. The tilt needs no tree of
        // the candidate, so its tree is built once, after the flips.
        let tilted: Vec<bool> = triangle_gaps(tree, &candidate, &used, &mut memo).into_iter().map(|(_, tilted)| tilted).collect();
        let flipped = flip_thin(&mut candidate, &tilted);
        if flipped > 0 && trace {
            eprintln!("[decimate] {flipped} thin tilted triangles flipped");
        }
        let coarse_tree = TriangleBvh::new(&candidate);
        let m = measure(input, tree, &candidate, &used, &coarse_tree, limit, &spike_tips, &mut memo);
        let far_triangles: Vec<usize> = (0..candidate.triangles.len()).filter(|&t| m.far_triangles[t]).collect();
        if trace {
            eprintln!(
                "[decimate] bound {bound:.4} mm: {} tris, measured deviation {:.4} mm ({} level-set vertices, {} triangles beyond {limit} mm); simplified in {simplify_ms:.0} ms, checked and measured in {:.0} ms",
                candidate.triangles.len(),
                m.deviation,
                m.far_vertices.len(),
                far_triangles.len(),
                run_start.elapsed().as_secs_f64() * 1e3 - simplify_ms
            );
        }
        let radius = |t: usize| {
            let c = candidate.barycentre(t);
            (c, candidate.corners(t).iter().map(|p| (p - c).norm()).fold(0.0, f64::max))
        };
        // Lock the fine mesh in a ball around each bad place, so the collapses that made it
        // cannot happen again.
        let lock_ball = |lock: &mut [bool], c: &Point3<f64>, r: f64| {
            tree.for_each_within(c, r, |u, _, _| mesh.triangles[u].iter().for_each(|&v| lock[v as usize] = true));
        };
        // A defect (a triangle tilted over, crossing or too close): its corners, and the fine
        // vertices in a ball of `grow` times its size.
        let lock_defect = |lock: &mut [bool], t: usize, grow: f64| {
            for &v in &candidate.triangles[t] {
                lock[used[v as usize] as usize] = true;
            }
            let (c, r) = radius(t);
            lock_ball(lock, &c, grow * r);
        };
        // Locks the fine vertex nearest to `p` that is neither locked yet nor one of `corners`
        // (see [`nearest_free_vertex`]); false when there is none within `reach`.
        let lock_nearest_free = |lock: &mut [bool], p: &Point3<f64>, corners: &[u32], reach: f64| -> bool {
            nearest_free_vertex(mesh, tree, lock, p, corners, reach).map(|v| lock[v as usize] = true).is_some()
        };
        if m.deviation > limit {
            let places = m.far_vertices.len() + far_triangles.len();
            if places as f64 > LOCAL_FRACTION * candidate.triangles.len() as f64 {
                // By at most 0.7 a step: how far the worst chords overshoot does not scale with
                // the bound (a step of 0.2 at once took a mug shell from 0.042 to 0.0085 mm and
                // 30k to 86k triangles, where 0.03 mm would have passed).
                bound *= (0.9 * limit / m.deviation).clamp(0.7, 0.9);
                far_rounds = 0;
                continue;
            }
            // First, for [`FREE_LOCK_ROUNDS`] rounds, one more fine vertex at each place where it
            // is measured (a far triangle's centre and edge midpoints: the nearest one not yet
            // locked and not the triangle's corner; a far fine vertex itself), so the chord is
            // split there and the rest stays decimated; where that is not enough, a ball around
            // the place, wider each round. (Locking only the nearest vertex, often a corner or
            // kept already, left the same places too far, and the balls then locked kept patches
            // at grid resolution: with the looser first bound, 7-10k triangles per mug shell.)
            let round = far_rounds;
            far_rounds += 1;
            // Triangles tilted over (measured with the deviation, so known already) are locked
            // as the first defect round would lock them: the rerun mends both at once.
            for t in (0..candidate.triangles.len()).filter(|&t| m.tilted[t]) {
                lock_defect(&mut lock, t, 0.5);
            }
            if round < FREE_LOCK_ROUNDS {
                // Each round keeps at least one more fine vertex at each place (or finds none
                // left there and locks a ball), so a place that stays too far cannot stall.
                let mut stuck = Vec::new();
                for &t in &far_triangles {
                    let (_, r) = radius(t);
                    let fine_corners = candidate.triangles[t].map(|v| used[v as usize]);
                    let [a, b, c] = candidate.corners(t);
                    // Only where the triangle is measured too far (a lock at a sample within
                    // the limit keeps a vertex the surface does not need there).
                    let samples = [candidate.barycentre(t), nalgebra::center(&a, &b), nalgebra::center(&b, &c), nalgebra::center(&c, &a)];
                    let beyond = |s: &Point3<f64>| tree.nearest(s, f64::INFINITY).is_none_or(|n| n.distance > limit);
                    for s in samples.iter().filter(|s| beyond(s)) {
                        if !lock_nearest_free(&mut lock, s, &fine_corners, r) {
                            stuck.push(t);
                        }
                    }
                }
                stuck.dedup();
                for t in stuck {
                    let (c, r) = radius(t);
                    lock_ball(&mut lock, &c, r);
                }
                for &v in &m.far_vertices {
                    let p = input.vertices[v];
                    let reach = coarse_tree.nearest(&p, f64::INFINITY).map_or(limit, |n| radius(n.triangle).1);
                    lock_nearest_free(&mut lock, &p, &[], reach);
                }
                continue;
            }
            let grow = 0.5 * (round + 1 - FREE_LOCK_ROUNDS) as f64;
            for &t in &far_triangles {
                let (c, r) = radius(t);
                lock_ball(&mut lock, &c, grow * r);
            }
            for &v in &m.far_vertices {
                let p = input.vertices[v];
                if let Some(n) = coarse_tree.nearest(&p, f64::INFINITY) {
                    lock_ball(&mut lock, &p, grow * radius(n.triangle).1);
                }
            }
            continue;
        }
        // Defects the deviation cannot see: folds and crossings lie on the surface.
        let defects_start = std::time::Instant::now();
        let crossing = coarse_tree.self_intersecting();
        let close = keep_out(&candidate, &coarse_tree);
        // The fine triangles near each flagged one of `candidate` (within its size of its centre).
        // (`None` for a triangle not flagged.)
        let near_flagged = |flags: &[bool]| -> Vec<Option<Vec<usize>>> {
            (0..candidate.triangles.len())
                .into_par_iter()
                .map(|t| {
                    flags[t].then(|| {
                        let mut near = Vec::new();
                        let (c, r) = radius(t);
                        tree.for_each_within(&c, r, |u, _, _| near.push(u));
                        near
                    })
                })
                .collect()
        };
        // Flags of `candidate`'s triangles that the fine mesh's do not have anywhere near them.
        let not_inherited = |near: &[Option<Vec<usize>>], fine: &FineFlags| -> Vec<bool> {
            near.iter().map(|n| n.as_ref().is_some_and(|n| !n.iter().any(|&u| fine.get(u)))).collect()
        };
        // Where the fine mesh is too close as well, the caller cuts the object's neighbourhood
        // out; only what the decimation made worse is redone here. The caller's flags depend
        // on each triangle alone, so they are asked for the fine triangles wanted only.
        let near_close = near_flagged(&close);
        fine_close.fill(&near_close, |wanted| {
            let (piece, _) = compact(mesh, &wanted.iter().flat_map(|&u| mesh.triangles[u]).collect::<Vec<u32>>());
            keep_out(&piece, &TriangleBvh::new(&piece))
        });
        let new_close = not_inherited(&near_close, &fine_close);
        // Likewise crossings the (repaired) level-set mesh already has where they are: locks
        // cannot undo them (the boot's shells keep ~500 after the repair), and keeping the
        // grid mesh for them would print the same crossings at eight times the size.
        let near_crossing = near_flagged(&crossing);
        fine_crossing.fill(&near_crossing, |wanted| tree.self_intersecting_among(wanted));
        let new_crossing = not_inherited(&near_crossing, &fine_crossing);
        let defects: Vec<usize> = (0..candidate.triangles.len()).filter(|&t| new_crossing[t] || m.tilted[t] || new_close[t]).collect();
        if trace {
            let count = |f: &[bool]| f.iter().filter(|&&x| x).count();
            eprintln!(
                "[decimate] defect round {defect_rounds}: {} self-intersecting ({} where the fine mesh is too), {} tilted, {} too close to the object ({} where the fine mesh is too); found in {:.0} ms",
                count(&new_crossing),
                count(&crossing) - count(&new_crossing),
                count(&m.tilted),
                count(&new_close),
                count(&close) - count(&new_close),
                defects_start.elapsed().as_secs_f64() * 1e3
            );
        }
        if defects.is_empty() {
            let n = candidate.triangles.len();
            let passed = Decimated { mesh: candidate, fine_triangles, deviation_mm: m.deviation, decimated: true, within_triangle_limit: n <= opts.max_triangles };
            if passed.within_triangle_limit {
                return passed;
            }
            // Over the triangle limit: a looser bound, keeping the locks (they mark where the
            // deviation or the checks need the fine mesh).
            if best.as_ref().is_none_or(|b| n < b.mesh.triangles.len()) {
                best = Some(passed);
            }
            bound *= LOOSEN;
            far_rounds = 0;
            continue;
        }
        // Chords too close all over (an object as curved as the shell, hugging it): the bound
        // is what is too loose, not a few collapses.
        let too_close = new_close.iter().filter(|&&x| x).count();
        if too_close * 100 > candidate.triangles.len() {
            bound *= 0.7;
            continue;
        }
        // The defect's corners and a ball of half its size, wider each round (a full-size ball
        // at first cost the mug's shells thousands of triangles for no fewer rounds).
        let grow = 0.5 + 0.5 * defect_rounds as f64;
        defect_rounds += 1;
        for t in defects {
            lock_defect(&mut lock, t, grow);
        }
    }
    match best {
        Some(b) => {
            if trace {
                eprintln!(
                    "[decimate] no decimation within {} triangles keeps {limit} mm: the finest one that does is kept ({} triangles)",
                    opts.max_triangles,
                    b.mesh.triangles.len()
                );
            }
            b
        }
        None => {
            if trace {
                eprintln!("[decimate] no decimation passed in {MAX_RUNS} runs: the fine mesh is kept");
            }
            keep()
        }
    }
}

/// Per-triangle flags of the fine mesh, computed only for the triangles asked for and kept
/// (see [`decimate_clear_of`]'s defect checks).
struct FineFlags {
    /// Per triangle: `None` not computed yet.
    flags: Vec<Option<bool>>,
}

impl FineFlags {
    /// Nothing computed yet for `n` triangles.
    fn unknown(n: usize) -> Self {
        FineFlags { flags: vec![None; n] }
    }

    /// Every triangle's flag known.
    fn known(flags: &[bool]) -> Self {
        FineFlags { flags: flags.iter().map(|&f| Some(f)).collect() }
    }

    /// Computes the flags not known yet among `wanted` (lists of triangles) by `compute`, which
    /// answers for a list of distinct triangles in its order.
    fn fill(&mut self, wanted: &[Option<Vec<usize>>], compute: impl FnOnce(&[usize]) -> Vec<bool>) {
        let mut missing: Vec<usize> = wanted.iter().flatten().flatten().copied().filter(|&u| self.flags[u].is_none()).collect();
        missing.sort_unstable();
        missing.dedup();
        if missing.is_empty() {
            return;
        }
        for (u, f) in missing.iter().zip(compute(&missing)) {
            self.flags[*u] = Some(f);
        }
    }

    /// The flag of triangle `u` (false when not computed).
    fn get(&self, u: usize) -> bool {
        self.flags[u].unwrap_or(false)
    }
}

/// A triangle whose height over its longest edge is below this fraction of that edge is thin
/// (see [`flip_thin`]).
const THIN_ASPECT: f64 = 0.05;

/// Flips the longest edge of every thin triangle of `mesh` flagged in `flagged`: a thin
/// triangle (a, b, c) with c near its longest edge a -> b and the neighbour (b, a, d) across it
/// become (c, a, d) and (b, c, d), the neighbour split at c, which covers the same surface
/// within the thin triangle's height. Skipped where the edge c-d already exists. Returns how
/// many were flipped.
fn flip_thin(mesh: &mut Mesh, flagged: &[bool]) -> usize {
    let v = &mesh.vertices;
    let tris = &mut mesh.triangles;
    let mut edge: HashMap<(u32, u32), usize> = HashMap::with_capacity_and_hasher(3 * tris.len(), Default::default());
    for (i, t) in tris.iter().enumerate() {
        for k in 0..3 {
            edge.insert((t[k], t[(k + 1) % 3]), i);
        }
    }
    let mut dead = vec![false; tris.len()];
    let mut flipped = 0;
    for s in 0..tris.len() {
        if !flagged.get(s).copied().unwrap_or(false) || dead[s] {
            continue;
        }
        let t = tris[s];
        let len = |k: usize| (v[t[(k + 1) % 3] as usize] - v[t[k] as usize]).norm();
        let k = (0..3).max_by(|&i, &j| len(i).total_cmp(&len(j))).unwrap_or(0);
        let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
        let longest = len(k);
        let height = (v[b as usize] - v[a as usize]).cross(&(v[c as usize] - v[a as usize])).norm() / longest.max(1e-300);
        if !(height < THIN_ASPECT * longest) {
            continue;
        }
        let Some(&n) = edge.get(&(b, a)) else { continue };
        if n == usize::MAX || dead[n] || n == s {
            continue;
        }
        let Some(d) = tris[n].iter().copied().find(|&x| x != a && x != b) else { continue };
        if d == c || edge.contains_key(&(c, d)) || edge.contains_key(&(d, c)) {
            continue;
        }
        tris[s] = [c, a, d];
        tris[n] = [b, c, d];
        for (x, y) in [(c, a), (a, d), (d, c), (b, c), (c, d), (d, b)] {
            edge.insert((x, y), usize::MAX);
        }
        edge.remove(&(a, b));
        edge.remove(&(b, a));
        dead[s] = true;
        dead[n] = true;
        flipped += 1;
    }
    flipped
}

/// The vertex of `mesh` (with its tree) nearest to `p` within `reach` that `lock` does not hold
/// yet and that is none of `exclude` (ties to the lower index), searched in a ball growing from
/// a quarter of `reach`. Where a chord lies too far from the fine surface, keeping this vertex
/// splits it there; the vertex nearest to `p` may be a corner the chord already has, or one
/// already kept (then locking it again changes nothing and the place stays too far).
fn nearest_free_vertex(mesh: &Mesh, tree: &TriangleBvh, lock: &[bool], p: &Point3<f64>, exclude: &[u32], reach: f64) -> Option<u32> {
    let mut best: Option<(f64, u32)> = None;
    let mut radius = (0.25 * reach).max(1e-3).min(reach);
    loop {
        tree.for_each_within(p, radius, |u, _, _| {
            for &v in &mesh.triangles[u] {
                if lock[v as usize] || exclude.contains(&v) {
                    continue;
                }
                // Only a vertex within the ball is sure to be the nearest (one farther, a
                // corner of a triangle reaching into it, may have a nearer one outside).
                let d = (mesh.vertices[v as usize] - p).norm_squared();
                if d > radius * radius {
                    continue;
                }
                if best.is_none_or(|(bd, bv)| d < bd || (d == bd && v < bv)) {
                    best = Some((d, v));
                }
            }
        });
        if best.is_some() || radius >= reach {
            return best.map(|(_, v)| v);
        }
        radius = (2.0 * radius).min(reach);
    }
}

/// Side of the cubes the simplifier runs in, mm (see [`simplify_tiled`]).
const TILE_MM: f64 = 16.0;

/// Offsets of the cube grids of the simplifier's passes, in cubes (see [`simplify_tiled`]).
const TILE_OFFSETS: [f64; 3] = [0.0, 0.5, 0.25];

/// meshoptimizer's simplification of the triangles `indices` (flat, into `positions`) within
/// `bound` mm, run in cubes of [`TILE_MM`]. Its quadrics are `f32` sums in coordinates scaled to
/// the extent of what it simplifies, so it resolves distances to about 3e-4 of that extent
/// (0.04-0.06 mm on a 130 mm mug shell, whatever the bound asked); within a 16 mm cube, to
/// about 5 um. Each cube is simplified on its own with its border locked; a second and a
/// third pass over cubes shifted by half and a quarter of a side free only the vertices that
/// lay on every earlier pass's cube borders (the rest stays locked, so errors do not add up).
/// `lock` holds the vertices no pass may move.
fn simplify_tiled(mesh: &Mesh, indices: &[u32], positions: &[[f32; 3]], lock: &[bool], bound: f64) -> Vec<u32> {
    let bytes = meshopt::typed_to_bytes(positions);
    let Ok(adapter) = meshopt::VertexDataAdapter::new(bytes, std::mem::size_of::<[f32; 3]>(), 0) else {
        return indices.to_vec();
    };
    let options = meshopt::SimplifyOptions::ErrorAbsolute | meshopt::SimplifyOptions::Sparse | meshopt::SimplifyOptions::LockBorder;
    let origin = mesh.bbox().min;
    let mut current = indices.to_vec();
    // Vertices on a cube border in every pass so far: the only ones a later pass may move.
    let mut seam_so_far = vec![true; positions.len()];
    for (pass, offset) in TILE_OFFSETS.iter().enumerate() {
        let cube = |t: &[u32]| -> [i64; 3] {
            let c = t.iter().fold(nalgebra::Vector3::zeros(), |a, &v| a + mesh.vertices[v as usize].coords) / 3.0;
            [0, 1, 2].map(|k| ((c[k] - origin[k]) / TILE_MM + offset).floor() as i64)
        };
        let cubes: Vec<[i64; 3]> = current.chunks_exact(3).map(cube).collect();
        let mut groups: std::collections::BTreeMap<[i64; 3], Vec<u32>> = std::collections::BTreeMap::new();
        for (t, c) in current.chunks_exact(3).zip(&cubes) {
            groups.entry(*c).or_default().extend_from_slice(t);
        }
        // This pass's cube borders: vertices used by triangles of two cubes.
        let mut first: Vec<Option<[i64; 3]>> = vec![None; positions.len()];
        let mut seam = vec![false; positions.len()];
        for (t, c) in current.chunks_exact(3).zip(&cubes) {
            for &v in t {
                match first[v as usize] {
                    None => first[v as usize] = Some(*c),
                    Some(f) if f != *c => seam[v as usize] = true,
                    _ => {}
                }
            }
        }
        let pass_lock: Vec<bool> = if pass == 0 {
            lock.to_vec()
        } else {
            (0..positions.len()).map(|v| lock[v] || !seam_so_far[v]).collect()
        };
        let groups: Vec<Vec<u32>> = groups.into_values().collect();
        let parts: Vec<Vec<u32>> = groups
            .par_iter()
            .map(|g| meshopt::simplify_with_locks(g, &adapter, &pass_lock, 0, bound as f32, options, None))
            .collect();
        current = parts.concat();
        for v in 0..positions.len() {
            seam_so_far[v] &= seam[v];
        }
    }
    current
}

/// Welded ids of the end points of edges (of the flat triangle list `indices`) that are not
/// shared by exactly two triangles running them in opposite directions.
fn non_manifold_vertices(indices: &[u32], weld: &[u32]) -> HashSet<u32> {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::default();
    for t in indices.chunks_exact(3) {
        for k in 0..3 {
            let e = (weld[t[k] as usize], weld[t[(k + 1) % 3] as usize]);
            *directed.entry(e).or_default() += 1;
        }
    }
    directed
        .iter()
        .filter(|(&(a, b), &n)| n != 1 || directed.get(&(b, a)) != Some(&1))
        .flat_map(|(&(a, b), _)| [a, b])
        .collect()
}

/// The mesh with triangles `indices` (flat, into `mesh.vertices`), keeping only used vertices;
/// also the index into `mesh.vertices` of each of its vertices.
fn compact(mesh: &Mesh, indices: &[u32]) -> (Mesh, Vec<u32>) {
    let mut map = vec![u32::MAX; mesh.vertices.len()];
    let mut vertices = Vec::new();
    let mut used = Vec::new();
    let mut triangles = Vec::with_capacity(indices.len() / 3);
    for t in indices.chunks_exact(3) {
        let mut tri = [0u32; 3];
        for k in 0..3 {
            let v = t[k] as usize;
            if map[v] == u32::MAX {
                map[v] = vertices.len() as u32;
                vertices.push(mesh.vertices[v]);
                used.push(v as u32);
            }
            tri[k] = map[v];
        }
        triangles.push(tri);
    }
    (Mesh::new(vertices, triangles), used)
}

/// Two-sided sampled distance between `fine` (with its tree) and `coarse`, mm: every fine vertex
/// to the coarse surface, and every coarse triangle's centre and edge midpoints to the fine one.
pub fn deviation(fine: &Mesh, fine_tree: &TriangleBvh, coarse: &Mesh) -> f64 {
    let ids: Vec<u32> = (0..coarse.vertices.len() as u32).collect();
    measure(fine, fine_tree, coarse, &ids, &TriangleBvh::new(coarse), f64::INFINITY, &[], &mut MeasureMemo::default()).deviation
}

/// What [`measure`] found.
#[derive(Debug, PartialEq)]
struct Measured {
    /// The two-sided sampled deviation, mm (see [`deviation`]).
    deviation: f64,
    /// Reference vertices farther than the limit from the coarse surface.
    far_vertices: Vec<usize>,
    /// Per coarse triangle: its centre or an edge midpoint lies farther than the limit from
    /// the reference surface.
    far_triangles: Vec<bool>,
    /// Per coarse triangle: its normal is tilted more than [`MAX_TILT_COS`] allows from the
    /// fine surface's pseudo-normal at the point nearest its centre.
    tilted: Vec<bool>,
}

/// What earlier measurements within one decimation found, reused where a later candidate is
/// unchanged (see [`measure`]). Coarse triangles are known by their corners' stable ids (indices
/// into the mesh being decimated), in their listed order.
#[derive(Default)]
struct MeasureMemo {
    /// Per triangle of the candidate last asked about (empty before the first): its gap to
    /// the reference surface and whether it is tilted ([`triangle_gaps`]).
    triangles: HashMap<[u32; 3], (f64, bool)>,
    /// The triangles of the candidate last measured whole ([`measure`]), which the vertex
    /// distances below were taken to.
    measured: HashSet<[u32; 3]>,
    /// Per reference vertex: its distance to the previous candidate's surface and the triangle
    /// where it was reached.
    vertex_distance: Vec<f64>,
    vertex_nearest: Vec<[u32; 3]>,
}

/// A triangle id no candidate has.
const NO_TRIANGLE: [u32; 3] = [u32::MAX; 3];

/// [`deviation`] of `coarse` (with its tree) from `reference` (the level-set mesh: its vertices
/// to the coarse surface) and from the surface of `surface_tree` (the reference without its
/// folded spikes, whose normals say nothing about the surface: the coarse triangles' samples),
/// where it exceeds `limit`, and the tilt of each coarse triangle against that surface.
/// `coarse_ids` gives each coarse vertex a stable id; `memo` carries what earlier calls of the
/// same decimation measured. Reuse is exact, not an estimate: a triangle's gap and tilt depend
/// only on its corners; a reference vertex whose nearest triangle on the previous candidate is
/// still there is as far from the kept triangles as before (they are a subset of the previous
/// ones), so its distance is the smaller of that and its distance to the new triangles alone.
/// The result is the one a fresh measurement gives, to the bit.
#[allow(clippy::too_many_arguments)]
fn measure(
    reference: &Mesh,
    surface_tree: &TriangleBvh,
    coarse: &Mesh,
    coarse_ids: &[u32],
    coarse_tree: &TriangleBvh,
    limit: f64,
    spike_tips: &[bool],
    memo: &mut MeasureMemo,
) -> Measured {
    let keys = triangle_keys(coarse, coarse_ids);
    let current: HashSet<[u32; 3]> = keys.iter().copied().collect();
    // The nearest point of `tree` within `bound` of `p`: its distance and the coarse triangle's
    // id (`subset` maps the tree's triangles to the coarse ones when it holds only some).
    let nearest_key = |tree: &TriangleBvh, subset: Option<&[usize]>, p: &Point3<f64>, bound: f64| {
        tree.nearest(p, bound).map(|n| (n.distance, keys[subset.map_or(n.triangle, |s| s[n.triangle])]))
    };
    // The triangles the previous candidate did not have, in a tree of their own.
    let fresh: Vec<usize> = (0..keys.len()).filter(|&t| !memo.measured.contains(&keys[t])).collect();
    let incremental = !memo.measured.is_empty() && memo.vertex_distance.len() == reference.vertices.len() && 2 * fresh.len() < keys.len();
    let fresh_tree = incremental.then(|| {
        let sub = Mesh::new(coarse.vertices.clone(), fresh.iter().map(|&t| coarse.triangles[t]).collect());
        TriangleBvh::new(&sub)
    });
    let to_coarse: Vec<(f64, [u32; 3])> = reference
        .vertices
        .par_iter()
        .enumerate()
        .map(|(v, p)| {
            if spike_tips.get(v).copied().unwrap_or(false) {
                return (0.0, NO_TRIANGLE);
            }
            if let Some(sub) = &fresh_tree {
                let (d, k) = (memo.vertex_distance[v], memo.vertex_nearest[v]);
                if current.contains(&k) {
                    // The bound a little above `d`: squaring it must not round below the
                    // squared distance that gave `d`, or a new triangle just nearer is missed.
                    return match nearest_key(sub, Some(&fresh), p, d * (1.0 + 1e-9)) {
                        Some((e, k_new)) if e < d => (e, k_new),
                        _ => (d, k),
                    };
                }
            }
            nearest_key(coarse_tree, None, p, f64::INFINITY).unwrap_or((f64::INFINITY, NO_TRIANGLE))
        })
        .collect();
    let per_triangle = triangle_gaps(surface_tree, coarse, coarse_ids, memo);
    memo.measured = current;
    let a = to_coarse.iter().map(|x| x.0).fold(0.0, f64::max);
    let b = per_triangle.iter().map(|x| x.0).fold(0.0, f64::max);
    let measured = Measured {
        deviation: a.max(b),
        far_vertices: (0..to_coarse.len()).filter(|&v| !(to_coarse[v].0 <= limit)).collect(),
        far_triangles: per_triangle.iter().map(|x| !(x.0 <= limit)).collect(),
        tilted: per_triangle.into_iter().map(|x| x.1).collect(),
    };
    memo.vertex_distance = to_coarse.iter().map(|x| x.0).collect();
    memo.vertex_nearest = to_coarse.into_iter().map(|x| x.1).collect();
    measured
}

/// Each coarse triangle's id: its corners' stable ids (see [`MeasureMemo`]).
fn triangle_keys(coarse: &Mesh, coarse_ids: &[u32]) -> Vec<[u32; 3]> {
    coarse.triangles.iter().map(|t| t.map(|v| coarse_ids[v as usize])).collect()
}

/// Per triangle of `coarse`: its gap to the surface of `surface_tree` (the largest distance of
/// its centre and edge midpoints) and whether it is tilted more than 60 degrees from that
/// surface's normal at the point nearest its centre, reusing what `memo` knows (both depend
/// on the triangle's corners alone); `memo` then holds these triangles.
fn triangle_gaps(surface_tree: &TriangleBvh, coarse: &Mesh, coarse_ids: &[u32], memo: &mut MeasureMemo) -> Vec<(f64, bool)> {
    let keys = triangle_keys(coarse, coarse_ids);
    let far = |p: &Point3<f64>| surface_tree.nearest(p, f64::INFINITY).map_or(f64::INFINITY, |n| n.distance);
    let per_triangle: Vec<(f64, bool)> = (0..coarse.triangles.len())
        .into_par_iter()
        .map(|t| {
            if let Some(&known) = memo.triangles.get(&keys[t]) {
                return known;
            }
            let [p, q, r] = coarse.corners(t);
            let centre = Point3::from((p.coords + q.coords + r.coords) / 3.0);
            let samples = [nalgebra::center(&p, &q), nalgebra::center(&q, &r), nalgebra::center(&r, &p)];
            let gap = samples.iter().map(far).fold(0.0, f64::max);
            match surface_tree.nearest(&centre, f64::INFINITY) {
                Some(n) => {
                    let normal = surface_tree.pseudo_normal(&n).try_normalize(1e-300).unwrap_or_else(nalgebra::Vector3::zeros);
                    let gap = gap.max(n.distance);
                    (gap, !(coarse.normal(t).dot(&normal) >= MAX_TILT_COS))
                }
                None => (f64::INFINITY, true),
            }
        })
        .collect();
    // Only this candidate's triangles are kept: a rerun mostly repeats the last candidate,
    // and the memo stays one candidate in size.
    memo.triangles = keys.into_iter().zip(per_triangle.iter().copied()).collect();
    per_triangle
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manifold::Solid;

    #[test]
    fn a_finely_meshed_sphere_shrinks_within_the_bound_and_stays_closed() {
        let fine = Solid::sphere(20.0, 256).unwrap().to_mesh();
        let d = decimate(&fine, &DecimateOptions { max_deviation_mm: 0.05, max_triangles: 60_000 });
        assert!(d.decimated);
        assert!(d.mesh.triangles.len() * 4 < fine.triangles.len(), "{} of {}", d.mesh.triangles.len(), fine.triangles.len());
        assert!(d.deviation_mm <= 0.05 && d.deviation_mm > 0.0, "{}", d.deviation_mm);
        assert!(crate::mesh::check::inspect(&d.mesh).printable());
        assert!((d.mesh.volume() / fine.volume() - 1.0).abs() < 0.01);
        // Every vertex is one of the fine mesh's vertices.
        assert!(d.mesh.vertices.iter().all(|p| fine.vertices.contains(p)));
    }

    /// Per triangle of `coarse`: its normal is tilted more than 60 degrees from `fine`'s at the
    /// point nearest its centre.
    fn tilted(fine: &Mesh, coarse: &Mesh) -> usize {
        let tree = TriangleBvh::new(fine);
        let ids: Vec<u32> = (0..coarse.vertices.len() as u32).collect();
        let m = measure(fine, &tree, coarse, &ids, &TriangleBvh::new(coarse), f64::INFINITY, &[], &mut MeasureMemo::default());
        m.tilted.iter().filter(|&&x| x).count()
    }

    #[test]
    fn a_level_set_cup_decimates_without_folds_or_self_intersections() {
        // The grid mesh of a cup below a sphere's equator (the solids test's): quadric collapses
        // folded two triangles flat onto each other at its rounded rim (normals -0.99999999
        // apart), which the deviation cannot see and which flipped the inside test there.
        let r = 20.0;
        let s = Solid::sphere(r, 96).unwrap().to_mesh();
        let cup: Vec<usize> = (0..s.triangles.len()).filter(|&t| s.barycentre(t).z < -0.2 * r).collect();
        let opts = crate::freeform::thicken::ShellSolidOptions { resolution_mm: 0.75, decimate: None, ..Default::default() };
        let fine = crate::freeform::thicken::solidify(&s, &cup, &opts).unwrap();
        let d = decimate(&fine, &DecimateOptions::default());
        assert!(d.decimated && d.mesh.triangles.len() * 3 < fine.triangles.len(), "{} of {}", d.mesh.triangles.len(), fine.triangles.len());
        let crossing = TriangleBvh::new(&d.mesh).self_intersecting().iter().filter(|&&x| x).count();
        assert_eq!(crossing, 0, "self-intersecting triangles");
        assert_eq!(tilted(&fine, &d.mesh), 0, "folded triangles");
        assert!(crate::mesh::check::inspect(&d.mesh).printable());
    }

    #[test]
    fn a_keep_out_holds_the_chords_off_an_object_just_inside() {
        // A keep-out 0.02 mm inside the fine sphere's innermost face centre: chords at the full
        // 0.05 mm deviation cross it, so the decimation must hold them off (a tighter bound).
        let fine = Solid::sphere(20.0, 256).unwrap().to_mesh();
        let inner = (0..fine.triangles.len()).map(|t| fine.barycentre(t).coords.norm()).fold(f64::INFINITY, f64::min);
        let keep_out = |m: &Mesh, _: &TriangleBvh| (0..m.triangles.len()).map(|t| m.barycentre(t).coords.norm() < inner - 0.02).collect::<Vec<bool>>();
        assert!(!keep_out(&fine, &TriangleBvh::new(&fine)).iter().any(|&x| x), "the fine mesh keeps the gap");
        let plain = decimate(&fine, &DecimateOptions::default());
        assert!(keep_out(&plain.mesh, &TriangleBvh::new(&plain.mesh)).iter().any(|&x| x), "without the keep-out some chord comes closer");
        let d = decimate_clear_of(&fine, &DecimateOptions::default(), &keep_out);
        assert!(d.decimated && d.mesh.triangles.len() * 4 < 3 * fine.triangles.len(), "{} of {}", d.mesh.triangles.len(), fine.triangles.len());
        assert!(!keep_out(&d.mesh, &TriangleBvh::new(&d.mesh)).iter().any(|&x| x));
        assert!(d.deviation_mm <= 0.05);
        assert!(crate::mesh::check::inspect(&d.mesh).printable());
    }

    #[test]
    fn a_mug_sized_sphere_decimates_within_the_bound_and_the_triangle_limit() {
        // 120 mm across, as a mug shell: meshoptimizer's f32 quadrics over the whole extent
        // resolve only about 0.04 mm there, so its error stalled above the bound whatever was
        // asked (mug shells: 0.057 mm at every bound from 0.003 to 0.0005 mm) and the grid mesh
        // was kept. A 4.9 mm chord keeps 0.05 mm on a 60 mm radius: a few thousand triangles.
        let fine = Solid::sphere(60.0, 384).unwrap().to_mesh();
        let opts = DecimateOptions { max_deviation_mm: 0.05, max_triangles: 20_000 };
        let d = decimate(&fine, &opts);
        assert!(d.decimated && d.within_triangle_limit, "{} of {} tris, {} mm", d.mesh.triangles.len(), fine.triangles.len(), d.deviation_mm);
        assert!(d.mesh.triangles.len() <= opts.max_triangles, "{}", d.mesh.triangles.len());
        assert!(d.deviation_mm > 0.0 && d.deviation_mm <= 0.05, "{}", d.deviation_mm);
        // The deviation is measured against the input: check it independently.
        assert!(deviation(&fine, &TriangleBvh::new(&fine), &d.mesh) <= 0.05);
        assert!(crate::mesh::check::inspect(&d.mesh).printable());
    }

    #[test]
    fn a_triangle_limit_the_deviation_cannot_meet_keeps_the_finer_mesh_and_says_so() {
        let fine = Solid::sphere(20.0, 256).unwrap().to_mesh();
        let d = decimate(&fine, &DecimateOptions { max_deviation_mm: 0.05, max_triangles: 100 });
        assert!(d.decimated && !d.within_triangle_limit, "{} tris", d.mesh.triangles.len());
        assert!(d.mesh.triangles.len() > 100 && d.deviation_mm <= 0.05, "{} tris, {} mm", d.mesh.triangles.len(), d.deviation_mm);
        assert!(crate::mesh::check::inspect(&d.mesh).printable());
    }

    #[test]
    fn a_measurement_reusing_earlier_ones_equals_a_fresh_one() {
        // Reruns with a growing locked cap change the simplification only near the cap: the
        // memo must then give what a fresh measurement gives, bit for bit.
        let fine = Solid::sphere(20.0, 160).unwrap().to_mesh();
        let tree = TriangleBvh::new(&fine);
        let centre = fine.bbox().center();
        let positions: Vec<[f32; 3]> = fine.vertices.iter().map(|p| [(p.x - centre.x) as f32, (p.y - centre.y) as f32, (p.z - centre.z) as f32]).collect();
        let indices: Vec<u32> = fine.triangles.iter().flatten().copied().collect();
        let mut memo = MeasureMemo::default();
        let mut lock = vec![false; fine.vertices.len()];
        let mut previous: HashSet<[u32; 3]> = Default::default();
        let mut reruns_mostly_unchanged = 0;
        for round in 0..4 {
            for (v, p) in fine.vertices.iter().enumerate() {
                if p.z > 19.0 - 3.0 * round as f64 {
                    lock[v] = true;
                }
            }
            let out = simplify_tiled(&fine, &indices, &positions, &lock, 0.02);
            let (coarse, used) = compact(&fine, &out);
            let keys: HashSet<[u32; 3]> = coarse.triangles.iter().map(|t| t.map(|v| used[v as usize])).collect();
            if round > 0 && 2 * keys.difference(&previous).count() < keys.len() {
                reruns_mostly_unchanged += 1;
            }
            previous = keys;
            // As in a run: the candidate's tilt is asked first (before its flips and its tree),
            // which must not make the vertices' memo look as if taken against this candidate.
            triangle_gaps(&tree, &coarse, &used, &mut memo);
            let coarse_tree = TriangleBvh::new(&coarse);
            let reused = measure(&fine, &tree, &coarse, &used, &coarse_tree, 0.01, &[], &mut memo);
            let fresh = measure(&fine, &tree, &coarse, &used, &coarse_tree, 0.01, &[], &mut MeasureMemo::default());
            assert!(!fresh.far_vertices.is_empty() && fresh.deviation > 0.01, "the limit is met everywhere: nothing to compare");
            assert_eq!(reused, fresh, "round {round}");
        }
        assert_eq!(reruns_mostly_unchanged, 3, "the reruns took the reusing path");
    }

    #[test]
    fn fine_flags_are_computed_once_each_and_only_where_asked() {
        let truth = |u: usize| u.is_multiple_of(3);
        let asked = std::cell::RefCell::new(Vec::new());
        let compute = |wanted: &[usize]| {
            asked.borrow_mut().extend_from_slice(wanted);
            wanted.iter().map(|&u| truth(u)).collect()
        };
        let mut flags = FineFlags::unknown(20);
        flags.fill(&[Some(vec![3, 4, 5]), None, Some(vec![5, 6])], compute);
        assert_eq!(*asked.borrow(), vec![3, 4, 5, 6]);
        flags.fill(&[Some(vec![6, 9, 3]), Some(vec![])], compute);
        assert_eq!(*asked.borrow(), vec![3, 4, 5, 6, 9]);
        for u in [3, 4, 5, 6, 9] {
            assert_eq!(flags.get(u), truth(u), "{u}");
        }
        // Not asked for: not computed, read as false.
        assert!(!flags.get(0) && !flags.get(12));
        let known = FineFlags::known(&[false, true]);
        assert!(!known.get(0) && known.get(1));
    }

    #[test]
    fn the_vertex_locked_at_a_far_place_is_the_nearest_one_still_free() {
        // Against a brute-force search over every vertex: never a locked one or an excluded
        // corner, the nearest of the rest within reach (ties to the lower index), none when
        // every vertex within reach is taken. Locking the nearest vertex whatever it was (the
        // old rule) returns a locked vertex or a corner here and fails.
        use rand::{Rng, SeedableRng};
        let mesh = Solid::sphere(10.0, 48).unwrap().to_mesh();
        let tree = TriangleBvh::new(&mesh);
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut lock = vec![false; mesh.vertices.len()];
        let (mut found, mut none) = (0, 0);
        for round in 0..400 {
            let v = rng.gen_range(0..mesh.vertices.len());
            let p = mesh.vertices[v] + nalgebra::Vector3::new(rng.gen_range(-0.3..0.3), rng.gen_range(-0.3..0.3), rng.gen_range(-0.3..0.3));
            let t = mesh.triangles[rng.gen_range(0..mesh.triangles.len())];
            let exclude = if round % 2 == 0 { t.to_vec() } else { Vec::new() };
            let reach = rng.gen_range(0.2..2.0);
            let brute = (0..mesh.vertices.len() as u32)
                .filter(|&u| !lock[u as usize] && !exclude.contains(&u))
                .map(|u| ((mesh.vertices[u as usize] - p).norm_squared(), u))
                .filter(|&(d, _)| d.sqrt() <= reach)
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                .map(|(_, u)| u);
            let got = nearest_free_vertex(&mesh, &tree, &lock, &p, &exclude, reach);
            assert_eq!(got, brute, "round {round}: p {p}, reach {reach}");
            match got {
                Some(u) => {
                    found += 1;
                    lock[u as usize] = true;
                }
                None => none += 1,
            }
        }
        assert!(found > 100 && none > 20, "found {found}, none {none}: the fixture must test both");
    }

    #[test]
    fn a_mesh_with_nothing_to_remove_is_kept() {
        let cube = Solid::cube([10.0; 3], true).unwrap().to_mesh();
        let d = decimate(&cube, &DecimateOptions::default());
        assert_eq!(d.mesh.triangles.len(), cube.triangles.len());
        assert_eq!(d.deviation_mm, 0.0);
    }
}

