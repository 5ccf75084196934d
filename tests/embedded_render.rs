//! Integration tests: embedded_render.
//!
//! Conformance of the embedded geometry backend with OpenSCAD 2021.01: every case is built
//! twice from the same description, as a `Csg` tree (embedded, manifold3d) and as .scad text
//! (the openscad binary); volumes must agree within 0.5 % and bounding boxes within 0.05 mm.
//! Also the OpenSCAD engine's own behaviour (warnings fail, timeouts kill, echo lines).

use crate::common;
use autoconnect::mesh::Mesh;
use autoconnect::render::csg::{Csg, Matrix};
use autoconnect::render::geometry::{build, build_detailed, GeometryError};
use autoconnect::render::openscad::{echo_lines, echo_output, openscad_version, render_with_openscad, OpenscadError};
use nalgebra::Point3;
use rayon::prelude::*;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// One shape described twice: as a geometry tree and as the equivalent OpenSCAD source.
#[derive(Clone)]
struct S {
    csg: Csg,
    scad: String,
}

fn s(csg: Csg, scad: impl Into<String>) -> S {
    S { csg, scad: scad.into() }
}

fn cube(size: [f64; 3], center: bool) -> S {
    s(Csg::Cube { size, center }, format!("cube({size:?}, center={center});"))
}

fn sphere(r: f64, n: u32) -> S {
    s(Csg::Sphere { r, fragments: n }, format!("sphere(r={r}, $fn={n});"))
}

fn cylinder(h: f64, r1: f64, r2: f64, center: bool, n: u32) -> S {
    s(
        Csg::Cylinder { h, r1, r2, center, fragments: n },
        format!("cylinder(h={h}, r1={r1}, r2={r2}, center={center}, $fn={n});"),
    )
}

fn square(size: [f64; 2], center: bool) -> S {
    s(Csg::Square { size, center }, format!("square({size:?}, center={center});"))
}

fn circle(r: f64, n: u32) -> S {
    s(Csg::Circle { r, fragments: n }, format!("circle(r={r}, $fn={n});"))
}

fn block(kids: &[S]) -> String {
    kids.iter().map(|k| k.scad.as_str()).collect::<Vec<_>>().join(" ")
}

fn op(name: &str, kids: Vec<S>, make: fn(Vec<Csg>) -> Csg) -> S {
    let scad = format!("{name}() {{ {} }}", block(&kids));
    s(make(kids.into_iter().map(|k| k.csg).collect()), scad)
}

fn union(kids: Vec<S>) -> S {
    op("union", kids, Csg::Union)
}
fn difference(kids: Vec<S>) -> S {
    op("difference", kids, Csg::Difference)
}
fn intersection(kids: Vec<S>) -> S {
    op("intersection", kids, Csg::Intersection)
}
fn hull(kids: Vec<S>) -> S {
    op("hull", kids, Csg::Hull)
}

fn multmatrix(m: Matrix, kids: Vec<S>) -> S {
    let rows: Vec<String> = m.iter().map(|r| format!("{r:?}")).collect();
    let scad = format!("multmatrix([{}]) {{ {} }}", rows.join(", "), block(&kids));
    s(Csg::Transform { matrix: m, children: kids.into_iter().map(|k| k.csg).collect() }, scad)
}

fn translate(v: [f64; 3], kids: Vec<S>) -> S {
    let mut m = identity();
    for i in 0..3 {
        m[i][3] = v[i];
    }
    multmatrix(m, kids)
}

fn identity() -> Matrix {
    let mut m = [[0.0; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    m
}

/// Rotation about z by `deg` (as OpenSCAD's rotate([0,0,deg])) combined with a scale.
fn rot_z_scale(deg: f64, sc: [f64; 3]) -> Matrix {
    let (c, sn) = (deg.to_radians().cos(), deg.to_radians().sin());
    [[c * sc[0], -sn * sc[1], 0.0, 0.0], [sn * sc[0], c * sc[1], 0.0, 0.0], [0.0, 0.0, sc[2], 0.0], [0.0, 0.0, 0.0, 1.0]]
}

fn linear_extrude(height: f64, center: bool, twist: f64, slices: u32, scale: [f64; 2], kids: Vec<S>) -> S {
    let scad = format!(
        "linear_extrude(height={height}, center={center}, twist={twist}, slices={slices}, scale={scale:?}) {{ {} }}",
        block(&kids)
    );
    s(
        Csg::LinearExtrude {
            height,
            center,
            twist_deg: twist,
            slices,
            scale,
            children: kids.into_iter().map(|k| k.csg).collect(),
        },
        scad,
    )
}

fn rotate_extrude(angle: f64, n: u32, kids: Vec<S>) -> S {
    let scad = format!("rotate_extrude(angle={angle}, $fn={n}) {{ {} }}", block(&kids));
    s(Csg::RotateExtrude { angle_deg: angle, fragments: n, children: kids.into_iter().map(|k| k.csg).collect() }, scad)
}

fn polygon(points: Vec<[f64; 2]>, paths: Option<Vec<Vec<usize>>>) -> S {
    let scad = match &paths {
        None => format!("polygon(points={points:?});"),
        Some(p) => format!("polygon(points={points:?}, paths={p:?});"),
    };
    s(Csg::Polygon { points, paths }, scad)
}

fn polyhedron(points: Vec<[f64; 3]>, faces: Vec<Vec<usize>>) -> S {
    let scad = format!("polyhedron(points={points:?}, faces={faces:?});");
    s(Csg::Polyhedron { points, faces }, scad)
}

fn resize(size: [f64; 3], auto: [bool; 3], kids: Vec<S>) -> S {
    let scad = format!("resize({size:?}, auto={auto:?}) {{ {} }}", block(&kids));
    s(Csg::Resize { size, auto, children: kids.into_iter().map(|k| k.csg).collect() }, scad)
}

/// Renders `shape` both ways and returns a description of the disagreement, if any.
fn compare(name: &str, shape: &S) -> Result<String, String> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let scad = dir.path().join(format!("{name}.scad"));
    std::fs::write(&scad, &shape.scad).map_err(|e| e.to_string())?;
    let reference = render_with_openscad(&scad, &dir.path().join(format!("{name}.stl")), &[], Duration::from_secs(120))
        .map_err(|e| format!("{name}: openscad: {e}\n  scad: {}", shape.scad))?;
    let ours = build(&shape.csg).map_err(|e| format!("{name}: embedded: {e}"))?;
    let (v_ref, v_ours) = (reference.volume(), ours.volume());
    let dv = (v_ours - v_ref).abs() / v_ref;
    let db = ours.bbox().max_corner_distance(&reference.bbox());
    let line = format!("{name}: volume {v_ours:.4} vs openscad {v_ref:.4} ({:+.4}%), bbox off by {db:.4} mm", 100.0 * (v_ours - v_ref) / v_ref);
    if dv > 0.005 || db > 0.05 {
        return Err(format!("{line}\n  scad: {}", shape.scad));
    }
    Ok(line)
}

/// Compares all cases in parallel and fails listing every disagreement.
fn conform(cases: Vec<(&str, S)>) {
    if !common::openscad_available() {
        return;
    }
    let results: Vec<Result<String, String>> = cases.par_iter().map(|(n, c)| compare(n, c)).collect();
    let mut failures = Vec::new();
    for r in results {
        match r {
            Ok(line) => eprintln!("{line}"),
            Err(e) => failures.push(e),
        }
    }
    assert!(failures.is_empty(), "{} case(s) disagree with OpenSCAD:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn primitives_match_openscad_including_fn_variants_centering_and_cones() {
    conform(vec![
        ("cube", cube([3.0, 4.0, 5.0], false)),
        ("cube_centered", cube([2.0, 6.0, 1.5], true)),
        ("sphere_fn8", sphere(5.0, 8)),
        ("sphere_fn7_odd", sphere(3.0, 7)),
        ("sphere_fn16", sphere(4.0, 16)),
        ("cylinder_fn10", cylinder(10.0, 3.0, 3.0, false, 10)),
        ("cone_down_centered", cylinder(5.0, 3.0, 0.0, true, 8)),
        ("cone_up", cylinder(4.0, 0.0, 2.0, false, 6)),
        ("frustum_fn5", cylinder(3.0, 2.0, 1.0, true, 5)),
    ]);
}

#[test]
fn transforms_resize_and_polyhedra_match_openscad() {
    // OpenSCAD's documented cube polyhedron (quad faces, clockwise seen from outside).
    let pts = vec![
        [0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 7.0, 0.0], [0.0, 7.0, 0.0],
        [0.0, 0.0, 5.0], [10.0, 0.0, 5.0], [10.0, 7.0, 5.0], [0.0, 7.0, 5.0],
    ];
    let faces = vec![vec![0, 1, 2, 3], vec![4, 5, 1, 0], vec![7, 6, 5, 4], vec![5, 6, 2, 1], vec![6, 7, 3, 2], vec![7, 4, 0, 3]];
    // A pyramid with a non-convex (L-shaped) base face.
    let lpts = vec![[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [4.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 4.0, 0.0], [0.0, 4.0, 0.0], [1.0, 1.0, 3.0]];
    let lfaces = vec![vec![0, 1, 2, 3, 4, 5], vec![0, 6, 1], vec![1, 6, 2], vec![2, 6, 3], vec![3, 6, 4], vec![4, 6, 5], vec![5, 6, 0]];
    let mut mirror = identity();
    mirror[0][0] = -1.0;
    mirror[0][3] = 2.0;
    conform(vec![
        ("polyhedron_cube", polyhedron(pts, faces)),
        ("polyhedron_l_pyramid", polyhedron(lpts, lfaces)),
        ("rotated_scaled_cylinder", multmatrix(rot_z_scale(30.0, [2.0, 1.0, 0.5]), vec![cylinder(6.0, 2.0, 2.0, false, 12)])),
        ("mirrored_cone", multmatrix(mirror, vec![cylinder(4.0, 0.0, 2.0, false, 7)])),
        ("resize_auto", resize([10.0, 0.0, 0.0], [false, true, false], vec![translate([1.0, 1.0, 1.0], vec![cube([2.0, 4.0, 8.0], false)])])),
        ("resize_sphere", resize([8.0, 4.0, 2.0], [false; 3], vec![sphere(3.0, 10)])),
    ]);
}

#[test]
fn booleans_and_hulls_match_openscad_including_coplanar_faces() {
    conform(vec![
        (
            "difference_coplanar_through_hole",
            difference(vec![cube([10.0, 10.0, 10.0], false), translate([5.0, 5.0, 0.0], vec![cylinder(10.0, 2.0, 2.0, false, 12)])]),
        ),
        (
            "difference_flush_pocket",
            difference(vec![cube([10.0, 10.0, 4.0], false), translate([2.0, 2.0, 2.0], vec![cube([6.0, 6.0, 2.0], false)])]),
        ),
        ("union_touching", union(vec![cube([2.0, 2.0, 2.0], false), translate([2.0, 0.0, 0.0], vec![cube([2.0, 2.0, 2.0], false)])])),
        ("intersection_sphere_cube", intersection(vec![sphere(5.0, 12), cube([6.0, 6.0, 6.0], true)])),
        ("hull_3d", hull(vec![sphere(2.0, 8), translate([8.0, 0.0, 3.0], vec![cube([1.0, 2.0, 3.0], false)])])),
        (
            "hull_2d_extruded",
            linear_extrude(2.0, false, 0.0, 1, [1.0, 1.0], vec![hull(vec![circle(2.0, 10), translate([6.0, 1.0, 0.0], vec![square([1.0, 1.0], true)])])]),
        ),
        (
            "difference_2d_extruded",
            linear_extrude(3.0, true, 0.0, 1, [1.0, 1.0], vec![difference(vec![square([8.0, 6.0], true), circle(2.0, 9)])]),
        ),
    ]);
}

#[test]
fn extrusions_match_openscad_twisted_scaled_and_partial() {
    let lshape = || polygon(vec![[0.0, 0.0], [5.0, 0.0], [5.0, 1.0], [1.0, 1.0], [1.0, 4.0], [0.0, 4.0]], None);
    let frame = || {
        polygon(
            vec![[0.0, 0.0], [6.0, 0.0], [6.0, 6.0], [0.0, 6.0], [1.0, 1.0], [5.0, 1.0], [5.0, 5.0], [1.0, 5.0]],
            Some(vec![vec![0, 1, 2, 3], vec![4, 5, 6, 7]]),
        )
    };
    conform(vec![
        ("extrude_plain", linear_extrude(5.0, false, 0.0, 1, [1.0, 1.0], vec![lshape()])),
        ("extrude_centered_with_hole", linear_extrude(4.0, true, 0.0, 1, [1.0, 1.0], vec![frame()])),
        ("extrude_twist90_slices5", linear_extrude(10.0, false, 90.0, 5, [1.0, 1.0], vec![square([4.0, 2.0], true)])),
        ("extrude_twist_pos_one_slice", linear_extrude(6.0, false, 60.0, 1, [1.0, 1.0], vec![translate([1.0, 0.0, 0.0], vec![square([3.0, 1.0], false)])])),
        ("extrude_twist_neg_one_slice", linear_extrude(6.0, false, -60.0, 1, [1.0, 1.0], vec![translate([1.0, 0.0, 0.0], vec![square([3.0, 1.0], false)])])),
        ("extrude_scaled", linear_extrude(5.0, false, 0.0, 1, [0.5, 1.5], vec![lshape()])),
        ("extrude_twist_scale_hole", linear_extrude(8.0, true, 45.0, 4, [0.6, 0.6], vec![translate([-3.0, -3.0, 0.0], vec![frame()])])),
        ("extrude_scale_x_zero_wedge", linear_extrude(4.0, false, 0.0, 1, [0.0, 1.0], vec![square([2.0, 3.0], true)])),
        ("extrude_mirrored_2d_profile", linear_extrude(2.0, false, 30.0, 3, [1.0, 1.0], vec![multmatrix(
            [[-1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]],
            vec![lshape()],
        )])),
        ("extrude_resized_2d", linear_extrude(1.0, false, 0.0, 1, [1.0, 1.0], vec![resize([10.0, 0.0, 0.0], [true; 3], vec![circle(2.0, 7)])])),
        ("extrude_scale_zero_cone", linear_extrude(6.0, false, 0.0, 1, [0.0, 0.0], vec![circle(3.0, 10)])),
        ("rotate_full_odd_fn5", rotate_extrude(360.0, 5, vec![translate([4.0, 0.0, 0.0], vec![square([1.0, 1.0], false)])])),
        ("rotate_full_torus", rotate_extrude(360.0, 12, vec![translate([5.0, 0.0, 0.0], vec![circle(1.5, 8)])])),
        ("rotate_partial_120", rotate_extrude(120.0, 12, vec![translate([3.0, 0.0, 0.0], vec![square([2.0, 3.0], false)])])),
        ("rotate_partial_100_fn10", rotate_extrude(100.0, 10, vec![translate([2.0, 0.0, 0.0], vec![lshape()])])),
        ("rotate_touching_axis", rotate_extrude(360.0, 10, vec![polygon(vec![[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]], None)])),
        (
            "rotate_2d_multmatrix_profile",
            rotate_extrude(360.0, 9, vec![multmatrix(rot_z_scale(20.0, [1.0, 2.0, 5.0]), vec![translate([4.0, 0.0, 7.0], vec![square([1.0, 1.0], false)])])]),
        ),
    ]);
}

#[test]
fn an_l_profile_extruded_to_a_zero_y_scale_stays_printable_where_openscad_breaks() {
    // OpenSCAD 2021.01 writes this with 3 boundary edges; the area shrinks linearly to 0, so
    // the volume is area * height / 2 = 8 * 5 / 2.
    let l = polygon(vec![[0.0, 0.0], [5.0, 0.0], [5.0, 1.0], [1.0, 1.0], [1.0, 4.0], [0.0, 4.0]], None);
    let e = linear_extrude(5.0, false, 0.0, 2, [1.0, 0.0], vec![translate([-2.0, -2.0, 0.0], vec![l])]);
    let b = build_detailed(&e.csg).unwrap();
    assert!((b.volume - 20.0).abs() < 1e-4, "{}", b.volume);
    let bb = b.mesh.bbox();
    assert!((bb.max.z - 5.0).abs() < 1e-12 && (bb.min.x + 2.0).abs() < 1e-12);
}

#[test]
fn mixing_two_and_three_dimensional_children_is_an_error_naming_the_operator() {
    let mixed = Csg::Difference(vec![Csg::Cube { size: [2.0; 3], center: false }, Csg::Circle { r: 1.0, fragments: 8 }]);
    let err = build(&mixed).unwrap_err();
    assert_eq!(err, GeometryError::MixedDimensions { op: "difference" });
    assert!(err.to_string().contains("difference()"));
    let extrude3d = Csg::LinearExtrude {
        height: 1.0,
        center: false,
        twist_deg: 0.0,
        slices: 1,
        scale: [1.0, 1.0],
        children: vec![Csg::Cube { size: [1.0; 3], center: false }],
    };
    assert_eq!(build(&extrude3d).unwrap_err(), GeometryError::Expected2d { op: "linear_extrude" });
}

/// A closed, outward UV sphere with about `2 * n * n` triangles (a stand-in for a free-form shell).
fn uv_sphere(r: f64, n: usize, centre: [f64; 3]) -> Mesh {
    let mut v = vec![Point3::new(centre[0], centre[1], centre[2] + r), Point3::new(centre[0], centre[1], centre[2] - r)];
    for i in 1..n {
        let phi = std::f64::consts::PI * i as f64 / n as f64;
        for j in 0..n {
            let th = std::f64::consts::TAU * j as f64 / n as f64;
            v.push(Point3::new(centre[0] + r * phi.sin() * th.cos(), centre[1] + r * phi.sin() * th.sin(), centre[2] + r * phi.cos()));
        }
    }
    let idx = |i: usize, j: usize| (2 + (i - 1) * n + j % n) as u32;
    let mut t = Vec::new();
    for j in 0..n {
        t.push([0, idx(1, j), idx(1, j + 1)]);
        t.push([1, idx(n - 1, j + 1), idx(n - 1, j)]);
    }
    for i in 1..n - 1 {
        for j in 0..n {
            t.push([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)]);
            t.push([idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)]);
        }
    }
    Mesh::new(v, t)
}

#[test]
fn a_union_of_holders_and_a_ten_thousand_triangle_shell_builds_quickly() {
    let shell = uv_sphere(20.0, 71, [0.0, 0.0, 0.0]);
    assert!(shell.triangles.len() > 9_900, "{}", shell.triangles.len());
    let holder = |x: f64| {
        Csg::Difference(vec![
            Csg::Transform {
                matrix: {
                    let mut m = identity();
                    m[0][3] = x;
                    m
                },
                children: vec![Csg::Cylinder { h: 30.0, r1: 12.0, r2: 12.0, center: true, fragments: 64 }],
            },
            Csg::Transform {
                matrix: {
                    let mut m = identity();
                    m[0][3] = x;
                    m
                },
                children: vec![Csg::Cylinder { h: 32.0, r1: 9.0, r2: 9.0, center: true, fragments: 64 }],
            },
        ])
    };
    let tree = Csg::Union(vec![
        holder(-25.0),
        holder(25.0),
        Csg::Cube { size: [60.0, 6.0, 6.0], center: true },
        Csg::Mesh(Arc::new(shell.clone())),
    ]);
    let t = Instant::now();
    let b = build_detailed(&tree).unwrap();
    let dt = t.elapsed();
    eprintln!("holders + 10k-triangle shell: {} triangles, genus {}, {:?}", b.mesh.triangles.len(), b.genus, dt);
    assert_eq!(b.components, 1);
    // The same shell as an OpenSCAD polyhedron (clockwise faces), moved so it overlaps again.
    let points = shell.vertices.iter().map(|p| [p.x, p.y + 5.0, p.z]).collect();
    let faces = shell.triangles.iter().map(|t| vec![t[2] as usize, t[1] as usize, t[0] as usize]).collect();
    let tree = Csg::Union(vec![tree, Csg::Polyhedron { points, faces }]);
    let t = Instant::now();
    let b = build_detailed(&tree).unwrap();
    let dt2 = t.elapsed();
    eprintln!("... plus the shell again as a 10k-face polyhedron: {} triangles, {:?}", b.mesh.triangles.len(), dt2);
    assert_eq!(b.components, 1);
    assert!(dt2 < Duration::from_secs(3), "took {dt2:?}");
    // Generous for the shared, unoptimised test build; release builds take a fraction of it.
    assert!(dt < Duration::from_secs(3), "took {dt:?}");
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn openscad_warnings_fail_a_render_even_when_it_exits_zero() {
    if !common::openscad_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scad = write(dir.path(), "warn.scad", "cube(size = w);\ncube(2);\n");
    let err = render_with_openscad(&scad, &dir.path().join("warn.stl"), &[], Duration::from_secs(60)).unwrap_err();
    match &err {
        OpenscadError::Failed { code, lines, .. } => {
            assert_eq!(*code, Some(0));
            assert!(lines.iter().any(|l| l.contains("WARNING") && l.contains("'w'")), "{lines:?}");
        }
        other => panic!("expected Failed, got {other}"),
    }
    // The same file with the variable defined on the command line renders cleanly.
    let defines = [("w".to_string(), "[3, 2, 1]".to_string())];
    let mesh = render_with_openscad(&scad, &dir.path().join("ok.stl"), &defines, Duration::from_secs(60)).unwrap();
    // cube([3,2,1]) and cube(2) overlap in 2 x 2 x 1.
    assert!((mesh.volume() - (6.0 + 8.0 - 4.0)).abs() < 1e-6, "{}", mesh.volume());
    assert!(openscad_version().is_some_and(|v| v.starts_with("20")));
}

#[test]
fn a_slow_openscad_render_is_killed_at_the_timeout() {
    if !common::openscad_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // 10^10 iterations of a list comprehension that keeps nothing: hours of CPU in constant
    // memory, so the render cannot finish before the limit however fast the machine is.
    let scad = write(dir.path(), "slow.scad", "n = len([for (i = [0:99999], j = [0:99999]) if (i < 0) i]);\ncube(n + 1);\n");
    let t = Instant::now();
    let err = render_with_openscad(&scad, &dir.path().join("slow.stl"), &[], Duration::from_millis(700)).unwrap_err();
    assert!(matches!(err, OpenscadError::Timeout { .. }), "{err}");
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
}

#[test]
fn echo_lines_come_back_in_order_and_warnings_are_reported() {
    if !common::openscad_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scad = write(dir.path(), "echo.scad", "echo(\"a\", 1 + 2);\necho(v = [n, 2]);\n");
    let lines = echo_lines(&scad, &[("n".into(), "7".into())]).unwrap();
    assert_eq!(lines, vec!["\"a\", 3".to_string(), "v = [7, 2]".to_string()]);
    let out = echo_output(&scad, &[]).unwrap();
    assert_eq!(out.echo[1], "v = [undef, 2]");
    assert!(out.diagnostics.iter().any(|l| l.contains("WARNING")), "{:?}", out.diagnostics);
    assert!(matches!(echo_lines(&scad, &[]), Err(OpenscadError::Failed { .. })));
}

// ---------------------------------------------------------------- the holder library

use autoconnect::holders::table::{self, HolderSpec};
use autoconnect::holders::HolderKind;
use autoconnect::render::{render_file, Engine};

/// Facets used by every library conformance case (the same `fn`/`$fn` for both engines).
const LIBRARY_FN: u32 = 32;

/// The fit values and parameters of `spec`, each chosen by `pick(min, max, default)`; a fit
/// argument's "default" is the middle of its range, at most 17 mm above its minimum.
fn holder_values(spec: &HolderSpec, pick: impl Fn(f64, f64, f64) -> f64) -> Vec<(String, f64)> {
    let fit = spec.fit.iter().map(|f| (f.name.clone(), pick(f.min, f.max, (0.5 * (f.min + f.max)).min(f.min + 17.0))));
    let params = spec.params.iter().map(|p| (p.name.clone(), pick(p.min, p.max, p.default)));
    fit.chain(params).collect()
}

/// A .scad file calling `module <kind>(...)` from the repository's library by absolute path.
fn holder_source(kind: HolderKind, values: &[(String, f64)]) -> String {
    let lib = common::repo().join("scad/holders").join(format!("{}.scad", kind.name()));
    let source = std::fs::read_to_string(&lib).expect("library file");
    let takes_fn = source.contains(&format!("module {}(", kind.name())) && {
        let head = &source[source.find(&format!("module {}(", kind.name())).unwrap_or(0)..];
        head[..head.find(')').unwrap_or(0)].contains("fn =")
    };
    let mut args: Vec<String> = values.iter().map(|(n, v)| format!("{n} = {v}")).collect();
    if takes_fn {
        args.push(format!("fn = {LIBRARY_FN}"));
    }
    format!("$fn = {LIBRARY_FN};\nuse <{}>\n{}({});\n", lib.display(), kind.name(), args.join(", "))
}

/// Renders `source` (written as `dir/name.scad`) with both engines and compares them.
fn compare_source(dir: &Path, name: &str, source: &str, defines: &[(String, String)]) -> Result<String, String> {
    let scad = dir.join(format!("{name}.scad"));
    std::fs::write(&scad, source).map_err(|e| e.to_string())?;
    let reference = render_with_openscad(&scad, &dir.join(format!("{name}.stl")), defines, Duration::from_secs(300))
        .map_err(|e| format!("{name}: openscad: {e}"))?;
    let ours = render_file(&scad, defines, Engine::Embedded).map_err(|e| format!("{name}: embedded: {e}"))?;
    let (v_ref, v_ours) = (reference.volume(), ours.volume());
    let dv = (v_ours - v_ref).abs() / v_ref;
    let db = ours.bbox().max_corner_distance(&reference.bbox());
    let line = format!("{name}: volume {v_ours:.3} vs openscad {v_ref:.3} ({:+.4}%), bbox off by {db:.4} mm", 100.0 * (v_ours - v_ref) / v_ref);
    if dv > 0.005 || db > 0.05 {
        return Err(format!("{line}\n  scad: {source}"));
    }
    Ok(line)
}

/// Every holder module at its defaults and with every fit value and parameter at its lower
/// and at its upper bound, plus the rod: the embedded engine agrees with OpenSCAD 2021.01.
#[test]
fn every_holder_at_defaults_and_bounds_and_the_rod_match_openscad() {
    if !common::openscad_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mut cases: Vec<(String, String)> = Vec::new();
    for kind in HolderKind::ALL {
        let spec = table::spec(kind);
        let picks: [(&str, fn(f64, f64, f64) -> f64); 3] =
            [("default", |_, _, d| d), ("min", |lo, _, _| lo), ("max", |_, hi, _| hi)];
        for (tag, pick) in picks {
            cases.push((format!("{}_{tag}", kind.name()), holder_source(kind, &holder_values(spec, pick))));
        }
    }
    let rod = common::repo().join("scad/rod.scad");
    cases.push(("rod_default".into(), format!("use <{}>\nrod(fn = {LIBRARY_FN});\n", rod.display())));
    cases.push(("rod_oblique".into(), format!("use <{}>\nrod([1, 2, 3], [21, -8, 33], 4, {LIBRARY_FN});\n", rod.display())));
    let t = Instant::now();
    let results: Vec<Result<String, String>> = cases.par_iter().map(|(n, src)| compare_source(dir.path(), n, src, &[])).collect();
    let failures: Vec<String> = results.iter().filter_map(|r| r.as_ref().err().cloned()).collect();
    for line in results.iter().filter_map(|r| r.as_ref().ok()) {
        eprintln!("{line}");
    }
    eprintln!("{} library cases in {:.1} s", cases.len(), t.elapsed().as_secs_f64());
    assert!(failures.is_empty(), "{} case(s) disagree with OpenSCAD:\n{}", failures.len(), failures.join("\n"));
}

/// A hand-edited assembly: Customizer parameters at the top, changed with `-D`, re-render
/// the same way in both engines, and differently from the file's own values.
#[test]
fn a_customizer_parameter_changed_with_dash_d_rerenders_like_openscad() {
    let lib = common::repo().join("scad");
    let source = format!(
        "/* [Holder] */\npipe_d = 25; // [8:120]\nwall_t = 3; // [1.6:0.1:8]\n/* [Rod] */\nrod_r = 4;\n\
         use <{h}>\nuse <{r}>\nsnap_pipe_clamp(pipe_d = pipe_d, wall_t = wall_t, fn = {LIBRARY_FN});\n\
         rod([0, 0, 0], [0, pipe_d / 2 + wall_t + 30, 0], rod_r, {LIBRARY_FN});\n",
        h = lib.join("holders/snap_pipe_clamp.scad").display(),
        r = lib.join("rod.scad").display(),
    );
    let dir = tempfile::tempdir().unwrap();
    let scad = write(dir.path(), "assembly.scad", &source);
    let defines = [("pipe_d".to_string(), "40".to_string()), ("wall_t".to_string(), "4.5".to_string())];
    let plain = render_file(&scad, &[], Engine::Embedded).unwrap();
    let edited = render_file(&scad, &defines, Engine::Embedded).unwrap();
    // The ring grows with the pipe and the wall: the part is wider and heavier.
    assert!(edited.bbox().max.y > plain.bbox().max.y + 7.0, "{:?} vs {:?}", edited.bbox(), plain.bbox());
    assert!(edited.volume() > 1.3 * plain.volume(), "{} vs {}", edited.volume(), plain.volume());
    if !common::openscad_available() {
        return;
    }
    let line = compare_source(dir.path(), "assembly_d", &source, &defines).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("{line}");
}

// ---------------------------------------------------------------- built-in modules via .scad

/// Built-in modules written as users write them (positional and named arguments, `d =`,
/// 3x4 matrices, `auto` resize, `angle`, `intersection_for`, modules passing `children()`,
/// `import()` of STL, OFF and 3MF), rendered by both engines from the same file.
#[test]
fn built_in_modules_called_from_scad_match_openscad() {
    if !common::openscad_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // Files to import, written by OpenSCAD itself.
    let part = write(dir.path(), "part.scad", "difference() { cube(10); translate([5, 5, -1]) cylinder(r = 2, h = 12, $fn = 12); }\n");
    for ext in ["stl", "off", "3mf"] {
        render_with_openscad(&part, &dir.path().join(format!("part.{ext}")), &[], Duration::from_secs(120)).unwrap();
    }
    let cases: &[(&str, &str)] = &[
        ("rotate_xyz", "rotate([30, 45, 60]) cube([10, 5, 2]);"),
        ("rotate_axis_angle", "rotate(a = 50, v = [1, 1, 0]) cylinder(h = 8, r = 2, $fn = 10);"),
        ("rotate_scalar_2d", "linear_extrude(1) rotate(33) square([4, 2]);"),
        ("mirror_scale", "mirror([1, 1, 0]) scale([2, 1, 0.5]) translate([3, 0, 0]) sphere(3, $fn = 10);"),
        ("multmatrix_3x4_shear", "multmatrix([[1, 0.5, 0, 1], [0, 1, 0.2, 0], [0, 0, 1, 2]]) cube(4);"),
        ("color_resize_auto", "color(\"red\") resize([6, 0, 3], auto = true) cylinder(h = 5, d = 4, $fn = 14);"),
        (
            "primitive_argument_forms",
            "cube(2, center = true); translate([5, 0, 0]) sphere(d = 3, $fn = 9);\n\
             translate([0, 5, 0]) cylinder(h = 3, d1 = 4, d2 = 1, center = true, $fn = 11);\n\
             translate([-6, 0, 0]) cylinder(3, 2, 1, $fn = 7); translate([0, -9, 0]) cylinder(h = 2, r = 5);",
        ),
        ("sphere_fa_fs", "sphere(r = 7, $fa = 15, $fs = 1);"),
        (
            "polygon_with_hole",
            "linear_extrude(height = 2, center = true, convexity = 4)\n\
             polygon(points = [[0, 0], [8, 0], [8, 8], [0, 8], [2, 2], [6, 2], [6, 6], [2, 6]], paths = [[0, 1, 2, 3], [4, 5, 6, 7]]);",
        ),
        ("extrude_positional_height", "linear_extrude(5, twist = 30, slices = 4, scale = 0.5) square(3, center = true);"),
        ("rotate_extrude_angle", "rotate_extrude(angle = 270, $fn = 16) translate([4, 0]) circle(1, $fn = 8);"),
        ("hull_of_a_for", "hull() for (i = [0 : 3]) rotate(i * 90) translate([5, 0, 0]) cylinder(h = 2, r = 1, $fn = 8);"),
        ("intersection_for", "intersection_for(i = [0 : 2]) rotate([0, 0, i * 60]) cube([10, 4, 4], center = true);"),
        ("module_with_children", "module shell(t) difference() { children(); scale(1 - t) children(); }\nshell(0.2) sphere(5, $fn = 12);"),
        (
            "two_d_booleans",
            "linear_extrude(1) { difference() { square(10); translate([5, 5]) circle(3, $fn = 12); }\n\
             translate([12, 0]) intersection() { square(4); circle(4, $fn = 10); } }",
        ),
        ("for_translate_rotate", "for (i = [0 : 4]) translate([i * 3, 0, 0]) rotate([0, 0, i * 15]) cube([2, 1, 1 + i]);"),
        ("mirror_2d_profile", "linear_extrude(2) mirror([1, 0]) polygon([[0, 0], [4, 0], [1, 3]]);"),
        ("render_group", "render(convexity = 2) group() { cube(3); translate([1, 1, 1]) cube(3); }"),
        ("import_stl", "import(\"part.stl\");"),
        ("import_off_moved", "translate([20, 0, 0]) rotate([0, 0, 10]) import(\"part.off\");"),
        ("import_3mf_cut", "difference() { import(\"part.3mf\", convexity = 3); translate([0, 0, 8]) cube(20); }"),
    ];
    let results: Vec<Result<String, String>> =
        cases.par_iter().map(|(n, src)| compare_source(dir.path(), n, &format!("{src}\n"), &[])).collect();
    let failures: Vec<String> = results.iter().filter_map(|r| r.as_ref().err().cloned()).collect();
    for line in results.iter().filter_map(|r| r.as_ref().ok()) {
        eprintln!("{line}");
    }
    assert!(failures.is_empty(), "{} case(s) disagree with OpenSCAD:\n{}", failures.len(), failures.join("\n"));
}
