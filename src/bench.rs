//! The `bench` subcommand: stage timings on built-in and reference inputs, printed as a table
//! on stdout (one JSON object per line with `--json`-like fields, so scripts can read it).
//!
//! It measures what the issues set targets for: holder optimisation per type and per object,
//! the embedded renderer against the OpenSCAD binary on an assembly with a 10k-triangle
//! polyhedron, free-form shell generation / clustering / thickening on the shared meshes,
//! preview rendering of nine candidates, and shape detection on meshes (10k triangles < 1 s).

use crate::holders::optimize::{self, Load};
use crate::holders::{table, HolderKind};
use anyhow::Result;
use std::time::Instant;

/// Median of a few timings, ms.
fn median_ms(mut runs: Vec<f64>) -> f64 {
    runs.sort_by(f64::total_cmp);
    runs[runs.len() / 2]
}

/// Times `f` `reps` times and returns the median in ms.
pub fn time_ms<T>(reps: usize, mut f: impl FnMut() -> T) -> f64 {
    let runs = (0..reps.max(1))
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64() * 1000.0
        })
        .collect();
    median_ms(runs)
}

/// A typical target for each holder type (fit values in table order) and load.
pub fn typical_case(kind: HolderKind) -> (Vec<f64>, Load) {
    // A 25.4 mm handlebar, a 35 x 30 mm light body, an 18 mm shelf board.
    let fit: Vec<f64> = table::spec(kind)
        .fit
        .iter()
        .map(|f| match crate::holders::shape_field_str(f.from) {
            "diameter" => 25.4,
            "width" => 35.0,
            "height" => 30.0,
            _ => 18.0,
        })
        .collect();
    (fit, Load { mass_kg: 0.15, safety_factor: 5.0, lever_mm: 40.0 })
}

/// One printed row.
fn row(stage: &str, input: &str, ms: f64, target: &str) {
    println!("{stage:<34} {input:<34} {ms:>10.1} ms   {target}");
}

/// Runs every measurement (only the detection rows with `detect_only`) and prints the table.
pub fn run(quick: bool, detect_only: bool) -> Result<()> {
    if let Some(n) = std::env::var_os(crate::freeform::bench::SCALING_CASE_ENV) {
        // A child of `scaling_rows`: one case, one result line.
        let n: usize = n.to_string_lossy().parse()?;
        let (ms, grid, tris, kb) = crate::freeform::bench::scaling_case(n)?;
        println!("scaling {ms} {grid} {tris} {kb}");
        return Ok(());
    }
    let reps = if quick { 3 } else { 9 };
    println!("{:<34} {:<34} {:>13}   target", "stage", "input", "median");
    if detect_only {
        return detect_rows(reps, &mut |s, i, ms, t| row(s, i, ms, t));
    }
    // Holder optimisation.
    let mut cyl_total = 0.0;
    for kind in HolderKind::ALL {
        let (fit, load) = typical_case(kind);
        let ms = time_ms(reps, || optimize::optimise(kind, &fit, &load, 1));
        if table::spec(kind).applies_to.iter().any(|s| crate::holders::shape_type_str(*s) == "cylinder") {
            cyl_total += ms;
        }
        row("optimise (20 COBYLA starts)", kind.name(), ms, "< 50 ms");
    }
    row("optimise all holders of a pipe", "3 pipe clamps", cyl_total, "< 200 ms");
    crate::render::bench::bench_rows(reps, &mut |s, i, ms, t| row(s, i, ms, t))?;
    crate::examples::bench_rows(reps, &mut |s, i, ms, t| row(s, i, ms, t))?;
    // Thickening one object remeshed at three densities (time and memory per triangle).
    crate::freeform::bench::scaling_rows(&mut |s, i, ms, t| row(s, i, ms, t))?;
    detect_rows(reps, &mut |s, i, ms, t| row(s, i, ms, t))?;
    if !quick {
        // Shell generation, clustering and thickening on the shared meshes (minutes).
        crate::freeform::bench::bench_rows(1, &mut |s, i, ms, t| row(s, i, ms, t))?;
    }
    Ok(())
}

/// A closed box of `size` (mm) with about `n` triangles, for timing detection without files.
pub fn bench_box(size: [f64; 3], n: usize) -> crate::mesh::Mesh {
    let area = 2.0 * (size[0] * size[1] + size[1] * size[2] + size[0] * size[2]);
    crate::mesh::Mesh::gridded_box(size, (2.0 * area / n as f64).sqrt())
}

/// Shape detection (`src/detect/`): the shared peg, potted-meat can and boot (10k triangles, at
/// the tolerance its wrinkles need) and a procedural 10k-triangle board, each with its
/// triangle count and the shapes found.
pub fn detect_rows(reps: usize, row: &mut dyn FnMut(&str, &str, f64, &str)) -> Result<()> {
    use crate::detect::{detect_shapes, DetectOptions};
    let mut inputs: Vec<(String, crate::mesh::Mesh, Option<f64>)> = vec![("board 300x150x18".into(), bench_box([300.0, 150.0, 18.0], 10_000), None)];
    match crate::freeform::bench::shared_public_dir() {
        Some(dir) => {
            for (name, file, scale, tol) in [("peg", "peg.obj", 1000.0, None), ("potted-meat can", "meatcan.obj", 10.0, None), ("boot", "boot.obj", 1000.0, Some(4.0))] {
                if let Ok(m) = crate::freeform::bench::load_bench_mesh(&dir, file, scale, 0.0) {
                    inputs.push((name.to_string(), m, tol));
                }
            }
        }
        None => println!("note: shared/meshes/public not found; detection timed on the procedural board only"),
    }
    for (name, mesh, tol) in inputs {
        let opts = DetectOptions { tolerance_mm: tol, ..Default::default() };
        let found = detect_shapes(&mesh, &opts).map(|d| d.shapes.len()).unwrap_or(0);
        let ms = time_ms(reps, || detect_shapes(&mesh, &opts));
        let input = format!("{name} ({}k tris, {found} shapes)", (mesh.triangles.len() as f64 / 1000.0).round());
        row("detect shapes", &input, ms, if mesh.triangles.len() >= 9000 { "< 1000 ms" } else { "" });
    }
    Ok(())
}
