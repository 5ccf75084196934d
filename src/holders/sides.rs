//! The holders stage: the design options of each side of the connector (holder A on the held
//! object, holder B on the base) and the pairs of options shown as candidates.
//!
//! A side is held by an optimised mechanical holder on one of its attachment areas (the
//! labelled shape, or each shape detected on its mesh, [`crate::detect`]), by a free-form shell
//! grown on its mesh ([`crate::freeform::solids`]), or is itself printed and fused to the rod.

use super::optimize::{self, HolderDesign, Load, OptimizeError};
use super::placement::{holder_frame, lever_arm_mm};
use super::{table, HolderKind};
use crate::freeform::solids::{shell_solids, ShellSolid, ShellSolidsError};
use crate::detect::area::AttachmentArea;
use crate::mesh::Mesh;
use crate::scene::{PlacedObject, Scene, Shape};
use nalgebra::{Matrix4, Point3};
use rayon::prelude::*;

/// One side's design option.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // a handful per job; boxing buys nothing
pub enum SideDesign {
    /// An optimised mechanical holder placed by `pose` (holder frame -> world).
    Mechanical {
        /// The optimised design.
        design: HolderDesign,
        /// Holder frame to world.
        pose: Matrix4<f64>,
        /// The shape it grips, its point where the holder sits (world mm).
        shape: Shape,
        /// The detected shape it grips (`d1`, ... in the object's `detected_shapes`); `None`
        /// on a labelled shape.
        area: Option<String>,
    },
    /// A verified free-form shell.
    Shell(Box<ShellSolid>),
    /// The object itself, printed and fused to the rod (world mm).
    Printed {
        /// The object's mesh.
        mesh: Mesh,
    },
}

impl SideDesign {
    /// Printed volume of the side (mm^3): V(x) of a mechanical holder, the measured volume of
    /// a shell's parts or a printed object.
    pub fn volume(&self) -> f64 {
        match self {
            SideDesign::Mechanical { design, .. } => design.volume_mm3,
            SideDesign::Shell(s) => s.volume(),
            SideDesign::Printed { mesh } => mesh.volume(),
        }
    }

    /// The side's holder type as the report names it (`snap_pipe_clamp`, `free_form`, `printed`).
    pub fn type_name(&self) -> &'static str {
        match self {
            SideDesign::Mechanical { design, .. } => design.kind.name(),
            SideDesign::Shell(_) => "free_form",
            SideDesign::Printed { .. } => "printed",
        }
    }
}

/// One holder type that could not be designed on an attachment area.
#[derive(Debug)]
pub struct FailedHolder {
    /// Holder type.
    pub kind: HolderKind,
    /// The area's id, when the object has several.
    pub area: Option<String>,
    /// Why it failed.
    pub error: AreaDesignError,
}

impl std::fmt::Display for FailedHolder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.kind.name())?;
        if let Some(a) = &self.area {
            write!(f, " on area {a}")?;
        }
        write!(f, ": {}", crate::error::chain(&self.error))
    }
}

/// Every holder type tried on an object, one per line.
#[derive(Debug)]
pub struct FailedHolders(pub Vec<FailedHolder>);

impl std::fmt::Display for FailedHolders {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (k, h) in self.0.iter().enumerate() {
            if k > 0 {
                f.write_str("\n  ")?;
            }
            write!(f, "{h}")?;
        }
        Ok(())
    }
}

/// Why a side has no design.
#[derive(Debug, thiserror::Error)]
pub enum SideError {
    /// No holder type can carry the load on this side.
    #[error("object '{object}': no holder can carry the load:\n  {tried}")]
    NoHolder {
        /// Object name.
        object: String,
        /// Each holder type tried and why it failed.
        tried: FailedHolders,
    },
    /// The labelled shape does not match the object's mesh at the labelled point.
    #[error("object '{object}': the labelled shape does not match its mesh")]
    Mislabelled {
        /// Object name.
        object: String,
        /// What the mesh measures.
        #[source]
        source: super::fit::FitError,
    },
    /// Growing shells failed.
    #[error("object '{object}'")]
    FreeForm {
        /// Object name.
        object: String,
        /// Cause.
        #[source]
        source: crate::freeform::FreeFormError,
    },
    /// No grown shell became a verified solid.
    #[error("object '{object}': cannot thicken the shell")]
    Solid {
        /// Object name.
        object: String,
        /// Cause.
        #[source]
        source: ShellSolidsError,
    },
}

/// Why one holder type could not be designed on one attachment area (a reason the side lists).
#[derive(Debug, thiserror::Error)]
pub enum AreaDesignError {
    /// The area is too small for the holder, or of another shape.
    #[error(transparent)]
    Area(#[from] crate::detect::area::AreaError),
    /// The optimiser found no design.
    #[error(transparent)]
    Optimize(#[from] OptimizeError),
}

/// Half length (mm) along the axis (or radius on a plane) over which a labelled shape is
/// compared with the mesh at its point, before any holder is designed.
const LABEL_PROBE_HALF_MM: f64 = 10.0;

/// Holder kinds to try on `shape` of `o`: the one named, or every kind that fits the shape.
fn kinds_for(o: &PlacedObject, shape: &Shape) -> Vec<HolderKind> {
    o.allowed_kinds().into_iter().filter(|&k| super::applies_to(k, shape.type_name())).collect()
}

/// One holder of `kind` optimised on `area` of `o`, its anchor facing `toward`: the design, its
/// pose and the shape with its point where the holder sits. A detected area caps the holder's
/// length at the stretch it offers and slides the holder towards `toward` within it.
fn design_on_area(
    scene: &Scene,
    area: &AttachmentArea,
    kind: HolderKind,
    toward: &Point3<f64>,
) -> Result<(HolderDesign, Matrix4<f64>, Shape), AreaDesignError> {
    let plan = area.plan(kind, toward)?;
    let shape = area.shape_at(&plan.aim);
    let (pose, dims) = holder_frame(kind, &shape, &plan.aim);
    let fit: Vec<f64> = table::spec(kind)
        .fit
        .iter()
        .map(|f| dims.iter().find(|(n, _)| *n == super::shape_field_str(f.from)).map_or(f64::NAN, |d| d.1))
        .collect();
    let lever_mm = lever_arm_mm(kind, &pose, &scene.held.center_of_mass);
    let load = Load { mass_kg: scene.held.mass_kg, safety_factor: scene.settings.safety_factor, lever_mm };
    let design = optimize::optimise_capped(kind, &fit, &load, scene.settings.seed, &plan.caps)?;
    // A holder shorter than its area slides towards the other side, along the axis only (its
    // lever arm about that axis does not change).
    let aim = area.settle(&design, &plan, toward);
    let shape = area.shape_at(&aim);
    let pose = holder_frame(kind, &shape, &aim).0;
    Ok((design, pose, shape))
}

/// Optimises every applicable mechanical holder on every attachment area of `o`, whose anchor
/// must face `toward`; smallest volume first. Holders that cannot carry the load, or do not fit
/// an area, are skipped with a warning.
pub fn mechanical_designs(scene: &Scene, o: &PlacedObject, toward: &Point3<f64>, warnings: &mut Vec<String>) -> Result<Vec<SideDesign>, SideError> {
    // A label must match the mesh where the holders will sit (detected shapes come from it).
    if let (Some(shape), Some(mesh)) = (&o.shape, &o.mesh) {
        if let Some(&kind) = kinds_for(o, shape).first() {
            let (pose, _) = holder_frame(kind, shape, toward);
            let centre = Point3::new(pose[(0, 3)], pose[(1, 3)], pose[(2, 3)]);
            super::fit::check(mesh, shape, &super::fit::Footprint { centre, half_size_mm: LABEL_PROBE_HALF_MM })
                .map_err(|source| SideError::Mislabelled { object: o.name.clone(), source })?;
        }
    }
    let jobs: Vec<(&AttachmentArea, HolderKind)> = o.areas.iter().flat_map(|a| kinds_for(o, &a.shape).into_iter().map(move |k| (a, k))).collect();
    let results: Vec<(HolderKind, &AttachmentArea, Result<(HolderDesign, Matrix4<f64>, Shape), AreaDesignError>)> =
        jobs.into_par_iter().map(|(area, kind)| (kind, area, design_on_area(scene, area, kind, toward))).collect();
    let several = o.areas.len() > 1;
    let mut out = Vec::new();
    let mut failed = Vec::new();
    for (kind, area, r) in results {
        let on = if several { format!(" on area {}", area.id) } else { String::new() };
        match r {
            Ok((design, pose, shape)) => {
                warnings.extend(design.warnings.iter().map(|w| format!("object '{}'{on}: {w}", o.name)));
                let area = (area.id != AttachmentArea::LABELLED_ID).then(|| area.id.clone());
                out.push(SideDesign::Mechanical { design, pose, shape, area });
            }
            Err(error) => failed.push(FailedHolder { kind, area: several.then(|| area.id.clone()), error }),
        }
    }
    if out.is_empty() {
        return Err(SideError::NoHolder { object: o.name.clone(), tried: FailedHolders(failed) });
    }
    warnings.extend(failed.iter().map(|r| format!("object '{}': skipped {r}", o.name)));
    out.sort_by(|a, b| a.volume().total_cmp(&b.volume()));
    Ok(out)
}

/// Design options of one side, given where the other side is.
pub fn side_designs(
    scene: &Scene,
    o: &PlacedObject,
    toward: &Point3<f64>,
    warnings: &mut Vec<String>,
    progress: &crate::progress::Progress,
) -> Result<Vec<SideDesign>, SideError> {
    if o.printed {
        return Ok(vec![SideDesign::Printed { mesh: o.mesh.clone().expect("printed objects have meshes") }]);
    }
    if o.is_free_form() {
        let mesh = o.mesh.as_ref().expect("free-form objects have meshes");
        return shell_solids(&o.name, mesh, &o.shell, toward, warnings, progress)
            .map(|v| v.into_iter().map(|s| SideDesign::Shell(Box::new(s))).collect())
            .map_err(|e| match e {
                ShellSolidsError::Grow(source) => SideError::FreeForm { object: o.name.clone(), source },
                other => SideError::Solid { object: o.name.clone(), source: other },
            });
    }
    mechanical_designs(scene, o, toward, warnings)
}

/// Both sides' design options `[held, base]`. Each side's anchor faces the other side's
/// reference point; the cheap mechanical side is designed first, so an infeasible load fails
/// before shells are grown.
pub fn design_sides(scene: &Scene, warnings: &mut Vec<String>, progress: &crate::progress::Progress) -> Result<[Vec<SideDesign>; 2], SideError> {
    let held_toward = scene.base.reference_point();
    let base_toward = scene.held.reference_point();
    if scene.held.is_free_form() && !scene.base.is_free_form() {
        let base = side_designs(scene, &scene.base, &base_toward, warnings, progress)?;
        Ok([side_designs(scene, &scene.held, &held_toward, warnings, progress)?, base])
    } else {
        let held = side_designs(scene, &scene.held, &held_toward, warnings, progress)?;
        Ok([held, side_designs(scene, &scene.base, &base_toward, warnings, progress)?])
    }
}

/// One candidate's choice: option `held` of the held side, `base` of the base side, and which
/// variant of the rod attachment (several for printed sides).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pairing {
    /// Index into the held side's options.
    pub held: usize,
    /// Index into the base side's options.
    pub base: usize,
    /// Rod attachment variant (0: the best attachment).
    pub variant: usize,
}

/// Chooses up to `n` pairings: with a shell on either side, shells paired with the other
/// side's options in turn; else every mechanical combination by total volume, and with a
/// printed side further rod attachment variants of the same pairs.
pub fn pair_designs(sides: &[Vec<SideDesign>; 2], n: usize) -> Vec<Pairing> {
    let [held, base] = sides;
    let has_shell = |s: &[SideDesign]| s.iter().any(|o| matches!(o, SideDesign::Shell(_)));
    if has_shell(held) || has_shell(base) {
        let k = held.len().max(base.len());
        return (0..k.min(n)).map(|i| Pairing { held: i % held.len(), base: i % base.len(), variant: 0 }).collect();
    }
    let mut pairs: Vec<(usize, usize)> = (0..held.len()).flat_map(|a| (0..base.len()).map(move |b| (a, b))).collect();
    let volume = |p: &(usize, usize)| held[p.0].volume() + base[p.1].volume();
    pairs.sort_by(|x, y| volume(x).total_cmp(&volume(y)));
    let printed = held.iter().chain(base).any(|o| matches!(o, SideDesign::Printed { .. }));
    let variants = if printed { n.div_ceil(pairs.len().max(1)) } else { 1 };
    (0..variants)
        .flat_map(|v| pairs.iter().map(move |&(a, b)| Pairing { held: a, base: b, variant: v }))
        .take(n)
        .collect()
}
