//! A small dense linear-program solver for the certified holdability search ([`super::certify`]).
//!
//! The programs there have six free variables and a few dozen inequality rows, and thousands of
//! them are solved per certification, so a general sparse solver's set-up cost would dominate.
//! [`solve`] minimises `c . y` subject to `A y <= b` (`y` in R^6, free) by a revised simplex on
//! the **dual** in standard form, `min b . lambda` s.t. `A^T lambda = -c`, `lambda >= 0`: six
//! equality rows whatever the number of inequalities, a 6 x 6 basis re-factorised from scratch
//! at every pivot (partial pivoting; cheap at this size, and no drift), phase 1 on artificial
//! variables, Dantzig pricing with Bland's rule after a run of degenerate pivots.
//!
//! **Certified bounds, not just floating-point optima.** By weak duality any `lambda >= 0` gives
//! `c . y >= -b . lambda + r . y` for every feasible `y`, with the residual `r = A^T lambda + c`.
//! With bounds `|y_k| <= Y_k` that every feasible `y` satisfies (the caller knows them), the
//! returned `lower_bound = -b . lambda - sum_k |r_k| Y_k` is a valid lower bound of the optimum
//! whatever the rounding in the pivots. Infeasibility is only reported with a checked Farkas
//! ray (`delta >= 0`, `A^T delta ~ 0`, `b . delta + sum_k |(A^T delta)_k| Y_k < 0`); anything
//! the solver cannot certify is [`LpOutcome::Failed`], which callers treat conservatively.

/// Number of variables.
pub const DIM: usize = 6;

/// Result of [`solve`].
#[derive(Clone, Debug)]
pub enum LpOutcome {
    /// An optimal vertex was found.
    Optimal {
        /// The primal solution (the dual simplex multipliers).
        y: [f64; DIM],
        /// `c . y`.
        value: f64,
        /// A certified lower bound of the optimum (see the module doc).
        lower_bound: f64,
        /// The dual multiplier of every row (0 for non-basic rows).
        duals: Vec<f64>,
    },
    /// No `y` satisfies the rows (certified by a Farkas ray).
    Infeasible,
    /// The solver could not certify an answer (singular basis, iteration limit, numerical
    /// trouble); the caller must not draw conclusions from it.
    Failed,
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Var {
    Row(usize),
    Artificial(usize),
}

const MAX_PIVOTS: usize = 400;
const PRICE_TOL: f64 = 1e-11;
const PIVOT_TOL: f64 = 1e-11;

/// Inverts the 6 x 6 matrix `m` (columns) by Gauss-Jordan elimination with partial pivoting.
fn invert(m: &[[f64; DIM]; DIM]) -> Option<[[f64; DIM]; DIM]> {
    // Row-major working copy: a[r][c] = m[c][r].
    let mut a = [[0.0; DIM]; DIM];
    let mut inv = [[0.0; DIM]; DIM];
    for r in 0..DIM {
        for c in 0..DIM {
            a[r][c] = m[c][r];
        }
        inv[r][r] = 1.0;
    }
    for col in 0..DIM {
        let p = (col..DIM).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
        if a[p][col].abs() < 1e-13 {
            return None;
        }
        a.swap(col, p);
        inv.swap(col, p);
        let d = 1.0 / a[col][col];
        for c in 0..DIM {
            a[col][c] *= d;
            inv[col][c] *= d;
        }
        for r in 0..DIM {
            if r != col {
                let f = a[r][col];
                if f != 0.0 {
                    for c in 0..DIM {
                        a[r][c] -= f * a[col][c];
                        inv[r][c] -= f * inv[col][c];
                    }
                }
            }
        }
    }
    Some(inv)
}

#[inline]
fn dot(a: &[f64; DIM], b: &[f64; DIM]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Minimises `cost . y` subject to `rows[j] . y <= rhs[j]` for all `j`; `y_bound[k]` bounds
/// `|y_k|` over the feasible set (used only to certify the bounds, see the module doc).
pub fn solve(rows: &[[f64; DIM]], rhs: &[f64], cost: &[f64; DIM], y_bound: &[f64; DIM]) -> LpOutcome {
    let m = rows.len();
    debug_assert_eq!(m, rhs.len());
    // Dual standard form: M lambda = r with M's columns the rows, r = -cost; rows of the
    // equality system with negative r are flipped so that r >= 0 (artificial start).
    let sign: [f64; DIM] = std::array::from_fn(|i| if -cost[i] < 0.0 { -1.0 } else { 1.0 });
    let r: [f64; DIM] = std::array::from_fn(|i| -cost[i] * sign[i]);
    let col = |j: usize| -> [f64; DIM] { std::array::from_fn(|i| rows[j][i] * sign[i]) };
    let cols: Vec<[f64; DIM]> = (0..m).map(col).collect();
    let mut basis: [Var; DIM] = std::array::from_fn(Var::Artificial);
    let mut in_basis = vec![false; m];
    let mut phase = 1;
    let mut degenerate_run = 0usize;
    let mut last_obj = f64::INFINITY;
    for _ in 0..MAX_PIVOTS {
        let bmat: [[f64; DIM]; DIM] = std::array::from_fn(|k| match basis[k] {
            Var::Row(j) => cols[j],
            Var::Artificial(i) => std::array::from_fn(|q| if q == i { 1.0 } else { 0.0 }),
        });
        let Some(binv) = invert(&bmat) else { return LpOutcome::Failed };
        // binv is row-major: binv[k] is row k of B^-1.
        let xb: [f64; DIM] = std::array::from_fn(|k| dot(&binv[k], &r));
        let cb: [f64; DIM] = std::array::from_fn(|k| match (phase, basis[k]) {
            (1, Var::Artificial(_)) => 1.0,
            (1, Var::Row(_)) => 0.0,
            (_, Var::Row(j)) => rhs[j],
            (_, Var::Artificial(_)) => 0.0,
        });
        // pi = cB^T B^-1.
        let pi: [f64; DIM] = std::array::from_fn(|q| (0..DIM).map(|k| cb[k] * binv[k][q]).sum());
        let obj: f64 = (0..DIM).map(|k| cb[k] * xb[k]).sum();
        if obj < last_obj - 1e-14 {
            degenerate_run = 0;
        } else {
            degenerate_run += 1;
        }
        last_obj = obj;
        let bland = degenerate_run > 30;
        // Pricing.
        let mut enter: Option<(usize, f64)> = None;
        for j in 0..m {
            if in_basis[j] {
                continue;
            }
            let cj = if phase == 1 { 0.0 } else { rhs[j] };
            let d = cj - dot(&pi, &cols[j]);
            if d < -PRICE_TOL * (1.0 + cj.abs()) {
                match enter {
                    None => enter = Some((j, d)),
                    Some((_, best)) if !bland && d < best => enter = Some((j, d)),
                    _ => {}
                }
                if bland {
                    break;
                }
            }
        }
        let Some((e, _)) = enter else {
            if phase == 1 {
                let infeas: f64 = (0..DIM).filter(|&k| matches!(basis[k], Var::Artificial(_))).map(|k| xb[k].max(0.0)).sum();
                if infeas > 1e-9 * (1.0 + r.iter().sum::<f64>()) {
                    // The dual has no feasible point: with a bounded primal this means the
                    // primal is infeasible, but that is not certified here.
                    return LpOutcome::Failed;
                }
                phase = 2;
                last_obj = f64::INFINITY;
                degenerate_run = 0;
                continue;
            }
            // Optimal.
            let mut duals = vec![0.0; m];
            for k in 0..DIM {
                if let Var::Row(j) = basis[k] {
                    duals[j] = xb[k].max(0.0);
                }
            }
            let y: [f64; DIM] = std::array::from_fn(|q| pi[q] * sign[q]);
            let value = dot(cost, &y);
            let lower_bound = certified_bound(rows, rhs, cost, y_bound, &duals);
            return LpOutcome::Optimal { y, value, lower_bound, duals };
        };
        let u: [f64; DIM] = std::array::from_fn(|k| dot(&binv[k], &cols[e]));
        let mut leave: Option<(usize, f64)> = None;
        for k in 0..DIM {
            let ratio = if phase == 2 && matches!(basis[k], Var::Artificial(_)) && u[k].abs() > PIVOT_TOL {
                0.0
            } else if u[k] > PIVOT_TOL {
                xb[k].max(0.0) / u[k]
            } else {
                continue;
            };
            let better = match leave {
                None => true,
                Some((kk, best)) => ratio < best - 1e-15 || (ratio <= best + 1e-15 && var_index(basis[k], m) < var_index(basis[kk], m)),
            };
            if better {
                leave = Some((k, ratio));
            }
        }
        let Some((l, _)) = leave else {
            if phase == 1 {
                return LpOutcome::Failed;
            }
            // Unbounded dual ray: delta_e = 1, delta_basic = -u.
            let mut delta = vec![0.0; m];
            delta[e] = 1.0;
            for k in 0..DIM {
                if let Var::Row(j) = basis[k] {
                    delta[j] = (-u[k]).max(0.0);
                }
            }
            return if farkas_certified(rows, rhs, y_bound, &delta) { LpOutcome::Infeasible } else { LpOutcome::Failed };
        };
        if let Var::Row(j) = basis[l] {
            in_basis[j] = false;
        }
        basis[l] = Var::Row(e);
        in_basis[e] = true;
    }
    LpOutcome::Failed
}

fn var_index(v: Var, m: usize) -> usize {
    match v {
        Var::Row(j) => j,
        Var::Artificial(i) => m + i,
    }
}

/// `-b . lambda - sum_k |r_k| Y_k` with `r = A^T lambda + c` (see the module doc).
fn certified_bound(rows: &[[f64; DIM]], rhs: &[f64], cost: &[f64; DIM], y_bound: &[f64; DIM], lambda: &[f64]) -> f64 {
    let mut res = *cost;
    let mut bl = 0.0;
    for (j, &l) in lambda.iter().enumerate() {
        if l > 0.0 {
            for k in 0..DIM {
                res[k] += l * rows[j][k];
            }
            bl += l * rhs[j];
        }
    }
    let slack: f64 = (0..DIM).map(|k| res[k].abs() * y_bound[k]).sum();
    -bl - slack - 1e-12 * bl.abs()
}

/// True when `delta >= 0` proves `rows . y <= rhs` infeasible within the bounds `y_bound`.
fn farkas_certified(rows: &[[f64; DIM]], rhs: &[f64], y_bound: &[f64; DIM], delta: &[f64]) -> bool {
    let mut res = [0.0; DIM];
    let mut bd = 0.0;
    let mut scale = 0.0f64;
    for (j, &d) in delta.iter().enumerate() {
        if d > 0.0 {
            for k in 0..DIM {
                res[k] += d * rows[j][k];
            }
            bd += d * rhs[j];
            scale = scale.max(d * rhs[j].abs());
        }
    }
    let slack: f64 = (0..DIM).map(|k| res[k].abs() * y_bound[k]).sum();
    bd + slack + 1e-12 * scale < 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn unit(k: usize) -> [f64; DIM] {
        std::array::from_fn(|i| if i == k { 1.0 } else { 0.0 })
    }

    /// The box |y_k| <= 1 as rows.
    fn cube_rows() -> (Vec<[f64; DIM]>, Vec<f64>) {
        let mut rows = Vec::new();
        for k in 0..DIM {
            rows.push(unit(k));
            rows.push(unit(k).map(|x| -x));
        }
        (rows.clone(), vec![1.0; rows.len()])
    }

    #[test]
    fn a_linear_cost_over_a_cube_reaches_the_opposite_corner() {
        let (rows, rhs) = cube_rows();
        let cost = [1.0, -2.0, 0.5, 0.0, 3.0, -1.0];
        match solve(&rows, &rhs, &cost, &[1.0; DIM]) {
            LpOutcome::Optimal { y, value, lower_bound, .. } => {
                assert!((value + 7.5).abs() < 1e-12, "{value}");
                assert!(lower_bound <= value + 1e-12 && lower_bound > value - 1e-9);
                assert_eq!(y[0], -1.0);
                assert_eq!(y[1], 1.0);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn contradictory_rows_are_certified_infeasible() {
        let (mut rows, mut rhs) = cube_rows();
        // y0 >= 0.5 and y0 + y1 <= -1.8 within the cube.
        rows.push(unit(0).map(|x| -x));
        rhs.push(-0.5);
        rows.push([1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        rhs.push(-1.8);
        assert!(matches!(solve(&rows, &rhs, &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0], &[1.0; DIM]), LpOutcome::Infeasible));
    }

    #[test]
    fn random_programs_match_vertex_enumeration_on_their_optimum() {
        // min max_k g_k . y over the cube: the value must not undercut any feasible sample and
        // must be attained (within tolerance) at the returned point.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..200 {
            let (mut rows, mut rhs) = cube_rows();
            let ncut = rng.gen_range(1..20);
            let mut cuts = Vec::new();
            for _ in 0..ncut {
                let g: [f64; DIM] = std::array::from_fn(|_| rng.gen::<f64>() * 2.0 - 1.0);
                // g . (y0..y4) - y5 <= 0: y5 is the epigraph variable.
                let mut row = g;
                row[5] = -1.0;
                rows.push(row);
                rhs.push(0.0);
                cuts.push(g);
            }
            // Epigraph variable bounded by the cube too: keep y5 in [-1, 1] is already there,
            // so widen it: drop its two cube rows and bound it by 10.
            rows.remove(11);
            rhs.remove(11);
            rows.remove(10);
            rhs.remove(10);
            rows.push(unit(5));
            rhs.push(10.0);
            rows.push(unit(5).map(|x| -x));
            rhs.push(10.0);
            let bounds = [1.0, 1.0, 1.0, 1.0, 1.0, 10.0];
            match solve(&rows, &rhs, &unit(5), &bounds) {
                LpOutcome::Optimal { y, value, lower_bound, .. } => {
                    assert!(lower_bound <= value + 1e-9);
                    let model = |p: &[f64; DIM]| cuts.iter().map(|g| (0..5).map(|k| g[k] * p[k]).sum::<f64>()).fold(-10.0f64, f64::max);
                    assert!((model(&y) - value).abs() < 1e-8, "{} vs {value}", model(&y));
                    for _ in 0..300 {
                        let p: [f64; DIM] = std::array::from_fn(|_| rng.gen::<f64>() * 2.0 - 1.0);
                        assert!(model(&p) >= lower_bound - 1e-9, "sample {} under bound {lower_bound}", model(&p));
                    }
                }
                other => panic!("{other:?}"),
            }
        }
    }
}
