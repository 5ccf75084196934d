//! Integration tests: freeform.
//!
//! Known answers on synthetic shapes (cube, sphere), invariants of the growth (monotone
//! holdability, free directions stay free, uncoverable stays uncovered) and the real meshes.

use crate::common;
use autoconnect::freeform::certify::{certify, Bracket, CertifyOptions};
use autoconnect::freeform::holdability::{translation, Contacts, MotionExclusion};
use autoconnect::freeform::{
    design_shells, free_motion, holdability, FreeFormError, FreeFormOptions, HullMode, TargetKind, Uncoverable, UnitFrame,
    BLOCK_TOL, FREE_CONE_COSINE,
};
use autoconnect::mesh::{io::load, Mesh};
use nalgebra::{Matrix4, Point3, Vector3};

/// An axis-aligned cube [-1, 1]^3 with every face split into `k` x `k` squares (2 triangles
/// each), faces ordered -z, +z, -x, +x, -y, +y.
fn grid_cube(k: usize) -> Mesh {
    let mut m = Mesh::default();
    // (normal axis, sign) for -z, +z, -x, +x, -y, +y.
    for (axis, sign) in [(2usize, -1.0f64), (2, 1.0), (0, -1.0), (0, 1.0), (1, -1.0), (1, 1.0)] {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let base = m.vertices.len() as u32;
        for j in 0..=k {
            for i in 0..=k {
                let mut p = [0.0; 3];
                p[axis] = sign;
                p[u] = -1.0 + 2.0 * i as f64 / k as f64;
                p[v] = -1.0 + 2.0 * j as f64 / k as f64;
                m.vertices.push(Point3::new(p[0], p[1], p[2]));
            }
        }
        let id = |i: usize, j: usize| base + (j * (k + 1) + i) as u32;
        for j in 0..k {
            for i in 0..k {
                let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                // (u x v) = axis direction: counter-clockwise seen from +axis.
                if sign > 0.0 {
                    m.triangles.push([a, b, c]);
                    m.triangles.push([a, c, d]);
                } else {
                    m.triangles.push([a, c, b]);
                    m.triangles.push([a, d, c]);
                }
            }
        }
    }
    m.weld(1e-9)
}

/// A UV sphere of radius `r`.
fn sphere(r: f64, nu: usize, nv: usize) -> Mesh {
    use std::f64::consts::PI;
    let mut m = Mesh::default();
    m.vertices.push(Point3::new(0.0, 0.0, -r));
    for j in 1..nv {
        let th = PI * j as f64 / nv as f64 - PI / 2.0;
        for i in 0..nu {
            let ph = 2.0 * PI * i as f64 / nu as f64;
            m.vertices.push(Point3::new(r * th.cos() * ph.cos(), r * th.cos() * ph.sin(), r * th.sin()));
        }
    }
    m.vertices.push(Point3::new(0.0, 0.0, r));
    let top = (m.vertices.len() - 1) as u32;
    let id = |j: usize, i: usize| (1 + (j - 1) * nu + i % nu) as u32;
    for i in 0..nu {
        m.triangles.push([0, id(1, i + 1), id(1, i)]);
        m.triangles.push([top, id(nv - 1, i), id(nv - 1, i + 1)]);
    }
    for j in 1..nv - 1 {
        for i in 0..nu {
            m.triangles.push([id(j, i), id(j, i + 1), id(j + 1, i + 1)]);
            m.triangles.push([id(j, i), id(j + 1, i + 1), id(j + 1, i)]);
        }
    }
    m
}

fn unit_mesh(m: &Mesh) -> Mesh {
    m.transformed(&UnitFrame::of(m).unwrap().to_unit())
}

fn unit_contacts(m: &Mesh) -> Contacts {
    Contacts::from_mesh(&unit_mesh(m))
}

fn faces(m: &Mesh, pred: impl Fn(Vector3<f64>) -> bool) -> Vec<usize> {
    (0..m.triangles.len()).filter(|&t| pred(m.normal(t))).collect()
}

fn up() -> Vector3<f64> {
    Vector3::z()
}

#[test]
fn a_cube_bottom_alone_cannot_hold_because_lifting_is_free() {
    let cube = grid_cube(3);
    let c = unit_contacts(&cube);
    let bottom = faces(&cube, |n| n.z < -0.9);
    assert_eq!(bottom.len(), 18);
    let h = holdability(&c, &bottom, &MotionExclusion::none());
    assert!(h.abs() < 1e-9, "bottom alone holds with H = {h}");
    // Lifting is a twist the bottom never blocks.
    let lift = translation(&up());
    assert!(bottom.iter().all(|&t| c.normal_velocity(t, &lift) <= 0.0));
}

#[test]
fn a_cube_held_from_below_and_four_sides_is_held_with_up_free() {
    let cube = grid_cube(3);
    let c = unit_contacts(&cube);
    let cup = faces(&cube, |n| n.z < 0.5);
    let excl = MotionExclusion::new(&[], &[translation(&up())], FREE_CONE_COSINE);
    let h = holdability(&c, &cup, &excl);
    assert!(h > 0.01, "H = {h}");
    // Without the free cone, lifting gives zero.
    assert!(holdability(&c, &cup, &MotionExclusion::none()) < 1e-9);
}

#[test]
fn a_sphere_has_three_intrinsic_rotations_and_a_cube_none() {
    let s = sphere(10.0, 32, 16);
    let su = unit_mesh(&s);
    let free = free_motion::intrinsic_free_motions_of(&su, &Contacts::from_mesh(&su));
    assert_eq!(free.len(), 3, "{free:?}");
    for f in &free {
        let v = Vector3::new(f[3], f[4], f[5]).norm();
        assert!(v < 1e-2, "a sphere's free motion should be a pure rotation: {f:?}");
    }
    for k in [2, 3] {
        let cu = unit_mesh(&grid_cube(k));
        assert!(free_motion::intrinsic_free_motions_of(&cu, &Contacts::from_mesh(&cu)).is_empty(), "grid cube {k}");
    }

}

/// A closed cylinder of radius `r` and height `h` about z: `nu` sides, `rows` rows, fan caps.
fn cylinder(r: f64, h: f64, nu: usize, rows: usize) -> Mesh {
    use std::f64::consts::PI;
    let mut m = Mesh::default();
    for j in 0..=rows {
        let z = -h / 2.0 + h * j as f64 / rows as f64;
        for i in 0..nu {
            let ph = 2.0 * PI * i as f64 / nu as f64;
            m.vertices.push(Point3::new(r * ph.cos(), r * ph.sin(), z));
        }
    }
    let id = |j: usize, i: usize| (j * nu + i % nu) as u32;
    for j in 0..rows {
        for i in 0..nu {
            m.triangles.push([id(j, i), id(j, i + 1), id(j + 1, i + 1)]);
            m.triangles.push([id(j, i), id(j + 1, i + 1), id(j + 1, i)]);
        }
    }
    let bottom = m.vertices.len() as u32;
    m.vertices.push(Point3::new(0.0, 0.0, -h / 2.0));
    let top = bottom + 1;
    m.vertices.push(Point3::new(0.0, 0.0, h / 2.0));
    for i in 0..nu {
        m.triangles.push([bottom, id(0, i + 1), id(0, i)]);
        m.triangles.push([top, id(rows, i), id(rows, i + 1)]);
    }
    m
}

#[test]
fn a_cylinder_spins_freely_but_the_mug_handle_blocks_its_spin() {
    let c = unit_mesh(&cylinder(10.0, 30.0, 24, 3));
    assert_eq!(autoconnect::mesh::check::inspect(&c).boundary_edges, 0);
    let free = free_motion::intrinsic_free_motions_of(&c, &Contacts::from_mesh(&c));
    assert_eq!(free.len(), 1, "{free:?}");
    assert!(free[0][2].abs() > 0.999, "the spin is about the axis: {:?}", free[0]);
    let mug = unit_mesh(&real("public/mug.obj", 10.0, 0.0));
    assert!(free_motion::intrinsic_free_motions_of(&mug, &Contacts::from_mesh(&mug)).is_empty());
}

#[test]
fn a_sphere_still_gets_shells_with_its_rotations_excluded() {
    let s = sphere(20.0, 24, 12);
    let opts = FreeFormOptions { generated: 6, candidates: 3, free_directions: vec![up()], ..Default::default() };
    let shells = design_shells(&s, &opts).unwrap();
    assert!(!shells.is_empty());
    for sh in &shells {
        assert!(sh.holdability >= opts.threshold);
        // On the surface: three intrinsic rotations plus the user's lift; the extrusion (a
        // hemisphere under a cylinder) keeps only the spin about the lift axis.
        let expect = if sh.target == TargetKind::Surface { 4 } else { 2 };
        assert_eq!(sh.free_motions.len(), expect, "{:?}: {:?}", sh.target, sh.free_motions);
    }
}

#[test]
fn holdability_never_decreases_along_a_growth_order() {
    let cube = grid_cube(4);
    let opts = FreeFormOptions { generated: 2, candidates: 1, free_directions: vec![up()], seed: 3, ..Default::default() };
    let shells = design_shells(&cube, &opts).unwrap();
    let sh = shells.iter().find(|s| s.target == TargetKind::Surface).expect("a shell on the surface");
    // Re-grow by geodesic order from the seed over the eligible triangles of the shell's own
    // target (the cube subdivided: it is coarse) and check prefixes.
    let target = &sh.target_mesh;
    let c = unit_contacts(target);
    let excl = MotionExclusion::new(&[], &[translation(&up())], FREE_CONE_COSINE);
    let graph = autoconnect::freeform::geodesic::DualGraph::new(target);
    let eligible: Vec<bool> = (0..target.triangles.len()).map(|t| target.normal(t).z <= BLOCK_TOL).collect();
    let prio = autoconnect::freeform::geodesic::geodesic_distances(&graph, sh.seed_triangle);
    let order = autoconnect::freeform::growth::growth_order(&graph, &eligible, &prio, sh.seed_triangle);
    assert!(order.len() > 100, "{} triangles in the order", order.len());
    // Certified brackets of nested prefixes must be consistent with H growing: a prefix's
    // lower bound never exceeds a longer prefix's upper bound.
    let mut brackets = Vec::new();
    for k in (1..=order.len()).step_by(order.len() / 12) {
        let b = certify(&c.gather(&order[..k]), &excl, &[], &CertifyOptions::default()).unwrap();
        assert!(b.upper <= 1.05 * b.lower + 1e-12, "prefix {k}: {b:?}");
        brackets.push(b);
    }
    for (i, a) in brackets.iter().enumerate() {
        for b in &brackets[i..] {
            assert!(a.lower <= b.upper + 1e-12, "a prefix's lower bound {} exceeds a longer one's upper {}", a.lower, b.upper);
        }
    }
    assert!(brackets.last().unwrap().lower > 0.0);
}

#[test]
fn holdability_never_decreases_along_a_weighted_growth_order_on_the_mug() {
    use autoconnect::freeform::growth::{growth_order, priorities, GrowthParams};
    let mug = unit_mesh(&real("public/mug.obj", 10.0, 0.0));
    let c = Contacts::from_mesh(&mug);
    let excl = MotionExclusion::new(&[], &[translation(&up())], FREE_CONE_COSINE);
    let graph = autoconnect::freeform::geodesic::DualGraph::new(&mug);
    let eligible: Vec<bool> = (0..mug.triangles.len()).map(|t| mug.normal(t).z <= BLOCK_TOL).collect();
    let seed = (0..mug.triangles.len()).find(|&t| eligible[t] && mug.normal(t).z < -0.9).unwrap();
    let params = GrowthParams { seed_triangle: seed, weights: [1.0, 0.0, 0.8], planes: vec![], direction: -up() };
    let order = growth_order(&graph, &eligible, &priorities(&mug, &graph, &params), seed);
    assert!(order.len() > 1000);
    let full = certify(&c, &excl, &[], &CertifyOptions::default()).unwrap();
    let mut last: Option<Bracket> = None;
    for k in (1..=16).map(|i| i * order.len() / 16) {
        let b = certify(&c.gather(&order[..k]), &excl, &[], &CertifyOptions::default()).unwrap();
        if let Some(prev) = last {
            assert!(prev.lower <= b.upper + 1e-12, "H dropped: [{}, {}] then [{}, {}] at {k} of {}", prev.lower, prev.upper, b.lower, b.upper, order.len());
        }
        last = Some(b);
    }
    // The outside alone (the inside is not connected to it through lift-free triangles)
    // blocks little, so the mug needs its extrusion target: see the mug test below.
    let last = last.unwrap();
    assert!(last.upper > 0.0 && last.upper / full.lower < 0.1, "the connected outside reaches {}", last.upper / full.lower);
}

#[test]
fn free_directions_stay_free_and_uncoverable_regions_stay_uncovered() {
    let cube = sphere(20.0, 32, 16);
    let side = Vector3::new(1.0, 0.0, 0.0);
    let opts = FreeFormOptions {
        generated: 8,
        candidates: 3,
        free_directions: vec![up()],
        uncoverable: vec![
            Uncoverable::Normal { normal: -side, within_deg: 20.0 },
            Uncoverable::Box { min: Point3::new(-30.0, 15.0, -30.0), max: Point3::new(30.0, 30.0, 30.0) },
        ],
        convex_hull: HullMode::Never,
        ..Default::default()
    };
    let shells = design_shells(&cube, &opts).unwrap();
    assert!(!shells.is_empty());
    for sh in &shells {
        let m = &sh.target_mesh;
        for &t in &sh.triangles {
            let n = m.normal(t);
            assert!(n.dot(&up()) <= BLOCK_TOL, "triangle {t} faces into the free direction: {n}");
            assert!(n.angle(&-side).to_degrees() > 20.0, "triangle {t} has an uncoverable normal");
            let b = m.barycentre(t);
            assert!(!(b.y >= 15.0), "triangle {t} lies in the uncoverable box: {b}");
        }
        assert!(sh.holdability >= opts.threshold);
    }
}

#[test]
fn uncoverable_triangle_lists_are_respected() {
    let cube = grid_cube(4);
    // Half of the bottom: the other half still stops the cube from sinking.
    let banned: Vec<usize> = faces(&cube, |n| n.z < -0.9).into_iter().filter(|&t| cube.barycentre(t).x < 0.0).collect();
    assert_eq!(banned.len(), 16);
    let opts = FreeFormOptions {
        generated: 4,
        candidates: 2,
        uncoverable: vec![Uncoverable::Triangles(banned.clone())],
        ..Default::default()
    };
    for sh in design_shells(&cube, &opts).unwrap() {
        if sh.target == TargetKind::Surface {
            // The target may be the cube subdivided (it is coarse): the banned squares of the
            // bottom all lie at x < 0, so no covered bottom triangle may lie there.
            for &t in &sh.triangles {
                let (n, b) = (sh.target_mesh.normal(t), sh.target_mesh.barycentre(t));
                assert!(!(n.z < -0.9 && b.x < 0.0), "triangle {t} at {b:?} lies on a banned one");
            }
        }
    }
}

#[test]
fn with_nothing_free_the_shell_holds_every_motion() {
    let cube = grid_cube(3);
    let opts = FreeFormOptions { generated: 4, candidates: 2, ..Default::default() };
    let shells = design_shells(&cube, &opts).unwrap();
    for sh in &shells {
        assert_eq!(sh.target, TargetKind::Surface);
        // Indices are into the shell's own target (the cube, subdivided when coarse).
        let c = unit_contacts(&sh.target_mesh);
        let h = holdability(&c, &sh.triangles, &MotionExclusion::none());
        assert!(h > 0.0);
        assert!(sh.free_motions.is_empty());
    }
}

#[test]
fn everything_uncoverable_is_a_clear_error() {
    let cube = grid_cube(2);
    let opts = FreeFormOptions {
        uncoverable: vec![Uncoverable::Normal { normal: up(), within_deg: 180.0 }],
        convex_hull: HullMode::Never,
        ..Default::default()
    };
    let e = design_shells(&cube, &opts).unwrap_err();
    assert!(matches!(e, FreeFormError::NothingCoverable(_)), "{e}");
}

#[test]
fn an_unreachable_threshold_reports_the_best_value_per_target() {
    // Freeing +z and +x on a cube leaves too little to block: the threshold 1.0 cannot be met.
    let cube = grid_cube(2);
    let opts = FreeFormOptions { free_directions: vec![up(), Vector3::x()], threshold: 1.0, convex_hull: HullMode::Never, ..Default::default() };
    match design_shells(&cube, &opts) {
        Err(e @ FreeFormError::Unreachable { .. }) => {
            assert!(e.to_string().contains("or lower for this object"), "{e}");
            let FreeFormError::Unreachable { best, targets, estimated, .. } = e else { unreachable!() };
            assert!(!estimated);
            assert!(best < 1.0);
            assert!(targets.contains("surface") && targets.contains("extrusion"), "{targets}");
            // The value bounds what the coverable triangles hold from above: just over it
            // nothing grows; half of it does.
            let at = |threshold: f64| design_shells(&cube, &FreeFormOptions { threshold, generated: 4, candidates: 2, ..opts.clone() });
            assert!(matches!(at(1.01 * best), Err(FreeFormError::Unreachable { .. })), "{best}");
            let below = at(0.5 * best);
            assert!(below.as_ref().is_ok_and(|s| !s.is_empty()), "{best}: {:?}", below.map(|s| s.len()));
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
}

#[test]
fn the_open_teapot_and_the_broken_meshes_get_clear_errors() {
    let teapot = load(&common::shared_mesh("public/teapot.obj")).unwrap();
    let e = design_shells(&teapot, &FreeFormOptions::default()).unwrap_err();
    assert!(matches!(e, FreeFormError::OpenMesh { boundary_edges: 160 }), "{e}");
    assert!(e.to_string().contains("160 boundary edges"));
    let holes = load(&common::shared_mesh("bad/bunny_scan_holes.obj")).unwrap();
    assert!(matches!(design_shells(&holes, &FreeFormOptions::default()), Err(FreeFormError::OpenMesh { .. })));
    let fins = load(&common::shared_mesh("bad/spot_nonmanifold.obj")).unwrap();
    let e = design_shells(&fins, &FreeFormOptions::default()).unwrap_err();
    assert!(matches!(e, FreeFormError::NonManifold(3)), "{e}");
    assert!(matches!(design_shells(&Mesh::default(), &FreeFormOptions::default()), Err(FreeFormError::EmptyMesh)));
    let mut nan = grid_cube(1);
    nan.vertices[0].x = f64::NAN;
    assert!(matches!(design_shells(&nan, &FreeFormOptions::default()), Err(FreeFormError::NonFinite(1))));
}

#[test]
fn bad_options_are_refused() {
    let cube = grid_cube(1);
    for opts in [
        FreeFormOptions { threshold: 0.0, ..Default::default() },
        FreeFormOptions { candidates: 50, generated: 40, ..Default::default() },
        FreeFormOptions { free_directions: vec![Vector3::zeros()], ..Default::default() },
        FreeFormOptions { uncoverable: vec![Uncoverable::Triangles(vec![99])], ..Default::default() },
    ] {
        assert!(matches!(design_shells(&cube, &opts), Err(FreeFormError::BadOption(_))));
    }
}

#[test]
fn every_bad_shared_mesh_is_refused_clearly_and_the_valid_quad_mesh_is_held() {
    use autoconnect::mesh::io::{parse_obj, MeshError};
    let path = |r: &str| common::shared_mesh(r);
    // The loader refuses three outright, naming the problem.
    let e = load(&path("bad/boot_truncated.stl")).unwrap_err();
    assert!(matches!(e, MeshError::Truncated { .. }), "{e}");
    let e = load(&path("bad/empty.obj")).unwrap_err();
    assert!(matches!(e, MeshError::Empty { .. }) && e.to_string().contains("no geometry"), "{e}");
    let e = load(&path("bad/bunny_nan.obj")).unwrap_err();
    assert!(matches!(e, MeshError::NonFinite { .. }), "{e}");
    // A caller that parses without the loader's checks still gets a clear error here.
    let raw = parse_obj(&path("bad/bunny_nan.obj"), &std::fs::read(path("bad/bunny_nan.obj")).unwrap()).unwrap();
    let e = design_shells(&raw, &FreeFormOptions::default()).unwrap_err();
    assert!(matches!(e, FreeFormError::NonFinite(3)), "{e}");
    assert!(e.to_string().contains("NaN"), "{e}");
    let e = design_shells(&load(&path("bad/bunny_scan_holes.obj")).unwrap(), &FreeFormOptions::default()).unwrap_err();
    assert!(e.to_string().contains("boundary edges") && e.to_string().contains("Close the holes"), "{e}");
    let e = design_shells(&load(&path("bad/spot_nonmanifold.obj")).unwrap(), &FreeFormOptions::default()).unwrap_err();
    assert!(e.to_string().contains("non-manifold"), "{e}");
    // Quads with negative indices are valid: the same cow, held like public/spot.obj.
    let quads = real("bad/spot_quads_negidx.obj", 70.0, 90.0);
    assert_eq!(quads.triangles.len(), 5856);
    check_real("spot (quads)", &quads, 2, 3);
}

/// A shared mesh scaled to mm and rotated like its reference job.
fn real(rel: &str, scale: f64, rotate_x_deg: f64) -> Mesh {
    let m = load(&common::shared_mesh(rel)).unwrap();
    let rot = Matrix4::from_axis_angle(&Vector3::x_axis(), rotate_x_deg.to_radians());
    m.transformed(&(rot * Matrix4::new_scaling(scale)))
}

fn check_real(name: &str, mesh: &Mesh, n: usize, m: usize) -> std::time::Duration {
    let opts = FreeFormOptions { free_directions: vec![up()], generated: m, candidates: n, seed: 7, ..Default::default() };
    let t0 = std::time::Instant::now();
    let shells = design_shells(mesh, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
    let dt = t0.elapsed();
    assert_eq!(shells.len(), n, "{name}: {} shells", shells.len());
    for (i, a) in shells.iter().enumerate() {
        assert!(a.holdability >= opts.threshold, "{name}: {}", a.holdability);
        assert!(!a.triangles.is_empty());
        for b in &shells[i + 1..] {
            assert!(a.target != b.target || a.triangles != b.triangles, "{name}: duplicate shells");
        }
        for &t in &a.triangles {
            assert!(a.target_mesh.normal(t).z <= BLOCK_TOL, "{name}: a shell triangle blocks lifting");
        }
    }
    let kinds: Vec<_> = shells.iter().map(|s| (s.target, s.triangles.len(), (s.holdability * 1000.0).round() / 1000.0)).collect();
    eprintln!("{name}: {n} of {m} shells in {dt:?}: {kinds:?}");
    for s in &shells {
        eprintln!(
            "{name}: {:?} {} tris, Hbar [{:.4}, {:.4}], growth {:.0} ms, bracket {:.0} ms",
            s.target,
            s.triangles.len(),
            s.holdability,
            s.holdability_upper,
            s.growth_ms,
            s.bracket_ms
        );
    }
    dt
}

#[test]
fn the_mug_lifting_out_gets_distinct_holding_shells() {
    check_real("mug", &real("public/mug.obj", 10.0, 0.0), 3, 6);
}

#[test]
fn the_boot_lifting_out_gets_distinct_holding_shells() {
    check_real("boot", &real("public/boot.obj", 1000.0, 90.0), 3, 6);
}

#[test]
fn the_bunny_and_spot_lifting_out_get_distinct_holding_shells() {
    check_real("bunny", &real("public/bunny.obj", 78.0, 90.0), 3, 6);
    check_real("spot", &real("public/spot.obj", 70.0, 90.0), 3, 6);
}

/// Timing of the full method (40 generated, 9 chosen); run with
/// `cargo test --release --test suite freeform::timing -- --ignored --nocapture`.
#[test]
#[ignore]
fn timing_of_forty_candidates_on_the_real_meshes() {
    for (name, m) in [
        ("mug", real("public/mug.obj", 10.0, 0.0)),
        ("boot", real("public/boot.obj", 1000.0, 90.0)),
        ("bunny", real("public/bunny.obj", 78.0, 90.0)),
        ("spot", real("public/spot.obj", 70.0, 90.0)),
    ] {
        check_real(name, &m, 9, 40);
    }
}


#[test]
fn a_twelve_triangle_box_gets_no_spurious_free_rotation() {
    // Contacts at the centres of a box's two triangles per face would let it turn; targets this
    // coarse are subdivided before growing, so only the user's "up" is free.
    let cube = autoconnect::manifold::Solid::cube([40.0, 30.0, 20.0], true).unwrap().to_mesh();
    assert_eq!(cube.triangles.len(), 12);
    let opts = FreeFormOptions { free_directions: vec![up()], generated: 8, candidates: 2, ..Default::default() };
    let shells = autoconnect::freeform::design_shells(&cube, &opts).unwrap();
    assert!(!shells.is_empty());
    for s in &shells {
        assert_eq!(s.free_motions.len(), 1, "only the user's direction is free: {:?}", s.free_motions);
        assert!(s.holdability >= 0.1);
        assert!(s.target_mesh.triangles.len() > 12, "the target was subdivided");
    }
}

/// Contacts whose `J` are `+-e_k` with weight `w_k` in both senses: the zonotope is a box, so
/// `f(x) = sum_k w_k |x_k|` and its minimum over unit twists is the smallest weight.
fn box_zonotope(w: [f64; 6]) -> Contacts {
    let mut jac = Vec::new();
    let mut area = Vec::new();
    for (k, &wk) in w.iter().enumerate() {
        for s in [1.0, -1.0] {
            let mut j = [0.0; 6];
            j[k] = s;
            jac.push(j);
            area.push(wk);
        }
    }
    let points = vec![[0.0; 3]; jac.len()];
    Contacts { jac, area, points }
}

fn axis(k: usize) -> autoconnect::freeform::Twist {
    autoconnect::freeform::Twist::from_fn(|i, _| if i == k { 1.0 } else { 0.0 })
}

#[test]
fn the_certified_bound_of_a_box_is_its_smallest_side() {
    let w = [0.5, 0.3, 0.9, 0.7, 0.4, 0.8];
    let c = box_zonotope(w);
    let b = certify(&c, &MotionExclusion::none(), &[], &CertifyOptions::default()).unwrap();
    assert!(b.lower <= 0.3 + 1e-12 && b.upper >= 0.3 - 1e-12 && b.upper <= 1.05 * b.lower, "{b:?}");
    assert!(b.twist[1].abs() > 0.99, "weakest along the lightest axis: {:?}", b.twist);
    // Excluding the lightest axis in one sense leaves the other sense: the same minimum.
    let one = MotionExclusion::new(&[], &[axis(1)], FREE_CONE_COSINE);
    let b = certify(&c, &one, &[], &CertifyOptions::default()).unwrap();
    assert!(b.lower <= 0.3 + 1e-12 && b.upper >= 0.3 - 1e-12, "{b:?}");
    assert!(b.twist[1] < -0.99);
    // Excluding it in both senses (a free subspace): with |x_1| = t <= 0.5 the rest goes to
    // the next lightest axis (w = 0.4), f(t) = 0.3 t + 0.4 sqrt(1 - t^2) is concave, so the
    // minimum is at t = 0 or t = 0.5: min(0.4, 0.15 + 0.4 * 0.866) = 0.4.
    let both = MotionExclusion::new(&[axis(1)], &[], FREE_CONE_COSINE);
    let b = certify(&c, &both, &[], &CertifyOptions::default()).unwrap();
    assert!(b.lower <= 0.4 + 1e-12 && b.upper >= 0.4 - 1e-12 && b.upper <= 1.05 * b.lower, "{b:?}");
    // With a much lighter excluded axis the cone's rim wins: w_1 = 0.02, next 0.4:
    // 0.01 + 0.3464 = 0.356, 11% under 0.4, so the 5% bracket must find the rim.
    let c = box_zonotope([0.5, 0.02, 0.9, 0.7, 0.4, 0.8]);
    let b = certify(&c, &both, &[], &CertifyOptions::default()).unwrap();
    let rim = 0.02 * 0.5 + 0.4 * 0.75f64.sqrt();
    assert!(b.lower <= rim + 1e-12 && b.upper >= rim - 1e-12 && b.upper <= 1.05 * b.lower, "{b:?} vs {rim}");
    // Any twist within the 5% bracket is tilted well towards the rim (t = 0 gives 0.4).
    assert!((b.twist[1].abs() - 0.5).abs() < 0.1, "towards the cone's rim: {:?}", b.twist);
}

#[test]
fn a_closed_cylinder_is_held_only_once_its_spin_is_excluded() {
    let cyl = unit_mesh(&cylinder(10.0, 30.0, 24, 3));
    let c = Contacts::from_mesh(&cyl);
    // Nothing excluded: the spin is unblocked, H = 0, and the weakest twist is the spin.
    // (Up to faceting: flat side facets whose barycentres sit off their mid-lines.)
    let b0 = certify(&c, &MotionExclusion::none(), &[], &CertifyOptions::default()).unwrap();
    assert!(b0.twist[2].abs() > 0.99, "the spin: {:?}", b0.twist);
    // The spin found as an intrinsic free motion and excluded in both senses (Eq. 6 cones).
    let free = free_motion::intrinsic_free_motions_of(&cyl, &c);
    assert_eq!(free.len(), 1);
    let excl = MotionExclusion::new(&free, &[], FREE_CONE_COSINE);
    assert_eq!(excl.axes().len(), 2);
    let b = certify(&c, &excl, &[], &CertifyOptions::default()).unwrap();
    assert!(b.complete && b.lower > 0.01 && b.upper <= 1.05 * b.lower, "{b:?}");
    assert!(excl.allows(&b.twist));
    // Blocking grows away from the spin, so the weakest allowed twist sits on a cone's rim.
    assert!((b.twist[2].abs() - 0.5).abs() < 0.05, "{:?}", b.twist);
    // Measured: 0.0054 against 0.062 on 24 facets.
    assert!(b0.upper < 0.15 * b.lower, "the spin blocks {} against {} once excluded", b0.upper, b.lower);
}

#[test]
fn the_lower_bound_never_exceeds_the_blocking_at_ten_thousand_random_allowed_twists() {
    use rand::{Rng, SeedableRng};
    let mug = unit_mesh(&real("public/mug.obj", 10.0, 0.0));
    let c = Contacts::from_mesh(&mug);
    let lower_half: Vec<usize> = (0..mug.triangles.len()).filter(|&t| mug.barycentre(t).z < 0.0 && mug.normal(t).z <= BLOCK_TOL).collect();
    let shell = c.gather(&lower_half);
    let excl = MotionExclusion::new(&[], &[translation(&up())], FREE_CONE_COSINE);
    let b = certify(&shell, &excl, &[], &CertifyOptions::default()).unwrap();
    assert!(b.complete && b.upper <= 1.05 * b.lower, "{b:?}");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut tested = 0;
    while tested < 10_000 {
        let x = autoconnect::freeform::Twist::from_fn(|_, _| (0..6).map(|_| rng.gen::<f64>() - 0.5).sum::<f64>()).normalize();
        if !excl.allows(&x) {
            continue;
        }
        tested += 1;
        assert!(shell.blocking(&x) >= b.lower, "f = {} below the certified lower bound {}", shell.blocking(&x), b.lower);
    }
}

#[test]
fn a_motion_the_coverable_part_cannot_block_is_excluded_instead_of_failing() {
    // A cube lifted out, with its +x side uncoverable: nothing coverable can stop it sliding
    // out along +x. That one-way free motion is excluded (and reported) rather than making
    // the threshold unreachable.
    let cube = grid_cube(3);
    let opts = FreeFormOptions {
        free_directions: vec![up()],
        uncoverable: vec![Uncoverable::Normal { normal: Vector3::x(), within_deg: 10.0 }],
        convex_hull: HullMode::Never,
        generated: 4,
        candidates: 2,
        ..Default::default()
    };
    let shells = design_shells(&cube, &opts).unwrap();
    assert!(!shells.is_empty());
    for s in &shells {
        assert!(s.holdability >= opts.threshold && s.holdability_upper >= s.holdability);
        let slide = s.free_motions.iter().any(|m| m[3] > 0.9 && m[0].abs() + m[1].abs() + m[2].abs() < 0.5);
        assert!(slide, "+x is reported free: {:?}", s.free_motions);
        // The shell never blocks +x, so the exclusion is what lets it count as holding.
        let x = translation(&Vector3::x());
        assert!(!s.exclusion.allows(&x));
    }
}

/// The old local search against the certified bracket on the chosen shells of the real meshes,
/// with the certification time; run with
/// `cargo test --release --test suite freeform::certified_table -- --ignored --nocapture`.
#[test]
#[ignore]
fn certified_table_of_the_real_meshes() {
    for (name, m) in [
        ("mug", real("public/mug.obj", 10.0, 0.0)),
        ("boot", real("public/boot.obj", 1000.0, 90.0)),
        ("bunny", real("public/bunny.obj", 78.0, 90.0)),
    ] {
        let opts = FreeFormOptions { free_directions: vec![up()], generated: 40, candidates: 9, seed: 7, ..Default::default() };
        let t0 = std::time::Instant::now();
        let shells = design_shells(&m, &opts).unwrap();
        eprintln!("{name}: design {:?}", t0.elapsed());
        for (i, s) in shells.iter().enumerate() {
            let unit = s.target_mesh.transformed(&s.surface.frame.to_unit());
            let c = Contacts::from_mesh(&unit).gather(&s.triangles);
            let t = std::time::Instant::now();
            let b = certify(&c, &s.exclusion, &[], &CertifyOptions::default()).unwrap();
            let dt = t.elapsed();
            let local = autoconnect::freeform::min_blocking(&c, &s.exclusion, &[]).unwrap().value;
            eprintln!(
                "{name} #{i} {:?} {} tris: Hbar [{:.4}, {:.4}], H [{:.5}, {:.5}] in {} cells, {:.0} ms; local search {:.5} ({:+.0}%)",
                s.target,
                s.triangles.len(),
                s.holdability,
                s.holdability_upper,
                b.lower,
                b.upper,
                b.cells,
                dt.as_secs_f64() * 1e3,
                local,
                100.0 * (local / b.upper - 1.0)
            );
        }
    }
}

/// `touch_estimate` on a sphere: a target that is the object itself leaves every contact in
/// reach (the whole surface holds at any threshold); a target standing 30% off it leaves none.
#[test]
fn the_touch_estimate_counts_only_object_triangles_within_reach_of_the_target() {
    use autoconnect::freeform::{touch_estimate, SurfaceHoldability};
    let ball = unit_mesh(&sphere(20.0, 32, 16));
    let contacts = Contacts::from_mesh(&ball);
    let excl = MotionExclusion::new(&free_motion::intrinsic_free_motions_of(&ball, &contacts), &[translation(&up())], FREE_CONE_COSINE);
    let full = certify(&contacts, &excl, &[], &CertifyOptions::default()).unwrap();
    let frame = UnitFrame::of(&ball).unwrap();
    let surface = SurfaceHoldability { mesh: ball.clone(), frame, exclusion: excl, full: (full.lower, full.upper) };
    assert_eq!(touch_estimate(&ball, &ball, &contacts, &surface, 0.01, 0.9), None, "the object itself reaches 0.9 of itself");
    let off = ball.transformed(&Matrix4::new_scaling(1.3));
    assert_eq!(touch_estimate(&off, &ball, &contacts, &surface, 0.01, 0.1), Some(0.0), "nothing lies within reach");
    // Half the sphere in reach (a target made of its lower half): somewhere between.
    let lower = Mesh {
        vertices: ball.vertices.clone(),
        triangles: (0..ball.triangles.len()).filter(|&t| ball.barycentre(t).z < 0.0).map(|t| ball.triangles[t]).collect(),
    };
    let held = touch_estimate(&lower, &ball, &contacts, &surface, 1e-3, 0.99).expect("the lower half holds less than the whole");
    assert!(held > 0.0 && held < 0.99, "{held}");
    assert_eq!(touch_estimate(&lower, &ball, &contacts, &surface, 1e-3, 0.5 * held), None);
}

/// The boot lifted out upwards: its extrusion's walls stand off the boot above the toe, so a
/// printed solid there touches too little of it (its finished solids were certified at 0.0155
/// after 47 minutes of thickening). With the finished-solid check's reach given, the job is
/// refused while preparing its targets; with an unrealistic 10 mm reach the same shells grow.
#[test]
fn a_target_whose_solids_cannot_touch_enough_of_the_object_is_not_grown_on() {
    use autoconnect::freeform::SolidTouch;
    let boot = real("public/boot.obj", 1000.0, 90.0);
    let with = |reach_mm: f64| FreeFormOptions {
        free_directions: vec![up()],
        generated: 40,
        candidates: 9,
        seed: 7,
        solid_touch: Some(SolidTouch { reach_mm, threshold: 0.1 }),
        ..Default::default()
    };
    match design_shells(&boot, &with(1.5)) {
        Err(e @ FreeFormError::Unreachable { .. }) => {
            let text = e.to_string();
            assert!(text.contains("bounds the finished solids from above") && !text.contains("or lower for this object"), "{text}");
            let FreeFormError::Unreachable { best, targets, estimated, .. } = e else { unreachable!() };
            assert!(estimated);
            assert!(best < 0.1, "{best}");
            assert!(targets.contains("extrusion") && targets.contains("estimated for its finished solid"), "{targets}");
            // The surface's value is bracketed, not the witness that settled its decision (0.092).
            let surface: f64 = targets.split("surface ").nth(1).and_then(|t| t.split(',').next()).and_then(|v| v.parse().ok()).unwrap();
            assert!(surface < 0.05, "{targets}");
        }
        other => panic!("expected the boot's targets refused, got {:?}", other.map(|s| s.len())),
    }
    let shells = design_shells(&boot, &with(10.0)).unwrap();
    assert!(shells.iter().all(|s| s.target == TargetKind::Extrusion && s.holdability >= 0.1));
    // The mug's extrusion, where finished solids do pass, is kept at its 1 mm grid step.
    let mug = real("public/mug.obj", 10.0, 0.0);
    let opts = FreeFormOptions { solid_touch: Some(SolidTouch { reach_mm: 1.0, threshold: 0.1 }), ..with(1.0) };
    let shells = design_shells(&mug, &opts).unwrap();
    assert!(shells.iter().any(|s| s.target == TargetKind::Extrusion));
}

#[test]
fn a_solid_touch_reach_that_is_not_positive_is_refused() {
    use autoconnect::freeform::SolidTouch;
    let opts = FreeFormOptions { free_directions: vec![up()], solid_touch: Some(SolidTouch { reach_mm: -1.0, threshold: 0.1 }), ..Default::default() };
    let err = design_shells(&sphere(20.0, 16, 8), &opts).unwrap_err();
    assert!(err.to_string().contains("solid touch reach -1 mm"), "{err}");
}
