//! Built-in example jobs and the end-to-end runs the benchmarks time: the demo behind
//! `autoconnect demo`, and a job with nine distinct candidates for the pictures benchmark.
//!
//! This module depends on the pipeline and the pictures, never the other way round.

use crate::job::{self, Job};
use crate::pictures::write_previews;
use crate::pipeline::{self, ConnectOptions, ConnectOutcome};
use crate::render::Engine;
use crate::scene::{self, Scene};
use std::path::Path;

/// The built-in demo job: a 0.4 kg bottle (70 mm) beside a 35 mm bike frame tube, both
/// cylinders, so it needs no files.
pub const DEMO_JOB: &str = r#"# Built-in demo: a bottle held beside a bike frame tube.
units = "mm"
safety_factor = 5.0
gravity = [0, 0, -1]
[material]
sigma_max_mpa = 25.0
[output]
candidates = 3
seed = 1
[[object]]
name = "bottle"
role = "held"
mass_kg = 0.4
center_of_mass = [0, 70, 0]
shape = { type = "cylinder", point = [0, 70, 0], axis = [0, 0, 1], diameter = 70 }
[[object]]
name = "frame_tube"
role = "base"
shape = { type = "cylinder", point = [0, 0, 0], axis = [0.5, 0, 1], diameter = 35 }
"#;

/// The demo job, parsed.
pub fn demo_job() -> Job {
    job::parse_job(DEMO_JOB, None).expect("the built-in demo job is valid")
}

/// A job with nine distinct candidates for the preview benchmark when the demo cannot run: a
/// 0.3 kg can (66 mm) beside a 40 mm table leg, both cylinders.
pub const BENCH_JOB: &str = r#"units = "mm"
safety_factor = 5.0
[output]
candidates = 9
seed = 1
[[object]]
name = "can"
role = "held"
mass_kg = 0.3
center_of_mass = [0, 70, 10]
shape = { type = "cylinder", point = [0, 70, 0], axis = [0, 0, 1], diameter = 66 }
[[object]]
name = "leg"
role = "base"
shape = { type = "cylinder", point = [0, 0, 0], axis = [0, 0, 1], diameter = 40 }
"#;

/// Runs `connect` (no previews) for the demo with nine candidates, or [`BENCH_JOB`] when the
/// demo fails, into `out`; returns the job's scene, the outcome and the input's name.
fn bench_connect(out: &Path) -> anyhow::Result<(Scene, ConnectOutcome, &'static str)> {
    let opts = ConnectOptions { out_dir: out.to_path_buf(), force: true, engine: Some(Engine::Embedded), previews: false, progress: false, only_valid: false, slice: false };
    let mut demo = demo_job();
    demo.file.output.candidates = 9;
    if let Ok(outcome) = pipeline::connect(&demo, &opts) {
        return Ok((scene::build_scene(&demo)?, outcome, "demo"));
    }
    let job = job::parse_job(BENCH_JOB, None)?;
    let outcome = pipeline::connect(&job, &opts)?;
    Ok((scene::build_scene(&job)?, outcome, "can beside a table leg"))
}

/// Benchmark rows for previews: nine candidates' pictures, sheet and page drawn again (`reps`
/// times, median).
pub fn bench_rows(reps: usize, row: &mut dyn FnMut(&str, &str, f64, &str)) -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("out");
    let (scene, outcome, name) = bench_connect(&out)?;
    let n = outcome.report.candidates.len();
    let ms = crate::bench::time_ms(reps, || write_previews(&out, &scene, &outcome.report, &outcome.parts).expect("previews"));
    row("previews (PNGs, sheet, index.html)", &format!("{name}, {n} candidates"), ms, "< 1000 ms for 9");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pictures::{candidate_scene, SHEET_COLUMNS, TILE_PX, VIEWS};
    use crate::preview::{contact_sheet, render_views};

    /// Times `write_previews` for nine candidates (run with
    /// `cargo test --release --lib examples::tests::preview_bench -- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn preview_bench() {
        let mut rows = Vec::new();
        bench_rows(5, &mut |what, input, ms, goal| rows.push(format!("{what} [{input}]: {ms:.1} ms (goal {goal})"))).unwrap();
        for r in &rows {
            eprintln!("{r}");
        }
        assert_eq!(rows.len(), 1);
        // Where the time goes, summed over the candidates (one thread).
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let (scene, outcome, _) = bench_connect(&out).unwrap();
        let mut t = [0.0f64; 5];
        let mut images = Vec::new();
        for (i, e) in outcome.report.candidates.iter().enumerate() {
            let c0 = std::time::Instant::now();
            let connector = crate::mesh::io::load(&out.join(e.files.stl.as_ref().unwrap())).unwrap();
            let c1 = std::time::Instant::now();
            let sc = candidate_scene(&scene, e, &connector, &outcome.parts[i]);
            let c2 = std::time::Instant::now();
            let img = render_views(&sc, &VIEWS, TILE_PX);
            let c3 = std::time::Instant::now();
            std::hint::black_box(img.encode_png());
            let c4 = std::time::Instant::now();
            for (k, (a, b)) in [(c0, c1), (c1, c2), (c2, c3), (c3, c4)].iter().enumerate() {
                t[k] += (*b - *a).as_secs_f64() * 1000.0;
            }
            images.push((e.id.clone(), img));
        }
        let c0 = std::time::Instant::now();
        std::hint::black_box(contact_sheet(&images, SHEET_COLUMNS).encode_png());
        t[4] = c0.elapsed().as_secs_f64() * 1000.0;
        eprintln!(
            "serial: load meshes {:.0} ms, split/scene {:.0} ms, rasterise {:.0} ms, encode PNGs {:.0} ms, sheet {:.0} ms",
            t[0], t[1], t[2], t[3], t[4]
        );
    }

}
