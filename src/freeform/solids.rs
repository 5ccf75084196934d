//! From grown shells to printable, verified solids: each chosen shell is built by
//! [`super::candidate`] (thickened at print resolution, split into parts that come off when
//! nothing is free, every part checked against the real object), and the holdability of what is
//! printed is certified again ([`super::solid_holdability`]). Candidates that fail are dropped
//! with their reason; [`shell_solids`] is the free-form side's design stage.

use super::candidate::{build_candidate, CandidateSolid, CandidateSpec, CANDIDATE_STEPS};
use super::solid_holdability::{solid_holdability, SolidHoldability};
use super::split::{self, ShellPart, SplitOptions};
use super::thicken::{ShellSolidOptions, SolidStats};
use super::{design_shells, FreeFormError, ShellCandidate, SolidTouch};
use crate::mesh::Mesh;
use crate::scene::ShellSettings;
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

/// Shells are grown to this multiple of the holdability threshold so the finished solid, which
/// touches a little less of the object than the shell covers, still reaches the threshold.
pub const GROWTH_MARGIN: f64 = 1.3;

/// One printable free-form holder: the grown shell and its verified solid parts.
#[derive(Clone, Debug)]
pub struct ShellSolid {
    /// The grown shell (target, triangles, holdability).
    pub shell: ShellCandidate,
    /// The part the rod joins (the one nearest the other side).
    pub solid: Mesh,
    /// Unit direction `solid` comes off the object along (zero when the shell is not split).
    pub removal: Vector3<f64>,
    /// The other parts of a split shell: printed separately and snapped on.
    pub extra_parts: Vec<ShellPart>,
    /// Measurements of the thickening (resolution, triangles, decimation deviation, time).
    pub stats: SolidStats,
}

impl ShellSolid {
    /// Printed volume of every part (mm^3).
    pub fn volume(&self) -> f64 {
        self.solid.volume() + self.extra_parts.iter().map(|p| p.mesh.volume()).sum::<f64>()
    }
}

/// Why one grown shell did not become a printable holder.
#[derive(Debug, thiserror::Error)]
pub enum CandidateError {
    /// Thickening, splitting or the check against the object failed.
    #[error(transparent)]
    Build(#[from] super::candidate::CandidateError),
    /// The finished solid holds less than the threshold (certified on the triangles it touches).
    #[error(
        "its finished solid holds the object at a certified holdability of only {:.4} (bracket [{:.4}, {:.4}] on {} touched triangles), below the threshold {threshold}",
        .held.lower, .held.lower, .held.upper, .held.contacts
    )]
    Weak {
        /// The solid's bracket.
        held: SolidHoldability,
        /// The holdability threshold.
        threshold: f64,
    },
}

/// Why the free-form side has no holder at all.
#[derive(Debug, thiserror::Error)]
pub enum ShellSolidsError {
    /// Growing shells failed.
    #[error(transparent)]
    Grow(#[from] FreeFormError),
    /// The shells' targets could not be prepared for thickening.
    #[error("cannot prepare the shells for thickening")]
    Prepare(#[source] Box<super::candidate::CandidateError>),
    /// Every grown shell failed; the first reason is kept, with the strongest certified
    /// holdability any finished solid reached when some were dropped as too weak.
    #[error("no thickened shell passed verification ({}){}", crate::error::chain(.reason.as_ref()), weak_hint(*.strongest))]
    NoneVerified {
        /// The first candidate's reason.
        reason: Box<CandidateError>,
        /// The largest certified lower bound among the solids dropped as too weak.
        strongest: Option<f64>,
    },
}

/// What a maker can change when every finished solid held too little.
fn weak_hint(strongest: Option<f64>) -> String {
    match strongest {
        Some(best) => format!(
            "; the strongest finished solid held at {best:.4}: free fewer motions (free_directions, free_motions) or shrink the uncoverable regions so the shell can wrap more of the object, or give it a mechanical holder; a holdability_threshold of {} or lower for this object accepts holders that weak",
            super::reachable_threshold(best)
        ),
        None => String::new(),
    }
}

/// The measured holdability of a built candidate's parts, which must reach the threshold.
fn check_holdability(shell: &ShellCandidate, built: &CandidateSolid, settings: &ShellSettings) -> Result<SolidHoldability, CandidateError> {
    let meshes: Vec<&Mesh> = built.parts.iter().map(|p| &p.mesh).collect();
    // The inner surface lies within half a grid step of the clearance surface.
    let held = solid_holdability(shell, &meshes, settings.clearance_mm, 0.5 * built.stats.resolution_mm);
    let threshold = settings.options.threshold;
    if held.lower < threshold {
        return Err(CandidateError::Weak { held, threshold });
    }
    Ok(held)
}

/// Most growth rounds: a round whose solids hold less than the threshold is grown again, further.
pub const MAX_GROWTH_ROUNDS: usize = 3;

/// One round of [`shell_solids`] at one growth margin.
struct Round {
    solids: Vec<ShellSolid>,
    warnings: Vec<String>,
    first_failure: Option<CandidateError>,
    /// The smallest `solid lower bound / threshold` among the candidates dropped as too weak.
    weakest_ratio: Option<f64>,
    /// The largest certified solid lower bound among the candidates dropped as too weak.
    strongest_weak: Option<f64>,
}

/// The free-form side's design stage: grows the shells of `object` (world mm), builds each
/// one's solid at print resolution and verifies it against the object (in parallel, one
/// progress bar per candidate), certifies the holdability of what is printed, and gives the
/// verified ones, best first, with the rod's part nearest `toward`. Shells are grown to
/// [`GROWTH_MARGIN`] times the threshold; when some finished solids still hold less than the
/// threshold, the shells are grown further (the margin scaled by the worst shortfall, capped by
/// what the targets can reach) for up to [`MAX_GROWTH_ROUNDS`] rounds, keeping the round with the
/// most verified candidates. A round that could grow the shells no further than the previous
/// one is not built (it would thicken the same or smaller shells again). Every dropped
/// candidate adds a line to `warnings`.
pub fn shell_solids(
    name: &str,
    object: &Mesh,
    settings: &ShellSettings,
    toward: &Point3<f64>,
    warnings: &mut Vec<String>,
    progress: &crate::progress::Progress,
) -> Result<Vec<ShellSolid>, ShellSolidsError> {
    let threshold = settings.options.threshold;
    let mut margin = GROWTH_MARGIN;
    let mut best: Option<(Round, f64)> = None;
    let mut grown_before: Option<f64> = None;
    let mut strongest: Option<f64> = None;
    for _ in 0..MAX_GROWTH_ROUNDS {
        let (shells, grown_to) = grow_shells(object, settings, margin)?;
        if grown_before.is_some_and(|g| grown_to <= g * 1.001) {
            break;
        }
        grown_before = Some(grown_to);
        let round = build_round(name, object, settings, toward, progress, shells)?;
        if let Some(s) = round.strongest_weak {
            strongest = Some(strongest.map_or(s, |b: f64| b.max(s)));
        }
        let weakest = round.weakest_ratio;
        let better = best.as_ref().is_none_or(|(b, _)| round.solids.len() > b.solids.len());
        if better {
            best = Some((round, grown_to / threshold));
        }
        let Some(ratio) = weakest else { break };
        let next = (margin / ratio.max(0.05) * 1.05).min(1.0 / threshold);
        if next <= margin * 1.001 {
            break;
        }
        margin = next;
    }
    let (round, used) = best.expect("at least one round ran");
    if used > GROWTH_MARGIN * 1.001 {
        warnings.push(format!(
            "object '{name}': finished solids held less than the shells they came from; the shells were grown to {:.2}x the threshold {threshold}",
            used
        ));
    }
    warnings.extend(round.warnings);
    match (round.solids.is_empty(), round.first_failure) {
        (true, Some(why)) => Err(ShellSolidsError::NoneVerified { reason: Box::new(why), strongest }),
        _ => Ok(round.solids),
    }
}

/// Grows the shells to `margin` times the threshold; when no target can reach that, to just
/// under the best any target reaches (when that is above the threshold), else to the threshold
/// itself. Gives the shells and the holdability they were grown to.
fn grow_shells(object: &Mesh, settings: &ShellSettings, margin: f64) -> Result<(Vec<ShellCandidate>, f64), ShellSolidsError> {
    let base = settings.options.threshold;
    let mut options = settings.options.clone();
    // Targets whose finished solids could not reach the threshold are not grown on.
    let reach_mm = ShellSolidOptions::for_object(object, settings.thickness_mm, settings.clearance_mm).resolution_mm;
    options.solid_touch = Some(SolidTouch { reach_mm, threshold: base });
    let grow_to = |t: f64| {
        let mut grown = options.clone();
        grown.threshold = t;
        design_shells(object, &grown)
    };
    let wanted = (base * margin).min(1.0);
    let reach = match grow_to(wanted) {
        Ok(shells) => return Ok((shells, wanted)),
        Err(FreeFormError::Unreachable { best, .. }) => REACH_SHARE * best,
        Err(e) => return Err(e.into()),
    };
    if reach > base {
        match grow_to(reach) {
            Ok(shells) => return Ok((shells, reach)),
            Err(FreeFormError::Unreachable { .. }) => {}
            Err(e) => return Err(e.into()),
        }
    }
    Ok((design_shells(object, &options)?, base))
}

/// When a growth margin cannot be reached, the shells are grown to this share of the best
/// normalised holdability any target reaches (a little under it, so the growth can stop).
const REACH_SHARE: f64 = 0.98;

/// Builds, verifies and certifies every grown shell.
fn build_round(
    name: &str,
    object: &Mesh,
    settings: &ShellSettings,
    toward: &Point3<f64>,
    progress: &crate::progress::Progress,
    shells: Vec<ShellCandidate>,
) -> Result<Round, ShellSolidsError> {
    let planes = if settings.split_planes.is_empty() { split::default_split_planes(object) } else { settings.split_planes.clone() };
    let options = &settings.options;
    let spec = CandidateSpec::new(
        object,
        &shells,
        &options.free_directions,
        settings.nothing_free(),
        &planes,
        SplitOptions { clearance_mm: settings.clearance_mm, ..Default::default() },
        ShellSolidOptions::for_object(object, settings.thickness_mm, settings.clearance_mm),
    )
    .map_err(|e| ShellSolidsError::Prepare(Box::new(e)))?;
    let bars = progress.candidates(shells.len(), CANDIDATE_STEPS, &format!("shell for '{name}'"));
    let built: Vec<Result<(CandidateSolid, SolidHoldability), CandidateError>> = shells
        .par_iter()
        .enumerate()
        .map(|(i, s)| {
            let r = build_candidate(&spec, s, &|step, label| bars.step(i, step, label))
                .map_err(CandidateError::from)
                .and_then(|b| check_holdability(s, &b, settings).map(|h| (b, h)));
            bars.finish(i, if r.is_ok() { "verified" } else { "dropped" });
            r
        })
        .collect();
    drop(bars);
    drop(spec);
    let mut round = Round { solids: Vec::new(), warnings: Vec::new(), first_failure: None, weakest_ratio: None, strongest_weak: None };
    for (i, (mut shell, built)) in shells.into_iter().zip(built).enumerate() {
        match built {
            Ok((CandidateSolid { mut parts, stats, .. }, held)) => {
                shell.solid_holdability = Some(held);
                let distance = |m: &Mesh| (m.volume_centroid() - toward).norm();
                let near = (0..parts.len()).min_by(|&a, &b| distance(&parts[a].mesh).total_cmp(&distance(&parts[b].mesh))).unwrap_or(0);
                let main = parts.remove(near);
                round.solids.push(ShellSolid { shell, solid: main.mesh, removal: main.removal, extra_parts: parts, stats });
            }
            Err(why) => {
                if let CandidateError::Weak { held, threshold } = &why {
                    let ratio = held.lower / threshold;
                    round.weakest_ratio = Some(round.weakest_ratio.map_or(ratio, |r: f64| r.min(ratio)));
                    round.strongest_weak = Some(round.strongest_weak.map_or(held.lower, |s: f64| s.max(held.lower)));
                }
                round.warnings.push(format!("object '{name}': shell candidate {} dropped: {}", i + 1, crate::error::chain(&why)));
                round.first_failure.get_or_insert(why);
            }
        }
    }
    Ok(round)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn weak(lower: f64) -> CandidateError {
        let held = SolidHoldability { lower, upper: lower * 1.07, weakest_twist: [0.0; 6], contacts: 3026, complete: true };
        CandidateError::Weak { held, threshold: 0.1 }
    }

    #[test]
    fn every_solid_too_weak_says_how_strong_the_best_was_and_what_to_change() {
        let e = ShellSolidsError::NoneVerified { reason: Box::new(weak(0.0155)), strongest: Some(0.0412) };
        let text = e.to_string();
        assert!(text.contains("certified holdability of only 0.0155"), "{text}");
        assert!(text.contains("the strongest finished solid held at 0.0412"), "{text}");
        assert!(text.contains("free fewer motions (free_directions, free_motions)"), "{text}");
        assert!(text.contains("holdability_threshold of 0.041 or lower"), "{text}");
    }

    #[test]
    fn a_failure_that_is_not_weakness_gets_no_threshold_advice() {
        let reason = CandidateError::Build(super::super::candidate::CandidateError::Thicken(super::super::thicken::SolidError::EmptyShell));
        let text = ShellSolidsError::NoneVerified { reason: Box::new(reason), strongest: None }.to_string();
        assert!(!text.contains("holdability_threshold"), "{text}");
    }
}
