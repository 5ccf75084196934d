//! One free-form candidate from its grown shell to verified printable parts: thickened at print
//! resolution ([`super::thicken`]), split when nothing is free ([`super::split`]), and every
//! part checked against the real object ([`super::verify`]) on the very mesh that is printed.
//!
//! The pipeline calls [`build_candidate`] once per chosen shell (in parallel); a candidate that
//! fails any step comes back as a [`CandidateError`] naming the step, and is dropped with that
//! reason.

use super::split::{split_solid, ShellPart, SplitOptions, SplitPlane};
use super::thicken::{solidify_candidate_with, FineCheck, PreparedTarget, ShellSolidOptions, SolidError, SolidStats, ThickenStep};
use super::verify::{blocked_by, verify_solid, VerifyError};
use super::ShellCandidate;
use crate::mesh::Mesh;
use nalgebra::Vector3;

/// What every candidate of one object shares.
pub struct CandidateSpec<'a> {
    /// The held object, world mm.
    pub object: &'a Mesh,
    /// Directions the object must slide out along.
    pub free_directions: &'a [Vector3<f64>],
    /// Nothing is free (no free direction or motion): the shell wraps the object and is split.
    pub nothing_free: bool,
    /// Planes to split a shell along when nothing is free.
    pub split_planes: &'a [SplitPlane],
    /// How to split.
    pub split: SplitOptions,
    /// How to thicken.
    pub solid: ShellSolidOptions,
    /// The targets of the shells, refined and with their distance trees, built once.
    pub prepared: Vec<PreparedTarget<'a>>,
}

impl<'a> CandidateSpec<'a> {
    /// The spec for `shells` of `object` (world mm), their targets prepared once (see
    /// [`PreparedTarget::for_shells`]).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        object: &'a Mesh,
        shells: &'a [ShellCandidate],
        free_directions: &'a [Vector3<f64>],
        nothing_free: bool,
        split_planes: &'a [SplitPlane],
        split: SplitOptions,
        solid: ShellSolidOptions,
    ) -> Result<Self, CandidateError> {
        let prepared = PreparedTarget::for_shells(object, shells, &solid).map_err(CandidateError::Thicken)?;
        Ok(CandidateSpec { object, free_directions, nothing_free, split_planes, split, solid, prepared })
    }
}

/// A verified candidate: its printable parts and what building it measured.
#[derive(Clone, Debug)]
pub struct CandidateSolid {
    /// The printed parts (one unless split), each with the direction it comes off the object
    /// (zero for an unsplit shell).
    pub parts: Vec<ShellPart>,
    /// Measurements of the thickening.
    pub stats: SolidStats,
    /// Time spent checking the parts, ms.
    pub verify_ms: f64,
}

/// Why a candidate was dropped.
#[derive(Debug, thiserror::Error)]
pub enum CandidateError {
    /// The shell could not be thickened.
    #[error("{0}")]
    Thicken(SolidError),
    /// The shell wraps the object and no split plane works.
    #[error("cannot split it: {0}")]
    Split(SolidError),
    /// A part fails the check against the object.
    #[error("{0}")]
    Verify(VerifyError),
}

/// Steps a candidate goes through (for a progress bar's length): the thickening's steps, then
/// splitting and verification.
pub const CANDIDATE_STEPS: u64 = ThickenStep::COUNT + 2;

/// Thickens, splits (when nothing is free) and verifies one shell; `progress(position, label)`
/// is called as each step starts.
pub fn build_candidate(
    spec: &CandidateSpec<'_>,
    shell: &ShellCandidate,
    progress: &(dyn Fn(u64, &str) + Sync),
) -> Result<CandidateSolid, CandidateError> {
    // A solid that already blocks a free direction with faces no later step touches is dropped
    // before its decimation and cuts (the final check below decides for every other one).
    let predict_stuck = |untouched: &Mesh| {
        blocked_by(spec.object, untouched, spec.free_directions).map(|why| {
            format!(
                "{why} (seen on the level-set solid, before decimation, on faces more than {:.2} mm from the object, which no later step moves)",
                spec.solid.untouched_beyond_mm()
            )
        })
    };
    // (A shell split because nothing is free has its parts checked along their removal
    // directions, known only after the split.)
    let check: Option<&FineCheck<'_>> = if spec.nothing_free { None } else { Some(&predict_stuck) };
    let solid = solidify_candidate_with(&spec.prepared, shell, &spec.solid, &|s| progress(s.index(), s.label()), check)
        .map_err(CandidateError::Thicken)?;
    let nothing_free = spec.nothing_free;
    progress(ThickenStep::COUNT, if nothing_free { "splitting" } else { "verifying" });
    let parts = if nothing_free {
        split_solid(spec.object, &solid.mesh, spec.split_planes, &spec.split).map_err(CandidateError::Split)?
    } else {
        vec![ShellPart { mesh: solid.mesh, removal: Vector3::zeros() }]
    };
    progress(ThickenStep::COUNT + 1, "verifying");
    // Every part against the real object: no overlap, the clearance kept, and the object slides
    // out along each free direction (a split part: comes off along its removal direction).
    let t = std::time::Instant::now();
    for p in &parts {
        let dirs: Vec<Vector3<f64>> = if nothing_free { vec![-p.removal] } else { spec.free_directions.to_vec() };
        verify_solid(spec.object, &p.mesh, &dirs, spec.solid.clearance_mm).map_err(CandidateError::Verify)?;
    }
    Ok(CandidateSolid { parts, stats: solid.stats, verify_ms: t.elapsed().as_secs_f64() * 1e3 })
}
