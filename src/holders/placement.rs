//! Where a mechanical holder sits: its frame on the labelled shape, the lever arm of the held
//! weight about its rotation axis, and its anchor (where the rod attaches) and extent, both
//! evaluated from the holder library (the .scad modules are the source of truth).

use super::checks::{self, Body, CheckFailure};
use super::fit::{self, Footprint};
use super::optimize::HolderDesign;
use super::sides::SideDesign;
use super::HolderKind;
use crate::geom::{frame_matrix, perpendicular_pair};
use crate::mesh::Mesh;
use crate::render;
use crate::scene::{Scene, Shape};
use nalgebra::{Matrix4, Point3, Vector3};
use std::path::{Path, PathBuf};

/// Why a holder's anchor or extent could not be evaluated from the library.
#[derive(Debug, thiserror::Error)]
pub enum PlacementError {
    /// The library's `<kind>_anchor(...)` call failed.
    #[error("{file}: cannot evaluate {call}: {source}")]
    Anchor {
        /// The holder module file.
        file: PathBuf,
        /// The call evaluated.
        call: String,
        /// The evaluator's error.
        source: render::lang::ScadError,
    },
    /// The anchor function returned something other than `[pos, dir]`.
    #[error("{file}: {call} returned {value} instead of [pos, dir]")]
    AnchorShape {
        /// The holder module file.
        file: PathBuf,
        /// The call evaluated.
        call: String,
        /// What it returned.
        value: String,
    },
    /// Rendering the holder module alone failed.
    #[error("{kind}: cannot render the module alone")]
    Render {
        /// Holder type name.
        kind: &'static str,
        /// The renderer's error.
        source: render::RenderError,
    },
}

/// The holder frame (holder local -> world) and the fit dimensions by shape field, for a holder
/// of `kind` on `shape` at the labelled point (a pipe's or bar's `point` on its axis, a board
/// edge's `point`; on a plane, the foot of `toward`, the shortest rod), turned so its anchor
/// faces `toward`.
pub fn holder_frame(kind: HolderKind, shape: &Shape, toward: &Point3<f64>) -> (Matrix4<f64>, Vec<(&'static str, f64)>) {
    let perp = |axis: &Vector3<f64>, o: &Point3<f64>| -> Vector3<f64> {
        let d = toward - o;
        let p = d - axis * d.dot(axis);
        if p.norm() > 1e-6 {
            p.normalize()
        } else {
            perpendicular_pair(axis).0
        }
    };
    match shape {
        Shape::Cylinder { point, axis, diameter } => {
            let o = *point;
            let x = perp(axis, &o);
            (frame_matrix(&x, &axis.cross(&x), axis, &o), vec![("diameter", *diameter)])
        }
        Shape::RectPrism { point, axis, width_dir, width, height } => {
            let o = *point;
            let hdir = axis.cross(width_dir);
            let want = perp(axis, &o);
            // Candidate "out" directions and the half extent along them / across them.
            let options = [
                (hdir, *height, *width),
                (-hdir, *height, *width),
                (*width_dir, *width, *height),
                (-width_dir, *width, *height),
            ];
            let (out, along_out, across) = options
                .into_iter()
                .max_by(|a, b| a.0.dot(&want).total_cmp(&b.0.dot(&want)))
                .expect("four options");
            match kind {
                HolderKind::ToggleClamp => {
                    // Board frame: x = bar axis (edge), y = out, z = x cross y; the edge face at y = 0.
                    let z = axis.cross(&out);
                    let oo = o + out * (along_out / 2.0);
                    (frame_matrix(axis, &out, &z, &oo), vec![("thickness", across)])
                }
                _ => {
                    // Bar frame: z = axis, y = out, x = y cross z; box_w along x, box_h along y.
                    let x = out.cross(axis);
                    (frame_matrix(&x, &out, axis, &o), vec![("width", across), ("height", along_out)])
                }
            }
        }
        Shape::BoxEdge { point, edge, outward, up, thickness } => {
            let o = *point;
            (frame_matrix(edge, outward, up, &o), vec![("thickness", *thickness)])
        }
        Shape::Plane { point, normal } => {
            let o = toward - normal * (toward - point).dot(normal);
            let (u, v) = perpendicular_pair(normal);
            (frame_matrix(&u, &v, normal, &o), vec![])
        }
    }
}

/// The lever arm `l` (mm) of the worst-case load about the holder's rotation axis: the
/// distance from the held centre of mass `com` to that axis, so a force of the held weight's
/// size applied perpendicular to the arm (the method's worst case, any direction, not just
/// gravity's) turns the holder with `l * m * g`. The axis is the pipe/bar axis (local z
/// through the frame origin) for pipe and box clamps and the board edge (local x) for the
/// toggle clamp. A suction cup peels about axes in its face (local x-y plane) through its
/// centre; the farthest such axis from `com` is at `|com - centre|`.
pub fn lever_arm_mm(kind: HolderKind, pose: &Matrix4<f64>, com: &Point3<f64>) -> f64 {
    let o = Point3::new(pose[(0, 3)], pose[(1, 3)], pose[(2, 3)]);
    let col = |j: usize| Vector3::new(pose[(0, j)], pose[(1, j)], pose[(2, j)]).normalize();
    let d = com - o;
    let off_axis = |axis: Vector3<f64>| (d - axis * d.dot(&axis)).norm();
    match kind {
        HolderKind::SnapPipeClamp | HolderKind::CamPipeClamp | HolderKind::StrapPipeClamp | HolderKind::SnapBoxClamp => off_axis(col(2)),
        HolderKind::ToggleClamp => off_axis(col(0)),
        HolderKind::SuctionCup => d.norm(),
    }
}

/// The `name = value, ...` argument list of a design, as .scad text.
fn scad_arguments(design: &HolderDesign) -> String {
    design.arguments().iter().map(|(n, v)| format!("{n} = {}", crate::assembly::num(*v))).collect::<Vec<_>>().join(", ")
}

/// The anchor (rod attachment point and outward direction) of a placed mechanical holder in
/// world coordinates, from the library's `<kind>_anchor(...)` in `lib` (the staged `lib/`).
pub fn anchor_world(lib: &Path, design: &HolderDesign, pose: &Matrix4<f64>) -> Result<(Point3<f64>, Vector3<f64>), PlacementError> {
    let file = lib.join("holders").join(format!("{}.scad", design.kind.name()));
    let call = format!("{}_anchor({})", design.kind.name(), scad_arguments(design));
    let v = render::lang::eval_expression(&file, &call)
        .map_err(|source| PlacementError::Anchor { file: file.clone(), call: call.clone(), source })?;
    let (p, d) = match &v {
        render::lang::Value::Vector(items) if items.len() == 2 => (items[0].as_vec3(), items[1].as_vec3()),
        _ => (None, None),
    };
    let (Some(p), Some(d)) = (p, d) else {
        return Err(PlacementError::AnchorShape { file, call, value: v.to_echo_string() });
    };
    let p = pose.transform_point(&Point3::from(p));
    let d = pose.transform_vector(&Vector3::from(d)).normalize();
    Ok((p, d))
}

/// Smallest clear distance (mm) between two holders' rod pads along the rod.
pub const MIN_ROD_GAP_MM: f64 = 2.0;

/// Step (mm) by which a base holder slides further when it still cuts into the held object.
const SLIDE_STEP_MM: f64 = 2.5;

/// Most steps tried per slide direction (80 steps: 200 mm).
const SLIDE_STEPS: usize = 80;

/// The holder module at `pose`, rendered alone by the embedded engine (world mm). `root` is
/// the folder holding `lib/`.
pub fn placed_mesh(root: &Path, design: &HolderDesign, pose: &Matrix4<f64>) -> Result<Mesh, PlacementError> {
    let kind = design.kind.name();
    let src = format!("use <lib/holders/{kind}.scad>\n{kind}({});\n", scad_arguments(design));
    let mesh = render::render_source(&src, &root.join("holder.scad"), &[]).map_err(|source| PlacementError::Render { kind, source })?;
    Ok(mesh.transformed(pose))
}

/// The footprint of a placed holder on its shape: its frame origin, and half its extent along
/// the direction it may slide (`slide`, unit).
fn footprint(mesh: &Mesh, pose: &Matrix4<f64>, slide: &Vector3<f64>) -> Footprint {
    let centre = Point3::new(pose[(0, 3)], pose[(1, 3)], pose[(2, 3)]);
    let (lo, hi) = extent_along(mesh, slide);
    Footprint { centre, half_size_mm: ((hi - lo) / 2.0).max(1.0) }
}

/// The smallest and largest `p . d` over a mesh's vertices.
fn extent_along(mesh: &Mesh, d: &Vector3<f64>) -> (f64, f64) {
    mesh.vertices.iter().map(|p| p.coords.dot(d)).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
}

/// One candidate's two sides after placement on the real objects.
#[derive(Clone, Debug)]
pub struct PlacedPair {
    /// Held and base designs as placed (a base holder may have slid along its surface).
    pub sides: [SideDesign; 2],
    /// World anchors (rod attachment point, outward direction) of the mechanical sides.
    pub anchors: [Option<(Point3<f64>, Vector3<f64>)>; 2],
    /// The placed mechanical holders rendered alone (world mm).
    pub holder_meshes: [Option<Mesh>; 2],
    /// Geometric checks that failed.
    pub failures: Vec<CheckFailure>,
    /// What was changed to make the pair fit (for the report's warnings).
    pub notes: Vec<String>,
}

/// True when two placed holders run into each other: their rod pads face each other closer
/// than [`MIN_ROD_GAP_MM`], or either mesh reaches into the other.
fn holders_clash(meshes: [&Mesh; 2], anchors: [(Point3<f64>, Vector3<f64>); 2]) -> bool {
    let [(pa, da), (pb, db)] = anchors;
    if (pb - pa).dot(&da) < MIN_ROD_GAP_MM || (pa - pb).dot(&db) < MIN_ROD_GAP_MM {
        return true;
    }
    let body = Body::Mesh(meshes[1], Box::new(crate::mesh::bvh::TriangleBvh::with_robust_signs(meshes[1])));
    checks::contact(meshes[0], &body).depth_mm > 0.0
}

/// Places a candidate's sides on the scene's objects (`bodies[i]`: object `i` as a body) and
/// checks them: each mechanical holder's anchor from the library, the labelled dimension
/// measured on the mesh under it ([`fit::check`]), and the holder touching the object it grips
/// without cutting into either object ([`checks::check_holder`]). Two mechanical holders that
/// run into each other make the base holder slide along its surface (the pipe or bar axis, the
/// board edge, within the plane), against gravity first, until they sit side by side on the
/// mesh; when no slide stays on the mesh the pair fails with the reason.
pub fn place_pair(root: &Path, scene: &Scene, sides: [SideDesign; 2], bodies: &[Option<Body>; 2]) -> Result<PlacedPair, PlacementError> {
    let lib = root.join("lib");
    let objects = [&scene.held, &scene.base];
    let mut sides = sides;
    let mut anchors = [None, None];
    let mut holder_meshes: [Option<Mesh>; 2] = [None, None];
    for i in 0..2 {
        if let SideDesign::Mechanical { design, pose, .. } = &sides[i] {
            anchors[i] = Some(anchor_world(&lib, design, pose)?);
            holder_meshes[i] = Some(placed_mesh(root, design, pose)?);
        }
    }
    let mut failures = Vec::new();
    let mut notes = Vec::new();
    if let (
        [SideDesign::Mechanical { .. }, SideDesign::Mechanical { design: d1, pose: p1, shape: s1, area: area1 }],
        [Some(a0), Some(a1)],
        [Some(m0), Some(m1)],
    ) = (&sides, anchors, &holder_meshes)
    {
        if holders_clash([m0, m1], [a0, a1]) {
            let shape = s1;
            let mut tried = Vec::new();
            // The smallest slide along the surface that clears the held holder, keeps the base
            // holder on its mesh and off the held object.
            let mut best: Option<(Matrix4<f64>, Mesh, f64)> = None;
            for dir in slide_options(shape, &(a1.0 - a0.0), &scene.gravity) {
                let (_, held_hi) = extent_along(m0, &dir);
                let (base_lo, _) = extent_along(m1, &dir);
                let first = held_hi - base_lo + MIN_ROD_GAP_MM;
                let towards = format!("towards [{:.2}, {:.2}, {:.2}]", tidy(dir.x), tidy(dir.y), tidy(dir.z));
                // Past the held holder, then further in steps until the base holder is clear
                // of the held object too, or runs off its mesh.
                for step in 0..SLIDE_STEPS {
                    let shift = first + step as f64 * SLIDE_STEP_MM;
                    if best.as_ref().is_some_and(|b| b.2 <= shift) {
                        break;
                    }
                    let t = Matrix4::new_translation(&(dir * shift));
                    let (pose, mesh) = (t * p1, m1.transformed(&t));
                    let slide = checks::slide_direction(shape, &dir);
                    if let Some(m) = &objects[1].mesh {
                        if let Err(e) = fit::check(m, shape, &footprint(&mesh, &pose, &slide)) {
                            tried.push(format!("{shift:.1} mm {towards}: {e}"));
                            break;
                        }
                    }
                    if let Some(held_body) = &bodies[0] {
                        let c = checks::contact(&mesh, held_body);
                        if c.depth_mm > checks::NO_CONTACT_MM {
                            if step + 1 == SLIDE_STEPS {
                                tried.push(format!("up to {shift:.1} mm {towards} it still cuts {:.1} mm into '{}'", c.depth_mm, objects[0].name));
                            }
                            continue;
                        }
                    }
                    best = Some((pose, mesh, shift));
                    break;
                }
            }
            match best {
                Some((pose, mesh, shift)) => {
                    notes.push(format!(
                        "the holders on '{}' and '{}' would overlap; the {} on '{}' was moved {shift:.1} mm along its {}",
                        objects[0].name,
                        objects[1].name,
                        d1.kind.name(),
                        objects[1].name,
                        slide_name(shape)
                    ));
                    let design = d1.clone();
                    anchors[1] = Some(anchor_world(&lib, &design, &pose)?);
                    holder_meshes[1] = Some(mesh);
                    // The shape's point follows the holder (a slide along the surface).
                    let moved = Vector3::new(pose[(0, 3)] - p1[(0, 3)], pose[(1, 3)] - p1[(1, 3)], pose[(2, 3)] - p1[(2, 3)]);
                    let mut shape = shape.clone();
                    match &mut shape {
                        Shape::Cylinder { point, .. } | Shape::RectPrism { point, .. } | Shape::BoxEdge { point, .. } | Shape::Plane { point, .. } => {
                            *point += moved
                        }
                    }
                    sides[1] = SideDesign::Mechanical { design, pose, shape, area: area1.clone() };
                }
                None => failures.push(CheckFailure::Placement(format!(
                    "the holders on '{}' and '{}' overlap, and the {} on '{}' cannot slide along its {} to make room ({})",
                    objects[0].name,
                    objects[1].name,
                    d1.kind.name(),
                    objects[1].name,
                    slide_name(shape),
                    tried.join("; ")
                ))),
            }
        }
    }
    for i in 0..2 {
        let (SideDesign::Mechanical { pose, shape, .. }, Some(mesh)) = (&sides[i], &holder_meshes[i]) else { continue };
        let o = objects[i];
        if let Some(m) = &o.mesh {
            let slide = checks::slide_direction(shape, &Vector3::new(pose[(0, 0)], pose[(1, 0)], pose[(2, 0)]));
            if let Err(problem) = fit::check(m, shape, &footprint(mesh, pose, &slide)) {
                failures.push(CheckFailure::Fit { object: o.name.clone(), problem });
            }
        }
        if let Some(gripped) = &bodies[i] {
            let other = bodies[1 - i].as_ref().map(|b| (objects[1 - i].name.as_str(), b));
            failures.extend(checks::check_holder(mesh, (&o.name, gripped), other));
        }
    }
    Ok(PlacedPair { sides, anchors, holder_meshes, failures, notes })
}

/// The directions a holder on `shape` may slide to make room, best first: both senses of a
/// pipe's or bar's axis or a board's edge (against gravity first), or on a plane four
/// directions in it (`away`, from the other holder, made parallel to the plane, and the
/// perpendicular one, both senses).
fn slide_options(shape: &Shape, away: &Vector3<f64>, gravity: &Vector3<f64>) -> Vec<Vector3<f64>> {
    let d = checks::slide_direction(shape, away);
    match shape {
        Shape::Plane { normal, .. } => {
            let e = normal.cross(&d);
            vec![d, e, -e, -d]
        }
        _ => {
            let up = d.dot(&-gravity);
            let first = if up.abs() > 1e-9 { d * up.signum() } else if away.dot(&d) < 0.0 { -d } else { d };
            vec![first, -first]
        }
    }
}

/// `x` rounded to 0.01 without a sign on zero, for messages.
fn tidy(x: f64) -> f64 {
    (x * 100.0).round() / 100.0 + 0.0
}

/// What a holder on `shape` slides along, in words.
fn slide_name(shape: &Shape) -> &'static str {
    match shape {
        Shape::Cylinder { .. } | Shape::RectPrism { .. } => "axis",
        Shape::BoxEdge { .. } => "board edge",
        Shape::Plane { .. } => "plane",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bike light job: the light's centre of mass 70 mm above a handlebar along y. Gravity
    /// points straight at the bar, so its own moment is zero, but a knock sideways turns the
    /// light round the bar with 70 mm of lever: l = 70 mm for every pipe clamp.
    #[test]
    fn the_lever_arm_is_the_distance_to_the_rotation_axis_whatever_gravity_does() {
        let bar = Shape::Cylinder { point: Point3::origin(), axis: Vector3::y(), diameter: 25.4 };
        let com = Point3::new(0.0, 0.0, 70.0);
        for kind in [HolderKind::SnapPipeClamp, HolderKind::CamPipeClamp, HolderKind::StrapPipeClamp] {
            let (pose, _) = holder_frame(kind, &bar, &com);
            assert!((lever_arm_mm(kind, &pose, &com) - 70.0).abs() < 1e-9, "{kind:?}");
        }
        // Moving along the axis does not change the distance to it.
        let off = Point3::new(0.0, 30.0, 70.0);
        let (pose, _) = holder_frame(HolderKind::StrapPipeClamp, &bar, &Point3::origin());
        assert!((lever_arm_mm(HolderKind::StrapPipeClamp, &pose, &off) - 70.0).abs() < 1e-9);
        // A cup on a wall peels about an axis in its face: the whole distance counts.
        let wall = Shape::Plane { point: Point3::new(0.0, 40.0, 0.0), normal: -Vector3::y() };
        let (pose, _) = holder_frame(HolderKind::SuctionCup, &wall, &Point3::origin());
        assert!((lever_arm_mm(HolderKind::SuctionCup, &pose, &Point3::new(0.0, 0.0, 30.0)) - 50.0).abs() < 1e-9);
    }
}
