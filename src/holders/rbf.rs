//! Gaussian radial-basis-function interpolation of grip strength.
//!
//! Inputs are normalised per column to [0, 1] by the interpolant's box (the sample range, or a
//! declared range such as a holder's parameter bounds), so one shape parameter fits all
//! dimensions (on a log scale for positive inputs). phi(r) = exp(-(eps r)^2) plus an affine
//! tail; positive data (grip) are
//! interpolated in log space, so the result is always positive and follows the table's power-law
//! trend between sparse samples. The shape parameter eps is chosen by leave-one-out
//! cross-validation (Rippa's closed form) among a few candidates. Queries outside the box are
//! clamped to it and flagged.

use nalgebra::{DMatrix, DVector};

/// Why an interpolant could not be built.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum RbfError {
    /// No sample rows.
    #[error("the grip table has no rows")]
    Empty,
    /// Rows of different lengths.
    #[error("grip table row {row} has {got} inputs, expected {want}")]
    Ragged {
        /// 0-based row.
        row: usize,
        /// Inputs found.
        got: usize,
        /// Inputs expected.
        want: usize,
    },
    /// A value is NaN or infinite.
    #[error("grip table row {row} has a non-finite value")]
    NonFinite {
        /// 0-based row.
        row: usize,
    },
    /// The kernel matrix could not be factorised (duplicate rows?).
    #[error("the grip table's kernel matrix is singular; remove duplicate sample points")]
    Singular,
}

/// A fitted Gaussian RBF interpolant over `dim` inputs.
#[derive(Clone, Debug)]
pub struct GaussianRbf {
    centres: Vec<Vec<f64>>,
    weights: Vec<f64>,
    /// Affine tail: constant, then one slope per normalised input.
    tail: Vec<f64>,
    /// True when the model interpolates `ln(value)` (all samples positive).
    log_space: bool,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Per input: normalised on a log scale (the box is positive) rather than linearly.
    log_input: Vec<bool>,
    sample_lo: Vec<f64>,
    sample_hi: Vec<f64>,
    eps: f64,
}

/// The result of a query: the value and whether the point had to be clamped into range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interpolated {
    /// Interpolated value.
    pub value: f64,
    /// True when some input lay outside the interpolant's box and was clamped.
    pub clamped: bool,
}

fn kernel(eps: f64, a: &[f64], b: &[f64]) -> f64 {
    let r2: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    (-(eps * eps) * r2).exp()
}

fn check_rows(inputs: &[Vec<f64>], values: &[f64]) -> Result<usize, RbfError> {
    let n = inputs.len();
    if n == 0 || values.len() != n {
        return Err(RbfError::Empty);
    }
    let dim = inputs[0].len();
    for (row, r) in inputs.iter().enumerate() {
        if r.len() != dim {
            return Err(RbfError::Ragged { row, got: r.len(), want: dim });
        }
        if !r.iter().all(|x| x.is_finite()) || !values[row].is_finite() {
            return Err(RbfError::NonFinite { row });
        }
    }
    Ok(dim)
}

impl GaussianRbf {
    /// Fits the interpolant to `inputs` (rows) and `values`, over the box the samples span.
    pub fn fit(inputs: &[Vec<f64>], values: &[f64]) -> Result<GaussianRbf, RbfError> {
        let dim = check_rows(inputs, values)?;
        let mut lo = vec![f64::INFINITY; dim];
        let mut hi = vec![f64::NEG_INFINITY; dim];
        for r in inputs {
            for k in 0..dim {
                lo[k] = lo[k].min(r[k]);
                hi[k] = hi[k].max(r[k]);
            }
        }
        Self::fit_in_box(inputs, values, &lo, &hi)
    }

    /// Fits the interpolant over the declared box `lo..hi` (e.g. a holder's parameter bounds,
    /// which Latin-hypercube samples never quite reach). Inputs are normalised by the box.
    ///
    /// Model: `s(q) = sum_i w_i exp(-(eps |q - c_i|)^2) + a_0 + a . q`, interpolating
    /// `ln(value)` when every sample is positive (grip forces and torques are), else the value
    /// itself. The affine tail carries the table's trend (a power law in log space) into the
    /// corners of the box between and beyond the samples, where a pure Gaussian sum would decay
    /// towards zero or undershoot to negative grip.
    pub fn fit_in_box(inputs: &[Vec<f64>], values: &[f64], lo: &[f64], hi: &[f64]) -> Result<GaussianRbf, RbfError> {
        let dim = check_rows(inputs, values)?;
        let n = inputs.len();
        let mut sample_lo = vec![f64::INFINITY; dim];
        let mut sample_hi = vec![f64::NEG_INFINITY; dim];
        for r in inputs {
            for k in 0..dim {
                sample_lo[k] = sample_lo[k].min(r[k]);
                sample_hi[k] = sample_hi[k].max(r[k]);
            }
        }
        let (lo, hi) = (lo.to_vec(), hi.to_vec());
        let log_input: Vec<bool> = (0..dim).map(|k| lo[k] > 0.0 && hi[k] > lo[k]).collect();
        let centres: Vec<Vec<f64>> = inputs.iter().map(|r| (0..dim).map(|k| normalise(r[k], lo[k], hi[k], log_input[k])).collect()).collect();
        let log_space = values.iter().all(|v| *v > 0.0);
        let y: Vec<f64> = values.iter().map(|v| if log_space { v.ln() } else { *v }).collect();
        // The affine tail needs dim + 1 samples in general position; with fewer, constant only.
        let tail_len = if n > dim + 1 { dim + 1 } else { 1 };
        let m = n + tail_len;
        let mut rhs = DVector::zeros(m);
        for i in 0..n {
            rhs[i] = y[i];
        }
        let scale = y.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-12);
        // Typical spacing of n points in the unit cube: n^(-1/dim); eps around 1/spacing.
        let spacing = (n as f64).powf(-1.0 / dim.max(1) as f64);
        let mut best: Option<(f64, f64, Vec<f64>)> = None;
        for factor in [0.3, 0.5, 0.7, 1.0, 1.4, 2.0] {
            let eps = factor / spacing;
            let ridge = 1e-10 * n as f64;
            let a = DMatrix::from_fn(m, m, |i, j| match (i < n, j < n) {
                (true, true) => kernel(eps, &centres[i], &centres[j]) + if i == j { ridge } else { 0.0 },
                (true, false) => tail_basis(&centres[i], j - n),
                (false, true) => tail_basis(&centres[j], i - n),
                (false, false) => 0.0,
            });
            let Some(inv) = a.try_inverse() else { continue };
            let sol = &inv * &rhs;
            if !sol.iter().all(|x| x.is_finite()) {
                continue;
            }
            // Rippa's closed form holds for the augmented system too: e_i = c_i / inv_ii.
            let loo: f64 = (0..n).map(|i| (sol[i] / inv[(i, i)]).powi(2)).sum::<f64>() / n as f64;
            // Reject ill-conditioned fits whose weights explode relative to the data.
            if sol.amax() > 1e8 * scale || !loo.is_finite() {
                continue;
            }
            if best.as_ref().is_none_or(|b| loo < b.0) {
                best = Some((loo, eps, sol.iter().copied().collect()));
            }
        }
        let (_, eps, sol) = best.ok_or(RbfError::Singular)?;
        let weights = sol[..n].to_vec();
        let tail = sol[n..].to_vec();
        Ok(GaussianRbf { centres, weights, tail, log_space, lo, hi, log_input, sample_lo, sample_hi, eps })
    }

    /// Number of inputs.
    pub fn dim(&self) -> usize {
        self.lo.len()
    }

    /// The shape parameter chosen by cross-validation (in normalised units).
    pub fn epsilon(&self) -> f64 {
        self.eps
    }

    /// True when the model interpolates the logarithm of the values.
    pub fn log_space(&self) -> bool {
        self.log_space
    }

    /// Evaluates at `x`, clamping each input into the interpolant's box.
    pub fn eval(&self, x: &[f64]) -> Interpolated {
        let mut clamped = false;
        let q: Vec<f64> = (0..self.dim())
            .map(|k| {
                let (lo, hi) = (self.lo[k], self.hi[k]);
                let tol = 1e-9 * (hi - lo).abs().max(1.0);
                if x[k] < lo - tol || x[k] > hi + tol {
                    clamped = true;
                }
                normalise(x[k].clamp(lo, hi), lo, hi, self.log_input[k])
            })
            .collect();
        let radial: f64 = self.centres.iter().zip(&self.weights).map(|(c, w)| w * kernel(self.eps, c, &q)).sum();
        let affine: f64 = self.tail.iter().enumerate().map(|(j, a)| a * tail_basis(&q, j)).sum();
        let s = radial + affine;
        Interpolated { value: if self.log_space { s.exp() } else { s }, clamped }
    }

    /// The interpolant's box along input `k` (min, max).
    pub fn range(&self, k: usize) -> (f64, f64) {
        (self.lo[k], self.hi[k])
    }

    /// The range the samples actually span along input `k` (min, max).
    pub fn sample_range(&self, k: usize) -> (f64, f64) {
        (self.sample_lo[k], self.sample_hi[k])
    }
}

/// Maps `x` in `lo..hi` to 0..1, on a log scale when `log` (so power laws become affine).
fn normalise(x: f64, lo: f64, hi: f64, log: bool) -> f64 {
    if hi <= lo {
        0.0
    } else if log {
        (x.max(lo * 1e-6).ln() - lo.ln()) / (hi.ln() - lo.ln())
    } else {
        (x - lo) / (hi - lo)
    }
}

/// The `j`-th affine basis function at normalised point `q`: 1, then q_0, q_1, ...
fn tail_basis(q: &[f64], j: usize) -> f64 {
    if j == 0 {
        1.0
    } else {
        q[j - 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn table(seed: u64, n: usize) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let xs: Vec<Vec<f64>> = (0..n).map(|_| vec![rng.gen_range(1.0..5.0), rng.gen_range(10.0..40.0)]).collect();
        let ys = xs.iter().map(|x| 20.0 * x[0] * x[0] + x[1]).collect();
        (xs, ys)
    }

    #[test]
    fn the_interpolant_reproduces_its_table() {
        let (xs, ys) = table(3, 20);
        let f = GaussianRbf::fit(&xs, &ys).unwrap();
        for (x, y) in xs.iter().zip(&ys) {
            let v = f.eval(x);
            assert!(!v.clamped);
            assert!((v.value - y).abs() < 1e-4 * y.abs().max(1.0), "{} vs {y}", v.value);
        }
    }

    #[test]
    fn between_samples_it_stays_close_to_a_smooth_truth() {
        let (xs, ys) = table(5, 25);
        let f = GaussianRbf::fit(&xs, &ys).unwrap();
        let truth = 20.0 * 9.0 + 25.0;
        let v = f.eval(&[3.0, 25.0]).value;
        assert!((v - truth).abs() / truth < 0.1, "{v} vs {truth}");
    }

    #[test]
    fn queries_outside_the_range_are_clamped_and_flagged() {
        let (xs, ys) = table(3, 20);
        let f = GaussianRbf::fit(&xs, &ys).unwrap();
        let (lo, _) = f.range(0);
        let a = f.eval(&[lo - 10.0, 20.0]);
        let b = f.eval(&[lo, 20.0]);
        assert!(a.clamped && !b.clamped);
        assert_eq!(a.value, b.value);
    }

    #[test]
    fn positive_data_stay_positive_and_follow_the_trend_into_empty_corners() {
        // A power law sampled away from the corner (0.1, 0.1): a plain Gaussian sum decays there.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let truth = |x: &[f64]| 50.0 * x[0].powi(3) * x[1];
        let xs: Vec<Vec<f64>> = (0..20).map(|_| vec![rng.gen_range(1.5..4.0), rng.gen_range(1.5..4.0)]).collect();
        let ys: Vec<f64> = xs.iter().map(|x| truth(x)).collect();
        let f = GaussianRbf::fit_in_box(&xs, &ys, &[1.0, 1.0], &[4.0, 4.0]).unwrap();
        assert!(f.log_space());
        let corner = [1.0, 1.0];
        let v = f.eval(&corner);
        assert!(!v.clamped);
        assert!(v.value > 0.0);
        assert!((v.value / truth(&corner)).ln().abs() < 0.5f64.ln().abs(), "{} vs {}", v.value, truth(&corner));
        for (x, y) in xs.iter().zip(&ys) {
            assert!((f.eval(x).value - y).abs() < 1e-4 * y, "reproduces its samples");
        }
        assert!(f.sample_range(0).0 >= 1.5);
    }

    #[test]
    fn ragged_and_nan_tables_are_refused() {
        assert_eq!(GaussianRbf::fit(&[vec![1.0], vec![1.0, 2.0]], &[1.0, 2.0]).unwrap_err(), RbfError::Ragged { row: 1, got: 2, want: 1 });
        assert_eq!(GaussianRbf::fit(&[vec![f64::NAN]], &[1.0]).unwrap_err(), RbfError::NonFinite { row: 0 });
    }
}
