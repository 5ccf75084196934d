//! Integration tests: solids (free-form shells thickened into printable solids, verified,
//! split into removable parts with snap-fits).

use crate::common;
use autoconnect::freeform::thicken::{solidify, ShellSolidOptions};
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

#[test]
#[ignore]
fn debug_inspect() {
    let a = 20.0;
    let cube = cube(a);
    let cup = select(&cube, |t| cube.normal(t).z < 0.5);
    let opts = ShellSolidOptions::default();
    let solid = solidify(&cube, &cup, &opts).unwrap();
    let b = solid.bbox();
    eprintln!("cup vol {:.0} bbox {:?}", solid.volume(), b);
    let hi = solid.vertices.iter().filter(|p| p.z > 10.0 && p.x.abs() < 10.0 && p.y.abs() < 10.0).count();
    eprintln!("above top inside footprint: {hi}");
    for zc in [9.0, 10.0, 10.5, 11.0, 11.5, 12.0, 12.5, 13.0] {
        let n = solid.vertices.iter().filter(|p| p.z > zc).count();
        eprintln!("z > {zc}: {n}");
    }
    // Volume above z=10: clip with manifold
    let s = Solid::from_mesh(&solid).unwrap();
    let (up, down) = s.split_by_plane([0.0, 0.0, 1.0], 10.0).unwrap();
    eprintln!("vol above 10: {:.1}, below {:.1}", up.volume(), down.volume());
    let (up, _) = s.split_by_plane([0.0, 0.0, -1.0], 10.0).unwrap();
    let (l, _) = up.split_by_plane([0.0, 0.0, 1.0], -10.0).unwrap();
    eprintln!("vol between -10 and 10: {:.1} (expect faces 4*400*3 = 4800 + 4 vert edges 641)", l.volume());
    let (bot, _) = s.split_by_plane([0.0, 0.0, -1.0], -10.0).unwrap();
    eprintln!("vol below -10: {:.1} (expect 1200 + 641 + 68.6)", bot.volume());
    let rep = clearance_report(&cube, &solid);
    eprintln!("{rep:?}");
    let lid = select(&cube, |t| cube.normal(t).z > -0.5);
    let solid = solidify(&cube, &lid, &ShellSolidOptions::default()).unwrap();
    let up = Vector3::z();
    eprintln!("lid vol {:.0} bbox {:?}", solid.volume(), solid.bbox());
    eprintln!("up {} down {}", slides_out(&cube, &solid, &up, escape_distance(&cube, &solid, &up)), slides_out(&cube, &solid, &-up, escape_distance(&cube, &solid, &-up)));
    let mug = mug();
    let r = check::inspect(&mug);
    eprintln!("mug {r:?} bbox {:?}", mug.bbox());
}

#[test]
#[ignore]
fn debug_values() {
    let cube = cube(20.0);
    let cup = select(&cube, |t| cube.normal(t).z < 0.5);
    let vals = autoconnect::freeform::thicken::debug_region(&cube, &cup, &ShellSolidOptions::default());
    let mut edge: Vec<_> = vals.iter().filter(|(p, _)| (p.z - 10.0).abs() < 1e-9 && (p.x - 10.0).abs() < 1e-9).collect();
    edge.sort_by(|a, b| a.0.y.partial_cmp(&b.0.y).unwrap());
    for (p, v) in &edge { eprintln!("edge y {:.2} g {:.3}", p.y, v); }
    let mut line: Vec<_> = vals.iter().filter(|(p, _)| (p.y).abs() < 0.8 && ((p.z - 10.0).abs() < 1e-9 || (p.x - 10.0).abs() < 1e-9)).collect();
    line.sort_by(|a, b| (a.0.x - a.0.z).partial_cmp(&(b.0.x - b.0.z)).unwrap());
    for (p, v) in &line { eprintln!("line {:.2} {:.2} {:.2} g {:.3}", p.x, p.y, p.z, v); }
    eprintln!("n {}", vals.len());
}

#[test]
#[ignore]
fn debug_top() {
    let cube = cube(20.0);
    let cup = select(&cube, |t| cube.normal(t).z < 0.5);
    let vals = autoconnect::freeform::thicken::debug_region(&cube, &cup, &ShellSolidOptions::default());
    let top: Vec<_> = vals.iter().filter(|(p, _)| (p.z - 10.0).abs() < 1e-9).collect();
    eprintln!("top vertices {}", top.len());
    for (p, v) in top.iter().filter(|(p, _)| p.x.abs() < 9.99 && p.y.abs() < 9.99) { eprintln!("{:.2} {:.2} g {:.2}", p.x, p.y, v); }
}

#[test]
#[ignore]
fn debug_over() {
    let cube = cube(20.0);
    let cup = select(&cube, |t| cube.normal(t).z < 0.5);
    let solid = solidify(&cube, &cup, &ShellSolidOptions::default()).unwrap();
    let mut over: Vec<_> = solid.vertices.iter().filter(|p| p.z > 10.0 && p.x.abs() < 10.0 && p.y.abs() < 10.0).map(|p| (10.0 - p.x.abs().max(p.y.abs()), p)).collect();
    over.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
    for (d, p) in over.iter().take(30) { eprintln!("inset {:.2} at {:.2} {:.2} {:.2}", d, p.x, p.y, p.z); }
    // slice at y = 0: vertices near the plane
    let mut sl: Vec<_> = solid.vertices.iter().filter(|p| p.y.abs() < 0.3 && p.x > 5.0 && p.z > 5.0).collect();
    sl.sort_by(|a, b| a.z.partial_cmp(&b.z).unwrap());
    for p in sl { eprintln!("slice {:.2} {:.2} {:.2}", p.x, p.y, p.z); }
}

#[test]
#[ignore]
fn debug_gvals() {
    let cube = cube(20.0);
    let cup = select(&cube, |t| cube.normal(t).z < 0.5);
    let pts: Vec<_> = [(10.13, 13.2), (11.15, 12.62), (12.0, 12.0), (12.95, 10.92), (9.0, 11.7), (10.5, 11.0)].iter().map(|&(x, z)| nalgebra::Point3::new(x, 0.0, z)).collect();
    let g = autoconnect::freeform::thicken::debug_g(&cube, &cup, &ShellSolidOptions::default(), &pts);
    for (p, v) in pts.iter().zip(g) { eprintln!("{:.2} {:.2}: {:?}", p.x, p.z, v); }
}

#[test]
#[ignore]
fn debug_mug() {
    use autoconnect::freeform::bvh::TriangleBvh;
    let mug = mug();
    let b = mug.bbox();
    let zmid = b.center().z;
    let patch = select(&mug, |t| mug.barycentre(t).z < zmid && mug.normal(t).z < 0.2);
    let opts = ShellSolidOptions::default();
    let solid = solidify(&mug, &patch, &opts).unwrap();
    let ob = TriangleBvh::with_robust_signs(&mug);
    eprintln!("unreliable {}", ob.unreliable_count());
    let sb = TriangleBvh::new(&solid);
    for p in &solid.vertices { let d = ob.signed_distance(p, 10.0).unwrap_or(10.0); if d < 0.1 { let n = ob.nearest(p, 10.0).unwrap(); eprintln!("solid v d {d:.3} at {:.2} {:.2} {:.2} w {} tri {}", p.x, p.y, p.z, ob.winding(p), n.triangle); } }
    for p in &mug.vertices { if sb.contains(p) { let n = sb.nearest(p, 10.0).unwrap(); eprintln!("mug v inside solid at {:.2} {:.2} {:.2}, mug winding {} depth {:.3}", p.x, p.y, p.z, ob.winding(p), n.distance); } }
    let mut cnt = 0;
    for t in 0..solid.triangles.len() { if ob.hits_swept_triangle(&solid.corners(t), &Vector3::zeros()) { cnt += 1; if cnt < 20 { let c = solid.barycentre(t); eprintln!("tri hit at {:.2} {:.2} {:.2} d {:?}", c.x, c.y, c.z, ob.signed_distance(&c, 10.0)); } } }
    eprintln!("{cnt} solid triangles hit the mug");
}

#[test]
#[ignore]
fn debug_mug_selfx() {
    use autoconnect::freeform::bvh::TriangleBvh;
    let mug = mug();
    let ob = TriangleBvh::new(&mug);
    let mut hits = Vec::new();
    for t in 0..mug.triangles.len() {
        let c = mug.corners(t);
        let m = mug.barycentre(t);
        let r = c.iter().map(|p| (p - m).norm()).fold(0.0, f64::max);
        let mut cand = Vec::new();
        ob.for_each_within(&m, r + 1e-9, |u, _, _| {
            let shares = mug.triangles[u].iter().any(|a| mug.triangles[t].iter().any(|b| mug.vertices[*a as usize] == mug.vertices[*b as usize]));
            if !shares { cand.push(u); }
        });
        if cand.is_empty() { continue; }
        let sub = mug.submesh(&cand);
        if TriangleBvh::new(&sub).hits_swept_triangle(&c, &Vector3::zeros()) { hits.push(t); }
    }
    eprintln!("{} self-intersecting triangles", hits.len());
    for &t in hits.iter().take(40) { eprintln!("  {t} at {:?}", mug.barycentre(t).coords.as_slice()); }
}

#[test]
#[ignore]
fn debug_mug_spot() {
    use autoconnect::freeform::bvh::TriangleBvh;
    let mug = mug();
    let ob = TriangleBvh::with_robust_signs(&mug);
    for c in [nalgebra::Point3::new(47.24, -7.51, -19.57), nalgebra::Point3::new(-40.2, 14.5, -35.3), nalgebra::Point3::new(17.80, -24.44, -37.79)] {
        eprintln!("around {c:?}");
        let mut list = Vec::new();
        ob.for_each_within(&c, 3.0, |t, _, d2| list.push((d2.sqrt(), t)));
        list.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
        for (d, t) in list.iter().take(14) { let n = mug.normal(*t); eprintln!("  t {t} d {d:.2} area {:.2} n {:.2} {:.2} {:.2} bc {:?}", mug.triangle_area(*t), n.x, n.y, n.z, mug.barycentre(*t).coords.as_slice()); }
        // Probe along the axes: signed distance profile
        for dir in [Vector3::x(), Vector3::y(), Vector3::z()] {
            let prof: Vec<String> = (-8..=8).map(|i| { let p = c + dir * (i as f64 * 0.5); format!("{:.1}", ob.signed_distance(&p, 20.0).unwrap_or(99.0)) }).collect();
            eprintln!("  profile {:?}: {}", dir.as_slice(), prof.join(" "));
        }
    }
}
