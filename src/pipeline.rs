//! The connect pipeline: the stages in order, each a function of the module that owns it,
//! each taking the previous stage's typed output.
//!
//! ```text
//! job ──> scene::build_scene ──> holders::sides::design_sides ──> holders::sides::pair_designs
//!   ──> place_candidate (holders::placement anchors, rod::plan_rods) ──> assembly::write_candidate
//!   ──> render::connectors::make_connector ──> report ──> print::prepare (parts laid flat, BOM)
//!   ──> print::slice_candidates (PrusaSlicer) ──> pictures::write_previews ──> commit
//! ```
//!
//! [`connect`] stages all output in a temporary folder beside the target and renames it into
//! place only when everything succeeded, so a failure never leaves a half-written result (and
//! an existing folder is replaced only with `force`).

use crate::assembly::{self, AssemblyError};
use crate::holders::checks::{self, Body, CheckFailure};
use crate::holders::placement::{self, PlacementError};
use crate::holders::sides::{self, Pairing, SideDesign, SideError};
use crate::holders::table;
use crate::job::Job;
use crate::mesh::Mesh;
use crate::pictures::PictureError;
use crate::render::connectors::{self, Connector, ConnectorError};
use crate::render::Engine;
use crate::report::{self, Report};
use crate::rod::{self, RodPlan};
use crate::scene::{self, Scene};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why `connect` failed. Each message names the job or file and the problem.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The scene could not be built (bad mesh, intersecting objects).
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
    /// A side has no design (no holder carries the load, no shell verified).
    #[error("{job}")]
    Side {
        /// Job name.
        job: String,
        /// Cause.
        #[source]
        source: Box<SideError>,
    },
    /// The output folder exists.
    #[error("{0}: output folder already exists; pass --force to replace it")]
    OutputExists(PathBuf),
    /// The output folder could not be claimed or put in place (not ours, protected, busy).
    #[error(transparent)]
    Claim(crate::fsout::OutputError),
    /// The output folder could not be staged or moved into place.
    #[error("{0}: cannot write output")]
    Output(PathBuf, #[source] std::io::Error),
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] crate::fsout::OutputError),
    /// A holder's anchor or extent could not be evaluated from the library.
    #[error(transparent)]
    Placement(#[from] PlacementError),
    /// A candidate's sources could not be written.
    #[error("{0}")]
    Assembly(String, #[source] AssemblyError),
    /// Rendering a candidate failed.
    #[error("candidate {0}")]
    Connector(String, #[source] ConnectorError),
    /// A candidate's print-ready parts could not be made.
    #[error("candidate {0}: print-ready parts")]
    Print(String, #[source] crate::print::PrintError),
    /// The pictures could not be drawn.
    #[error(transparent)]
    Pictures(#[from] PictureError),
    /// The job combines sides in a way not supported.
    #[error("{job}: {detail}")]
    Unsupported {
        /// Job name.
        job: String,
        /// What and why.
        detail: String,
    },
}

/// How `connect` runs.
#[derive(Clone, Debug)]
pub struct ConnectOptions {
    /// Output folder.
    pub out_dir: PathBuf,
    /// Replace an existing output folder.
    pub force: bool,
    /// Engine for the final meshes; `None` writes only .scad sources and the report.
    pub engine: Option<Engine>,
    /// Write preview pictures, the gallery and index.html.
    pub previews: bool,
    /// Show progress on stderr.
    pub progress: bool,
    /// Leave out candidates that failed a check (instead of listing them after the valid ones).
    pub only_valid: bool,
    /// Slice every valid candidate's parts with PrusaSlicer (when installed) for print time and
    /// filament.
    pub slice: bool,
}

/// What `connect` produced.
#[derive(Clone, Debug)]
pub struct ConnectOutcome {
    /// The report as written.
    pub report: Report,
    /// The output folder.
    pub out_dir: PathBuf,
    /// Per candidate (report order): the printed solids that are not holder-library modules
    /// (free-form shells, printed objects), world mm, for pictures.
    pub parts: Vec<Vec<Mesh>>,
}

/// Wall-clock time per stage, in the order the stages ran, with the progress line.
struct Stages {
    progress: crate::progress::Progress,
    timings: Vec<(String, f64)>,
}

impl Stages {
    /// Runs one stage: announces `what`, times `f` (given the progress line, for per-candidate
    /// bars) and records it as `name`.
    fn run<T>(&mut self, name: &str, what: &str, f: impl FnOnce(&crate::progress::Progress) -> T) -> T {
        self.progress.stage(what);
        let t = Instant::now();
        let out = f(&self.progress);
        self.timings.push((name.to_string(), (t.elapsed().as_secs_f64() * 10000.0).round() / 10.0));
        out
    }
}

/// One candidate after placement and the rods stage.
struct PlacedCandidate {
    id: String,
    /// Held and base designs as placed (the base holder may have been moved).
    sides: [SideDesign; 2],
    rods: RodPlan,
    /// Geometric checks that failed so far.
    failures: Vec<CheckFailure>,
    /// Warnings about this candidate, without its id: they are labelled once ranking has given
    /// the candidate its final id ([`candidate_warnings`]).
    notes: Vec<String>,
}

/// The id (and folder name) of the candidate ranked `index` (0-based): `c01`, `c02`, ...
fn candidate_id(index: usize) -> String {
    format!("c{:02}", index + 1)
}

/// One candidate after the assembly and meshes stages.
struct BuiltCandidate {
    placed: PlacedCandidate,
    files: report::CandidateFiles,
    connector: Option<Connector>,
}

/// Runs the whole pipeline for `job` and writes the result folder.
pub fn connect(job: &Job, opts: &ConnectOptions) -> Result<ConnectOutcome, PipelineError> {
    let out = &opts.out_dir;
    // Claim the output folder now (created or refused: an existing folder is replaced only with
    // --force and only when autoconnect wrote it), so nothing else can take it meanwhile.
    let claim = crate::fsout::OutputClaim::claim(out, opts.force, &job.protected_folders()).map_err(|e| match e {
        crate::fsout::OutputError::Exists(_) => PipelineError::OutputExists(out.clone()),
        e => PipelineError::Claim(e),
    })?;
    let mut stages = Stages { progress: crate::progress::Progress::new(opts.progress), timings: Vec::new() };
    let mut warnings = Vec::new();
    let scene = stages.run("scene", "placing objects", |_| scene::build_scene(job))?;
    warnings.extend(scene.warnings.iter().cloned());
    let job_name = scene.settings.job_name.clone();
    let designs = stages
        .run("holders", "designing holders", |progress| sides::design_sides(&scene, &mut warnings, progress))
        .map_err(|source| PipelineError::Side { job: job_name.clone(), source: Box::new(source) })?;
    let pairings = sides::pair_designs(&designs, scene.settings.candidates);
    if pairings.len() < scene.settings.candidates {
        warnings.push(format!(
            "{} candidate(s) asked, {} distinct design(s) exist for this pair of objects",
            scene.settings.candidates,
            pairings.len()
        ));
    }
    // Everything is staged in the claim's hidden sibling folder and put in place at the end.
    warnings.extend(claim.notes().iter().cloned());
    let root = claim.staging().to_path_buf();
    write_library(&root.join("lib"))?;
    let bodies = [Body::of(&scene.held), Body::of(&scene.base)];
    let built = stages.run("assembly", "writing assemblies", |_| write_assemblies(&root, &scene, &designs, &pairings, &bodies))?;
    let built = match opts.engine {
        Some(engine) => stages.run("render", "rendering print-ready meshes", |_| render_connectors(&root, &scene, &bodies, built, engine))?,
        None => built
            .into_iter()
            .map(|mut b| {
                b.placed.failures.push(CheckFailure::Mesh("not rendered (--engine none), so the final mesh was not checked".into()));
                b
            })
            .collect(),
    };
    let (built, dropped) = rank(&root, built, opts.only_valid)?;
    warnings.extend(candidate_warnings(&built));
    let mut report = build_report(&scene, &built, warnings, Vec::new());
    report.dropped = dropped;
    if opts.engine.is_some() {
        stages.run("print", "laying parts flat", |_| prepare_prints(&root, &scene, &built, &mut report.candidates))?;
        if opts.slice && crate::slicer::prusa_slicer_available() {
            let density = |m: &str| crate::print::material_density(m, &scene.settings);
            stages.run("slice", "slicing parts with PrusaSlicer", |_| crate::print::slice_candidates(&root, &density, &mut report.candidates));
        }
    }
    let parts: Vec<Vec<Mesh>> = built.iter().map(|b| solids_of(&b.placed.sides)).collect();
    if opts.previews {
        stages.run("preview", "drawing previews", |_| crate::pictures::write_previews(&root, &scene, &report, &parts))?;
    }
    report.timings_ms = report::NamedValues(stages.timings);
    crate::fsout::write_text(&root.join("report.json"), &report.to_json(), true)?;
    claim.commit().map_err(PipelineError::Claim)?;
    stages.progress.done();
    Ok(ConnectOutcome { report, out_dir: out.clone(), parts })
}

/// Writes the .scad holder library (holders + rod) into `dir`.
pub fn write_library(dir: &Path) -> Result<(), PipelineError> {
    for (rel, src) in table::library_files() {
        crate::fsout::write_text(&dir.join(rel), src, true)?;
    }
    Ok(())
}

/// The placement, rods and assembly stages for every pairing: each candidate's folder of
/// sources under `root`.
fn write_assemblies(
    root: &Path,
    scene: &Scene,
    designs: &[Vec<SideDesign>; 2],
    pairings: &[Pairing],
    bodies: &[Option<Body>; 2],
) -> Result<Vec<BuiltCandidate>, PipelineError> {
    let obstacles = [scene.held.solid_mesh(OBSTACLE_PROXY_EXTENT_MM), scene.base.solid_mesh(OBSTACLE_PROXY_EXTENT_MM)];
    let mut built = Vec::new();
    for (ci, pairing) in pairings.iter().enumerate() {
        let placed = place_candidate(root, scene, designs, pairing, candidate_id(ci), &obstacles, bodies)?;
        let dir = root.join(&placed.id);
        let files = assembly::write_candidate(&dir, &placed.id, "../lib", scene, [&placed.sides[0], &placed.sides[1]], &placed.rods)
            .map_err(|e| PipelineError::Assembly(placed.id.clone(), e))?;
        built.push(BuiltCandidate { placed, files, connector: None });
    }
    Ok(built)
}

/// A shape without a mesh stands for an object as a proxy this long (mm) when rods are kept
/// clear of it.
const OBSTACLE_PROXY_EXTENT_MM: f64 = 400.0;

/// Places one candidate's holders on the objects ([`placement::place_pair`]: anchors from the
/// library, the label measured on the mesh, clashes resolved along the surfaces), plans its
/// rods and checks that they keep out of both objects.
#[allow(clippy::too_many_arguments)]
fn place_candidate(
    root: &Path,
    scene: &Scene,
    designs: &[Vec<SideDesign>; 2],
    pairing: &Pairing,
    id: String,
    obstacles: &[Mesh; 2],
    bodies: &[Option<Body>; 2],
) -> Result<PlacedCandidate, PipelineError> {
    let sides = [designs[0][pairing.held].clone(), designs[1][pairing.base].clone()];
    let pair = placement::place_pair(root, scene, sides, bodies)?;
    if scene.settings.rod_count > 1 && pair.sides.iter().all(|s| matches!(s, SideDesign::Mechanical { .. })) {
        return Err(PipelineError::Unsupported {
            job: scene.settings.job_name.clone(),
            detail: "rod.count > 1 needs a free-form or printed side (a mechanical holder has one anchor)".into(),
        });
    }
    let rods = rod::plan_rods(scene, [&pair.sides[0], &pair.sides[1]], &pair.anchors, pairing.variant, obstacles);
    let mut failures = pair.failures;
    let objects = [&scene.held, &scene.base];
    for r in &rods.rods {
        for i in 0..2 {
            // A printed object is fused to its rod.
            let (false, Some(body)) = (matches!(pair.sides[i], SideDesign::Printed { .. }), &bodies[i]) else { continue };
            let depth_mm = checks::rod_depth(r, body);
            if depth_mm > checks::NO_CONTACT_MM {
                failures.push(CheckFailure::Overlap { part: "the rod".into(), object: objects[i].name.clone(), depth_mm });
            }
        }
    }
    Ok(PlacedCandidate { id, sides: pair.sides, rods, failures, notes: pair.notes })
}

/// The meshes stage: every candidate's connector rendered, checked and written (in parallel).
/// A fused connector that fails against an object a shell holds is kept but flagged.
fn render_connectors(
    root: &Path,
    scene: &Scene,
    bodies: &[Option<Body>; 2],
    mut built: Vec<BuiltCandidate>,
    engine: Engine,
) -> Result<Vec<BuiltCandidate>, PipelineError> {
    use rayon::prelude::*;
    let printed: Vec<(String, usize)> = [&scene.held, &scene.base]
        .iter()
        .filter(|o| o.printed)
        .filter_map(|o| Some((o.name.clone(), crate::mesh::check::inspect(o.mesh.as_ref()?).components)))
        .collect();
    let results: Vec<Result<Connector, ConnectorError>> = built
        .par_iter()
        .map(|b| {
            let shells = b.placed.sides.each_ref().map(|s| match s {
                SideDesign::Shell(sh) => Some(!sh.extra_parts.is_empty()),
                _ => None,
            });
            let checks = connectors::shell_object_checks(scene, shells);
            let objects = [&scene.held, &scene.base];
            let gripped: Vec<(&str, &Body)> = (0..2)
                .filter(|&i| matches!(b.placed.sides[i], SideDesign::Mechanical { .. }))
                .filter_map(|i| bodies[i].as_ref().map(|body| (objects[i].name.as_str(), body)))
                .collect();
            connectors::make_connector(&root.join(&b.files.assembly), engine, &checks, &gripped)
        })
        .collect();
    for (b, r) in built.iter_mut().zip(results) {
        let c = r.map_err(|e| PipelineError::Connector(b.placed.id.clone(), e))?;
        for (name, check) in &c.shell_checks {
            if let Err(why) = check {
                b.placed.notes.push(format!("the fused connector fails against '{name}': {why}"));
                b.placed.failures.push(CheckFailure::ShellObject { object: name.clone(), detail: why.to_string() });
            }
        }
        for (name, contact) in &c.grip_contacts {
            if contact.depth_mm > checks::GRIP_CONTACT_MM {
                b.placed.failures.push(CheckFailure::Overlap { part: "the fused connector".into(), object: name.clone(), depth_mm: contact.depth_mm });
            }
        }
        if let Some(problem) = c.report.problems() {
            b.placed.failures.push(CheckFailure::Mesh(format!("the connector is not printable: {problem}")));
        }
        for problem in crate::printable::print_problems(&b.placed.rods, Some(&c.report), &printed, scene.settings.sigma_max_mpa) {
            b.placed.failures.push(CheckFailure::Mesh(problem));
        }
        b.connector = Some(c);
    }
    Ok(built)
}

/// The candidates' own warnings, each labelled with the candidate's final (ranked) id.
fn candidate_warnings(built: &[BuiltCandidate]) -> Vec<String> {
    built.iter().flat_map(|b| b.placed.notes.iter().map(move |n| format!("{}: {n}", b.placed.id))).collect()
}

/// Orders the candidates valid first (each group in design order), renumbers them `c01`... and
/// renames their folders and rewrites their assemblies' ids to match; with `only_valid` the
/// invalid ones are removed instead.
fn rank(root: &Path, built: Vec<BuiltCandidate>, only_valid: bool) -> Result<(Vec<BuiltCandidate>, Vec<report::DroppedCandidate>), PipelineError> {
    let (mut valid, invalid): (Vec<_>, Vec<_>) = built.into_iter().partition(|b| b.placed.failures.is_empty());
    let mut dropped = Vec::new();
    if only_valid {
        for b in &invalid {
            let dir = root.join(&b.placed.id);
            std::fs::remove_dir_all(&dir).map_err(|e| PipelineError::Output(dir, e))?;
            let design = b.placed.sides.iter().map(|s| s.type_name()).collect::<Vec<_>>().join(" + ");
            dropped.push(report::DroppedCandidate { id: b.placed.id.clone(), design, failed_checks: report::failed_checks(&b.placed.failures) });
        }
    } else {
        valid.extend(invalid);
    }
    // Two passes through temporary names, so no rename lands on a folder still in use.
    let renamed: Vec<bool> = valid.iter().enumerate().map(|(k, b)| b.placed.id != candidate_id(k)).collect();
    for (b, &moved) in valid.iter().zip(&renamed) {
        if moved {
            let (from, to) = (root.join(&b.placed.id), root.join(format!("{}.ranking", b.placed.id)));
            std::fs::rename(&from, &to).map_err(|e| PipelineError::Output(from, e))?;
        }
    }
    for (k, (b, &moved)) in valid.iter_mut().zip(&renamed).enumerate() {
        if !moved {
            continue;
        }
        let new_id = candidate_id(k);
        let (from, to) = (root.join(format!("{}.ranking", b.placed.id)), root.join(&new_id));
        std::fs::rename(&from, &to).map_err(|e| PipelineError::Output(from, e))?;
        assembly::renumber(&to, &b.placed.id, &new_id).map_err(|e| PipelineError::Assembly(new_id.clone(), e))?;
        b.files = b.files.renumbered(&b.placed.id, &new_id);
        b.placed.id = new_id;
    }
    Ok((valid, dropped))
}

/// The print-ready stage: each rendered candidate's parts laid flat, `print.3mf` and bill of
/// materials ([`crate::print::prepare`]), in parallel; `entries` are the report's candidates in
/// the order of `built`.
fn prepare_prints(root: &Path, scene: &Scene, built: &[BuiltCandidate], entries: &mut [report::CandidateEntry]) -> Result<(), PipelineError> {
    use rayon::prelude::*;
    entries.par_iter_mut().zip(built).try_for_each(|(entry, b)| match &b.connector {
        Some(c) => crate::print::prepare(root, entry, &c.mesh, &scene.settings).map_err(|e| PipelineError::Print(entry.id.clone(), e)),
        None => Ok(()),
    })
}

/// The solids of a candidate that are not holder-library modules (shells, printed objects).
fn solids_of(sides: &[SideDesign; 2]) -> Vec<Mesh> {
    sides
        .iter()
        .filter_map(|s| match s {
            SideDesign::Shell(sh) => Some(sh.solid.clone()),
            SideDesign::Printed { mesh } => Some(mesh.clone()),
            SideDesign::Mechanical { .. } => None,
        })
        .collect()
}

/// The report stage: every number of the run, typed.
fn build_report(scene: &Scene, built: &[BuiltCandidate], warnings: Vec<String>, timings: Vec<(String, f64)>) -> Report {
    let candidates = built
        .iter()
        .map(|b| {
            report::candidate_entry(
                scene,
                &b.placed.id,
                &b.files,
                [&b.placed.sides[0], &b.placed.sides[1]],
                &b.placed.rods,
                b.connector.as_ref(),
                &b.placed.failures,
            )
        })
        .collect();
    Report {
        schema: report::SCHEMA.to_string(),
        tool: format!("autoconnect {}", env!("CARGO_PKG_VERSION")),
        units: Default::default(),
        job: scene.settings.job_name.clone(),
        seed: scene.settings.seed,
        safety_factor: scene.settings.safety_factor,
        gravity: scene.gravity.into(),
        sigma_max_mpa: scene.settings.sigma_max_mpa,
        timings_ms: report::NamedValues(timings),
        warnings,
        objects: [&scene.held, &scene.base].iter().map(|o| report::object_entry(o)).collect(),
        candidates,
        dropped: Vec::new(),
    }
}
