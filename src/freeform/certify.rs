//! Certified holdability: a global branch and bound over the unit twist sphere `S^5` that
//! brackets `H(T) = min f(u)` over allowed unit twists, `f(u) = sum_i a_i max(0, J_i . u)`
//! (see [`super::holdability`] for the model and [`MotionExclusion`] for the allowed set).
//!
//! **Cells.** The sphere is covered by the cones over the 12 faces of the cube `[-1, 1]^6`; a
//! cell is the cone over a 5-D box on one face, split in two across its widest side.
//!
//! **Lower bound of a cell.** Let `c` be the unit direction of the box's centre and `P` the
//! cell's cone cut by the plane `c . x = 1`. Every unit twist `u` of the cell is `x / |x|` for
//! `x = u / (c . u)` in `P`, and `f` is positively homogeneous, so `f(u) = (c . u) f(x) >=
//! cos_min * min_P f` with `cos_min` the smallest cosine between `c` and the cell (attained at a
//! box corner: the cosine is quasi-concave). `min_P f` is bounded below by Kelley's cutting
//! planes: for any subset `A` of contacts `f(x) >= (sum_{i in A} a_i J_i) . x` (and `f >= 0`),
//! so the subgradients of `f` at visited points are linear under-estimators valid on the whole
//! sphere; they live in one pool shared by all cells. The cell's LP minimises the epigraph
//! variable over `P` under the cuts inherited from its parent plus those added while the LP
//! optimum's true `f` exceeds the model ([`super::lp`], whose bound is certified by its dual).
//!
//! **Excluded cones.** A unit twist is allowed when `psi_j . u <= cos` for every cone axis
//! `psi_j`. On `P` that is relaxed to `psi_j . x <= cos / cos_min` (`|x| <= 1 / cos_min`): a
//! superset, so the bound stays valid. A cell whose corners all lie strictly inside one cone is
//! wholly excluded (the cone is convex) and dropped; so is a cell whose relaxed LP is certified
//! infeasible.
//!
//! **Upper bound.** `f` at allowed unit twists: the multi-start local search of
//! [`super::holdability::min_blocking`] as a warm start, then every allowed, normalised LP
//! optimum met in the cells.
//!
//! **Search.** Best-first on the cells' lower bounds. A bracket ([`certify`]) is done when the
//! smallest open lower bound `L` reaches `U / (1 + rel_gap)` (or `U - abs_gap`); a decision
//! ([`decide`], "is `H >= bound`?") stops as soon as an allowed twist with `f < bound` is found
//! (no) or every open cell's bound reaches `bound` (yes). Both stop at a cell budget and then
//! return what they have proven (conservatively, for a decision: undecided).

use super::holdability::{min_blocking, min_blocking_until, Contacts, MotionExclusion, Twist};
use super::lp::{self, LpOutcome};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// `f(x) = sum_i max(0, g_i . x)` with `g_i = a_i J_i`, stored column-wise for fast sums.
#[derive(Clone, Debug)]
pub struct Blocking {
    cols: [Vec<f64>; 6],
    /// `sum_i |g_i|`: `f(x) <= abs_sum * |x|`.
    abs_sum: f64,
}

impl Blocking {
    /// The blocking function of `contacts`.
    pub fn new(contacts: &Contacts) -> Self {
        let mut cols: [Vec<f64>; 6] = Default::default();
        let mut abs_sum = 0.0;
        for (j, &a) in contacts.jac.iter().zip(&contacts.area) {
            let mut n2 = 0.0;
            for k in 0..6 {
                cols[k].push(a * j[k]);
                n2 += (a * j[k]) * (a * j[k]);
            }
            abs_sum += n2.sqrt();
        }
        Blocking { cols, abs_sum }
    }

    /// `f(x)`.
    pub fn value(&self, x: &[f64; 6]) -> f64 {
        self.value_and_cut(x).0
    }

    /// `f(x)` and the subgradient `sum_{g_i . x > 0} g_i`.
    pub fn value_and_cut(&self, x: &[f64; 6]) -> (f64, [f64; 6]) {
        let n = self.cols[0].len();
        let mut s = 0.0;
        let mut g = [0.0; 6];
        for i in 0..n {
            let t = self.cols[0][i] * x[0]
                + self.cols[1][i] * x[1]
                + self.cols[2][i] * x[2]
                + self.cols[3][i] * x[3]
                + self.cols[4][i] * x[4]
                + self.cols[5][i] * x[5];
            if t > 0.0 {
                s += t;
                for k in 0..6 {
                    g[k] += self.cols[k][i];
                }
            }
        }
        (s, g)
    }
}

/// Limits and goals of a search.
#[derive(Clone, Copy, Debug)]
pub struct CertifyOptions {
    /// A bracket is done when `upper <= (1 + rel_gap) * lower`.
    pub rel_gap: f64,
    /// ... or when `upper - lower <= abs_gap`.
    pub abs_gap: f64,
    /// Most cells evaluated before giving up.
    pub max_cells: usize,
    /// Most cutting-plane rounds per cell.
    pub kelley_rounds: usize,
}

impl Default for CertifyOptions {
    fn default() -> Self {
        CertifyOptions { rel_gap: 0.05, abs_gap: 1e-9, max_cells: 20_000, kelley_rounds: 5 }
    }
}

/// A proven bracket of `H`.
#[derive(Clone, Copy, Debug)]
pub struct Bracket {
    /// Certified lower bound of `H`.
    pub lower: f64,
    /// `f(twist)`, an upper bound of `H`.
    pub upper: f64,
    /// The allowed unit twist attaining `upper` (the weakest motion found).
    pub twist: Twist,
    /// Cells evaluated.
    pub cells: usize,
    /// True when the goal (gap or decision) was reached within the budget.
    pub complete: bool,
}

/// The answer of [`decide`].
#[derive(Clone, Copy, Debug)]
pub enum Decision {
    /// `H >= bound`, with the proven lower bound.
    AtLeast(f64),
    /// `H < bound`: `f(twist) = value < bound` at an allowed twist.
    Below {
        /// The witness.
        twist: Twist,
        /// `f(twist)`.
        value: f64,
    },
    /// Neither could be shown within the budget (treat as "not shown to hold").
    Undecided {
        /// What was proven.
        lower: f64,
        /// The best allowed twist found.
        twist: Twist,
        /// Its value.
        upper: f64,
    },
    /// No allowed twist exists.
    NothingAllowed,
}

/// Brackets `H` of `contacts` under `excl` to `opts.rel_gap` (see the module doc). `seeds`
/// (weak twists of related problems) join the local search's starts. `None` when no allowed
/// twist exists.
pub fn certify(contacts: &Contacts, excl: &MotionExclusion, seeds: &[Twist], opts: &CertifyOptions) -> Option<Bracket> {
    let start = min_blocking(contacts, excl, seeds);
    let mut s = Search::new(contacts, excl, opts);
    if let Some(m) = start {
        s.offer(m.twist, m.value);
    }
    for t in seeds {
        s.seed_cut(t);
    }
    s.run(None)
}

/// Decides whether `H >= bound` (see the module doc): a failing problem is usually settled by
/// the local search alone (its weak twists, with `seeds` tried first, are witnesses).
pub fn decide(contacts: &Contacts, excl: &MotionExclusion, seeds: &[Twist], bound: f64, opts: &CertifyOptions) -> Decision {
    let start = min_blocking_until(contacts, excl, seeds, bound);
    if let Some(m) = start {
        if m.value < bound {
            return Decision::Below { twist: m.twist, value: m.value };
        }
    }
    let mut s = Search::new(contacts, excl, opts);
    if let Some(m) = start {
        s.offer(m.twist, m.value);
    }
    branch_and_bound_decision(s, seeds, bound)
}

/// [`decide`] without the local search's descent, for a problem on which it is already known
/// not to go below `bound` (a longer prefix of a growth order whose shorter prefix it passed:
/// the blockage only grows with contacts). In a decision the branch and bound prunes at the
/// bound, not at its incumbent, so the descent could only have found a witness, which here it
/// would not; `seeds` (weak twists of failing prefixes) are still tried first as witnesses and
/// cuts. The answer is as certified as [`decide`]'s.
pub fn decide_past_local_pass(contacts: &Contacts, excl: &MotionExclusion, seeds: &[Twist], bound: f64, opts: &CertifyOptions) -> Decision {
    branch_and_bound_decision(Search::new(contacts, excl, opts), seeds, bound)
}

fn branch_and_bound_decision(mut s: Search<'_>, seeds: &[Twist], bound: f64) -> Decision {
    for t in seeds {
        s.seed_cut(t);
    }
    if let Some((value, twist)) = s.best.filter(|b| b.0 < bound) {
        return Decision::Below { twist, value };
    }
    match s.run(Some(bound)) {
        None => Decision::NothingAllowed,
        Some(b) if b.upper < bound => Decision::Below { twist: b.twist, value: b.upper },
        Some(b) if b.lower >= bound => Decision::AtLeast(b.lower),
        Some(b) => Decision::Undecided { lower: b.lower, twist: b.twist, upper: b.upper },
    }
}

/// One cell: the cone over `[lo, hi]` (the five free coordinates) on face `axis = sign`.
#[derive(Clone, Debug)]
struct Cell {
    axis: usize,
    sign: f64,
    lo: [f64; 5],
    hi: [f64; 5],
    lower: f64,
    cuts: Vec<u32>,
}

struct Queued(Cell);

impl PartialEq for Queued {
    fn eq(&self, o: &Self) -> bool {
        self.0.lower == o.0.lower
    }
}
impl Eq for Queued {}
impl PartialOrd for Queued {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Queued {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on the lower bound.
        o.0.lower.total_cmp(&self.0.lower)
    }
}

/// What evaluating a cell gave.
enum CellBound {
    /// No allowed twist in the cell.
    Empty,
    /// Certified lower bound, and the cuts worth passing to the children.
    Bound(f64, Vec<u32>),
}

struct Search<'a> {
    f: Blocking,
    excl: &'a MotionExclusion,
    opts: CertifyOptions,
    pool: Vec<[f64; 6]>,
    best: Option<(f64, Twist)>,
    cells: usize,
    decide: Option<f64>,
}

#[inline]
fn dot6(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}

fn norm6(a: &[f64; 6]) -> f64 {
    dot6(a, a).sqrt()
}

/// The five coordinates of a face other than its axis.
fn free_coords(axis: usize) -> [usize; 5] {
    let mut out = [0; 5];
    let mut k = 0;
    for i in 0..6 {
        if i != axis {
            out[k] = i;
            k += 1;
        }
    }
    out
}

/// An orthonormal basis of `c`'s orthogonal complement (columns of a Householder reflection).
fn complement_basis(c: &[f64; 6]) -> [[f64; 6]; 5] {
    let m = (0..6).max_by(|&a, &b| c[a].abs().total_cmp(&c[b].abs())).unwrap_or(0);
    let s = if c[m] >= 0.0 { 1.0 } else { -1.0 };
    let mut v = *c;
    v[m] += s;
    let vv = dot6(&v, &v);
    let mut out = [[0.0; 6]; 5];
    let mut k = 0;
    for j in 0..6 {
        if j == m {
            continue;
        }
        // H e_j = e_j - 2 v v_j / (v . v).
        let mut col = [0.0; 6];
        for i in 0..6 {
            col[i] = if i == j { 1.0 } else { 0.0 } - 2.0 * v[i] * v[j] / vv;
        }
        out[k] = col;
        k += 1;
    }
    out
}

impl<'a> Search<'a> {
    fn new(contacts: &Contacts, excl: &'a MotionExclusion, opts: &CertifyOptions) -> Self {
        let f = Blocking::new(contacts);
        let mut s = Search { f, excl, opts: *opts, pool: Vec::new(), best: None, cells: 0, decide: None };
        for k in 0..6 {
            for sg in [1.0, -1.0] {
                let x: [f64; 6] = std::array::from_fn(|i| if i == k { sg } else { 0.0 });
                s.seed_cut(&Twist::from_column_slice(&x));
            }
        }
        s
    }

    /// Adds the subgradient at `t` to the pool (and offers `t` as an upper bound if allowed).
    fn seed_cut(&mut self, t: &Twist) {
        let n = t.norm();
        if !(n > 0.0) {
            return;
        }
        let x: [f64; 6] = std::array::from_fn(|i| t[i] / n);
        let (v, g) = self.f.value_and_cut(&x);
        self.pool.push(g);
        let u = Twist::from_column_slice(&x);
        if self.excl.allows(&u) {
            self.offer(u, v);
        }
    }

    fn offer(&mut self, twist: Twist, value: f64) {
        if self.best.is_none_or(|(b, _)| value < b) {
            self.best = Some((value, twist));
        }
    }

    fn upper(&self) -> f64 {
        self.best.map_or(f64::INFINITY, |b| b.0)
    }

    /// The prune level: cells whose bound reaches it cannot change the answer.
    fn prune_level(&self, decide: Option<f64>) -> f64 {
        let u = self.upper();
        match decide {
            Some(b) => b,
            None => (u / (1.0 + self.opts.rel_gap)).min(u - self.opts.abs_gap),
        }
    }

    fn run(&mut self, decide: Option<f64>) -> Option<Bracket> {
        let t0 = std::time::Instant::now();
        let r = self.search(decide);
        if std::env::var_os("AUTOCONNECT_TRACE").is_some() {
            eprintln!(
                "[certify] {} contacts, {} axes, decide {:?}: {:?} in {:.0} ms",
                self.f.cols[0].len(),
                self.excl.axes().len(),
                decide,
                r.map(|b| (b.lower, b.upper, b.cells, b.complete)),
                t0.elapsed().as_secs_f64() * 1e3
            );
        }
        r
    }

    fn search(&mut self, decide: Option<f64>) -> Option<Bracket> {
        self.decide = decide;
        let mut heap = BinaryHeap::new();
        let all: Vec<u32> = (0..self.pool.len() as u32).collect();
        let mut any_cell = false;
        for axis in 0..6 {
            for sign in [1.0, -1.0] {
                let mut cell = Cell { axis, sign, lo: [-1.0; 5], hi: [1.0; 5], lower: 0.0, cuts: all.clone() };
                if let CellBound::Bound(lb, cuts) = self.evaluate(&cell) {
                    cell.lower = lb;
                    cell.cuts = cuts;
                    heap.push(Queued(cell));
                    any_cell = true;
                }
            }
        }
        let mut pruned_min = f64::INFINITY;
        let mut complete = false;
        loop {
            if let Some(b) = decide {
                if self.upper() < b {
                    complete = true;
                    break;
                }
            }
            let level = self.prune_level(decide);
            let Some(Queued(cell)) = heap.pop() else {
                complete = true;
                break;
            };
            if cell.lower >= level {
                pruned_min = pruned_min.min(cell.lower);
                // Min-heap: every remaining cell is at least as high.
                while let Some(Queued(c)) = heap.pop() {
                    pruned_min = pruned_min.min(c.lower);
                }
                complete = true;
                break;
            }
            if self.cells >= self.opts.max_cells {
                heap.push(Queued(cell));
                break;
            }
            let (a, b) = split(&cell);
            for mut child in [a, b] {
                if let CellBound::Bound(lb, cuts) = self.evaluate(&child) {
                    child.lower = lb.max(cell.lower);
                    child.cuts = cuts;
                    heap.push(Queued(child));
                }
            }
        }
        let open_min = heap.iter().map(|q| q.0.lower).fold(f64::INFINITY, f64::min);
        let lower = open_min.min(pruned_min);
        if !any_cell && self.best.is_none() {
            return None;
        }
        let (upper, twist) = match self.best {
            Some(b) => b,
            None if lower.is_infinite() => return None,
            None => (f64::INFINITY, Twist::zeros()),
        };
        let lower = if lower.is_infinite() { upper } else { lower.min(upper) };
        Some(Bracket { lower, upper, twist, cells: self.cells, complete })
    }

    /// Lower-bounds `f` over the allowed unit twists of `cell` (see the module doc).
    fn evaluate(&mut self, cell: &Cell) -> CellBound {
        self.cells += 1;
        let fc = free_coords(cell.axis);
        // Box corners on the face (32 of them).
        let mut corners = [[0.0f64; 6]; 32];
        let mut centre = [0.0; 6];
        centre[cell.axis] = cell.sign;
        for j in 0..5 {
            centre[fc[j]] = 0.5 * (cell.lo[j] + cell.hi[j]);
        }
        for (m, v) in corners.iter_mut().enumerate() {
            v[cell.axis] = cell.sign;
            for j in 0..5 {
                v[fc[j]] = if m & (1 << j) == 0 { cell.lo[j] } else { cell.hi[j] };
            }
        }
        let cn = norm6(&centre);
        let c: [f64; 6] = std::array::from_fn(|i| centre[i] / cn);
        let mut cos_min = f64::INFINITY;
        let mut corner_norm = [0.0; 32];
        for (m, v) in corners.iter().enumerate() {
            corner_norm[m] = norm6(v);
            cos_min = cos_min.min(dot6(&c, v) / corner_norm[m]);
        }
        cos_min *= 1.0 - 1e-12;
        // Excluded cones near the cell.
        let ca = self.excl.cosine();
        let mut relevant: Vec<[f64; 6]> = Vec::new();
        if cos_min > 0.05 {
            let r_cell = cos_min.clamp(-1.0, 1.0).acos();
            let reach = (ca.clamp(-1.0, 1.0).acos() + r_cell).min(std::f64::consts::PI);
            let reach_cos = reach.cos();
            for psi in self.excl.axes() {
                let p: [f64; 6] = std::array::from_fn(|i| psi[i]);
                if dot6(&p, &c) <= reach_cos - 1e-9 {
                    continue;
                }
                let mut all_inside = true;
                let mut max_on_plane = f64::NEG_INFINITY;
                for (m, v) in corners.iter().enumerate() {
                    let pv = dot6(&p, v);
                    if pv <= ca * corner_norm[m] * (1.0 + 1e-12) {
                        all_inside = false;
                    }
                    max_on_plane = max_on_plane.max(pv / dot6(&c, v));
                }
                if all_inside {
                    return CellBound::Empty;
                }
                if max_on_plane > ca / cos_min {
                    relevant.push(p);
                }
            }
        } else {
            // Too wide to bound (never for the faces and their parts); split further.
            return CellBound::Bound(0.0, cell.cuts.clone());
        }
        let r = 1.0 / cos_min;
        let w_bound = (r * r - 1.0).max(0.0).sqrt() * (1.0 + 1e-9) + 1e-12;
        let z_bound = self.f.abs_sum * r * (1.0 + 1e-9) + 1e-12;
        let q = complement_basis(&c);
        // Rows in y = (w_0..w_4, z): a . (c + Q w) <= beta  ->  (Q^T a) . w <= beta - a . c.
        let lin_row = |a: &[f64; 6], beta: f64, zc: f64| -> ([f64; 6], f64) {
            let mut row = [0.0; 6];
            for k in 0..5 {
                row[k] = dot6(&q[k], a);
            }
            row[5] = zc;
            (row, beta - dot6(a, &c))
        };
        let mut rows: Vec<[f64; 6]> = Vec::with_capacity(16 + relevant.len() + cell.cuts.len() + self.opts.kelley_rounds);
        let mut rhs: Vec<f64> = Vec::with_capacity(rows.capacity());
        for j in 0..5 {
            let p = fc[j];
            let mut a = [0.0; 6];
            a[p] = 1.0;
            a[cell.axis] = -cell.hi[j] * cell.sign;
            let (row, b) = lin_row(&a, 0.0, 0.0);
            rows.push(row);
            rhs.push(b);
            let mut a = [0.0; 6];
            a[p] = -1.0;
            a[cell.axis] = cell.lo[j] * cell.sign;
            let (row, b) = lin_row(&a, 0.0, 0.0);
            rows.push(row);
            rhs.push(b);
        }
        rows.push([0.0, 0.0, 0.0, 0.0, 0.0, -1.0]);
        rhs.push(0.0);
        rows.push([0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        rhs.push(z_bound);
        for p in &relevant {
            let (row, b) = lin_row(p, ca * r, 0.0);
            rows.push(row);
            rhs.push(b);
        }
        let first_cut = rows.len();
        let mut cut_ids: Vec<u32> = cell.cuts.clone();
        for &id in &cut_ids {
            let (row, b) = lin_row(&self.pool[id as usize], 0.0, -1.0);
            rows.push(row);
            rhs.push(b);
        }
        let cost = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let ybound = [w_bound, w_bound, w_bound, w_bound, w_bound, z_bound];
        let mut lower = 0.0f64;
        let mut keep: Vec<u32> = Vec::new();
        let level = self.prune_level(self.decide).min(self.upper());
        for round in 0..self.opts.kelley_rounds.max(1) {
            match lp::solve(&rows, &rhs, &cost, &ybound) {
                LpOutcome::Infeasible => return CellBound::Empty,
                LpOutcome::Failed => {
                    // Nothing proven beyond what the parent had; split further.
                    return CellBound::Bound(lower, cut_ids);
                }
                LpOutcome::Optimal { y, value, lower_bound, duals } => {
                    lower = lower.max(lower_bound.max(0.0) * cos_min);
                    keep = (0..cut_ids.len()).filter(|&k| duals[first_cut + k] > 0.0).map(|k| cut_ids[k]).collect();
                    let x: [f64; 6] = std::array::from_fn(|i| c[i] + (0..5).map(|k| q[k][i] * y[k]).sum::<f64>());
                    let xn = norm6(&x);
                    let (fx, g) = self.f.value_and_cut(&x);
                    let u = Twist::from_fn(|i, _| x[i] / xn);
                    if self.excl.allows(&u) {
                        self.offer(u, fx / xn);
                    } else if round + 1 == self.opts.kelley_rounds {
                        if let Some(p) = self.excl.push_out(&u) {
                            let pv: [f64; 6] = std::array::from_fn(|i| p[i]);
                            let v = self.f.value(&pv);
                            self.offer(p, v);
                        }
                    }
                    // Stop when the model is tight at its optimum, or the cell is settled.
                    if fx <= value * (1.0 + 1e-3) + 1e-15 || lower >= level {
                        break;
                    }
                    let id = self.pool.len() as u32;
                    self.pool.push(g);
                    cut_ids.push(id);
                    let (row, b) = lin_row(&g, 0.0, -1.0);
                    rows.push(row);
                    rhs.push(b);
                }
            }
        }
        // Children inherit the cuts that carried the bound and the newest ones.
        let newest: Vec<u32> = cut_ids.iter().rev().take(2).copied().collect();
        for id in newest {
            if !keep.contains(&id) {
                keep.push(id);
            }
        }
        CellBound::Bound(lower, keep)
    }
}

/// Halves `cell` across its widest side.
fn split(cell: &Cell) -> (Cell, Cell) {
    let j = (0..5).max_by(|&a, &b| (cell.hi[a] - cell.lo[a]).total_cmp(&(cell.hi[b] - cell.lo[b]))).unwrap_or(0);
    let mid = 0.5 * (cell.lo[j] + cell.hi[j]);
    let mut a = cell.clone();
    let mut b = cell.clone();
    a.hi[j] = mid;
    b.lo[j] = mid;
    (a, b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::freeform::holdability::tests::random_contacts;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_unit(rng: &mut ChaCha8Rng) -> Twist {
        loop {
            let x = Twist::from_fn(|_, _| (0..6).map(|_| rng.gen::<f64>() - 0.5).sum::<f64>());
            if x.norm() > 1e-3 {
                return x.normalize();
            }
        }
    }

    #[test]
    fn the_bracket_holds_every_sampled_allowed_twist_and_is_tight() {
        for (n, seed) in [(10, 1), (30, 2), (80, 3)] {
            let c = random_contacts(n, seed);
            for excl in [MotionExclusion::none(), MotionExclusion::new(&[], &[Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0)], 0.5)] {
                let b = certify(&c, &excl, &[], &CertifyOptions::default()).unwrap();
                assert!(b.complete, "n={n}: {b:?}");
                assert!(b.upper <= 1.05 * b.lower + 1e-12, "{b:?}");
                assert!(excl.allows(&b.twist));
                assert!((c.blocking(&b.twist) - b.upper).abs() < 1e-12);
                let mut rng = ChaCha8Rng::seed_from_u64(seed + 100);
                for _ in 0..20_000 {
                    let x = random_unit(&mut rng);
                    if excl.allows(&x) {
                        assert!(c.blocking(&x) >= b.lower - 1e-12, "sample {} under the lower bound {}", c.blocking(&x), b.lower);
                    }
                }
            }
        }
    }

    #[test]
    fn a_decision_agrees_with_the_bracket_on_both_sides() {
        let c = random_contacts(40, 9);
        let excl = MotionExclusion::none();
        let b = certify(&c, &excl, &[], &CertifyOptions::default()).unwrap();
        match decide(&c, &excl, &[], 0.9 * b.lower, &CertifyOptions::default()) {
            Decision::AtLeast(l) => assert!(l >= 0.9 * b.lower),
            other => panic!("{other:?}"),
        }
        match decide(&c, &excl, &[], 1.01 * b.upper, &CertifyOptions::default()) {
            Decision::Below { value, .. } => assert!(value < 1.01 * b.upper),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_certified_minimum_is_found_where_the_local_search_stops_short() {
        // Twelve contact patches (points in the unit box, random normals and areas; seed 107 of
        // the scan below): the multi-start local search, the method the report used before, ends
        // at twice the true minimum. The certified search brackets the minimum, and its twist
        // attains the upper bound, well below the local search's answer.
        let c = random_contacts(12, 107);
        let excl = MotionExclusion::none();
        let local = min_blocking(&c, &excl, &[]).unwrap();
        let b = certify(&c, &excl, &[], &CertifyOptions::default()).unwrap();
        assert!(b.complete && b.upper <= 1.05 * b.lower, "{b:?}");
        assert!((c.blocking(&b.twist) - b.upper).abs() < 1e-12);
        assert!(local.value > 1.9 * b.upper, "local {} vs certified {:?}", local.value, b);
        // The local search, started at the certified twist, confirms it: nothing lower nearby.
        let polished = min_blocking(&c, &excl, &[b.twist]).unwrap();
        assert!(polished.value >= b.lower - 1e-12 && polished.value <= b.upper + 1e-12, "{} vs {b:?}", polished.value);
        // And no allowed twist of a dense sample goes under the lower bound.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let lowest = (0..20_000).map(|_| c.blocking(&random_unit(&mut rng))).fold(f64::INFINITY, f64::min);
        assert!(lowest >= b.lower - 1e-12, "sample {lowest} under {}", b.lower);
    }

    /// Scan for contact sets where the multi-start local search stops above the certified
    /// minimum (used to pick the case below): `cargo test --release --lib scan_local -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn scan_local_search_misses() {
        for n in [12, 16, 24, 40] {
            for seed in 0..300 {
                let c = random_contacts(n, seed);
                for (k, excl) in [MotionExclusion::none(), MotionExclusion::new(&[], &[Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0)], 0.5)].iter().enumerate() {
                    let Some(local) = min_blocking(&c, excl, &[]) else { continue };
                    let Some(b) = certify(&c, excl, &[], &CertifyOptions::default()) else { continue };
                    if local.value > 1.10 * b.upper && b.lower > 1e-6 {
                        eprintln!("n={n} seed={seed} excl={k}: local {:.5} certified [{:.5}, {:.5}] (+{:.0}%)", local.value, b.lower, b.upper, 100.0 * (local.value / b.upper - 1.0));
                    }
                }
            }
        }
    }
}
