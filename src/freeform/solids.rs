//! From grown shells to printable, verified solids: each chosen shell is built by
//! [`super::candidate`] (thickened at print resolution, split into parts that come off when
//! nothing is free, every part checked against the real object), and the holdability of what is
//! printed is certified again ([`super::solid_holdability`]). Candidates that fail are dropped
//! with their reason; [`shell_solids`] is the free-form side's design stage.

use super::candidate::{build_candidate, CandidateSolid, CandidateSpec, CANDIDATE_STEPS};
use super::solid_holdability::{solid_holdability, SolidHoldability};
use super::split::{self, ShellPart, SplitOptions};
use super::thicken::{ShellSolidOptions, SolidStats};
use super::{design_shells, FreeFormError, ShellCandidate};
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
    /// Every grown shell failed; the first reason is kept.
    #[error("no thickened shell passed verification ({})", crate::error::chain(.0))]
    NoneVerified(CandidateError),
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

/// The free-form side's design stage: grows the shells of `object` (world mm), builds each
/// one's solid at print resolution and verifies it against the object (in parallel, one
/// progress bar per candidate), certifies the holdability of what is printed, and gives the
/// verified ones, best first, with the rod's part nearest `toward`. Every dropped candidate
/// adds a line to `warnings`.
pub fn shell_solids(
    name: &str,
    object: &Mesh,
    settings: &ShellSettings,
    toward: &Point3<f64>,
    warnings: &mut Vec<String>,
    progress: &crate::progress::Progress,
) -> Result<Vec<ShellSolid>, ShellSolidsError> {
    // Grown with a margin over the threshold: smoothing and thickening leave the solid touching
    // fewer triangles than the shell covers, and a solid below the threshold is dropped.
    // Without the margin when it cannot be reached.
    let mut margin = settings.options.clone();
    margin.threshold = (settings.options.threshold * GROWTH_MARGIN).min(1.0);
    let shells = match design_shells(object, &margin) {
        Err(FreeFormError::Unreachable { .. }) => design_shells(object, &settings.options)?,
        other => other?,
    };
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
    let mut out = Vec::new();
    let mut first_failure = None;
    for (i, (mut shell, built)) in shells.into_iter().zip(built).enumerate() {
        match built {
            Ok((CandidateSolid { mut parts, stats, .. }, held)) => {
                shell.solid_holdability = Some(held);
                let distance = |m: &Mesh| (m.volume_centroid() - toward).norm();
                let near = (0..parts.len()).min_by(|&a, &b| distance(&parts[a].mesh).total_cmp(&distance(&parts[b].mesh))).unwrap_or(0);
                let main = parts.remove(near);
                out.push(ShellSolid { shell, solid: main.mesh, removal: main.removal, extra_parts: parts, stats });
            }
            Err(why) => {
                warnings.push(format!("object '{name}': shell candidate {} dropped: {}", i + 1, crate::error::chain(&why)));
                first_failure.get_or_insert(why);
            }
        }
    }
    match (out.is_empty(), first_failure) {
        (true, Some(why)) => Err(ShellSolidsError::NoneVerified(why)),
        _ => Ok(out),
    }
}
