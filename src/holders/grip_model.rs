//! Engineering grip models that generate `data/grip/<kind>.csv`.
//!
//! No pull-test measurements exist yet, so each holder's grip comes from a published model
//! (sources and formulas in `data/README.md`): cantilever snap-fit deflection and mating
//! force (Bayer), split-ring bending (Roark), hoop tension and Coulomb friction, the
//! Euler–Eytelwein capstan equation, suction pressure × area with a leakage factor, and a
//! toggle clamp's jaw stiffness and bending strength. Each model returns the *minimum* force
//! (N) and torque (N·m) over the ways the held object can move relative to the holder.
//! Samples are a seeded Latin hypercube over the fit range and parameter bounds.

use super::table::{FitSpec, ParamSpec};
use super::HolderKind;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Young's modulus of printed PLA, MPa.
pub const E_PLA: f64 = 3500.0;
/// Allowable strain of PLA in a snap or a clamp, dimensionless.
pub const STRAIN_ALLOW: f64 = 0.015;
/// Allowable bending/tensile stress of printed PLA, MPa.
pub const STRESS_ALLOW: f64 = 30.0;
/// Share of a PLA preload left after long-term stress relaxation.
pub const RELAXATION: f64 = 0.5;
/// Friction coefficient PLA on steel or aluminium.
pub const MU_PLA_METAL: f64 = 0.25;
/// Friction coefficient PLA on painted wood.
pub const MU_PLA_WOOD: f64 = 0.35;
/// Friction coefficient of a strap (nylon webbing) on a metal pipe.
pub const MU_STRAP: f64 = 0.4;
/// Friction coefficient TPU on glass or glazed tile.
pub const MU_TPU_GLASS: f64 = 0.5;
/// Strap tension per mm of strap width after hand tightening, N/mm.
pub const STRAP_TENSION_N_PER_MM: f64 = 4.0;
/// Atmospheric pressure, MPa.
pub const P_ATM: f64 = 0.101325;
/// Share of the ideal suction a printed TPU cup keeps over time (leakage factor).
pub const SUCTION_LEAKAGE: f64 = 0.6;
/// Samples per holder in the generated CSVs.
pub const SAMPLES: usize = 20;
/// Base seed of the Latin hypercube (plus the holder's index in [`HolderKind::ALL`]).
pub const SEED: u64 = 20_261_212;

/// Minimum force and torque that move the held object relative to the holder.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grip {
    /// Minimum force over the free directions, N.
    pub force_n: f64,
    /// Minimum torque over the free axes, N·m.
    pub torque_nm: f64,
}

/// Grip of holder `kind` at fit values `fit` and parameters `params` (table order, mm and
/// degrees). Both fields are NaN when a slice has the wrong length.
pub fn grip(kind: HolderKind, fit: &[f64], params: &[f64]) -> Grip {
    let (f, t) = match (kind, fit, params) {
        (HolderKind::SnapPipeClamp, &[pipe_d], &[wall_t, width, wrap_deg, interference]) => {
            snap_pipe(pipe_d, wall_t, width, wrap_deg, interference)
        }
        (HolderKind::CamPipeClamp, &[pipe_d], &[wall_t, width, cam_e]) => cam_pipe(pipe_d, wall_t, width, cam_e),
        (HolderKind::StrapPipeClamp, &[pipe_d], &[strap_w]) => strap_pipe(pipe_d, strap_w),
        (HolderKind::SnapBoxClamp, &[box_w, box_h], &[wall_t, width, lip_d, squeeze]) => {
            snap_box(box_w, box_h, wall_t, width, lip_d, squeeze)
        }
        (HolderKind::ToggleClamp, &[board_t], &[jaw_t, width, reach]) => toggle(board_t, jaw_t, width, reach),
        (HolderKind::SuctionCup, &[], &[cup_d, skirt_t, rim_w]) => suction(cup_d, skirt_t, rim_w),
        _ => (f64::NAN, f64::NAN),
    };
    Grip { force_n: f, torque_nm: t / 1000.0 }
}

/// Bayer's mating/separation factor `(μ + tan α) / (1 − μ tan α)`, with the denominator held
/// at >= 0.1 so a self-locking angle gives a large but finite factor.
fn wedge_factor(mu: f64, alpha_deg: f64) -> f64 {
    let t = alpha_deg.to_radians().tan();
    (mu + t) / (1.0 - mu * t).max(0.1)
}

/// Force at the tips of a split ring (mean radius `r`, bending stiffness `ei`) that changes
/// its gap by `delta` (Roark: Δ = 3π P R³ / EI), capped where the strain at the back
/// (P·R·t / EI) reaches the allowable strain.
fn split_ring_force(ei: f64, r: f64, t: f64, delta: f64) -> f64 {
    (ei * delta / (3.0 * PI * r.powi(3))).min(STRAIN_ALLOW * ei / (r * t))
}

/// Returns (force N, torque N·mm).
fn snap_pipe(pipe_d: f64, wall_t: f64, width: f64, wrap_deg: f64, interference: f64) -> (f64, f64) {
    let r = pipe_d / 2.0;
    let rm = r - interference + wall_t / 2.0;
    let ei = E_PLA * width * wall_t.powi(3) / 12.0;
    let half = 180.0 - wrap_deg / 2.0;
    // Preload: the interference widens the gap by wrap angle × δ; 4P of normal force
    // (P at each lip, 2P at the back), relaxed.
    let p_pre = split_ring_force(ei, rm, wall_t, wrap_deg.to_radians() * interference);
    let normal = 4.0 * p_pre * RELAXATION;
    let slide = MU_PLA_METAL * normal;
    // Pull-out through the opening: the chord 2r sin(h) must open to 2r; the lips meet the
    // pipe at α = 90° − h from the pull direction.
    let open = 2.0 * r * (1.0 - half.to_radians().sin());
    let p_open = split_ring_force(ei, rm, wall_t, open);
    let pull = 2.0 * p_open * wedge_factor(MU_PLA_METAL, 90.0 - half);
    let twist = slide * r;
    let tilt = pull * width / 4.0;
    (slide.min(pull), twist.min(tilt))
}

fn cam_pipe(pipe_d: f64, wall_t: f64, width: f64, cam_e: f64) -> (f64, f64) {
    let r = pipe_d / 2.0;
    let rm = r + 0.1 + wall_t / 2.0;
    // Hoop tension from the closing stroke beyond the 0.1 mm slide fit (2π·0.1 of circumference),
    // limited by the allowable strain and by the ears' bending strength (bolt 8 mm off the ring).
    let stroke = (cam_e - 2.0 * PI * 0.1).max(0.0);
    let strain = (stroke / (2.0 * PI * rm)).min(STRAIN_ALLOW);
    let hoop = E_PLA * width * wall_t * strain * RELAXATION;
    let ears = STRESS_ALLOW * width * wall_t * wall_t / 6.0 / 8.0;
    let tension = hoop.min(ears);
    let normal = 2.0 * PI * tension;
    let slide = MU_PLA_METAL * normal;
    let twist = slide * r;
    let tilt = normal * width / 4.0;
    (slide, twist.min(tilt))
}

fn strap_pipe(pipe_d: f64, strap_w: f64) -> (f64, f64) {
    let r = pipe_d / 2.0;
    let tension = STRAP_TENSION_N_PER_MM * strap_w;
    let wrap = 4.0 * PI / 3.0; // strap on the pipe; the saddle takes the other 120°
    let saddle_normal = 2.0 * tension * (PI / 3.0).sin();
    let slide = MU_STRAP * tension * wrap + MU_PLA_METAL * saddle_normal;
    let pull = 2.0 * tension;
    // Capstan (Euler–Eytelwein): the strap slips round the pipe at T (e^{μθ} − 1).
    let twist = r * (tension * ((MU_STRAP * wrap).exp() - 1.0) + MU_PLA_METAL * saddle_normal);
    let tilt = pull * (strap_w + 6.0) / 4.0;
    (slide.min(pull), twist.min(tilt))
}

fn snap_box(box_w: f64, box_h: f64, wall_t: f64, width: f64, lip_d: f64, squeeze: f64) -> (f64, f64) {
    let iy = box_h / 2.0 + 0.15;
    let l = 2.0 * iy + wall_t / 2.0;
    // Bayer: P = b h³ E y / (4 l³), strain ε = 1.5 y h / l², capped at the allowable strain.
    let cap = width * wall_t * wall_t * E_PLA * STRAIN_ALLOW / (6.0 * l);
    let p = |y: f64| (width * wall_t.powi(3) * E_PLA * y / (4.0 * l.powi(3))).min(cap);
    // Pulling off bends each arm by squeeze + lip_d; the 45° retention face wedges it open.
    let pull = (2.0 * p(squeeze + lip_d) * wedge_factor(MU_PLA_METAL, 45.0)).min(2.0 * STRESS_ALLOW * wall_t * width);
    let side = p(squeeze) * RELAXATION;
    let slide = 2.0 * MU_PLA_METAL * side;
    let roll = pull / 2.0 * (box_w + 2.0 * wall_t);
    let twist = slide * box_w / 2.0;
    (slide.min(pull), roll.min(twist))
}

fn toggle(_board_t: f64, jaw_t: f64, width: f64, reach: f64) -> (f64, f64) {
    let i = width * jaw_t.powi(3) / 12.0;
    // Two cantilever jaws in series take the 0.6 mm the lobe travels past touching.
    let stiff = 3.0 * E_PLA * i / reach.powi(3) / 2.0 * 0.6 * RELAXATION;
    let strength = STRESS_ALLOW * width * jaw_t * jaw_t / 6.0 / reach;
    let hand = 50.0 * 30.0 / 1.2; // 50 N on a 30 mm lever over a 1.2 mm eccentric
    let clamp = stiff.min(strength).min(hand);
    let slide = 2.0 * MU_PLA_WOOD * clamp;
    let spin = slide * (reach * reach + width * width).sqrt() / 3.0;
    let tilt = clamp * reach / 2.0;
    (slide, spin.min(tilt))
}

fn suction(cup_d: f64, skirt_t: f64, rim_w: f64) -> (f64, f64) {
    let re = cup_d / 2.0 - rim_w / 2.0;
    let area = PI * re * re;
    let seal = 1.0 - (-rim_w / 2.0).exp();
    let spring = 1.0 - (-(skirt_t / 2.0).powi(2)).exp();
    let pull = P_ATM * 0.8 * seal * spring * SUCTION_LEAKAGE * area;
    let slide = MU_TPU_GLASS * pull;
    let twist = slide * 2.0 * re / 3.0;
    let peel = pull * re / 2.0;
    (slide.min(pull), twist.min(peel))
}

/// A seeded Latin hypercube: `count` points over the fit ranges then the parameter bounds,
/// each value rounded to 0.001.
pub fn sample(fit: &[FitSpec], params: &[ParamSpec], count: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let bounds: Vec<(f64, f64)> = fit.iter().map(|f| (f.min, f.max)).chain(params.iter().map(|p| (p.min, p.max))).collect();
    let mut points = vec![vec![0.0; bounds.len()]; count];
    for (d, (lo, hi)) in bounds.iter().enumerate() {
        let mut strata: Vec<usize> = (0..count).collect();
        for i in (1..count).rev() {
            strata.swap(i, rng.gen_range(0..=i));
        }
        for (i, s) in strata.into_iter().enumerate() {
            let u: f64 = rng.gen();
            let v = lo + (s as f64 + u) / count as f64 * (hi - lo);
            points[i][d] = (v * 1000.0).round() / 1000.0;
        }
    }
    points
}

/// The grip CSV text of `kind` as generated by the model (header comment, column line, rows).
pub fn csv_text(kind: HolderKind, fit: &[FitSpec], params: &[ParamSpec]) -> String {
    let index = HolderKind::ALL.iter().position(|k| *k == kind).unwrap_or(0) as u64;
    let mut out = format!(
        "# source: model (src/holders/grip_model.rs, Latin hypercube seed {}, {} samples); see data/README.md\n",
        SEED + index,
        SAMPLES
    );
    let names: Vec<&str> = fit.iter().map(|f| f.name.as_str()).chain(params.iter().map(|p| p.name.as_str())).collect();
    out.push_str(&names.join(","));
    out.push_str(",force_n,torque_nm\n");
    for p in sample(fit, params, SAMPLES, SEED + index) {
        let g = grip(kind, &p[..fit.len()], &p[fit.len()..]);
        let vals: Vec<String> = p.iter().map(|v| format!("{v:.3}")).collect();
        out.push_str(&format!("{},{:.3},{:.5}\n", vals.join(","), g.force_n, g.torque_nm));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latin_hypercube_puts_one_sample_in_each_stratum() {
        let fit = vec![FitSpec { name: "d".into(), unit: "mm".into(), from: super::super::table::ShapeField::Diameter, min: 0.0, max: 10.0 }];
        let pts = sample(&fit, &[], 10, 7);
        let mut strata: Vec<usize> = pts.iter().map(|p| (p[0] / 1.0).floor() as usize).collect();
        strata.sort();
        assert_eq!(strata, (0..10).collect::<Vec<_>>());
        assert_eq!(pts, sample(&fit, &[], 10, 7));
    }

    #[test]
    fn a_self_locking_retention_angle_stays_finite() {
        assert!(wedge_factor(0.25, 80.0).is_finite());
        assert!(wedge_factor(0.25, 80.0) > wedge_factor(0.25, 45.0));
    }
}
