//! Free-form stage timings on the shared meshes, for the `bench` subcommand.
//!
//! [`bench_rows`] times, per mesh (mug, boot, bunny, spot, scaled to mm and turned so their
//! up axis is +z, lifting out along +z), 40 generated / 9 chosen candidates:
//! * `freeform: generate shells`: targets, contact data, free motions, the certified whole-
//!   target brackets and the 40 growths (each stop index found by certified decisions);
//! * `freeform: cluster`: choosing 9 diverse shells by spectral clustering;
//! * `freeform: certify chosen`: the 5% holdability bracket of each chosen shell;
//! * `freeform: thicken chosen`: [`super::thicken::solidify`] of all chosen shells with
//!   default options (a failing shell is counted and named in the target text).
//!
//! The meshes are found as `shared/meshes/public` beside the checkout or in one of its
//! ancestors (`../shared` from a worktree); a missing mesh is skipped with a printed note.

use super::thicken::{solidify_candidate_with, PreparedTarget, ShellSolidOptions};
use super::{choose, finish, generate, FreeFormOptions};
use crate::mesh::{io::load, Mesh};
use anyhow::{Context, Result};
use nalgebra::{Matrix4, Vector3};
use std::path::PathBuf;
use std::time::Instant;

/// The benchmark meshes: name, file, scale to mm, rotation about x (deg) making +z up.
pub const MESHES: [(&str, &str, f64, f64); 4] =
    [("mug", "mug.obj", 10.0, 0.0), ("boot", "boot.obj", 1000.0, 90.0), ("bunny", "bunny.obj", 78.0, 90.0), ("spot", "spot.obj", 70.0, 90.0)];

/// The shared public mesh directory, searched upwards from the crate root.
pub fn shared_public_dir() -> Option<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    root.ancestors()
        .flat_map(|a| [a.join("shared/meshes/public"), a.join("wt/shared/meshes/public")])
        .find(|p| p.is_dir())
}

/// A benchmark mesh in mm with +z up.
pub fn load_bench_mesh(dir: &std::path::Path, file: &str, scale: f64, rot_x_deg: f64) -> Result<Mesh> {
    let path = dir.join(file);
    let m = load(&path).with_context(|| format!("loading {}", path.display()))?;
    let rot = Matrix4::from_axis_angle(&Vector3::x_axis(), rot_x_deg.to_radians());
    Ok(m.transformed(&(rot * Matrix4::new_scaling(scale))))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Times shell generation, clustering and thickening on every shared mesh (see the module
/// doc), `reps` repetitions each (median reported), calling `row(stage, input, median_ms,
/// target_text)` per stage and mesh.
pub fn bench_rows(reps: usize, row: &mut dyn FnMut(&str, &str, f64, &str)) -> Result<()> {
    let reps = reps.max(1);
    let Some(dir) = shared_public_dir() else {
        println!("note: shared/meshes/public not found beside {}; free-form benchmarks skipped", env!("CARGO_MANIFEST_DIR"));
        return Ok(());
    };
    let opts = FreeFormOptions { free_directions: vec![Vector3::z()], generated: 40, candidates: 9, ..Default::default() };
    for (name, file, scale, rot) in MESHES {
        if !dir.join(file).is_file() {
            println!("note: {} missing; skipped", dir.join(file).display());
            continue;
        }
        let mesh = load_bench_mesh(&dir, file, scale, rot)?;
        let input = format!("{name} ({} tris), 40 -> 9, up free", mesh.triangles.len());
        let mut gen_ms = Vec::new();
        let mut last = None;
        for _ in 0..reps {
            let t = Instant::now();
            let g = generate(&mesh, &opts).with_context(|| format!("{name}: generating shells"))?;
            gen_ms.push(t.elapsed().as_secs_f64() * 1e3);
            last = Some(g);
        }
        let g = last.expect("reps >= 1");
        let target = if name == "mug" { "< 5000 ms (8k-tri mug, 2 cores)" } else { "-" };
        row("freeform: generate shells", &input, median(gen_ms), target);
        let mut cl_ms = Vec::new();
        let mut chosen = Vec::new();
        for _ in 0..reps {
            let t = Instant::now();
            chosen = choose(&g, &opts);
            cl_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        row("freeform: cluster", &format!("{name}: {} distinct shells", g.distinct.len()), median(cl_ms), "-");
        let mut fin_ms = Vec::new();
        let mut shells = Vec::new();
        for _ in 0..reps {
            let t = Instant::now();
            shells = finish(&g, &chosen);
            fin_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let incomplete = shells.iter().filter(|s| !s.bracket_complete).count();
        let note = if incomplete == 0 { "every bracket within 5%".to_string() } else { format!("{incomplete} brackets short of 5%") };
        row("freeform: certify chosen", &format!("{name}: {} shells", shells.len()), median(fin_ms), &note);
        let solid_opts = ShellSolidOptions::for_object(&mesh, 3.0, 0.2);
        let mut th_ms = Vec::new();
        let mut failed: Vec<String> = Vec::new();
        for rep in 0..reps {
            let t = Instant::now();
            // As the pipeline does: the targets prepared once, then every shell on them.
            let prepared = PreparedTarget::for_shells(&mesh, &shells, &solid_opts)?;
            for (i, s) in shells.iter().enumerate() {
                if let Err(e) = solidify_candidate_with(&prepared, s, &solid_opts, &|_| {}, None) {
                    if rep == 0 {
                        failed.push(format!("#{i} {:?}: {e}", s.target));
                    }
                }
            }
            th_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let note = if failed.is_empty() { "-".to_string() } else { format!("{} failed: {}", failed.len(), failed.join("; ")) };
        row("freeform: thicken chosen", &format!("{name}: {} shells, default options", shells.len()), median(th_ms), &note);
    }
    Ok(())
}

/// Environment variable that makes `autoconnect bench` run one scaling case in this process
/// (the parent runs each case in a child, so each peak resident memory is its own).
pub const SCALING_CASE_ENV: &str = "AUTOCONNECT_BENCH_SCALING_CASE";

/// Triangle counts of the scaling cases: one ellipsoid remeshed (octahedral subdivision).
pub const SCALING_TRIANGLES: [usize; 3] = [2048, 8192, 32768];

/// One scaling case: an ellipsoid of 60 x 40 x 30 mm meshed with `triangles` triangles (a power
/// of two times 8), its lower 45% thickened and verified as the pipeline does (clearance, and
/// the object lifting out upwards). Returns
/// (ms, level-set grid points, printed triangles, peak resident memory of this process in kB).
pub fn scaling_case(triangles: usize) -> Result<(f64, f64, usize, u64)> {
    let k = ((triangles as f64 / 8.0).sqrt().round() as u32).max(1);
    let mesh = crate::manifold::Solid::sphere(1.0, 4 * k)?
        .to_mesh()
        .transformed(&Matrix4::new_nonuniform_scaling(&Vector3::new(30.0, 20.0, 15.0)));
    // Below the equator, so the object lifts out upwards (a cut above it would lock it in).
    let zcut = mesh.bbox().min.z + 0.45 * mesh.bbox().size().z;
    let shell: Vec<usize> = (0..mesh.triangles.len()).filter(|&t| mesh.barycentre(t).z < zcut).collect();
    let opts = ShellSolidOptions::for_object(&mesh, 3.0, 0.2);
    let t = Instant::now();
    let solid = super::thicken::solidify_measured(&mesh, &shell, &opts)?;
    super::verify::verify_solid(&mesh, &solid.mesh, &[Vector3::z()], opts.clearance_mm)?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let b = mesh.bbox();
    let grow = 2.0 * (opts.clearance_mm + opts.thickness_mm + 2.0 * opts.resolution_mm);
    let grid = 2.0 * (0..3).map(|k| (b.size()[k] + grow) / opts.resolution_mm).product::<f64>();
    Ok((ms, grid, solid.stats.triangles, crate::progress::peak_rss_kb()))
}

/// Runs each scaling case in a child process (`exe bench` with [`SCALING_CASE_ENV`] set) and
/// calls `row` with its time; the input text carries the grid size, the printed triangles and
/// the child's peak memory, so time and memory per triangle can be compared across densities.
pub fn scaling_rows(row: &mut dyn FnMut(&str, &str, f64, &str)) -> Result<()> {
    let exe = std::env::current_exe()?;
    let mut first: Option<(f64, u64)> = None;
    for n in SCALING_TRIANGLES {
        let out = std::process::Command::new(&exe).arg("bench").env(SCALING_CASE_ENV, n.to_string()).output()?;
        let text = String::from_utf8_lossy(&out.stdout);
        let line = text.lines().find(|l| l.starts_with("scaling ")).with_context(|| {
            format!("scaling case {n}: no result ({})", String::from_utf8_lossy(&out.stderr).trim())
        })?;
        let v: Vec<f64> = line.split_whitespace().skip(1).filter_map(|x| x.parse().ok()).collect();
        anyhow::ensure!(v.len() == 4, "scaling case {n}: unreadable result {line:?}");
        let (ms, grid, tris, kb) = (v[0], v[1], v[2] as usize, v[3] as u64);
        let (ms0, kb0) = *first.get_or_insert((ms, kb));
        row(
            "freeform: thicken + verify, scaling",
            &format!("ellipsoid {n} tris, {:.1}M grid pts, {tris} printed tris, peak {} MB", grid / 1e6, kb / 1024),
            ms,
            &format!("x{:.2} time, x{:.2} memory for x{} triangles", ms / ms0, kb as f64 / kb0 as f64, n / SCALING_TRIANGLES[0]),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    /// Prints the rows; run with
    /// `cargo test --release --lib freeform::bench -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn print_freeform_bench_rows() {
        super::bench_rows(1, &mut |stage, input, ms, target| eprintln!("{stage:<28} {input:<44} {ms:>10.1} ms   {target}")).unwrap();
    }

    /// The smallest scaling case of `autoconnect bench` must pass the pipeline's checks (its
    /// shell once wrapped past the equator, so the object could not come out and the bench
    /// stopped at its first scaling row).
    #[test]
    fn the_smallest_scaling_case_thickens_and_verifies() {
        let (ms, grid, triangles, _) = super::scaling_case(super::SCALING_TRIANGLES[0]).unwrap();
        assert!(ms > 0.0 && grid > 0.0);
        assert!(triangles > 100, "{triangles} printed triangles");
    }
}

#[cfg(test)]
mod profile {
    /// Thickens the chosen shells of one mesh (env `PROFILE_MESH`, default mug; `PROFILE_FROM` and
    /// `PROFILE_SHELLS` pick which: the first to run and how many) one by one with
    /// timings; run with `AUTOCONNECT_TRACE=1 cargo test --release --lib profile_thicken --
    /// --ignored --nocapture`.
    #[test]
    #[ignore]
    fn profile_thicken() {
        use super::*;
        let want = std::env::var("PROFILE_MESH").unwrap_or_else(|_| "mug".into());
        let dir = shared_public_dir().expect("shared meshes");
        let (_, file, scale, rot) = MESHES.iter().copied().find(|m| m.0 == want).expect("known mesh");
        let mesh = load_bench_mesh(&dir, file, scale, rot).unwrap();
        let opts = FreeFormOptions { free_directions: vec![Vector3::z()], generated: 40, candidates: 9, ..Default::default() };
        let g = generate(&mesh, &opts).unwrap();
        let chosen = choose(&g, &opts);
        let shells = finish(&g, &chosen);
        let limit: usize = std::env::var("PROFILE_SHELLS").ok().and_then(|v| v.parse().ok()).unwrap_or(usize::MAX);
        let first: usize = std::env::var("PROFILE_FROM").ok().and_then(|v| v.parse().ok()).unwrap_or(0);
        // As the pipeline does: the targets prepared once for every chosen shell.
        let solid_opts = ShellSolidOptions::for_object(&mesh, 3.0, 0.2);
        let prepared = PreparedTarget::for_shells(&mesh, &shells, &solid_opts).unwrap();
        for (i, s) in shells.iter().enumerate().skip(first).take(limit) {
            eprintln!("shell {i} {:?}", s.target);
            let t = Instant::now();
            let r = solidify_candidate_with(&prepared, s, &solid_opts, &|_| {}, None).map(|s| s.mesh);
            eprintln!(
                "shell {i} {:?} ({} of {} tris): {:.0} ms, {}",
                s.target,
                s.triangles.len(),
                s.target_mesh.triangles.len(),
                t.elapsed().as_secs_f64() * 1e3,
                r.map(|m| format!("{} tris", m.triangles.len())).unwrap_or_else(|e| e.to_string())
            );
        }
    }
}
