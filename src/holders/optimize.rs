//! Choosing holder parameters: minimise the printed volume V(x) subject to
//! G_force(x) >= s*m*g and G_torque(x) >= s*l*m*g, the fit to the target dimension and the
//! minimum-thickness limits (the parameter bounds), by COBYLA from 20 seeded random starts.
//!
//! The fit arguments (pipe diameter, bar size, board thickness) are fixed to the target's
//! dimensions; only the design parameters move. Grip comes from Gaussian-RBF interpolants of
//! the holder's table ([`super::rbf`]); a target outside the table's range is clamped there and
//! reported. The interpolants extrapolate (log space, affine tail) into corners of the design
//! box no sample reaches, so G_force and G_torque are capped at the largest force and torque
//! the table holds, in the constraints and in the reported numbers alike: the model never
//! promises more grip than was measured. A value below the table's smallest is kept as it is
//! (raising it would promise grip a thinner design than any sample may not have). A design
//! whose interpolated grip was capped is marked clamped, with a warning giving both values.
//! An infeasible load is an error naming the binding constraint and the best safety factor the
//! holder can reach.

use super::rbf::{GaussianRbf, RbfError};
use super::table::{self, HolderSpec};
use super::{volume, HolderKind};
use crate::units::STANDARD_GRAVITY;
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::sync::OnceLock;

/// Number of random starts (the method's 20).
pub const STARTS: usize = 20;
/// Facets of round parts in the volume the 20 starts minimise.
const COARSE_FACETS: u32 = 12;
/// Best coarse solutions polished on the exact (48-facet) volume.
const POLISHED: usize = 3;

/// Why a holder could not be designed.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum OptimizeError {
    /// The target dimension is outside what the module can be built for.
    #[error("{kind}: {name} = {value:.2} mm is outside the module's range [{min}, {max}] mm")]
    FitOutOfRange {
        /// Holder type name.
        kind: &'static str,
        /// Fit argument.
        name: String,
        /// Target value.
        value: f64,
        /// Module minimum.
        min: f64,
        /// Module maximum.
        max: f64,
    },
    /// No parameters satisfy the load.
    #[error(
        "{kind}: infeasible load: the {constraint} constraint cannot be met (needs {required:.3} {unit}, at most {achievable:.3} {unit} reachable); the best achievable safety factor is {best_safety_factor:.2} (asked {asked:.2}); lower safety_factor or the mass, or choose another holder"
    )]
    Infeasible {
        /// Holder type name.
        kind: &'static str,
        /// "grip force" or "grip torque".
        constraint: &'static str,
        /// Required value.
        required: f64,
        /// Best reachable value of that constraint.
        achievable: f64,
        /// N or N*m.
        unit: &'static str,
        /// Best safety factor reachable.
        best_safety_factor: f64,
        /// The job's safety factor.
        asked: f64,
    },
    /// The table could not be interpolated.
    #[error("{kind}: grip table data/grip/{kind}.csv: cannot interpolate its {column} column")]
    Table {
        /// Holder type name.
        kind: &'static str,
        /// `force_n` or `torque_nm`.
        column: &'static str,
        /// Why.
        #[source]
        source: RbfError,
    },
}

/// What the holder must carry.
#[derive(Clone, Debug)]
pub struct Load {
    /// Held mass in kg.
    pub mass_kg: f64,
    /// Safety factor s.
    pub safety_factor: f64,
    /// Lever arm l from the centre of mass to the holder's rotation axis (mm).
    pub lever_mm: f64,
}

impl Load {
    /// s*m*g in N.
    pub fn required_force_n(&self) -> f64 {
        self.safety_factor * self.mass_kg * STANDARD_GRAVITY
    }
    /// s*l*m*g in N*m.
    pub fn required_torque_nm(&self) -> f64 {
        self.safety_factor * self.lever_mm / 1000.0 * self.mass_kg * STANDARD_GRAVITY
    }
}

/// An optimised holder.
#[derive(Clone, Debug, Serialize)]
pub struct HolderDesign {
    /// Holder type.
    #[serde(rename = "type")]
    pub kind: HolderKind,
    /// Fit argument names and values (mm) as used in the module.
    pub fit: Vec<(String, f64)>,
    /// Design parameter names and optimised values.
    pub params: Vec<(String, f64)>,
    /// Printed volume from the analytic model (mm^3).
    pub volume_mm3: f64,
    /// Interpolated grip force (N), at most the largest force in the grip table.
    pub grip_force_n: f64,
    /// s*m*g (N).
    pub required_force_n: f64,
    /// Interpolated grip torque (N*m), at most the largest torque in the grip table.
    pub grip_torque_nm: f64,
    /// s*l*m*g (N*m).
    pub required_torque_nm: f64,
    /// The lever arm l the torque was sized for (mm).
    pub lever_arm_mm: f64,
    /// True when the target lay outside the grip table's range and was clamped, or the
    /// interpolated grip exceeded the table's largest and was capped to it.
    pub clamped: bool,
    /// Human-readable notes (clamping).
    pub warnings: Vec<String>,
    /// Objective evaluations spent.
    pub evaluations: usize,
}

impl HolderDesign {
    /// Values of all module arguments in order (fit then design).
    pub fn arguments(&self) -> Vec<(String, f64)> {
        self.fit.iter().chain(&self.params).cloned().collect()
    }
}

/// A holder's grip model: the interpolants of its table and the largest grip the table holds.
struct Interpolants {
    force: GaussianRbf,
    torque: GaussianRbf,
    /// The table's largest force (N): G_force never reports more.
    force_max: f64,
    /// The table's largest torque (N*m): G_torque never reports more.
    torque_max: f64,
}

/// `value` capped at `max` (a NaN stays NaN, so it never passes as grip).
fn at_most(value: f64, max: f64) -> f64 {
    if value > max {
        max
    } else {
        value
    }
}

impl Interpolants {
    /// G_force at the full argument vector (fit + params), capped at the table's largest force.
    fn force(&self, args: &[f64]) -> f64 {
        at_most(self.force.eval(args).value, self.force_max)
    }

    /// G_torque at the full argument vector, capped at the table's largest torque.
    fn torque(&self, args: &[f64]) -> f64 {
        at_most(self.torque.eval(args).value, self.torque_max)
    }
}

fn interpolants(kind: HolderKind) -> Result<&'static Interpolants, OptimizeError> {
    static CACHE: OnceLock<Vec<Result<Interpolants, (&'static str, RbfError)>>> = OnceLock::new();
    let all = CACHE.get_or_init(|| {
        HolderKind::ALL
            .iter()
            .map(|&k| {
                let s = table::spec(k);
                let g = &s.grip;
                // The box of the interpolants: the fit range the samples cover (targets outside
                // it are clamped and reported), and the declared parameter bounds.
                let fit_n = s.fit.len();
                let probe = GaussianRbf::fit(&g.points, &g.force_n).map_err(|e| ("force_n", e))?;
                let lo: Vec<f64> = (0..fit_n).map(|k| probe.range(k).0).chain(s.params.iter().map(|p| p.min)).collect();
                let hi: Vec<f64> = (0..fit_n).map(|k| probe.range(k).1).chain(s.params.iter().map(|p| p.max)).collect();
                let force = GaussianRbf::fit_in_box(&g.points, &g.force_n, &lo, &hi).map_err(|e| ("force_n", e))?;
                let torque = GaussianRbf::fit_in_box(&g.points, &g.torque_nm, &lo, &hi).map_err(|e| ("torque_nm", e))?;
                let largest = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                Ok(Interpolants { force, torque, force_max: largest(&g.force_n), torque_max: largest(&g.torque_nm) })
            })
            .collect()
    });
    let i = HolderKind::ALL.iter().position(|&k| k == kind).expect("known kind");
    all[i].as_ref().map_err(|(column, source)| OptimizeError::Table { kind: kind.name(), column, source: source.clone() })
}

/// Grip force and torque interpolated at the full argument vector (fit + params), each capped at
/// the table's largest; the flag says whether the point was clamped into the table's range or a
/// value was capped.
pub fn grip(kind: HolderKind, args: &[f64]) -> Result<(f64, f64, bool), OptimizeError> {
    let ip = interpolants(kind)?;
    let f = ip.force.eval(args);
    let t = ip.torque.eval(args);
    let capped = f.value > ip.force_max || t.value > ip.torque_max;
    Ok((ip.force(args), ip.torque(args), f.clamped || t.clamped || capped))
}

/// The largest grip force (N) and torque (N*m) in `kind`'s table: what the model can promise.
pub fn table_grip_max(kind: HolderKind) -> Result<(f64, f64), OptimizeError> {
    let ip = interpolants(kind)?;
    Ok((ip.force_max, ip.torque_max))
}

/// Designs holder `kind` for target dimensions `fit` (mm, in the table's fit order) and `load`.
pub fn optimise(kind: HolderKind, fit: &[f64], load: &Load, seed: u64) -> Result<HolderDesign, OptimizeError> {
    optimise_capped(kind, fit, load, seed, &[])
}

/// [`optimise`] with some design parameters' upper bounds lowered to `caps` (name, value; a
/// value below the parameter's minimum is raised to it): a holder on a short attachment area
/// is never designed longer than the area.
pub fn optimise_capped(kind: HolderKind, fit: &[f64], load: &Load, seed: u64, caps: &[(&str, f64)]) -> Result<HolderDesign, OptimizeError> {
    let spec: &HolderSpec = table::spec(kind);
    for (f, v) in spec.fit.iter().zip(fit) {
        if !(*v >= f.min && *v <= f.max) {
            return Err(OptimizeError::FitOutOfRange { kind: kind.name(), name: f.name.clone(), value: *v, min: f.min, max: f.max });
        }
    }
    let ip = interpolants(kind)?;
    let d = spec.params.len();
    let lo: Vec<f64> = spec.params.iter().map(|p| p.min).collect();
    let hi: Vec<f64> = spec
        .params
        .iter()
        .map(|p| caps.iter().find(|c| c.0 == p.name).map_or(p.max, |c| c.1.clamp(p.min, p.max)))
        .collect();
    let to_x = |u: &[f64]| -> Vec<f64> { (0..d).map(|k| lo[k] + u[k].clamp(0.0, 1.0) * (hi[k] - lo[k])).collect() };
    let args = |x: &[f64]| -> Vec<f64> { fit.iter().copied().chain(x.iter().copied()).collect() };
    let f_req = load.required_force_n();
    let t_req = load.required_torque_nm();
    let v_ref = volume::volume_mm3(kind, fit, &to_x(&vec![1.0; d])).max(1.0);
    let evals = std::sync::atomic::AtomicUsize::new(0);
    let g_force = |u: &[f64]| ip.force(&args(&to_x(u)));
    let g_torque = |u: &[f64]| ip.torque(&args(&to_x(u)));
    // Constraints as c(u) >= 0, normalised by the requirement; a small margin keeps the
    // returned point strictly feasible.
    const MARGIN: f64 = 1e-4;
    let c_force = |u: &[f64], _: &mut ()| g_force(u) / f_req.max(1e-9) - 1.0 - MARGIN;
    let c_torque = |u: &[f64], _: &mut ()| {
        if t_req <= 1e-12 {
            1.0
        } else {
            g_torque(u) / t_req - 1.0 - MARGIN
        }
    };
    let bounds = vec![(0.0, 1.0); d];
    let feasible = |u: &[f64]| g_force(u) >= f_req && (t_req <= 1e-12 || g_torque(u) >= t_req);
    // One COBYLA run on the volume faceted with `facets` (the grip constraints do not depend on
    // faceting).
    let run = |u0: &[f64], rho: f64, facets: u32, maxfun: usize| -> Vec<f64> {
        let cons: Vec<&dyn cobyla::Func<()>> = vec![&c_force, &c_torque];
        let objective = |u: &[f64], _: &mut ()| -> f64 {
            evals.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            volume::volume_mm3_fn(kind, fit, &to_x(u), facets) / v_ref
        };
        let stop = cobyla::StopTols { ftol_rel: 1e-6, ..Default::default() };
        match cobyla::minimize(objective, u0, &bounds, &cons, (), maxfun, cobyla::RhoBeg::All(rho), Some(stop)) {
            Ok((_, u, _)) | Err((_, u, _)) => u,
        }
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ (kind as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    // Phase 1: the 20 seeded starts on a coarsely faceted volume (the exact faceted volume costs
    // up to ~0.2 ms per call; its minimiser moves by far less than the bounds' resolution).
    // The starts are drawn in order from the seeded stream, then run in parallel (each run is
    // deterministic, so the result does not depend on the thread count).
    let starts: Vec<Vec<f64>> = (0..STARTS).map(|_| (0..d).map(|_| rng.gen_range(0.0..1.0)).collect()).collect();
    use rayon::prelude::*;
    let mut coarse: Vec<(f64, Vec<f64>)> = starts
        .par_iter()
        .map(|u0| run(u0, 0.25, COARSE_FACETS, 300))
        .filter(|u| feasible(u))
        .map(|u| (volume::volume_mm3_fn(kind, fit, &to_x(&u), COARSE_FACETS), u))
        .collect();
    coarse.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Phase 2: polish the best few on the volume exactly as the module renders it.
    let mut best: Option<(f64, Vec<f64>)> = None;
    let polished: Vec<[Vec<f64>; 2]> = coarse.par_iter().take(POLISHED).map(|(_, u0)| [run(u0, 0.02, volume::DEFAULT_FN, 150), u0.clone()]).collect();
    for pair in polished {
        for u in pair {
            if feasible(&u) {
                let v = volume::volume_mm3(kind, fit, &to_x(&u));
                if best.as_ref().is_none_or(|b| v < b.0) {
                    best = Some((v, u));
                }
            }
        }
    }
    let Some((volume_mm3, u)) = best else {
        return Err(infeasible(kind, fit, load, ip, &lo, &hi, &mut rng));
    };
    let x = to_x(&u);
    let a = args(&x);
    let f = ip.force.eval(&a);
    let t = ip.torque.eval(&a);
    let mut warnings = Vec::new();
    if f.clamped || t.clamped {
        for (k, fs) in spec.fit.iter().enumerate() {
            let (tlo, thi) = ip.force.range(k);
            if fit[k] < tlo || fit[k] > thi {
                warnings.push(format!(
                    "{}: {} = {:.2} mm lies outside the grip table's range [{tlo:.2}, {thi:.2}] mm; grip was evaluated at the nearest table value (clamped)",
                    kind.name(),
                    fs.name,
                    fit[k]
                ));
            }
        }
    }
    for (what, raw, max, unit) in [("force", f.value, ip.force_max, "N"), ("torque", t.value, ip.torque_max, "N*m")] {
        if raw > max {
            warnings.push(format!(
                "{}: the interpolated grip {what}, {raw:.3} {unit}, is more than the largest grip {what} in its table ({max:.3} {unit}); reported as {max:.3} {unit} (clamped)",
                kind.name()
            ));
        }
    }
    let clamped = f.clamped || t.clamped || f.value > ip.force_max || t.value > ip.torque_max;
    Ok(HolderDesign {
        kind,
        fit: spec.fit.iter().map(|f| f.name.clone()).zip(fit.iter().copied()).collect(),
        params: spec.params.iter().map(|p| p.name.clone()).zip(x.iter().copied()).collect(),
        volume_mm3,
        grip_force_n: ip.force(&a),
        required_force_n: f_req,
        grip_torque_nm: ip.torque(&a),
        required_torque_nm: t_req,
        clamped,
        warnings,
        evaluations: evals.load(std::sync::atomic::Ordering::Relaxed),
        lever_arm_mm: load.lever_mm,
    })
}

/// Builds the infeasibility error: the best reachable safety factor over the design box and the
/// constraint that binds there.
fn infeasible(
    kind: HolderKind,
    fit: &[f64],
    load: &Load,
    ip: &Interpolants,
    lo: &[f64],
    hi: &[f64],
    rng: &mut rand_chacha::ChaCha8Rng,
) -> OptimizeError {
    let d = lo.len();
    let weight = load.mass_kg * STANDARD_GRAVITY;
    let torque_unit = load.lever_mm / 1000.0 * weight;
    let ratio = |x: &[f64]| -> (f64, f64, f64) {
        let a: Vec<f64> = fit.iter().copied().chain(x.iter().copied()).collect();
        let gf = ip.force(&a);
        let gt = ip.torque(&a);
        let sf = gf / weight;
        let st = if torque_unit > 1e-12 { gt / torque_unit } else { f64::INFINITY };
        (sf.min(st), gf, gt)
    };
    // Sample corners, the centre and random points, then keep the best.
    let mut pts: Vec<Vec<f64>> = (0..(1usize << d.min(10)))
        .map(|m| (0..d).map(|k| if m >> k & 1 == 1 { hi[k] } else { lo[k] }).collect())
        .collect();
    for _ in 0..2000 {
        pts.push((0..d).map(|k| rng.gen_range(lo[k]..=hi[k])).collect());
    }
    let mut best = (f64::NEG_INFINITY, 0.0, 0.0);
    let mut best_f = 0.0f64;
    let mut best_t = 0.0f64;
    for p in &pts {
        let r = ratio(p);
        best_f = best_f.max(r.1);
        best_t = best_t.max(r.2);
        if r.0 > best.0 {
            best = r;
        }
    }
    let force_binds = best_f < load.required_force_n();
    let (constraint, required, achievable, unit) = if force_binds {
        ("grip force", load.required_force_n(), best_f, "N")
    } else {
        ("grip torque", load.required_torque_nm(), best_t, "N*m")
    };
    OptimizeError::Infeasible {
        kind: kind.name(),
        constraint,
        required,
        achievable,
        unit,
        best_safety_factor: best.0.max(0.0),
        asked: load.safety_factor,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Input that broke it: the demo's snap pipe clamp was reported with 64 N of grip force
    /// while the largest force in its table is 23.6 N (the interpolant extrapolates into a
    /// corner of the design box that no sample reaches).
    #[test]
    fn the_reported_grip_never_exceeds_the_largest_in_the_table() {
        let mut designed = 0;
        for kind in HolderKind::ALL {
            let (force_max, torque_max) = table_grip_max(kind).unwrap();
            let (fit, _) = crate::bench::typical_case(kind);
            for mass_kg in [0.05, 0.15, 0.4] {
                let load = Load { mass_kg, safety_factor: 5.0, lever_mm: 40.0 };
                let Ok(d) = optimise(kind, &fit, &load, 1) else { continue };
                assert!(d.grip_force_n <= force_max, "{}: {} N reported, the table's largest is {force_max} N", kind.name(), d.grip_force_n);
                assert!(d.grip_torque_nm <= torque_max, "{}: {} N*m reported, the table's largest is {torque_max} N*m", kind.name(), d.grip_torque_nm);
                if d.warnings.iter().any(|w| w.contains("more than the largest grip")) {
                    assert!(d.clamped && d.warnings.iter().any(|w| w.contains("(clamped)")), "{:?}", d.warnings);
                }
                designed += 1;
            }
        }
        assert!(designed >= HolderKind::ALL.len(), "{designed} designs checked");
    }

    #[test]
    fn a_load_beyond_the_largest_grip_in_the_table_is_infeasible() {
        let kind = HolderKind::SnapPipeClamp;
        let (force_max, _) = table_grip_max(kind).unwrap();
        let (fit, _) = crate::bench::typical_case(kind);
        let load = Load { mass_kg: 1.05 * force_max / (2.0 * STANDARD_GRAVITY), safety_factor: 2.0, lever_mm: 0.0 };
        match optimise(kind, &fit, &load, 1) {
            Err(OptimizeError::Infeasible { constraint, achievable, .. }) => {
                assert_eq!(constraint, "grip force");
                assert!(achievable <= force_max, "{achievable} > {force_max}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_table_that_cannot_be_interpolated_names_its_file_and_keeps_the_cause() {
        let e = OptimizeError::Table { kind: "snap_pipe_clamp", column: "force_n", source: RbfError::Singular };
        assert!(std::error::Error::source(&e).is_some_and(|s| s.to_string().contains("singular")));
        assert!(crate::error::chain(&e).starts_with("snap_pipe_clamp: grip table data/grip/snap_pipe_clamp.csv: cannot interpolate its force_n column: "));
    }
}
