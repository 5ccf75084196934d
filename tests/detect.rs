//! Integration tests: standard shapes found on meshes (`src/detect/`), on the real meshes in
//! ../shared/meshes (the IndustReal peg, the potted-meat can scan, the bunny) and on procedural
//! meshes with known answers under Gaussian noise; the `detect` command, `shape = "detect"` in
//! jobs, and a job with two meshes and no shapes that gets mechanical holders end to end.

use crate::common;
use autoconnect::detect::area::AttachmentArea;
use autoconnect::detect::{detect_shapes, DetectOptions, DetectedShape, Detection, Extent};
use autoconnect::holders::HolderKind;
use autoconnect::mesh::{io, Mesh};
use autoconnect::scene::Shape;
use nalgebra::{Matrix4, Point3, Vector3};
use rand::{Rng, SeedableRng};
use std::path::Path;
use std::process::Command;

// ---------------------------------------------------------------------------------------------
// Procedural meshes with known answers.

/// A (nu x nv)-cell grid of `f(u, v)` (u, v in [0, 1]), two triangles per cell, oriented so that
/// `df/du x df/dv` is the outside.
fn grid(nu: usize, nv: usize, f: impl Fn(f64, f64) -> Point3<f64>) -> Mesh {
    let mut m = Mesh::default();
    for j in 0..=nv {
        for i in 0..=nu {
            m.vertices.push(f(i as f64 / nu as f64, j as f64 / nv as f64));
        }
    }
    let id = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    for j in 0..nv {
        for i in 0..nu {
            m.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            m.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    m
}

/// Patches welded into one mesh (seams and collapsed poles merged).
fn welded(parts: Vec<Mesh>) -> Mesh {
    let mut m = Mesh::default();
    for p in &parts {
        m.append(p);
    }
    let size = m.bbox().size().norm();
    m.weld(1e-7 * size)
}

/// A frame (e1, e2, axis) around `axis`.
fn frame(axis: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let a = axis.normalize();
    let (u, v) = autoconnect::geom::perpendicular_pair(&a);
    (u, v, a)
}

/// A closed tube (diameter `d`, length `l`) centred on `c` along `axis`, edges about `h` mm.
fn tube(c: Point3<f64>, axis: Vector3<f64>, d: f64, l: f64, h: f64) -> Mesh {
    let (e1, e2, a) = frame(&axis);
    let r = d / 2.0;
    let nu = ((std::f64::consts::PI * d / h).ceil() as usize).max(8);
    let nv = ((l / h).ceil() as usize).max(1);
    let nr = ((r / h).ceil() as usize).max(1);
    let ring = move |u: f64| e1 * (std::f64::consts::TAU * u).cos() + e2 * (std::f64::consts::TAU * u).sin();
    let side = grid(nu, nv, |u, v| c + ring(u) * r + a * ((v - 0.5) * l));
    let bottom = grid(nu, nr, |u, v| c - a * (l / 2.0) + ring(u) * (v * r));
    let mut top = grid(nu, nr, |u, v| c + a * (l / 2.0) + ring(u) * (v * r));
    top.flip();
    welded(vec![side, bottom, top])
}

/// Half of a tube's side (`d`, `l`, 180 degrees), open: a partial scan.
fn half_tube(c: Point3<f64>, axis: Vector3<f64>, d: f64, l: f64, h: f64) -> Mesh {
    let (e1, e2, a) = frame(&axis);
    let nu = ((std::f64::consts::PI * d / 2.0 / h).ceil() as usize).max(4);
    let nv = ((l / h).ceil() as usize).max(1);
    grid(nu, nv, |u, v| {
        let phi = std::f64::consts::PI * u;
        c + (e1 * phi.cos() + e2 * phi.sin()) * (d / 2.0) + a * ((v - 0.5) * l)
    })
}

/// A closed box of `size` (x, y, z) centred on the origin, edges about `h` mm, then `pose`d.
fn cuboid(size: [f64; 3], h: f64, pose: &Matrix4<f64>) -> Mesh {
    Mesh::gridded_box(size, h).transformed(pose)
}

/// A UV sphere of diameter `d`, edges about `h` mm.
fn sphere(d: f64, h: f64) -> Mesh {
    let r = d / 2.0;
    let nu = (std::f64::consts::PI * d / h).ceil() as usize;
    let nv = (std::f64::consts::PI * r / h).ceil() as usize;
    let mut m = welded(vec![grid(nu, nv, |u, v| {
        let (phi, theta) = (std::f64::consts::TAU * u, std::f64::consts::PI * v);
        Point3::new(r * theta.sin() * phi.cos(), r * theta.sin() * phi.sin(), -r * theta.cos())
    })]);
    if m.volume() < 0.0 {
        m.flip();
    }
    m
}

/// Every vertex moved along its normal by Gaussian noise of standard deviation `sigma` mm
/// (Box-Muller on a seeded ChaCha8 stream).
fn noisy(m: &Mesh, sigma: f64, seed: u64) -> Mesh {
    let mut n = vec![Vector3::zeros(); m.vertices.len()];
    for t in 0..m.triangles.len() {
        let s = m.scaled_normal(t);
        for &i in &m.triangles[t] {
            n[i as usize] += s;
        }
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = m.clone();
    for (p, n) in out.vertices.iter_mut().zip(&n) {
        let (a, b): (f64, f64) = (rng.gen_range(1e-12..1.0), rng.gen_range(0.0..1.0));
        let g = (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos();
        *p += n.try_normalize(1e-12).unwrap_or_else(Vector3::zeros) * (g * sigma);
    }
    out
}

fn tilted() -> Matrix4<f64> {
    Matrix4::new_translation(&Vector3::new(12.0, -7.0, 30.0)) * Matrix4::from_scaled_axis(Vector3::new(0.3, -0.2, 0.45))
}

// ---------------------------------------------------------------------------------------------
// Helpers.

fn detect(m: &Mesh) -> Detection {
    detect_shapes(m, &DetectOptions::default()).unwrap_or_else(|e| panic!("detection failed: {e}"))
}

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    (a.normalize().dot(&b.normalize())).abs().min(1.0).acos().to_degrees()
}

fn cylinders(det: &Detection) -> Vec<(&DetectedShape, Point3<f64>, Vector3<f64>, f64)> {
    det.shapes
        .iter()
        .filter_map(|d| match &d.shape {
            Shape::Cylinder { point, axis, diameter } => Some((d, *point, *axis, *diameter)),
            _ => None,
        })
        .collect()
}

fn planes(det: &Detection) -> Vec<(&DetectedShape, Point3<f64>, Vector3<f64>)> {
    det.shapes
        .iter()
        .filter_map(|d| match &d.shape {
            Shape::Plane { point, normal } => Some((d, *point, *normal)),
            _ => None,
        })
        .collect()
}

fn summary(det: &Detection) -> String {
    det.shapes.iter().map(autoconnect::detect::describe::label).collect::<Vec<_>>().join("; ")
}

fn load_mm(rel: &str, scale: f64) -> Mesh {
    let m = io::load(&common::shared_mesh(rel)).unwrap();
    m.transformed(&Matrix4::new_scaling(scale))
}

fn autoconnect() -> Command {
    Command::new(env!("CARGO_BIN_EXE_autoconnect"))
}

fn length_of(d: &DetectedShape) -> f64 {
    match d.extent {
        Extent::Axial { length_mm, .. } => length_mm,
        _ => 0.0,
    }
}

// ---------------------------------------------------------------------------------------------
// Real meshes.

#[test]
fn the_industreal_peg_is_a_12_mm_cylinder_along_the_files_z() {
    let det = detect(&load_mm("public/peg.obj", 1000.0));
    let cyl = cylinders(&det);
    let (d, _, axis, diameter) = cyl.iter().max_by(|a, b| a.0.area_mm2.total_cmp(&b.0.area_mm2)).expect("no cylinder on the peg");
    assert!((diameter - 12.0).abs() / 12.0 < 0.02, "diameter {diameter:.3} mm ({})", summary(&det));
    assert!(angle_deg(axis, &Vector3::z()) < 1.0, "axis {axis:?} is {:.2} deg off z", angle_deg(axis, &Vector3::z()));
    // The whole 50 mm shank is cylindrical and free for a clamp.
    assert!(length_of(d) > 45.0, "{}", summary(&det));
    assert!(d.fit_fraction > 0.9 && d.residual_rms_mm < 0.05, "{d:?}");
}

/// The extent of `m` along `dir` over the vertices whose coordinate along `axis` (from `c`)
/// lies within `half` of it.
fn slab_extent(m: &Mesh, c: &Point3<f64>, axis: &Vector3<f64>, half: f64, dir: &Vector3<f64>) -> f64 {
    let vals: Vec<f64> = m.vertices.iter().filter(|p| (*p - c).dot(axis).abs() <= half).map(|p| (p - c).dot(dir)).collect();
    vals.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - vals.iter().cloned().fold(f64::INFINITY, f64::min)
}

#[test]
fn the_potted_meat_can_gives_its_flat_faces_as_planes_and_its_body_as_a_rect_prism() {
    let can = load_mm("public/meatcan.obj", 10.0);
    let det = detect(&can);
    // The body: a bar standing up (the file's z), whose cross-section is the can's own outline
    // where the clamp grips it (the middle half of its height; the file's bounding box is 5
    // degrees turned and includes the lid's seam).
    let body = det
        .shapes
        .iter()
        .find_map(|d| match &d.shape {
            Shape::RectPrism { point, axis, width_dir, width, height } if angle_deg(axis, &Vector3::z()) < 5.0 => {
                Some((d, *point, *axis, *width_dir, *width, *height))
            }
            _ => None,
        })
        .unwrap_or_else(|| panic!("no upright rect prism: {}", summary(&det)));
    let (d, point, axis, wdir, width, height) = body;
    let half = length_of(d) / 4.0;
    let hdir = axis.cross(&wdir);
    let (ew, eh) = (slab_extent(&can, &point, &axis, half, &wdir), slab_extent(&can, &point, &axis, half, &hdir));
    assert!((width - ew).abs() / ew < 0.03, "width {width:.2} vs the can's {ew:.2} mm");
    assert!((height - eh).abs() / eh < 0.03, "height {height:.2} vs the can's {eh:.2} mm");
    // The YCB object set gives the can as 50 x 97 x 82 mm.
    let (small, large) = (width.min(height), width.max(height));
    assert!((small - 50.0).abs() < 2.0 && (large - 97.0).abs() < 3.0, "{small:.1} x {large:.1}");
    // Its flat faces are planes: the four sides of the body and the top and the bottom.
    let ps = planes(&det);
    for want in [wdir, -wdir, hdir, -hdir, Vector3::z(), -Vector3::z()] {
        assert!(ps.iter().any(|(_, _, n)| n.dot(&want) > 5f64.to_radians().cos()), "no plane facing {want:?}: {}", summary(&det));
    }
    assert_eq!(d.faces.len(), 4);
    assert!(cylinders(&det).is_empty(), "the can has no cylinder a clamp could wrap: {}", summary(&det));
}

#[test]
fn a_sphere_and_the_bunny_give_no_cylinder() {
    for (name, m) in [("sphere", sphere(50.0, 1.5)), ("bunny", load_mm("public/bunny.obj", 78.0))] {
        let det = detect(&m);
        assert!(cylinders(&det).is_empty(), "{name}: {}", summary(&det));
        // What came close is reported with its reason.
        let near: Vec<&str> = det.rejected.iter().map(|r| r.reason.as_str()).collect();
        assert!(!near.is_empty() && det.rejected.iter().all(|r| !r.reason.is_empty()), "{name}: {near:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Procedural meshes under noise.

#[test]
fn a_tube_is_found_at_its_diameter_and_axis_under_noise() {
    let axis = Vector3::new(0.3, -0.2, 1.0).normalize();
    let clean = tube(Point3::new(5.0, 3.0, -2.0), axis, 30.0, 100.0, 1.5);
    for sigma in [0.1, 0.3, 0.5] {
        let det = detect(&noisy(&clean, sigma, 7));
        let cyl = cylinders(&det);
        assert_eq!(cyl.len(), 1, "sigma {sigma}: {}", summary(&det));
        let (d, point, a, dia) = cyl[0];
        assert!((dia - 30.0).abs() < 0.15, "sigma {sigma}: diameter {dia:.3}");
        assert!(angle_deg(&a, &axis) < 0.5, "sigma {sigma}: axis off by {:.2} deg", angle_deg(&a, &axis));
        let off = point - Point3::new(5.0, 3.0, -2.0);
        assert!((off - axis * off.dot(&axis)).norm() < 0.2, "sigma {sigma}: axis misplaced by {off:?}");
        assert!((90.0..=100.5).contains(&length_of(d)), "sigma {sigma}: length {:.1}", length_of(d));
        // Both caps are planes facing along the axis within 1 degree (each plane is refitted on
        // its interior, away from the rim whose smoothed normals are blurred: before that, 0.3-0.5
        // mm noise tilted a cap by up to 1.24 degrees).
        let within = 1.0;
        let caps = planes(&det).iter().filter(|p| angle_deg(&p.2, &axis) < within).count();
        let angles: Vec<String> = planes(&det).iter().map(|p| format!("{:.2}", angle_deg(&p.2, &axis))).collect();
        assert_eq!(caps, 2, "sigma {sigma}: {} (cap normals off the axis by {angles:?} deg)", summary(&det));
    }
}

#[test]
fn a_half_cylinder_scan_is_a_cylinder_covering_half_its_circumference() {
    let axis = Vector3::new(1.0, 0.2, 0.1).normalize();
    let det = detect(&noisy(&half_tube(Point3::new(0.0, 0.0, 0.0), axis, 40.0, 80.0, 1.5), 0.2, 3));
    let cyl = cylinders(&det);
    assert_eq!(cyl.len(), 1, "{}", summary(&det));
    let (d, _, a, dia) = cyl[0];
    assert!((dia - 40.0).abs() < 0.2, "diameter {dia:.3}");
    assert!(angle_deg(&a, &axis) < 0.5);
    let Extent::Axial { arc_deg: Some(arc), .. } = d.extent else { panic!() };
    assert!((160.0..=200.0).contains(&arc), "arc {arc}");
}

#[test]
fn a_board_with_an_edge_gives_its_thickness_and_directions_under_noise() {
    let pose = tilted();
    let (ex, ey, ez) = (pose.transform_vector(&Vector3::x()), pose.transform_vector(&Vector3::y()), pose.transform_vector(&Vector3::z()));
    let clean = cuboid([300.0, 150.0, 18.0], 3.0, &pose);
    for sigma in [0.1, 0.3, 0.5] {
        let det = detect(&noisy(&clean, sigma, 11));
        let edges: Vec<_> = det
            .shapes
            .iter()
            .filter_map(|d| match &d.shape {
                Shape::BoxEdge { edge, outward, up, thickness, .. } => Some((d, *edge, *outward, *up, *thickness)),
                _ => None,
            })
            .collect();
        // The long front and back edges (and the two short ones, 300 mm deep), at every noise
        // level: at 0.5 mm a long side face (17 mm wide) was fitted 5.8 degrees off before planes
        // were refitted robustly on their interior, beyond the 5 degrees the faces of an edge may
        // disagree, and its edge was missed.
        let long: Vec<_> = edges.iter().filter(|e| angle_deg(&e.1, &ex) < 1.0).collect();
        let axes = [ex, ey, ez];
        let tilts: Vec<String> = planes(&det)
            .iter()
            .map(|(d, _, n)| format!("{} {:.2} deg", d.id, axes.iter().map(|a| angle_deg(n, a)).fold(f64::INFINITY, f64::min)))
            .collect();
        assert_eq!(long.len(), 2, "sigma {sigma}: {}; plane tilts from the board's faces: {}", summary(&det), tilts.join(", "));
        for (d, _, outward, up, t) in long {
            assert!((t - 18.0).abs() < 0.2, "sigma {sigma}: thickness {t:.3}");
            assert!(angle_deg(up, &ez) < 1.0 && angle_deg(outward, &ey) < 1.0, "sigma {sigma}: up {up:?} outward {outward:?}");
            let Extent::Axial { depth_mm: Some(depth), length_mm, .. } = d.extent else { panic!() };
            assert!((depth - 150.0).abs() < 5.0, "sigma {sigma}: depth {depth:.1}");
            assert!(length_mm > 280.0, "sigma {sigma}: length {length_mm:.1}");
        }
        assert!(edges.iter().filter(|e| angle_deg(&e.1, &ey) < 1.0).count() == 2, "sigma {sigma}: {}", summary(&det));
    }
}

#[test]
fn a_box_gives_three_prisms_and_six_planes() {
    let pose = tilted();
    let det = detect(&noisy(&cuboid([80.0, 50.0, 30.0], 2.0, &pose), 0.3, 5));
    assert_eq!(planes(&det).len(), 6, "{}", summary(&det));
    let mut prisms: Vec<(f64, f64, f64)> = det
        .shapes
        .iter()
        .filter_map(|d| match &d.shape {
            Shape::RectPrism { width, height, .. } => Some((length_of(d), width.min(*height), width.max(*height))),
            _ => None,
        })
        .collect();
    prisms.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(prisms.len(), 3, "{}", summary(&det));
    for ((l, a, b), (wl, wa, wb)) in prisms.iter().zip([(30.0, 50.0, 80.0), (50.0, 30.0, 80.0), (80.0, 30.0, 50.0)]) {
        assert!((a - wa).abs() < 0.3 && (b - wb).abs() < 0.3, "{a:.2} x {b:.2} vs {wa} x {wb}");
        assert!(*l > wl - 6.0 && *l <= wl + 0.5, "length {l:.1} vs {wl}");
    }
}

#[test]
fn detection_is_deterministic_for_a_seed() {
    let m = noisy(&tube(Point3::origin(), Vector3::z(), 25.0, 60.0, 2.0), 0.3, 1);
    let a = detect_shapes(&m, &DetectOptions { seed: 9, ..Default::default() }).unwrap();
    let b = detect_shapes(&m, &DetectOptions { seed: 9, ..Default::default() }).unwrap();
    let lines = |d: &Detection| d.shapes.iter().map(|s| autoconnect::detect::describe::toml_line(&s.shape)).collect::<Vec<_>>();
    assert_eq!(lines(&a), lines(&b));
}

// ---------------------------------------------------------------------------------------------
// What holders can use of an area.

#[test]
fn holder_lengths_match_the_modules() {
    // Each module rendered by the embedded engine: its extent along the area (the pipe / bar
    // axis z, the board edge x, the cup's diameter in xy) equals the length the area rules use.
    let dir = tempfile::tempdir().unwrap();
    autoconnect::pipeline::write_library(dir.path()).unwrap();
    for kind in HolderKind::ALL {
        let spec = autoconnect::holders::table::spec(kind);
        for pick in [0.0, 1.0] {
            let fit: Vec<(String, f64)> = spec.fit.iter().map(|f| (f.name.clone(), (f.min + f.max) / 2.0)).collect();
            let params: Vec<(String, f64)> = spec.params.iter().map(|p| (p.name.clone(), p.min + pick * (p.max - p.min))).collect();
            let args: Vec<String> = fit.iter().chain(&params).map(|(n, v)| format!("{n} = {v}")).collect();
            let src = format!("use <holders/{0}.scad>\n{0}({1});\n", kind.name(), args.join(", "));
            let ev = autoconnect::render::lang::evaluate_source(&src, &dir.path().join("probe.scad"), &[]).unwrap();
            let mesh = autoconnect::render::geometry::build(&ev.csg).unwrap();
            let size = mesh.bbox().size();
            let design = autoconnect::holders::optimize::HolderDesign {
                kind,
                fit: fit.clone(),
                params: params.clone(),
                volume_mm3: 0.0,
                grip_force_n: 0.0,
                required_force_n: 0.0,
                grip_torque_nm: 0.0,
                required_torque_nm: 0.0,
                lever_arm_mm: 0.0,
                clamped: false,
                warnings: vec![],
                evaluations: 0,
            };
            let rule = autoconnect::detect::area::holder_length(&design);
            let measured = match kind {
                HolderKind::ToggleClamp => size.x,
                HolderKind::SuctionCup => size.x.max(size.y),
                _ => size.z,
            };
            assert!((measured - rule).abs() < 0.05, "{}: rendered {measured:.3} mm along its area, the rule says {rule:.3}", kind.name());
        }
    }
}

#[test]
fn a_short_tube_caps_the_clamp_width_and_refuses_holders_longer_than_it() {
    let det = detect(&tube(Point3::origin(), Vector3::z(), 25.0, 16.0, 1.0));
    let (d, ..) = cylinders(&det).into_iter().next().expect("a cylinder");
    let area = AttachmentArea::detected(d).expect("usable");
    let toward = Point3::new(100.0, 0.0, 40.0);
    let plan = area.plan(HolderKind::CamPipeClamp, &toward).unwrap();
    let cap = plan.caps.iter().find(|c| c.0 == "width").expect("width capped").1;
    let Extent::Axial { usable_mm: Some([lo, hi]), .. } = d.extent else { panic!() };
    assert!(cap <= hi - lo + 1e-9 && cap > 10.0, "cap {cap} for {:.1} mm", hi - lo);
    // The aim stays on the tube although the other object is far above its end.
    assert!((plan.aim.z - d.shape.point().z).abs() <= (hi - lo) / 2.0);
    let short = detect(&tube(Point3::origin(), Vector3::z(), 25.0, 11.0, 1.0));
    let area = AttachmentArea::detected(cylinders(&short)[0].0).unwrap();
    let e = area.plan(HolderKind::StrapPipeClamp, &toward).unwrap_err().to_string();
    assert!(e.contains("less than the shortest strap_pipe_clamp (14.0 mm)"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// The command, the job contract, the pipeline.

fn write_mesh(dir: &Path, name: &str, m: &Mesh) -> std::path::PathBuf {
    let p = dir.join(name);
    io::save(m, &p, true).unwrap();
    p
}

#[test]
fn the_detect_command_prints_lines_a_job_accepts() {
    let peg = common::shared_mesh("public/peg.obj");
    let o = autoconnect().args(["detect", peg.to_str().unwrap(), "--units", "m"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let line = text.lines().find(|l| l.starts_with("shape = { type = \"cylinder\"")).unwrap_or_else(|| panic!("{text}"));
    // Pasted into a job next to the mesh it labels the same cylinder.
    let job = format!(
        "units = \"mm\"\n[[object]]\nname = \"peg\"\nrole = \"held\"\nmass_kg = 0.1\nmesh = \"{}\"\nmesh_units = \"m\"\n{line}\n[[object]]\nname = \"wall\"\nrole = \"base\"\nshape = {{ type = \"plane\", point = [0, 200, 0], normal = [0, -1, 0] }}\n",
        peg.display()
    );
    let job = autoconnect::job::parse_job(&job, None).unwrap();
    let scene = autoconnect::scene::build_scene(&job).unwrap();
    let Some(Shape::Cylinder { diameter, axis, .. }) = &scene.held.shape else { panic!("{:?}", scene.held.shape) };
    assert!((diameter - 12.0).abs() < 0.24 && angle_deg(axis, &Vector3::z()) < 1.0);
    // JSON: the same shapes, with units.
    let o = autoconnect().args(["detect", peg.to_str().unwrap(), "--units", "m", "--json"]).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["schema"], "autoconnect-detect/1");
    assert_eq!(v["units"]["length"], "mm");
    assert_eq!(v["shapes"][0]["type"], "cylinder");
    assert!(v["shapes"][0]["holders"].as_array().unwrap().iter().any(|h| h == "snap_pipe_clamp"));
}

#[test]
fn no_shape_and_too_much_noise_get_clear_messages() {
    let d = tempfile::tempdir().unwrap();
    // A sphere: nothing found; the message names what came closest and why it was refused.
    let ball = write_mesh(d.path(), "ball.stl", &sphere(50.0, 1.5));
    let o = autoconnect().args(["detect", ball.to_str().unwrap()]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("ball.stl") && err.contains("no standard shape found") && err.contains("closest was a cylinder"), "{err}");
    assert!(err.contains("refused:"), "{err}");
    // A scan far rougher than the automatic tolerance allows: which tolerance to raise, to what.
    let rough = write_mesh(d.path(), "rough.stl", &noisy(&tube(Point3::origin(), Vector3::z(), 30.0, 100.0, 1.5), 2.0, 2));
    let o = autoconnect().args(["detect", rough.to_str().unwrap()]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("too noisy") && err.contains("--tolerance") && err.contains("tolerance_mm"), "{err}");
    // With that tolerance the tube is found.
    let needed: f64 = err.split("--tolerance ").nth(1).unwrap().split(|c: char| !(c.is_ascii_digit() || c == '.')).next().unwrap().parse().unwrap();
    let o = autoconnect().args(["detect", rough.to_str().unwrap(), "--tolerance", &format!("{needed}")]).output().unwrap();
    assert!(o.status.success() && String::from_utf8_lossy(&o.stdout).contains("type = \"cylinder\""), "{}", String::from_utf8_lossy(&o.stderr));
    // A tolerance given below the noise: the message says to raise it.
    let noisy_tube = write_mesh(d.path(), "noisy.stl", &noisy(&tube(Point3::origin(), Vector3::z(), 30.0, 100.0, 1.5), 0.5, 2));
    let o = autoconnect().args(["detect", noisy_tube.to_str().unwrap(), "--tolerance", "0.1"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("raise") && err.contains("tolerance"), "{err}");
}

fn job_text(held_mesh: &Path, held_extra: &str) -> String {
    format!(
        "units = \"mm\"\n[output]\ncandidates = 3\n[[object]]\nname = \"thing\"\nrole = \"held\"\nmass_kg = 0.2\nmesh = \"{}\"\n{held_extra}\n[[object]]\nname = \"wall\"\nrole = \"base\"\nshape = {{ type = \"plane\", point = [0, 0, -200], normal = [0, 0, 1] }}\n",
        held_mesh.display()
    )
}

#[test]
fn shape_detect_in_a_job_is_parsed_validated_and_explained() {
    let d = tempfile::tempdir().unwrap();
    let ball = write_mesh(d.path(), "ball.stl", &sphere(50.0, 2.0));
    let parse = |extra: &str| autoconnect::job::parse_job(&job_text(&ball, extra), Some(&d.path().join("job.toml")));
    assert!(parse("shape = \"detect\"").is_ok());
    assert!(parse("shape = { type = \"detect\", tolerance_mm = 0.3, angle_deg = 15 }").is_ok());
    for (extra, needle) in [
        ("shape = \"detected\"", "shape = \"detect\""),
        ("shape = { type = \"detect\", tolerance = 0.3 }", "tolerance"),
        ("shape = { type = \"detect\", tolerance_mm = -1 }", "tolerance_mm"),
        ("shape = \"detect\"\nholder = \"free_form\"", "free_form"),
        ("mesh_scale = 0", "mesh_scale"),
    ] {
        let e = parse(extra).unwrap_err().to_string();
        assert!(e.contains("job.toml") && e.contains(needle), "{extra}: {e}");
    }
    // Explicit detection on a ball finds nothing a holder fits: an error with the closest shape.
    let job = parse("shape = \"detect\"").unwrap();
    let e = autoconnect::scene::build_scene(&job).unwrap_err().to_string();
    assert!(e.contains("'thing'") && e.contains("shape = \"detect\"") && e.contains("closest"), "{e}");
    // Implicit (holder = "auto", a mesh, no shape): the ball falls back to a free-form shell.
    let job = parse("").unwrap();
    let scene = autoconnect::scene::build_scene(&job).unwrap();
    assert!(scene.held.is_free_form() && scene.held.areas.is_empty());
    assert!(scene.warnings.iter().any(|w| w.contains("'thing'") && w.contains("free-form shell")), "{:?}", scene.warnings);
    // A tube gets its cylinder as attachment area instead.
    let pipe = write_mesh(d.path(), "pipe.stl", &tube(Point3::new(0.0, 0.0, 0.0), Vector3::x(), 30.0, 120.0, 2.0));
    let job = autoconnect::job::parse_job(&job_text(&pipe, ""), None).unwrap();
    let scene = autoconnect::scene::build_scene(&job).unwrap();
    assert!(!scene.held.is_free_form());
    assert!(matches!(scene.held.areas[0].shape, Shape::Cylinder { .. }), "{:?}", scene.held.areas);
}

#[test]
fn two_meshes_without_shapes_get_mechanical_holders_end_to_end() {
    // The IndustReal peg scaled up to a 22 mm handlebar (x1.833) lying along x, the potted-meat
    // can hanging beside it: no shape typed on either.
    let d = tempfile::tempdir().unwrap();
    let job_path = d.path().join("job.toml");
    let text = format!(
        r#"units = "mm"
safety_factor = 3.0
[output]
candidates = 4
seed = 3
[[object]]
name = "can"
role = "held"
mesh = "{}"
mesh_units = "cm"
translate = [0, -75, -20]
mass_kg = 0.34
[[object]]
name = "bar"
role = "base"
mesh = "{}"
mesh_units = "m"
mesh_scale = 1.833
rotate_deg = [0, 90, 0]
translate = [-51, 0, 0]
"#,
        common::shared_mesh("public/meatcan.obj").display(),
        common::shared_mesh("public/peg.obj").display()
    );
    std::fs::write(&job_path, &text).unwrap();
    let job = autoconnect::job::load_job(&job_path).unwrap();
    let out = d.path().join("out");
    let opts = autoconnect::pipeline::ConnectOptions {
        out_dir: out.clone(),
        force: false,
        engine: Some(autoconnect::render::Engine::Embedded),
        previews: false,
        progress: false,
        only_valid: false,
        slice: false,
    };
    autoconnect::pipeline::connect(&job, &opts).unwrap_or_else(|e| panic!("{e}"));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let objects = report["objects"].as_array().unwrap();
    for o in objects {
        assert_eq!(o["kind"], "structured", "{o}");
        assert!(!o["detected_shapes"].as_array().unwrap().is_empty(), "{o}");
    }
    let bar = objects.iter().find(|o| o["name"] == "bar").unwrap();
    let d1 = &bar["detected_shapes"][0];
    assert_eq!(d1["type"], "cylinder");
    assert!((d1["shape"]["diameter"].as_f64().unwrap() - 22.0).abs() < 0.44, "{d1}");
    let cands = report["candidates"].as_array().unwrap();
    assert!(!cands.is_empty());
    for c in cands {
        assert_eq!(c["mesh_check"]["watertight"], true, "{}", c["id"]);
        // One solid for the connector plus one per lever the holder library prints separately
        // (a cam or toggle clamp's lever is its own body by design; a part split off for another
        // material, the TPU cup, is cut from the connector's one body and adds none).
        let parts = c["print"]["parts"].as_array().unwrap_or_else(|| panic!("{}: no print parts", c["id"]));
        assert!(parts.iter().any(|p| p["name"] == "connector"), "{}: {parts:?}", c["id"]);
        let levers = parts.iter().filter(|p| p["name"].as_str().is_some_and(|n| n.ends_with("_lever"))).count() as u64;
        assert_eq!(c["mesh_check"]["components"].as_u64().unwrap(), 1 + levers, "{}: {parts:?}", c["id"]);
        for h in c["holders"].as_array().unwrap() {
            assert!(h.get("grip_force_n").is_some(), "mechanical holders only: {h}");
            assert!(h["grip_force_n"].as_f64().unwrap() >= h["required_force_n"].as_f64().unwrap());
            let o = objects.iter().find(|o| o["name"] == h["object"]).unwrap();
            let area = o["detected_shapes"].as_array().unwrap().iter().find(|s| s["id"] == h["area"]).unwrap_or_else(|| panic!("{h}: no area {}", h["area"]));
            assert!(area["holders"].as_array().unwrap().iter().any(|k| *k == h["type"]), "{h} on {area}");
            // The holder fits its area.
            let p = &h["params"];
            if let Some(u) = area["usable_mm"].as_array() {
                let room = u[1].as_f64().unwrap() - u[0].as_f64().unwrap();
                let len = match h["type"].as_str().unwrap() {
                    "strap_pipe_clamp" => p["strap_w"].as_f64().unwrap() + 6.0,
                    _ => p["width"].as_f64().unwrap(),
                };
                assert!(len <= room + 1e-6, "{h}: {len:.1} mm on {room:.1} mm");
            }
            if let Some(disc) = area["usable_diameter_mm"].as_f64() {
                assert!(p["cup_d"].as_f64().unwrap() <= disc + 1e-6, "{h}: cup on a {disc:.1} mm disc");
            }
        }
    }
    // A warning that names a candidate and a moved holder names the candidate as ranked: that
    // candidate has that holder on that object (warnings were once labelled before ranking).
    for w in report["warnings"].as_array().unwrap().iter().filter_map(|w| w.as_str()) {
        let Some((id, rest)) = w.split_once(": ") else { continue };
        let Some(moved) = rest.split("; the ").nth(1).and_then(|m| m.split(" was moved").next()) else { continue };
        let Some((holder, object)) = moved.split_once(" on '") else { continue };
        let object = object.trim_end_matches('\'');
        let c = cands.iter().find(|c| c["id"] == id).unwrap_or_else(|| panic!("{w}: no candidate {id}"));
        assert!(
            c["holders"].as_array().unwrap().iter().any(|h| h["type"] == holder && h["object"] == object),
            "{w}: {id} has no {holder} on '{object}'"
        );
    }
    // The placement preview draws the detected shapes, labelled.
    let scene = autoconnect::scene::build_scene(&job).unwrap();
    let pic = autoconnect::pictures::job_scene(&scene);
    let labels: Vec<String> = pic
        .items
        .iter()
        .filter_map(|i| match i {
            autoconnect::preview::Item::Mesh { label: Some(l), .. } => Some(l.clone()),
            _ => None,
        })
        .collect();
    // The bar's label names its diameter (22 mm within 2%).
    let bar_dia = labels.iter().find_map(|l| l.strip_prefix("d1 cylinder D")?.split_whitespace().next()?.parse::<f64>().ok());
    assert!(bar_dia.is_some_and(|x| (x - 22.0).abs() <= 0.44), "{labels:?}");
    assert!(labels.iter().any(|l| l.contains("rect_prism")), "{labels:?}");
    let png = d.path().join("scene.png");
    let st = autoconnect().args(["preview", job_path.to_str().unwrap(), "--out", png.to_str().unwrap()]).status().unwrap();
    assert!(st.success() && png.is_file());
}
