//! What a preview shows ([`Scene`] of [`Item`]s) and how it becomes tiles: one orthographic,
//! auto-fitted tile per [`View`], side by side, each with its name, a millimetre scale bar and an
//! axis triad.
//!
//! Per tile: opaque meshes (and 3-D arrows, as shaded cylinder + cone) are z-buffered with
//! Gouraud shading (crease-aware corner normals, one directional light from the upper left plus
//! ambient); silhouettes, object borders and creases are darkened in screen space; translucent
//! meshes are then blended back to front with their silhouette/crease edges drawn as lines
//! (hidden parts fainter); markers and labels go on top.

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use super::camera::{Camera, View};
use super::font::{draw_text, fit_text, text_width};
use super::image::{Image, Rgb};
use super::overlay::{axis_triad, scale_bar, LabelPlacer};
use super::primitives;
use super::raster::{Framebuffer, ScreenVertex};
use crate::mesh::Mesh;

/// One thing to draw, in world millimetres.
#[derive(Clone, Debug)]
pub enum Item {
    /// A triangle mesh; `alpha` < 1 draws it translucent (after every opaque item).
    Mesh {
        /// The mesh, already placed in the world frame.
        mesh: Mesh,
        /// Base colour.
        color: [u8; 3],
        /// Opacity, 0..=1 (values >= 0.999 are opaque).
        alpha: f32,
        /// Text drawn at the mesh's on-screen centre.
        label: Option<String>,
    },
    /// A 3-D arrow (shaded cylinder + cone) of `length_mm` from `from` along `dir`.
    Arrow {
        /// Tail point.
        from: Point3<f64>,
        /// Direction (any non-zero length).
        dir: Vector3<f64>,
        /// Overall length, mm.
        length_mm: f64,
        /// Colour.
        color: [u8; 3],
        /// Text drawn beyond the tip.
        label: Option<String>,
    },
    /// A point marker (a disc of fixed pixel size, always visible).
    Marker {
        /// Position.
        at: Point3<f64>,
        /// Colour.
        color: [u8; 3],
        /// Text drawn beside the marker.
        label: Option<String>,
    },
}

impl Item {
    /// An opaque, unlabelled mesh.
    pub fn mesh(mesh: Mesh, color: [u8; 3]) -> Item {
        Item::Mesh { mesh, color, alpha: 1.0, label: None }
    }

    /// A translucent, labelled mesh (e.g. the object a holder grips).
    pub fn ghost(mesh: Mesh, color: [u8; 3], alpha: f32, label: &str) -> Item {
        Item::Mesh { mesh, color, alpha, label: Some(label.to_string()) }
    }
}

/// Everything one picture shows.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// The items, drawn opaque first, then translucent, then markers.
    pub items: Vec<Item>,
    /// Optional caption strip above the tiles.
    pub title: Option<String>,
    /// Colour key drawn as a line of swatches under the title (adds [`LEGEND_H`]); empty = none.
    pub legend: Vec<([u8; 3], String)>,
    /// Views in which mesh labels are drawn (empty = every view). Arrow and marker labels are
    /// drawn in every view.
    pub label_views: Vec<View>,
}

/// A distinct, print-friendly colour for the `i`-th part of a picture.
pub fn palette(i: usize) -> [u8; 3] {
    const P: [[u8; 3]; 8] = [
        [66, 133, 214],
        [230, 126, 34],
        [46, 160, 90],
        [192, 57, 90],
        [142, 90, 200],
        [200, 170, 40],
        [40, 170, 180],
        [130, 130, 130],
    ];
    P[i % P.len()]
}

/// Height of the title strip drawn above the tiles when [`Scene::title`] is set.
pub const TITLE_H: u32 = 24;
/// Height of the legend line drawn under the title when [`Scene::legend`] is not empty.
pub const LEGEND_H: u32 = 16;
/// Smallest tile side accepted; smaller requests are enlarged to this.
pub const MIN_TILE: u32 = 32;
const HEADER_H: f64 = 20.0;
const FOOTER_H: f64 = 22.0;
const MARGIN: f64 = 8.0;
const CREASE_DEG: f64 = 35.0;
const OUTLINE_CREASE_DEG: f32 = 40.0;

/// A mesh ready for any view: finite, valid triangles with face and corner normals.
struct Prepared {
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
    face_n: Vec<Vector3<f64>>,
    corner_n: Vec<[Vector3<f64>; 3]>,
    color: [u8; 3],
    alpha: f32,
    label: Option<String>,
    /// Where the label goes: `None` = mesh centre; `Some(p)` = beyond that world point.
    label_at: Option<Point3<f64>>,
    /// Edges `(a, b, face, other face)` for translucent outlines (empty for opaque meshes).
    edges: Vec<(u32, u32, u32, u32)>,
    /// Drawn last, over everything else (arrows: a diagram must show them even inside objects).
    on_top: bool,
}

struct PreparedScene {
    meshes: Vec<Prepared>,
    markers: Vec<(Point3<f64>, [u8; 3], Option<String>)>,
    points: Vec<Point3<f64>>,
    title: Option<String>,
    label_views: Vec<View>,
}

fn finite(p: &Point3<f64>) -> bool {
    p.x.is_finite() && p.y.is_finite() && p.z.is_finite()
}

/// Keeps triangles whose indices are valid and corners finite; welds triangle soups so that
/// smooth surfaces shade smoothly.
fn clean(mesh: &Mesh) -> Mesh {
    let n = mesh.vertices.len();
    let keep: Vec<usize> = (0..mesh.triangles.len())
        .filter(|&t| mesh.triangles[t].iter().all(|&i| (i as usize) < n && finite(&mesh.vertices[i as usize])))
        .collect();
    let m = mesh.submesh(&keep);
    if !m.triangles.is_empty() && m.vertices.len() >= 2 * m.triangles.len() {
        let d = m.bbox().size().norm();
        return m.weld(1e-6 * d.max(1e-9));
    }
    m
}

fn prepare_mesh(mesh: &Mesh, color: [u8; 3], alpha: f32, label: Option<String>) -> Prepared {
    let m = clean(mesh);
    let face_s: Vec<Vector3<f64>> = (0..m.triangles.len()).map(|t| m.scaled_normal(t)).collect();
    let face_n: Vec<Vector3<f64>> = face_s.iter().map(|n| n.try_normalize(1e-300).unwrap_or_else(Vector3::zeros)).collect();
    // Incident faces per vertex (CSR).
    let nv = m.vertices.len();
    let mut start = vec![0usize; nv + 1];
    for t in &m.triangles {
        for &v in t {
            start[v as usize + 1] += 1;
        }
    }
    for i in 0..nv {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut inc = vec![0u32; 3 * m.triangles.len()];
    for (f, t) in m.triangles.iter().enumerate() {
        for &v in t {
            inc[fill[v as usize]] = f as u32;
            fill[v as usize] += 1;
        }
    }
    let cos_crease = CREASE_DEG.to_radians().cos();
    let corner_n = m
        .triangles
        .iter()
        .enumerate()
        .map(|(f, t)| {
            t.map(|v| {
                let mut acc = Vector3::zeros();
                for &g in &inc[start[v as usize]..start[v as usize + 1]] {
                    if face_n[g as usize].dot(&face_n[f]) >= cos_crease {
                        acc += face_s[g as usize];
                    }
                }
                acc.try_normalize(1e-300).unwrap_or(face_n[f])
            })
        })
        .collect();
    let edges = if alpha < 0.999 { edge_list(&m) } else { Vec::new() };
    Prepared { vertices: m.vertices, triangles: m.triangles, face_n, corner_n, color, alpha, label, label_at: None, edges, on_top: false }
}

/// Undirected edges with their one or two faces (`u32::MAX` when there is no second face).
fn edge_list(m: &Mesh) -> Vec<(u32, u32, u32, u32)> {
    let mut half: Vec<(u32, u32, u32)> = Vec::with_capacity(3 * m.triangles.len());
    for (f, t) in m.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            half.push((a.min(b), a.max(b), f as u32));
        }
    }
    half.sort_unstable();
    let mut out = Vec::new();
    let mut i = 0;
    while i < half.len() {
        let (a, b, f) = half[i];
        let mut j = i + 1;
        while j < half.len() && half[j].0 == a && half[j].1 == b {
            j += 1;
        }
        // Two faces: an ordinary edge; one: boundary; more: non-manifold, outline it.
        let g = if j - i == 2 { half[i + 1].2 } else { u32::MAX };
        out.push((a, b, f, g));
        i = j;
    }
    out
}

fn prepare(scene: &Scene) -> PreparedScene {
    let mut meshes = Vec::new();
    let mut markers = Vec::new();
    let mut points = Vec::new();
    let mut raw = Aabb3::default();
    for it in &scene.items {
        match it {
            Item::Mesh { mesh, .. } => mesh.vertices.iter().for_each(|p| raw.grow(p)),
            Item::Arrow { from, dir, length_mm, .. } => {
                raw.grow(from);
                if let Some(d) = dir.try_normalize(1e-300) {
                    raw.grow(&(from + d * *length_mm));
                }
            }
            Item::Marker { at, .. } => raw.grow(at),
        }
    }
    let diag = raw.diag();
    for it in &scene.items {
        match it {
            Item::Mesh { mesh, color, alpha, label } => {
                let a = if alpha.is_finite() { alpha.clamp(0.0, 1.0) } else { 1.0 };
                if a > 0.0 {
                    meshes.push(prepare_mesh(mesh, *color, a, label.clone()));
                }
            }
            Item::Arrow { from, dir, length_mm, color, label } => {
                let len = *length_mm;
                let shaft = (0.035 * len).max(0.006 * diag);
                let head_r = 2.4 * shaft;
                let head_len = (0.28 * len).min(6.0 * head_r).max(0.0);
                let m = primitives::arrow(from, dir, len, shaft, head_r, head_len, 20);
                let mut p = prepare_mesh(&m, *color, 1.0, label.clone());
                if let Some(d) = dir.try_normalize(1e-300) {
                    p.label_at = Some(from + d * len);
                }
                p.on_top = true;
                if !p.triangles.is_empty() {
                    meshes.push(p);
                }
            }
            Item::Marker { at, color, label } => {
                if finite(at) {
                    markers.push((*at, *color, label.clone()));
                }
            }
        }
    }
    for m in &meshes {
        points.extend_from_slice(&m.vertices);
    }
    points.extend(markers.iter().map(|m| m.0));
    PreparedScene { meshes, markers, points, title: scene.title.clone(), label_views: scene.label_views.clone() }
}

/// A bounding box over finite points (small helper for the arrow sizing).
#[derive(Default)]
struct Aabb3 {
    b: Option<(Point3<f64>, Point3<f64>)>,
}
impl Aabb3 {
    fn grow(&mut self, p: &Point3<f64>) {
        if !finite(p) {
            return;
        }
        self.b = Some(match self.b {
            None => (*p, *p),
            Some((lo, hi)) => (lo.inf(p), hi.sup(p)),
        });
    }
    fn diag(&self) -> f64 {
        self.b.map(|(lo, hi)| (hi - lo).norm()).unwrap_or(0.0)
    }
}

fn to_f32(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Z-buffers the triangles of one opaque mesh (Gouraud shaded, two-sided) with object id `id`.
fn draw_opaque(
    fb: &mut Framebuffer,
    m: &Prepared,
    pr: &[(f32, f32, f32)],
    id: u32,
    back: &Vector3<f64>,
    shade: &dyn Fn(&Vector3<f64>) -> f64,
) {
    let base = m.color.map(|c| c as f32);
    for (t, tri) in m.triangles.iter().enumerate() {
        let fnrm = m.face_n[t];
        let s = if fnrm.dot(back) < 0.0 { -1.0 } else { 1.0 };
        let mut sv = [ScreenVertex { x: 0.0, y: 0.0, z: 0.0, color: [0.0; 3] }; 3];
        for k in 0..3 {
            let (x, y, z) = pr[tri[k] as usize];
            let l = shade(&(m.corner_n[t][k] * s)) as f32;
            sv[k] = ScreenVertex { x, y, z, color: base.map(|c| c * l) };
        }
        fb.triangle(&sv, to_f32(&(fnrm * s)), id);
    }
}

/// Renders one `w` x `h` tile of the prepared scene.
fn render_tile(ps: &PreparedScene, view: View, w: u32, h: u32) -> Image {
    let (wf, hf) = (w as f64, h as f64);
    let rect = (MARGIN, HEADER_H + 2.0, (wf - 2.0 * MARGIN).max(1.0), (hf - HEADER_H - FOOTER_H - 4.0).max(1.0));
    let cam = Camera::fit(view, ps.points.iter(), rect);
    let mut fb = Framebuffer::new(w, h, Rgb::BACKGROUND);
    let (right, up, back) = (cam.right, cam.up, cam.back);
    let light = (right * -0.35 + up * 0.6 + back * 0.72).normalize();
    let shade = |n: &Vector3<f64>| 0.34 + 0.66 * n.dot(&light).max(0.0);

    // Opaque pass.
    let mut projected: Vec<Vec<(f32, f32, f32)>> = Vec::with_capacity(ps.meshes.len());
    for (mi, m) in ps.meshes.iter().enumerate() {
        let pr: Vec<(f32, f32, f32)> = m
            .vertices
            .iter()
            .map(|p| {
                let q = cam.project(p);
                (q.x as f32, q.y as f32, q.depth as f32)
            })
            .collect();
        if m.alpha >= 0.999 && !m.on_top {
            draw_opaque(&mut fb, m, &pr, mi as u32 + 1, &back, &shade);
        }
        projected.push(pr);
    }
    let depth_tol = (4.0 / cam.px_per_mm) as f32;
    fb.outline(depth_tol, OUTLINE_CREASE_DEG.to_radians().cos(), 0.42);

    // Translucent pass: every translucent triangle of every mesh, back to front. Surfaces
    // within `coincide` of the opaque ones (a holder hugging its object) do not veil them.
    let coincide = (1.5 / cam.px_per_mm) as f32;
    let mut tris: Vec<(f32, usize, usize)> = Vec::new();
    for (mi, m) in ps.meshes.iter().enumerate() {
        if m.alpha < 0.999 {
            let pr = &projected[mi];
            for (t, tri) in m.triangles.iter().enumerate() {
                let z = tri.iter().map(|&v| pr[v as usize].2).sum::<f32>() / 3.0;
                tris.push((z, mi, t));
            }
        }
    }
    tris.sort_by(|a, b| b.0.total_cmp(&a.0));
    for &(_, mi, t) in &tris {
        let m = &ps.meshes[mi];
        let pr = &projected[mi];
        let tri = m.triangles[t];
        let n = m.face_n[t];
        let n = if n.dot(&back) < 0.0 { -n } else { n };
        let l = (0.6 + 0.4 * n.dot(&light).max(0.0)) as f32;
        let sv = tri.map(|v| {
            let (x, y, z) = pr[v as usize];
            ScreenVertex { x, y, z, color: [0.0; 3] }
        });
        fb.translucent_triangle(&sv, m.color.map(|c| c as f32 * l), m.alpha, coincide);
    }
    let cos_edge = (OUTLINE_CREASE_DEG as f64).to_radians().cos();
    for (mi, m) in ps.meshes.iter().enumerate() {
        if m.alpha >= 0.999 {
            continue;
        }
        let pr = &projected[mi];
        let ink = Rgb(m.color).scaled(0.55);
        for &(a, b, f, g) in &m.edges {
            let draw = if g == u32::MAX {
                true
            } else {
                let (nf, ng) = (m.face_n[f as usize], m.face_n[g as usize]);
                (nf.dot(&back) > 0.0) != (ng.dot(&back) > 0.0) || nf.dot(&ng) < cos_edge
            };
            if draw {
                fb.line(pr[a as usize], pr[b as usize], 1.3, ink, 0.9, 0.3);
            }
        }
    }

    // Arrows over everything, outlined among themselves.
    if ps.meshes.iter().any(|m| m.on_top) {
        let mut top = Framebuffer::new(w, h, Rgb::BACKGROUND);
        for (mi, m) in ps.meshes.iter().enumerate() {
            if m.on_top {
                draw_opaque(&mut top, m, &projected[mi], mi as u32 + 1, &back, &shade);
            }
        }
        top.outline(depth_tol, OUTLINE_CREASE_DEG.to_radians().cos(), 0.42);
        for (i, &id) in top.id.iter().enumerate() {
            if id != super::raster::BACKGROUND_ID {
                fb.image.rgb[3 * i..3 * i + 3].copy_from_slice(&top.image.rgb[3 * i..3 * i + 3]);
            }
        }
    }

    // Markers, then labels, then the tile decorations.
    for (at, color, _) in &ps.markers {
        let q = cam.project(at);
        fb.disc(q.x as f32, q.y as f32, 4.5, Rgb(*color), 1.5, Rgb::INK);
    }
    let mut labels = LabelPlacer::default();
    labels.reserve(0, 0, text_width(view.name(), 2) + 12, HEADER_H as i64);
    let mesh_labels = ps.label_views.is_empty() || ps.label_views.contains(&view);
    for (mi, m) in ps.meshes.iter().enumerate() {
        let Some(text) = &m.label else { continue };
        if !mesh_labels && m.label_at.is_none() {
            continue;
        }
        let pr = &projected[mi];
        let ink = Rgb(m.color).scaled(0.5);
        let text = fit_text(text, 1, w as i64 - 4);
        let (x, y) = match m.label_at {
            Some(p) => {
                let q = cam.project(&p);
                (q.x as i64 + 4, q.y as i64 - 4)
            }
            None => {
                let (mut x0, mut x1, mut y0, mut y1) = (f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY);
                for p in pr {
                    x0 = x0.min(p.0);
                    x1 = x1.max(p.0);
                    y0 = y0.min(p.1);
                    y1 = y1.max(p.1);
                }
                if !x0.is_finite() {
                    continue;
                }
                (((x0 + x1) / 2.0) as i64 - text_width(&text, 1) / 2, ((y0 + y1) / 2.0) as i64 - 4)
            }
        };
        labels.place(&mut fb.image, x, y, &text, ink);
    }
    for (at, color, label) in &ps.markers {
        if let Some(text) = label {
            let q = cam.project(at);
            let text = fit_text(text, 1, w as i64 - 4);
            labels.place(&mut fb.image, q.x as i64 + 7, q.y as i64 - 4, &text, Rgb(*color).scaled(0.5));
        }
    }
    draw_text(&mut fb.image, 6, 5, view.name(), 2, Rgb::INK);
    if ps.points.is_empty() {
        let t = "(nothing to show)";
        draw_text(&mut fb.image, (w as i64 - text_width(t, 1)) / 2, h as i64 / 2 - 3, t, 1, Rgb::INK);
    } else {
        scale_bar(&mut fb, &cam, MARGIN, hf - 11.0, wf);
    }
    axis_triad(&mut fb, &cam, wf - 22.0, hf - 24.0, 12.0);
    fb.image
}

/// Renders one tile of `scene` seen from `view` (`tile_px` = width, height; each side at least
/// [`MIN_TILE`]). No title strip.
pub fn render_view(scene: &Scene, view: View, tile_px: (u32, u32)) -> Image {
    let ps = prepare(scene);
    render_tile(&ps, view, tile_px.0.max(MIN_TILE), tile_px.1.max(MIN_TILE))
}

/// The size [`render_views`] returns: `views.len()` tiles side by side (all four when `views` is
/// empty), plus a [`TITLE_H`] strip on top when the scene has a title and a [`LEGEND_H`] line
/// under it when it has a legend.
pub fn views_size(scene: &Scene, views: &[View], tile_px: (u32, u32)) -> (u32, u32) {
    let n = if views.is_empty() { View::ALL.len() } else { views.len() } as u32;
    let (tw, th) = (tile_px.0.max(MIN_TILE), tile_px.1.max(MIN_TILE));
    (n * tw, th + if scene.title.is_some() { TITLE_H } else { 0 } + if scene.legend.is_empty() { 0 } else { LEGEND_H })
}

/// Draws `legend` as swatch + text pairs on one line starting at row `y` (what does not fit
/// is shortened with `..`).
fn draw_legend(img: &mut Image, y: i64, legend: &[([u8; 3], String)]) {
    let mut x = 8i64;
    let sw = 10i64;
    for (color, text) in legend {
        let room = img.width as i64 - x - sw - 12;
        if room < 30 {
            break;
        }
        img.fill_rect(x, y + 3, sw, sw, Rgb::INK);
        img.fill_rect(x + 1, y + 4, sw - 2, sw - 2, Rgb(*color));
        let t = fit_text(text, 1, room);
        draw_text(img, x + sw + 4, y + 5, &t, 1, Rgb::INK);
        x += sw + 4 + text_width(&t, 1) + 16;
    }
}

/// Renders `scene` from each of `views` (all four when empty) into tiles of `tile_px` laid side
/// by side, each with its view name, a millimetre scale bar and an axis triad; a title strip on
/// top when [`Scene::title`] is set. Tiles render in parallel.
pub fn render_views(scene: &Scene, views: &[View], tile_px: (u32, u32)) -> Image {
    let views: Vec<View> = if views.is_empty() { View::ALL.to_vec() } else { views.to_vec() };
    let (tw, th) = (tile_px.0.max(MIN_TILE), tile_px.1.max(MIN_TILE));
    let ps = prepare(scene);
    let tiles: Vec<Image> = views.par_iter().map(|&v| render_tile(&ps, v, tw, th)).collect();
    let (w, h) = views_size(scene, &views, tile_px);
    let mut out = Image::new(w, h, Rgb::WHITE);
    let mut top = if ps.title.is_some() { TITLE_H as i64 } else { 0 };
    if let Some(title) = &ps.title {
        let t = fit_text(title, 2, w as i64 - 12);
        draw_text(&mut out, 6, 5, &t, 2, Rgb::INK);
    }
    if !scene.legend.is_empty() {
        draw_legend(&mut out, top, &scene.legend);
        top += LEGEND_H as i64;
    }
    for (i, tile) in tiles.iter().enumerate() {
        let x = i as i64 * tw as i64;
        out.blit(tile, x, top);
        if i > 0 {
            out.fill_rect(x, top, 1, th as i64, Rgb([196, 202, 212]));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mesh_with_bad_indices_and_nan_corners_still_renders() {
        let mut m = primitives::cuboid(&Point3::new(0.0, 0.0, 0.0), &Point3::new(10.0, 10.0, 10.0));
        m.triangles.push([0, 1, 99]);
        m.vertices.push(Point3::new(f64::NAN, 0.0, 0.0));
        let k = m.vertices.len() as u32 - 1;
        m.triangles.push([0, 1, k]);
        let s = Scene { items: vec![Item::mesh(m, palette(0))], title: Some("bad".into()), ..Default::default() };
        let img = render_views(&s, &[View::Iso], (120, 100));
        assert_eq!((img.width, img.height), (120, 100 + TITLE_H));
        assert!(img.count_unlike(Rgb::BACKGROUND) > 2000);
    }

    #[test]
    fn an_empty_scene_renders_a_note_instead_of_panicking() {
        let img = render_views(&Scene::default(), &[], (64, 48));
        assert_eq!((img.width, img.height), (4 * 64, 48));
    }

    #[test]
    fn crease_aware_normals_keep_box_faces_flat() {
        let p = prepare_mesh(&primitives::cuboid(&Point3::origin(), &Point3::new(1.0, 1.0, 1.0)), [0; 3], 1.0, None);
        for (t, c) in p.corner_n.iter().enumerate() {
            for n in c {
                assert!((n - p.face_n[t]).norm() < 1e-12);
            }
        }
        let cyl = prepare_mesh(&primitives::cylinder(&Point3::origin(), &Point3::new(0.0, 0.0, 1.0), 1.0, 48), [0; 3], 1.0, None);
        // Side corners are smoothed around the axis: they differ from their flat face normal.
        assert!(cyl.corner_n.iter().zip(&cyl.face_n).any(|(c, f)| (c[0] - f).norm() > 1e-3));
    }
}
