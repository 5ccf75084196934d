//! Pictures of jobs and candidates: glue between the pipeline and [`crate::preview`].
//!
//! * [`job_scene`] / [`write_job_preview`]: the two objects as placed, their labelled standard
//!   shapes as translucent primitives, the held object's centre of mass, gravity and every free
//!   direction as arrows (`autoconnect preview`).
//! * [`candidate_scene`] / [`write_previews`]: after `connect`, one PNG per candidate (objects
//!   grey, the connector split by colour into mechanical holder, free-form shell or printed
//!   object, and rod), the contact sheet `gallery.png` and the self-contained `index.html`.
//!
//! The pictures stage reads the typed [`Report`] and the candidates' rendered meshes only; it
//! never calls back into the pipeline.

use crate::mesh::bvh::TriangleBvh;
use crate::mesh::io::{self, MeshError};
use crate::mesh::union_find::triangle_components;
use crate::mesh::{Aabb, Mesh};
use crate::preview::html::standard_commands;
use crate::preview::{contact_sheet, palette, render_views, write_index_html, CandidateCard, GalleryPage, Item, PreviewError, View};
use crate::render::RenderError;
use crate::report::{CandidateEntry, HolderReport, Report};
use crate::scene::{PlacedObject, Scene};
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Why pictures could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PictureError {
    /// A candidate's connector mesh could not be read.
    #[error("candidate {0}")]
    Mesh(String, #[source] MeshError),
    /// A candidate without a rendered mesh could not be rendered now.
    #[error("candidate {0}")]
    Render(String, #[source] RenderError),
    /// A picture or the page could not be written.
    #[error("{}", .0.display())]
    Write(PathBuf, #[source] PreviewError),
}

/// The views of every picture (front, side, isometric).
pub const VIEWS: [View; 3] = [View::Front, View::Side, View::Iso];
/// Size of one view tile, pixels.
pub const TILE_PX: (u32, u32) = (360, 300);
/// Columns of the contact sheet.
pub const SHEET_COLUMNS: usize = 3;

/// Grey of the objects in candidate pictures.
const OBJECT_GREY: [u8; 3] = [170, 170, 170];
/// Colour of the held object's mechanical holder (holder-library modules).
pub const HOLDER_COLOR: [u8; 3] = [230, 126, 34];
/// Colour of the base object's mechanical holder.
pub const BASE_HOLDER_COLOR: [u8; 3] = [192, 57, 90];
/// Colour of the gravity arrow in placement previews.
pub const GRAVITY_COLOR: [u8; 3] = [200, 30, 30];
/// Colour of the centre-of-mass marker in placement previews.
pub const COM_COLOR: [u8; 3] = [250, 200, 0];
/// Colour of free-direction arrows in placement previews.
pub const FREE_COLOR: [u8; 3] = [30, 120, 200];
/// Colour of free-form shells and printed objects.
pub const SHELL_COLOR: [u8; 3] = [66, 133, 214];
/// Colour of the verdict line of a candidate that failed a check.
pub const INVALID_COLOR: [u8; 3] = [192, 20, 20];
/// Colour of rods.
pub const ROD_COLOR: [u8; 3] = [46, 160, 90];

/// Bounding box of everything the objects occupy (meshes, else shape points).
fn objects_bbox(scene: &Scene) -> Aabb {
    let mut bb = Aabb::empty();
    for o in [&scene.held, &scene.base] {
        if let Some(m) = &o.mesh {
            bb = bb.union(&m.bbox());
        }
        bb.grow(&o.reference_point());
    }
    bb
}

/// Extent (mm) used to draw shapes without a mesh: the scene's size, at least 60 mm.
fn shape_extent(scene: &Scene) -> f64 {
    let s = objects_bbox(scene).size();
    s.x.max(s.y).max(s.z).max(60.0)
}

/// A short label of an object's labelled shape, e.g. `cylinder D25.4`.
fn shape_label(o: &PlacedObject) -> String {
    match &o.shape {
        Some(s) => format!("{}: {}", o.name, s.type_name()),
        None => o.name.clone(),
    }
}

/// Items for the two objects: meshes (grey or their palette colour) and labelled shapes as
/// translucent primitives, plus their legend entries. Objects named in `skip` are left out
/// (a printed object is drawn as part of the connector).
fn object_items(scene: &Scene, grey: bool, skip: &[String]) -> (Vec<Item>, Vec<([u8; 3], String)>) {
    let extent = shape_extent(scene);
    let mut items = Vec::new();
    let mut legend = Vec::new();
    for (i, o) in [&scene.held, &scene.base].into_iter().enumerate() {
        if skip.contains(&o.name) {
            continue;
        }
        let role = if i == 0 { "held" } else { "base" };
        let color = if grey { OBJECT_GREY } else { palette(i + 6) };
        if let Some(m) = &o.mesh {
            items.push(Item::Mesh { mesh: m.clone(), color, alpha: if grey { 0.55 } else { 1.0 }, label: Some(o.name.clone()) });
            if !grey {
                legend.push((color, format!("{} ({role}): mesh", o.name)));
            }
        }
        if let (false, Some(det)) = (grey, &o.detection) {
            // The standard shapes found on the mesh, labelled (src/preview/detected.rs).
            items.extend(crate::preview::detected::detected_items(det, |k| palette(k + 1)));
            if !det.shapes.is_empty() {
                legend.push((palette(1), format!("{}: {} detected shape(s)", o.name, det.shapes.len())));
            }
        }
        if let Some(s) = &o.shape {
            let proxy = s.proxy_mesh(extent, 48);
            let alpha = if o.mesh.is_some() { 0.3 } else { 0.45 };
            let c = if grey { OBJECT_GREY } else { palette(i * 3 + 1) };
            items.push(Item::ghost(proxy, c, alpha, &shape_label(o)));
            if !grey {
                legend.push((c, format!("{} ({role}): {}", o.name, s.type_name())));
            }
        }
    }
    if grey && !items.is_empty() {
        legend.push((OBJECT_GREY, "objects".to_string()));
    }
    (items, legend)
}

/// Free directions of an object as unit vectors (world frame).
fn free_directions(o: &PlacedObject) -> &[Vector3<f64>] {
    &o.shell.options.free_directions
}

/// The placement preview of a job: objects, shapes, centre of mass, gravity, free directions.
pub fn job_scene(scene: &Scene) -> crate::preview::Scene {
    let (mut items, mut legend) = object_items(scene, false, &[]);
    let size = shape_extent(scene);
    let com = scene.held.center_of_mass;
    items.push(Item::Marker {
        at: com,
        color: COM_COLOR,
        label: Some(format!("centre of mass, {} kg", scene.held.mass_kg)),
    });
    items.push(Item::Arrow {
        from: com,
        dir: scene.gravity,
        length_mm: size * 0.35,
        color: GRAVITY_COLOR,
        label: Some("gravity".into()),
    });
    for o in [&scene.held, &scene.base] {
        for d in free_directions(o) {
            let from = o.reference_point();
            items.push(Item::Arrow {
                from,
                dir: *d,
                length_mm: size * 0.3,
                color: FREE_COLOR,
                label: Some(format!("free {} [{:.2}, {:.2}, {:.2}]", o.name, d.x, d.y, d.z)),
            });
        }
    }
    legend.push((GRAVITY_COLOR, "gravity".into()));
    legend.push((COM_COLOR, "centre of mass".into()));
    if items.iter().any(|i| matches!(i, Item::Arrow { color, .. } if *color == FREE_COLOR)) {
        legend.push((FREE_COLOR, "free direction".into()));
    }
    crate::preview::Scene { items, title: Some(format!("{} (units: mm)", scene.settings.job_name)), legend, label_views: Vec::new() }
}

/// Writes the placement preview PNG of a job to `out` (refuses an existing file without `force`).
pub fn write_job_preview(scene: &Scene, out: &Path, force: bool) -> Result<(), PictureError> {
    let img = render_views(&job_scene(scene), &VIEWS, TILE_PX);
    img.save_png(out, force).map_err(|e| PictureError::Write(out.to_path_buf(), e))
}

/// Distance from `p` to the segment `a`-`b`.
fn segment_distance(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared().max(1e-12)).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// Splits a rendered connector into (holder, shell/printed, rod) meshes by where each triangle
/// lies: on a rod's surface, on one of `solids` (shells, printed objects), or else on a holder.
pub fn split_connector(connector: &Mesh, solids: &[Mesh], rods: &[crate::rod::Rod]) -> [Mesh; 3] {
    let trees: Vec<TriangleBvh> = solids.iter().filter(|m| !m.is_empty()).map(TriangleBvh::new).collect();
    let class: Vec<u8> = (0..connector.triangles.len())
        .into_par_iter()
        .map(|t| {
            let c = connector.barycentre(t);
            let on_rod = rods.iter().any(|r| {
                let (a, b) = (Point3::from(r.from), Point3::from(r.to));
                segment_distance(&c, &a, &b) <= r.radius_mm * 1.02 + 0.05
            });
            if trees.iter().any(|tr| tr.nearest(&c, 0.05).is_some()) {
                1
            } else if on_rod {
                2
            } else {
                0
            }
        })
        .collect();
    let pick = |k: u8| {
        let idx: Vec<usize> = class.iter().enumerate().filter(|(_, c)| **c == k).map(|(i, _)| i).collect();
        connector.submesh(&idx)
    };
    [pick(0), pick(1), pick(2)]
}

/// One coloured part of a candidate's connector, as drawn in its picture.
#[derive(Clone, Debug)]
pub struct ConnectorPart {
    /// The part's triangles (world mm).
    pub mesh: Mesh,
    /// Its colour.
    pub color: [u8; 3],
    /// What it is, e.g. `can: strap_pipe_clamp`, `rod r 3.2`.
    pub label: String,
}

/// Distance from `p` to an object's surface: its shape when it has one, else its mesh.
fn object_distance(o: &PlacedObject, tree: Option<&TriangleBvh>, p: &Point3<f64>) -> f64 {
    if let Some(s) = &o.shape {
        return s.signed_distance(p).abs();
    }
    tree.and_then(|t| t.nearest(p, f64::INFINITY)).map(|n| n.distance).unwrap_or(f64::INFINITY)
}

/// Splits a candidate's connector into coloured parts: the rod, each free-form shell or printed
/// object (the triangles lying on `solids[i]`), and the mechanical holders, each connected
/// holder piece attributed to the object it lies closer to (held side [`HOLDER_COLOR`], base
/// side [`BASE_HOLDER_COLOR`]).
pub fn connector_parts(scene: &Scene, entry: &CandidateEntry, connector: &Mesh, solids: &[Mesh]) -> Vec<ConnectorPart> {
    let connector = if connector.vertices.len() >= 2 * connector.triangles.len() && !connector.triangles.is_empty() {
        connector.weld(1e-7 * connector.bbox().size().norm().max(1e-9))
    } else {
        connector.clone()
    };
    let [holder, shell, rod] = split_connector(&connector, solids, &entry.rods);
    let mut parts = Vec::new();
    // Holders: per connected piece, the nearer object (area-weighted vote of its triangles).
    if !holder.is_empty() {
        let objects = [&scene.held, &scene.base];
        let trees: Vec<Option<TriangleBvh>> =
            objects.iter().map(|o| if o.shape.is_none() { o.mesh.as_ref().map(TriangleBvh::new) } else { None }).collect();
        let mut side_tris: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
        // Per triangle: the nearer object. A piece that is (nearly) all one side's goes to that
        // side whole (tabs and bolts pointing at the other object stay with their holder);
        // pieces where two holders touch keep the per-triangle split.
        let side: Vec<usize> = (0..holder.triangles.len())
            .into_par_iter()
            .map(|t| {
                let c = holder.barycentre(t);
                let d: Vec<f64> = (0..2).map(|i| object_distance(objects[i], trees[i].as_ref(), &c)).collect();
                usize::from(d[1] < d[0])
            })
            .collect();
        for comp in triangle_components(&holder) {
            let mut area = [0.0; 2];
            for &t in &comp {
                area[side[t]] += holder.triangle_area(t);
            }
            let total = (area[0] + area[1]).max(1e-300);
            if area[1] / total < 0.15 {
                side_tris[0].extend(comp);
            } else if area[0] / total < 0.15 {
                side_tris[1].extend(comp);
            } else {
                for t in comp {
                    side_tris[side[t]].push(t);
                }
            }
        }
        for (i, tris) in side_tris.iter().enumerate() {
            if tris.is_empty() {
                continue;
            }
            let name = &objects[i].name;
            let kind = entry
                .mechanical()
                .find(|h| &h.object == name)
                .map(|h| h.kind.name())
                .or_else(|| entry.holders.iter().find(|h| h.object() == name).map(|h| h.type_name()))
                .unwrap_or("holder");
            parts.push(ConnectorPart {
                mesh: holder.submesh(tris),
                color: if i == 0 { HOLDER_COLOR } else { BASE_HOLDER_COLOR },
                label: format!("{name}: {kind}"),
            });
        }
    }
    if !shell.is_empty() {
        let names: Vec<String> = entry
            .holders
            .iter()
            .filter_map(|h| match h {
                HolderReport::FreeForm(f) => Some(format!("{}: shell", f.object)),
                HolderReport::Printed(p) => Some(format!("{}: printed", p.object)),
                HolderReport::Mechanical(_) => None,
            })
            .collect();
        let label = if names.is_empty() { "shell".to_string() } else { names.join(", ") };
        parts.push(ConnectorPart { mesh: shell, color: SHELL_COLOR, label });
    }
    if !rod.is_empty() {
        parts.push(ConnectorPart { mesh: rod, color: ROD_COLOR, label: format!("rod r {:.1}", entry.rod.radius_mm) });
    }
    parts
}

/// The picture of one candidate: objects grey and translucent, the connector coloured by part.
pub fn candidate_scene(scene: &Scene, entry: &CandidateEntry, connector: &Mesh, solids: &[Mesh]) -> crate::preview::Scene {
    let printed: Vec<String> = entry
        .holders
        .iter()
        .filter_map(|h| match h {
            HolderReport::Printed(p) => Some(p.object.clone()),
            _ => None,
        })
        .collect();
    let (mut items, grey) = object_items(scene, true, &printed);
    let mut legend = Vec::new();
    if !entry.valid {
        let why: Vec<&str> = entry.failed_checks.iter().map(|f| f.detail.as_str()).collect();
        legend.push((INVALID_COLOR, format!("INVALID: {}", why.join("; "))));
    }
    for p in connector_parts(scene, entry, connector, solids) {
        legend.push((p.color, p.label.clone()));
        items.push(Item::Mesh { mesh: p.mesh, color: p.color, alpha: 1.0, label: Some(p.label) });
    }
    legend.extend(grey);
    let types: Vec<&str> = entry.holders.iter().map(|h| h.type_name()).collect();
    crate::preview::Scene {
        items,
        title: Some(format!(
            "{}{}: {}, {:.0} mm³, {:.1} g, rod r {:.1} mm",
            entry.id,
            if entry.valid { "" } else { " INVALID" },
            types.join(" + "),
            entry.volume_mm3,
            entry.mass_g,
            entry.rod.radius_mm
        )),
        legend,
        label_views: vec![View::Iso],
    }
}

/// `x` with at most 3 decimals and no trailing zeros (`8`, `2.5`, `0.125`).
fn short_number(x: f64) -> String {
    let s = format!("{x:.3}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { &s };
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// One holder line for the gallery card, e.g. `light: snap_pipe_clamp (pipe_d 25.4, wall_t 3.1)`.
fn holder_line(h: &HolderReport) -> String {
    let mut s = format!("{}: {}", h.object(), h.type_name());
    match h {
        HolderReport::Mechanical(m) if !m.params.0.is_empty() => {
            let ps: Vec<String> = m.params.0.iter().map(|(k, x)| format!("{k} {}", short_number(*x))).collect();
            s += &format!(" ({})", ps.join(", "));
        }
        HolderReport::FreeForm(f) => s += &format!(" (holdability {:.3})", f.holdability),
        _ => {}
    }
    s
}

/// The connector mesh of a candidate: its rendered STL when there is one, else the assembly
/// rendered now with the embedded engine.
fn connector_mesh(root: &Path, entry: &CandidateEntry) -> Result<Mesh, PictureError> {
    if let Some(stl) = &entry.files.stl {
        return io::load(&root.join(stl)).map_err(|e| PictureError::Mesh(entry.id.clone(), e));
    }
    crate::render::render_file(&root.join(&entry.files.assembly), &[], crate::render::Engine::Embedded)
        .map_err(|e| PictureError::Render(entry.id.clone(), e))
}

/// Writes every candidate's `preview.png`, the contact sheet `gallery.png` and `index.html`
/// into the (fresh) output folder `root`. `parts[i]` are candidate `i`'s shells and printed
/// objects (world mm), used to colour them apart from holders.
pub fn write_previews(root: &Path, scene: &Scene, report: &Report, parts: &[Vec<Mesh>]) -> Result<(), PictureError> {
    let images: Vec<(String, crate::preview::Image)> = report
        .candidates
        .par_iter()
        .enumerate()
        .map(|(i, entry)| {
            let connector = connector_mesh(root, entry)?;
            let solids = parts.get(i).map(|v| v.as_slice()).unwrap_or(&[]);
            let img = render_views(&candidate_scene(scene, entry, &connector, solids), &VIEWS, TILE_PX);
            let path = root.join(&entry.id).join("preview.png");
            img.save_png(&path, true).map_err(|e| PictureError::Write(path, e))?;
            Ok((entry.id.clone(), img))
        })
        .collect::<Result<_, PictureError>>()?;
    let sheet = contact_sheet(&images, SHEET_COLUMNS);
    let sheet_path = root.join("gallery.png");
    sheet.save_png(&sheet_path, true).map_err(|e| PictureError::Write(sheet_path, e))?;

    let mut free: Vec<[f64; 3]> = Vec::new();
    for o in [&scene.held, &scene.base] {
        free.extend(free_directions(o).iter().map(|d| [d.x, d.y, d.z]));
    }
    let cards = report
        .candidates
        .iter()
        .map(|c| {
            let assembly = c.files.assembly.clone();
            let mesh = c.files.stl.clone();
            let mesh_out = mesh.clone().unwrap_or_else(|| format!("{}/connector.stl", c.id));
            CandidateCard {
                id: c.id.clone(),
                image: format!("{}/preview.png", c.id),
                holders: c.holders.iter().map(holder_line).collect(),
                printed_volume_mm3: c.volume_mm3,
                mass_g: c.mass_g,
                grip_margin: c.grip_margin,
                holdability: c.holdability,
                rod_radius_mm: c.rod.radius_mm,
                free_directions: free.clone(),
                commands: standard_commands(&assembly, &mesh_out),
                assembly,
                mesh,
                valid: c.valid,
                problems: c.failed_checks.iter().map(|f| f.detail.clone()).collect(),
                print: c.print.clone(),
            }
        })
        .collect();
    let page = GalleryPage {
        title: format!("autoconnect: {} candidate connectors", report.candidates.len()),
        job_name: report.job.clone(),
        seed: report.seed,
        candidates: cards,
    };
    write_index_html(root, &page, true).map_err(|e| PictureError::Write(root.join("index.html"), e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers_have_no_trailing_zeros() {
        assert_eq!(short_number(8.0), "8");
        assert_eq!(short_number(2.5), "2.5");
        assert_eq!(short_number(0.1234), "0.123");
        assert_eq!(short_number(-0.0001), "0");
    }

    #[test]
    fn touching_pieces_are_separate_components_only_when_they_share_no_vertex() {
        let a = crate::preview::primitives::cuboid(&Point3::origin(), &Point3::new(1.0, 1.0, 1.0));
        let b = crate::preview::primitives::cuboid(&Point3::new(3.0, 0.0, 0.0), &Point3::new(4.0, 1.0, 1.0));
        let mut m = a.clone();
        let off = m.vertices.len() as u32;
        m.vertices.extend(b.vertices.iter().copied());
        m.triangles.extend(b.triangles.iter().map(|t| t.map(|v| v + off)));
        let c = triangle_components(&m);
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].len() + c[1].len(), m.triangles.len());
    }
}
