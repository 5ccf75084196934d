//! Gaussian radial-basis-function interpolation of grip strength.
//!
//! Inputs are normalised per column to [0, 1] by the table's range, so one shape parameter fits
//! all dimensions. phi(r) = exp(-(eps r)^2); the weights solve (Phi + lambda I) w = y. The shape
//! parameter eps is chosen by leave-one-out cross-validation (Rippa's closed form) among a few
//! candidates. Queries outside the table's range are clamped to it and flagged.

use nalgebra::{DMatrix, DVector};

/// Why an interpolant could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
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
    lo: Vec<f64>,
    hi: Vec<f64>,
    eps: f64,
}

/// The result of a query: the value and whether the point had to be clamped into range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interpolated {
    /// Interpolated value.
    pub value: f64,
    /// True when some input lay outside the table's range and was clamped.
    pub clamped: bool,
}

fn kernel(eps: f64, a: &[f64], b: &[f64]) -> f64 {
    let r2: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    (-(eps * eps) * r2).exp()
}

impl GaussianRbf {
    /// Fits the interpolant to `inputs` (rows) and `values`.
    pub fn fit(inputs: &[Vec<f64>], values: &[f64]) -> Result<GaussianRbf, RbfError> {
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
        let mut lo = vec![f64::INFINITY; dim];
        let mut hi = vec![f64::NEG_INFINITY; dim];
        for r in inputs {
            for k in 0..dim {
                lo[k] = lo[k].min(r[k]);
                hi[k] = hi[k].max(r[k]);
            }
        }
        let norm = |r: &[f64]| -> Vec<f64> {
            (0..dim).map(|k| if hi[k] > lo[k] { (r[k] - lo[k]) / (hi[k] - lo[k]) } else { 0.0 }).collect()
        };
        let centres: Vec<Vec<f64>> = inputs.iter().map(|r| norm(r)).collect();
        let y = DVector::from_column_slice(values);
        // Typical spacing of n points in the unit cube: n^(-1/dim); eps around 1/spacing.
        let spacing = (n as f64).powf(-1.0 / dim.max(1) as f64);
        let mut best: Option<(f64, f64, Vec<f64>)> = None;
        for factor in [0.3, 0.5, 0.7, 1.0, 1.4, 2.0] {
            let eps = factor / spacing;
            let phi = DMatrix::from_fn(n, n, |i, j| kernel(eps, &centres[i], &centres[j]));
            let ridge = 1e-10 * n as f64;
            let a = &phi + DMatrix::identity(n, n) * ridge;
            let Some(inv) = a.clone().try_inverse() else { continue };
            let w = &inv * &y;
            if !w.iter().all(|x| x.is_finite()) {
                continue;
            }
            // Rippa: LOO error_i = w_i / inv_ii.
            let loo: f64 = (0..n).map(|i| (w[i] / inv[(i, i)]).powi(2)).sum::<f64>() / n as f64;
            // Reject ill-conditioned fits whose weights explode relative to the data.
            let scale = y.amax().max(1e-12);
            if w.amax() > 1e8 * scale || !loo.is_finite() {
                continue;
            }
            if best.as_ref().is_none_or(|b| loo < b.0) {
                best = Some((loo, eps, w.iter().copied().collect()));
            }
        }
        let (_, eps, weights) = best.ok_or(RbfError::Singular)?;
        Ok(GaussianRbf { centres, weights, lo, hi, eps })
    }

    /// Number of inputs.
    pub fn dim(&self) -> usize {
        self.lo.len()
    }

    /// The shape parameter chosen by cross-validation (in normalised units).
    pub fn epsilon(&self) -> f64 {
        self.eps
    }

    /// Evaluates at `x`, clamping each input into the table's range.
    pub fn eval(&self, x: &[f64]) -> Interpolated {
        let mut clamped = false;
        let q: Vec<f64> = (0..self.dim())
            .map(|k| {
                let (lo, hi) = (self.lo[k], self.hi[k]);
                let tol = 1e-9 * (hi - lo).abs().max(1.0);
                if x[k] < lo - tol || x[k] > hi + tol {
                    clamped = true;
                }
                let v = x[k].clamp(lo, hi);
                if hi > lo {
                    (v - lo) / (hi - lo)
                } else {
                    0.0
                }
            })
            .collect();
        let value = self.centres.iter().zip(&self.weights).map(|(c, w)| w * kernel(self.eps, c, &q)).sum();
        Interpolated { value, clamped }
    }

    /// The table's range of input `k` (min, max).
    pub fn range(&self, k: usize) -> (f64, f64) {
        (self.lo[k], self.hi[k])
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
    fn ragged_and_nan_tables_are_refused() {
        assert_eq!(GaussianRbf::fit(&[vec![1.0], vec![1.0, 2.0]], &[1.0, 2.0]).unwrap_err(), RbfError::Ragged { row: 1, got: 2, want: 1 });
        assert_eq!(GaussianRbf::fit(&[vec![f64::NAN]], &[1.0]).unwrap_err(), RbfError::NonFinite { row: 0 });
    }
}
