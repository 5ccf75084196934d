//! Integration tests: solids (free-form shells thickened into printable solids, verified,
//! split into removable parts with snap-fits).

use crate::common;
use autoconnect::freeform::split::{default_split_planes, split_solid, SplitOptions, SplitPlane};
use autoconnect::freeform::thicken::{solidify, ShellSolidOptions, SolidError};
use autoconnect::freeform::verify::{clearance_report, escape_distance, slides_out};
use autoconnect::manifold::Solid;
use autoconnect::mesh::{check, io, Mesh};
use nalgebra::{Matrix4, Vector3};
use std::f64::consts::PI;
use std::time::Instant;

fn sphere(r: f64) -> Mesh {
    Solid::sphere(r, 96).unwrap().to_mesh()
}

fn cube(a: f64) -> Mesh {
    // 12 triangles: solidify refines them near the patch boundary itself.
    Solid::cube([a; 3], true).unwrap().to_mesh()
}

fn mug() -> Mesh {
    io::load(&common::shared_mesh("public/mug.obj")).unwrap().transformed(&Matrix4::new_scaling(10.0))
}

fn printable(m: &Mesh) {
    let r = check::inspect(m);
    assert!(r.printable(), "not printable: {:?}", r.problems());
}

fn select(m: &Mesh, keep: impl Fn(usize) -> bool) -> Vec<usize> {
    (0..m.triangles.len()).filter(|&t| keep(t)).collect()
}

#[test]
fn a_sphere_cap_thickens_into_a_spherical_shell_cap_of_the_right_volume() {
    let r = 20.0;
    let s = sphere(r);
    let patch = select(&s, |t| s.barycentre(t).z > 0.5 * r);
    // The cap's solid angle, from the chosen triangles' own area.
    let omega = patch.iter().map(|&t| s.triangle_area(t)).sum::<f64>() / (r * r);
    let opts = ShellSolidOptions { resolution_mm: 0.75, ..Default::default() };
    let (c, th) = (opts.clearance_mm, opts.thickness_mm);
    let expected = omega / 3.0 * ((r + c + th).powi(3) - (r + c).powi(3));
    let solid = solidify(&s, &patch, &opts).unwrap();
    printable(&solid);
    assert_eq!(check::inspect(&solid).genus, 0);
    assert_eq!(Solid::from_mesh(&solid).unwrap().genus(), 0);
    let v = solid.volume();
    assert!((v / expected - 1.0).abs() < 0.04, "volume {v:.0} vs expected {expected:.0} mm^3");
    // It lies in the layer: bbox from the cap rim up to r + c + t.
    let b = solid.bbox();
    assert!((b.max.z - (r + c + th)).abs() < 0.3, "top {}", b.max.z);
    assert!(b.min.z > 0.4 * r && b.min.z < 0.6 * (r + c + th), "rim {}", b.min.z);
    let rep = clearance_report(&s, &solid);
    assert!(rep.ok(c), "{rep:?}");
    // The sphere drops out of the cap downwards but cannot move up into it.
    assert!(slides_out(&s, &solid, &Vector3::new(0.0, 0.0, -1.0), escape_distance(&s, &solid, &-Vector3::z())));
    assert!(!slides_out(&s, &solid, &Vector3::new(0.0, 0.0, 1.0), 5.0));
}

/// Layer volume of a cup (5 faces) around a cube of side `a` between offsets `r1` and `r2`
/// (Steiner's formula restricted to the faces, edges and corners the cup covers); `top_edges`
/// is the fraction of the four rim edges' rounded wedge that belongs to the cup.
fn cup_volume(a: f64, r1: f64, r2: f64, top_edges: f64) -> f64 {
    let faces = 5.0 * a * a * (r2 - r1);
    let edge = PI / 4.0 * a * (r2 * r2 - r1 * r1);
    let corner = PI / 6.0 * (r2.powi(3) - r1.powi(3));
    faces + (8.0 + 4.0 * top_edges) * edge + 4.0 * corner
}

#[test]
fn a_cubes_bottom_and_sides_thicken_into_a_cup_the_cube_slides_out_of_upwards() {
    let a = 20.0;
    let cube = cube(a);
    let cup = select(&cube, |t| cube.normal(t).z < 0.5);
    let opts = ShellSolidOptions::default();
    let solid = solidify(&cube, &cup, &opts).unwrap();
    printable(&solid);
    assert_eq!(check::inspect(&solid).genus, 0);
    let v = solid.volume();
    let (r1, r2) = (opts.clearance_mm, opts.clearance_mm + opts.thickness_mm);
    let (lo, hi) = (cup_volume(a, r1, r2, 0.0), cup_volume(a, r1, r2, 0.5));
    assert!(v > 0.97 * lo && v < 1.03 * hi, "cup volume {v:.0} outside [{lo:.0}, {hi:.0}]");
    // Open at the top: nothing over the top face, and the rim cut bisects the wedge outside the
    // top edges (so it rises at most (c + t) / sqrt(2) above the top face, plus a grid cell).
    let over = solid.vertices.iter().filter(|p| p.z > 0.5 * a && p.x.abs() < 0.5 * a && p.y.abs() < 0.5 * a).count();
    assert_eq!(over, 0, "{over} vertices over the top face");
    let rim = 0.5 * a + r2 * std::f64::consts::FRAC_1_SQRT_2;
    assert!(solid.bbox().max.z < rim + opts.resolution_mm, "{:?} vs rim {rim:.2}", solid.bbox());
    assert!(solid.bbox().max.z > rim - opts.resolution_mm, "{:?} vs rim {rim:.2}", solid.bbox());
    let rep = clearance_report(&cube, &solid);
    assert!(rep.ok(opts.clearance_mm), "{rep:?}");
    let up = Vector3::z();
    assert!(slides_out(&cube, &solid, &up, escape_distance(&cube, &solid, &up)));
    assert!(!slides_out(&cube, &solid, &-up, 2.0));
    assert!(!slides_out(&cube, &solid, &Vector3::x(), 2.0));
}

#[test]
fn a_shell_that_wraps_over_the_top_does_not_let_the_cube_slide_out_upwards() {
    let a = 20.0;
    let cube = cube(a);
    // Top and sides: an upside-down cup, then also wrapping under the bottom edge a little.
    let lid = select(&cube, |t| cube.normal(t).z > -0.5);
    let solid = solidify(&cube, &lid, &ShellSolidOptions::default()).unwrap();
    printable(&solid);
    let up = Vector3::z();
    assert!(!slides_out(&cube, &solid, &up, escape_distance(&cube, &solid, &up)));
    assert!(slides_out(&cube, &solid, &-up, escape_distance(&cube, &solid, &-up)));
}

#[test]
fn the_lower_half_of_a_real_mug_thickens_into_a_watertight_shell_that_keeps_clear() {
    let mug = mug();
    let b = mug.bbox();
    let zmid = b.center().z;
    // The lower half of the outside and of the handle's underside: facing down or sideways.
    let patch = select(&mug, |t| mug.barycentre(t).z < zmid && mug.normal(t).z < 0.2);
    let opts = ShellSolidOptions::default();
    let t0 = Instant::now();
    let solid = solidify(&mug, &patch, &opts).unwrap();
    let dt = t0.elapsed();
    printable(&solid);
    let t1 = Instant::now();
    let rep = clearance_report(&mug, &solid);
    let dv = t1.elapsed();
    eprintln!(
        "mug lower half: {} of {} triangles -> solid {} triangles, {:.0} mm^3, genus {}, in {:.0} ms; clearance check {:.0} ms: {rep:?}",
        patch.len(),
        mug.triangles.len(),
        solid.triangles.len(),
        solid.volume(),
        check::inspect(&solid).genus,
        dt.as_secs_f64() * 1e3,
        dv.as_secs_f64() * 1e3
    );
    assert!(rep.ok(opts.clearance_mm), "{rep:?}");
    // Roughly the patch area times the thickness (the offset surface is larger on convex parts).
    let area: f64 = patch.iter().map(|&t| mug.triangle_area(t)).sum();
    let v = solid.volume();
    assert!(v > 0.6 * area * opts.thickness_mm && v < 1.5 * area * opts.thickness_mm, "volume {v:.0} for patch area {area:.0}");
}


/// A shell wrapping the whole object, thickened.
fn full_wrap(m: &Mesh) -> Mesh {
    let all: Vec<usize> = (0..m.triangles.len()).collect();
    solidify(m, &all, &ShellSolidOptions::default()).unwrap()
}

fn check_parts(object: &Mesh, solid: &Mesh, planes: &[SplitPlane]) -> Vec<autoconnect::freeform::split::ShellPart> {
    let opts = SplitOptions::default();
    let parts = split_solid(object, solid, planes, &opts).unwrap();
    assert_eq!(parts.len(), 2);
    for (k, p) in parts.iter().enumerate() {
        printable(&p.mesh);
        let rep = clearance_report(object, &p.mesh);
        assert!(rep.ok(opts.clearance_mm), "part {k}: {rep:?}");
        // Comes off along its removal direction: the object moves the other way relative to it.
        let back = -p.removal;
        assert!(slides_out(object, &p.mesh, &back, escape_distance(object, &p.mesh, &back)), "part {k}");
    }
    // The parts do not overlap each other.
    let (a, b) = (Solid::from_mesh(&parts[0].mesh).unwrap(), Solid::from_mesh(&parts[1].mesh).unwrap());
    let overlap = a.intersection(&b).unwrap().volume();
    assert!(overlap < 1e-3 * solid.volume(), "parts overlap by {overlap} mm^3");
    // Snap-fits exist: the parts differ from the plain cut halves by their features (arms added
    // on part 0, slots cut from part 1), and part 0 reaches across the plane.
    let plain = SplitOptions { snap_fits: false, ..SplitOptions::default() };
    let halves = split_solid(object, solid, planes, &plain).unwrap();
    let (v0, h0) = (parts[0].mesh.volume(), halves[0].mesh.volume());
    let (v1, h1) = (parts[1].mesh.volume(), halves[1].mesh.volume());
    eprintln!("parts {v0:.0} + {v1:.0} mm^3 with snap-fits, {h0:.0} + {h1:.0} plain; solid {:.0}", solid.volume());
    assert!(v0 > h0 + 10.0, "no arms added: {v0} vs {h0}");
    assert!(v1 < h1 - 5.0, "no slots cut: {v1} vs {h1}");
    assert!(v0 + v1 > h0 + h1, "the union with snap-fits should be larger than the plain cut");
    parts
}

#[test]
fn a_fully_wrapped_cube_splits_into_two_halves_with_snap_fits_that_each_come_off() {
    let cube = cube(30.0);
    let solid = full_wrap(&cube);
    printable(&solid);
    // Wrapped fully, the cube cannot leave.
    for d in [Vector3::x(), Vector3::y(), Vector3::z(), -Vector3::z()] {
        assert!(!slides_out(&cube, &solid, &d, escape_distance(&cube, &solid, &d)));
    }
    let planes = default_split_planes(&cube);
    assert!(!planes.is_empty());
    let parts = check_parts(&cube, &solid, &planes);
    // The halves come off in opposite directions.
    assert!(parts[0].removal.dot(&parts[1].removal) < 0.0);
}

#[test]
fn a_fully_wrapped_sphere_splits_at_its_equator() {
    let s = sphere(15.0);
    let solid = full_wrap(&s);
    let plane = SplitPlane { point: nalgebra::Point3::origin(), normal: Vector3::z() };
    let parts = check_parts(&s, &solid, &[plane]);
    assert!((parts[0].removal - Vector3::z()).norm() < 1e-9, "{:?}", parts[0].removal);
}

#[test]
fn a_plane_that_leaves_a_part_locked_on_the_object_gives_a_clear_error() {
    let s = sphere(15.0);
    let solid = full_wrap(&s);
    // Far off-centre cut: the big part wraps past the equator and cannot come off.
    let plane = SplitPlane { point: nalgebra::Point3::new(0.0, 0.0, 10.0), normal: Vector3::z() };
    let missing = SplitPlane { point: nalgebra::Point3::new(0.0, 0.0, 100.0), normal: Vector3::z() };
    let e = split_solid(&s, &solid, &[plane, missing], &SplitOptions::default()).unwrap_err();
    assert!(matches!(e, SolidError::NoSplitPlane { tried: 2, .. }), "{e}");
    let msg = e.to_string();
    // The big part wraps past the equator: either clearing its way off would cut away most of
    // it, or what is left has no wall at the cut for the snap-fits.
    assert!(msg.contains("misses the solid"), "{msg}");
    assert!(msg.contains("plane 0: part 1 cannot come off") || msg.contains("plane 0: only"), "{msg}");
    let zero = SplitPlane { point: nalgebra::Point3::origin(), normal: Vector3::zeros() };
    assert!(matches!(split_solid(&s, &solid, &[zero], &SplitOptions::default()), Err(SolidError::BadPlane(_))));
}


#[test]
fn a_fully_wrapped_real_can_splits_into_parts_that_each_come_off_despite_its_scan_bumps() {
    // The potted-meat can scan (cm): its walls are bumpy at the clearance's scale and its lids
    // have rims, so no half slides off a plain cut; each half's path is cleared first.
    let can = io::load(&common::shared_mesh("public/meatcan.obj")).unwrap().transformed(&Matrix4::new_scaling(10.0));
    let t = Instant::now();
    let solid = full_wrap(&can);
    let planes = default_split_planes(&can);
    let parts = check_parts(&can, &solid, &planes);
    eprintln!("meat can: wrap + split in {:?}; removal {:?} / {:?}", t.elapsed(), parts[0].removal, parts[1].removal);
}

#[test]
fn a_decimated_shell_keeps_the_clearance_and_lets_the_object_slide_out() {
    // A fine sphere in a cup below its equator: the level set comes out at grid resolution,
    // decimation takes it to print resolution, and the checks run on that mesh.
    let r = 20.0;
    let s = sphere(r);
    let cup = select(&s, |t| s.barycentre(t).z < -0.2 * r);
    let fine_opts = ShellSolidOptions { resolution_mm: 0.75, decimate: None, ..Default::default() };
    let fine = autoconnect::freeform::thicken::solidify_measured(&s, &cup, &fine_opts).unwrap();
    let opts = ShellSolidOptions { resolution_mm: 0.75, ..Default::default() };
    let printed = autoconnect::freeform::thicken::solidify_measured(&s, &cup, &opts).unwrap();
    let st = &printed.stats;
    eprintln!("sphere cup: {} grid triangles -> {} printed, deviation {:.4} mm", st.fine_triangles, st.triangles, st.decimation_deviation_mm);
    assert!(st.decimated && !fine.stats.decimated);
    assert!(st.triangles * 3 < st.fine_triangles, "{st:?}");
    assert_eq!(st.triangles, printed.mesh.triangles.len());
    assert!(st.decimation_deviation_mm > 0.0 && st.decimation_deviation_mm <= 0.05, "{st:?}");
    printable(&printed.mesh);
    assert_eq!(check::inspect(&printed.mesh).components, 1, "one solid per printed part");
    // Same body: volume within 1% of the grid-resolution solid (0.05 mm of a 3 mm wall is 1.7%).
    let (v, vf) = (printed.mesh.volume(), fine.mesh.volume());
    assert!((v / vf - 1.0).abs() < 0.01, "{v} vs {vf}");
    // The checks on the printed mesh: no overlap, half the clearance kept at every vertex and
    // face centre, and the sphere lifts out upwards but cannot move down into the cup.
    let rep = clearance_report(&s, &printed.mesh);
    assert!(rep.ok(opts.clearance_mm), "{rep:?}");
    assert!(rep.min_face_centre_gap_mm >= 0.5 * opts.clearance_mm);
    let up = Vector3::z();
    assert!(slides_out(&s, &printed.mesh, &up, escape_distance(&s, &printed.mesh, &up)));
    assert!(!slides_out(&s, &printed.mesh, &-up, 5.0));
}

#[test]
fn a_free_form_assembly_renders_in_openscad_as_in_the_embedded_engine() {
    // A small ellipsoid (40 x 30 x 24 mm) lifted out upwards, held by a free-form shell on a
    // suction cup: the assembly with its print-resolution shell_held.scad, in both engines.
    use autoconnect::pipeline::{self, ConnectOptions};
    use autoconnect::render::{self, Engine};
    let d = tempfile::tempdir().unwrap();
    let egg = Solid::sphere(1.0, 64).unwrap().to_mesh().transformed(&Matrix4::new_nonuniform_scaling(&Vector3::new(20.0, 15.0, 12.0)));
    let mesh_path = d.path().join("egg.stl");
    io::save(&egg, &mesh_path, false).unwrap();
    let job = format!(
        r#"units = "mm"
safety_factor = 3.0
[output]
candidates = 1
generated = 4
seed = 5
[[object]]
name = "egg"
role = "held"
mesh = "{}"
mass_kg = 0.05
holder = "free_form"
free_directions = [[0, 0, 1]]
[[object]]
name = "tile"
role = "base"
shape = {{ type = "plane", point = [0, 45, 0], normal = [0, -1, 0] }}
"#,
        mesh_path.display()
    );
    let job_path = d.path().join("job.toml");
    std::fs::write(&job_path, job).unwrap();
    let job = autoconnect::job::load_job(&job_path).unwrap();
    let out = d.path().join("out");
    let opts = ConnectOptions { out_dir: out.clone(), force: false, engine: Some(Engine::Embedded), previews: false, progress: false, only_valid: false, slice: false };
    pipeline::connect(&job, &opts).unwrap_or_else(|e| panic!("{}", autoconnect::error::chain(&e)));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let c = &report["candidates"][0];
    let shell = c["holders"].as_array().unwrap().iter().find(|h| h["type"] == "free_form").expect("a free-form shell");
    let st = &shell["solid"];
    assert_eq!(st["decimated"], true, "{st}");
    assert!(st["triangles"].as_u64().unwrap() <= 60_000 && st["decimation_deviation_mm"].as_f64().unwrap() <= 0.05, "{st}");
    if !common::openscad_available() {
        return;
    }
    let assembly = out.join(c["files"]["assembly"].as_str().unwrap());
    // The OpenSCAD engine fails on any WARNING or ERROR on its stderr.
    let theirs = render::render_file(&assembly, &[], Engine::OpenScad).unwrap_or_else(|e| panic!("{e}"));
    let ours = io::load(&out.join(c["files"]["stl"].as_str().unwrap())).unwrap();
    printable(&theirs);
    let (vt, vo) = (theirs.volume(), ours.volume());
    assert!((vt / vo - 1.0).abs() < 0.005, "OpenSCAD {vt:.1} vs embedded {vo:.1} mm^3");
    let (a, b) = (theirs.bbox(), ours.bbox());
    let gap = (a.min - b.min).abs().max().max((a.max - b.max).abs().max());
    assert!(gap < 0.05, "bounding boxes differ by {gap:.4} mm");
}

