//! The `autoconnect` command line. Thin: clap parses the flags, [`autoconnect::commands`]
//! validates them and does the work. Exit codes: 0 success, 1 bad input or failed run (the
//! message on stderr names the file and the problem), 2 command-line usage error, 3 `check`
//! found the mesh not printable.

use autoconnect::render::Engine;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "autoconnect", version, about = "Designs 3D-printable connectors between two objects (units: mm, kg, N, MPa)")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Design connectors for a job file: report.json, one folder per candidate, meshes, previews.
    Connect {
        /// The job file (TOML).
        job: PathBuf,
        /// Output folder (refused if it exists, unless --force).
        #[arg(long)]
        out: PathBuf,
        /// Replace an existing output folder.
        #[arg(long)]
        force: bool,
        /// Engine for the print-ready meshes (none: only .scad sources and the report).
        #[arg(long, value_enum, default_value_t = MeshEngine::Embedded)]
        engine: MeshEngine,
        /// Skip pictures, gallery and index.html.
        #[arg(long)]
        no_previews: bool,
        /// Print the report as JSON on stdout.
        #[arg(long)]
        json: bool,
        /// Nothing on stderr but errors: no progress, no summary.
        #[arg(long, short)]
        quiet: bool,
        /// Leave out candidates that fail a check (default: list them after the valid ones).
        #[arg(long)]
        only_valid: bool,
        /// Do not slice the parts with PrusaSlicer (no print time or filament estimate).
        #[arg(long)]
        no_slice: bool,
    },
    /// Render a .scad file to a validated STL or 3MF.
    Render {
        /// The .scad file.
        file: PathBuf,
        /// Output mesh (.stl or .3mf).
        #[arg(long)]
        out: PathBuf,
        /// The renderer.
        #[arg(long, value_enum, default_value_t = Engine::Embedded)]
        engine: Engine,
        /// Override a top-level variable, like OpenSCAD's -D (repeatable).
        #[arg(short = 'D', value_name = "NAME=VALUE")]
        define: Vec<String>,
        /// Replace an existing output file.
        #[arg(long)]
        force: bool,
    },
    /// Validate a mesh (watertight, oriented, volume > 0) and print its numbers.
    Check {
        /// OBJ, STL, OFF or 3MF.
        mesh: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Run a built-in example (no files needed) and write a print-ready connector.
    Demo {
        /// Output folder.
        #[arg(long, default_value = "autoconnect-demo")]
        out: PathBuf,
        /// Replace an existing output folder.
        #[arg(long)]
        force: bool,
        /// Do not slice the parts with PrusaSlicer (no print time or filament estimate).
        #[arg(long)]
        no_slice: bool,
    },
    /// Draw the job's objects as placed, before any computation.
    Preview {
        /// The job file.
        job: PathBuf,
        /// Output PNG.
        #[arg(long)]
        out: PathBuf,
        /// Replace an existing file.
        #[arg(long)]
        force: bool,
    },
    /// Write the chosen candidate's print-ready mesh (and a slicer estimate when available).
    Pick {
        /// A `connect` output folder.
        dir: PathBuf,
        /// Candidate id (e.g. c01).
        id: String,
        /// Output mesh (.stl or .3mf).
        #[arg(long)]
        out: PathBuf,
        /// Replace an existing file.
        #[arg(long)]
        force: bool,
    },
    /// Find standard shapes (cylinders, rectangular prisms, box edges, planes) on a mesh and
    /// print them as job-file `shape = {...}` lines (mm).
    Detect {
        /// OBJ, STL, OFF or 3MF.
        mesh: PathBuf,
        /// Unit of the mesh's coordinates: mm, cm, m or in.
        #[arg(long, default_value = "mm")]
        units: String,
        /// Distance tolerance in mm (default: three times the measured surface noise).
        #[arg(long)]
        tolerance: Option<f64>,
        /// Normal tolerance in degrees.
        #[arg(long, default_value_t = autoconnect::detect::DEFAULT_ANGLE_DEG)]
        angle: f64,
        /// Seed of the random sampling.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Measure the pipeline's stages on the built-in and reference inputs.
    Bench {
        /// Fewer repetitions.
        #[arg(long)]
        quick: bool,
        /// Only the shape-detection rows (seconds instead of minutes).
        #[arg(long)]
        detect: bool,
    },
}

/// `connect --engine`: a renderer, or none.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum MeshEngine {
    /// Our evaluator + manifold3d, in-process.
    Embedded,
    /// The `openscad` binary.
    Openscad,
    /// Write only the .scad sources and the report.
    None,
}

impl MeshEngine {
    fn engine(self) -> Option<Engine> {
        match self {
            MeshEngine::Embedded => Some(Engine::Embedded),
            MeshEngine::Openscad => Some(Engine::OpenScad),
            MeshEngine::None => None,
        }
    }
}

fn main() -> ExitCode {
    autoconnect::manifold::tune_allocator();
    let cli = Cli::parse();
    use autoconnect::commands as c;
    let result = match cli.command {
        Command::Connect { job, out, force, engine, no_previews, json, quiet, only_valid, no_slice } => {
            let opts = autoconnect::pipeline::ConnectOptions {
                out_dir: out,
                force,
                engine: engine.engine(),
                previews: !no_previews,
                progress: !quiet,
                only_valid,
                slice: !no_slice,
            };
            c::connect(&job, &opts, json)
        }
        Command::Render { file, out, engine, define, force } => c::render(&file, &out, engine, &define, force),
        Command::Check { mesh, json } => c::check(&mesh, json),
        Command::Demo { out, force, no_slice } => c::demo(&out, force, !no_slice),
        Command::Preview { job, out, force } => c::preview(&job, &out, force),
        Command::Pick { dir, id, out, force } => c::pick(&dir, &id, &out, force),
        Command::Detect { mesh, units, tolerance, angle, seed, json } => c::detect(&mesh, &units, tolerance, angle, seed, json),
        Command::Bench { quick, detect } => c::bench(quick, detect),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("error: {}", autoconnect::commands::error_message(&e));
            ExitCode::from(1)
        }
    }
}
