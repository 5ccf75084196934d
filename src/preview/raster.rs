//! The software rasteriser: z-buffered Gouraud triangles, translucent triangles blended over the
//! opaque result, screen-space outlines (silhouettes, creases, object borders), anti-aliased thick
//! depth-tested lines and discs.
//!
//! Coordinates are pixels with (0, 0) the top-left corner of the top-left pixel; pixel centres
//! sit at `+0.5`. Depth is in millimetres, smaller = nearer.

use super::image::{Image, Rgb};

/// Object id of background pixels.
pub const BACKGROUND_ID: u32 = 0;

/// A colour buffer with depth, facing normal and object id per pixel.
pub struct Framebuffer {
    /// The colour buffer.
    pub image: Image,
    /// Depth per pixel (`f32::INFINITY` where nothing opaque was drawn).
    pub depth: Vec<f32>,
    /// Unit face normal per pixel, turned towards the viewer (zero on the background).
    pub normal: Vec<[f32; 3]>,
    /// Object id per pixel ([`BACKGROUND_ID`] on the background).
    pub id: Vec<u32>,
}

/// A triangle corner after projection: pixel position, depth and lit colour (0..255 floats).
#[derive(Clone, Copy, Debug)]
pub struct ScreenVertex {
    /// Pixel column.
    pub x: f32,
    /// Pixel row.
    pub y: f32,
    /// Depth, mm (smaller = nearer).
    pub z: f32,
    /// Lit colour at this corner.
    pub color: [f32; 3],
}

impl Framebuffer {
    /// An empty `w` x `h` buffer filled with `background`.
    pub fn new(w: u32, h: u32, background: Rgb) -> Framebuffer {
        let n = w as usize * h as usize;
        Framebuffer {
            image: Image::new(w, h, background),
            depth: vec![f32::INFINITY; n],
            normal: vec![[0.0; 3]; n],
            id: vec![BACKGROUND_ID; n],
        }
    }

    fn w(&self) -> i64 {
        self.image.width as i64
    }
    fn h(&self) -> i64 {
        self.image.height as i64
    }

    /// Draws an opaque Gouraud-shaded triangle with z-test and z-write, recording `normal` and `id`.
    pub fn triangle(&mut self, v: &[ScreenVertex; 3], normal: [f32; 3], id: u32) {
        let (w, h) = (self.w(), self.h());
        let width = w as usize;
        let (depth, normals, ids, rgb) = (&mut self.depth, &mut self.normal, &mut self.id, &mut self.image.rgb);
        scan(w, h, v, |x, y, a, b, c| {
            let i = y as usize * width + x as usize;
            let z = a * v[0].z + b * v[1].z + c * v[2].z;
            if z < depth[i] {
                depth[i] = z;
                normals[i] = normal;
                ids[i] = id;
                for k in 0..3 {
                    rgb[3 * i + k] = (a * v[0].color[k] + b * v[1].color[k] + c * v[2].color[k] + 0.5).clamp(0.0, 255.0) as u8;
                }
            }
        });
    }

    /// Blends a flat translucent triangle of colour `c` and opacity `alpha` where it is more than
    /// `bias` in front of the opaque depth (no depth write). Draw translucent triangles back to
    /// front.
    pub fn translucent_triangle(&mut self, v: &[ScreenVertex; 3], c: [f32; 3], alpha: f32, bias: f32) {
        let (w, h) = (self.w(), self.h());
        let width = w as usize;
        let al = alpha.clamp(0.0, 1.0);
        let (depth, rgb) = (&self.depth, &mut self.image.rgb);
        scan(w, h, v, |x, y, a, b, cc| {
            let i = y as usize * width + x as usize;
            let z = a * v[0].z + b * v[1].z + cc * v[2].z;
            if z + bias < depth[i] {
                for k in 0..3 {
                    let under = rgb[3 * i + k] as f32;
                    rgb[3 * i + k] = (c[k] * al + under * (1.0 - al)).round().clamp(0.0, 255.0) as u8;
                }
            }
        });
    }

    /// Darkens pixels on object borders, depth jumps (silhouettes) and normal jumps (creases):
    /// of two neighbouring pixels that differ, the nearer one is darkened by `factor`.
    /// `depth_tol` is the depth jump in mm counted as a silhouette; `crease_cos` the cosine of
    /// the smallest normal change counted as a crease.
    pub fn outline(&mut self, depth_tol: f32, crease_cos: f32, factor: f32) {
        let (w, h) = (self.image.width as usize, self.image.height as usize);
        let mut mark = vec![false; w * h];
        let differs = |fb: &Framebuffer, i: usize, j: usize| -> Option<usize> {
            let (ii, jj) = (fb.id[i], fb.id[j]);
            if ii == BACKGROUND_ID && jj == BACKGROUND_ID {
                return None;
            }
            let nearer = if fb.depth[i] <= fb.depth[j] { i } else { j };
            if ii != jj {
                return Some(nearer);
            }
            if (fb.depth[i] - fb.depth[j]).abs() > depth_tol {
                return Some(nearer);
            }
            let (a, b) = (fb.normal[i], fb.normal[j]);
            if a[0] * b[0] + a[1] * b[1] + a[2] * b[2] < crease_cos {
                return Some(nearer);
            }
            None
        };
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if x + 1 < w {
                    if let Some(k) = differs(self, i, i + 1) {
                        mark[k] = true;
                    }
                }
                if y + 1 < h {
                    if let Some(k) = differs(self, i, i + w) {
                        mark[k] = true;
                    }
                }
            }
        }
        for (i, m) in mark.iter().enumerate() {
            if *m {
                for k in 0..3 {
                    self.image.rgb[3 * i + k] = (self.image.rgb[3 * i + k] as f32 * factor) as u8;
                }
            }
        }
    }

    /// Draws an anti-aliased segment of `width` px from `a` to `b` (x, y, depth). Pixels behind the
    /// opaque depth get `hidden_alpha` (0 hides them), others `alpha`. Each pixel is touched once.
    pub fn line(&mut self, a: (f32, f32, f32), b: (f32, f32, f32), width: f32, c: Rgb, alpha: f32, hidden_alpha: f32) {
        let r = 0.5 * width.max(0.5);
        if ![a.0, a.1, a.2, b.0, b.1, b.2].iter().all(|v| v.is_finite()) {
            return;
        }
        let x0 = ((a.0.min(b.0) - r - 1.0).floor() as i64).max(0);
        let x1 = ((a.0.max(b.0) + r + 1.0).ceil() as i64).min(self.w() - 1);
        let y0 = ((a.1.min(b.1) - r - 1.0).floor() as i64).max(0);
        let y1 = ((a.1.max(b.1) + r + 1.0).ceil() as i64).min(self.h() - 1);
        let (ex, ey) = (b.0 - a.0, b.1 - a.1);
        let len2 = ex * ex + ey * ey;
        let width_px = self.image.width as usize;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f32 + 0.5 - a.0, y as f32 + 0.5 - a.1);
                let t = if len2 > 0.0 { ((px * ex + py * ey) / len2).clamp(0.0, 1.0) } else { 0.0 };
                let (qx, qy) = (px - t * ex, py - t * ey);
                let d = (qx * qx + qy * qy).sqrt();
                let cover = (r + 0.5 - d).clamp(0.0, 1.0);
                if cover <= 0.0 {
                    continue;
                }
                let z = a.2 + t * (b.2 - a.2);
                let i = y as usize * width_px + x as usize;
                let vis = if z <= self.depth[i] + 1e-3 { alpha } else { hidden_alpha };
                if vis > 0.0 {
                    self.image.blend(x, y, c, vis * cover);
                }
            }
        }
    }

    /// Draws a filled disc of radius `r` px at (`cx`, `cy`) with a `ring` px dark border (on top,
    /// no depth test).
    pub fn disc(&mut self, cx: f32, cy: f32, r: f32, fill: Rgb, ring: f32, ring_color: Rgb) {
        let x0 = (cx - r - 2.0).floor() as i64;
        let x1 = (cx + r + 2.0).ceil() as i64;
        let y0 = (cy - r - 2.0).floor() as i64;
        let y1 = (cy + r + 2.0).ceil() as i64;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d = ((x as f32 + 0.5 - cx).powi(2) + (y as f32 + 0.5 - cy).powi(2)).sqrt();
                let outer = (r + 0.5 - d).clamp(0.0, 1.0);
                if outer <= 0.0 {
                    continue;
                }
                let inner = (r - ring + 0.5 - d).clamp(0.0, 1.0);
                self.image.blend(x, y, ring_color, outer);
                self.image.blend(x, y, fill, inner);
            }
        }
    }
}

/// Pixel bounding box of a triangle, clipped to the buffer; `None` when off-screen or degenerate.
fn bounds(w: i64, h: i64, v: &[ScreenVertex; 3]) -> Option<(i64, i64, i64, i64)> {
    let (mut x0, mut x1, mut y0, mut y1) = (f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY);
    for p in v {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return None;
        }
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(p.y);
        y1 = y1.max(p.y);
    }
    let bx0 = (x0.floor() as i64).max(0);
    let by0 = (y0.floor() as i64).max(0);
    let bx1 = (x1.ceil() as i64).min(w - 1);
    let by1 = (y1.ceil() as i64).min(h - 1);
    if bx0 > bx1 || by0 > by1 {
        None
    } else {
        Some((bx0, by0, bx1, by1))
    }
}

/// Calls `f(x, y, w0, w1, w2)` for every pixel whose centre lies inside the triangle, with
/// barycentric weights. Both windings are accepted (two-sided).
fn scan(w: i64, h: i64, v: &[ScreenVertex; 3], mut f: impl FnMut(i64, i64, f32, f32, f32)) {
    let Some((bx0, by0, bx1, by1)) = bounds(w, h, v) else { return };
    let area = (v[1].x - v[0].x) * (v[2].y - v[0].y) - (v[1].y - v[0].y) * (v[2].x - v[0].x);
    if area.abs() < 1e-12 {
        return;
    }
    let inv = 1.0 / area;
    // Edge functions e_i(p) = cross(v_j - v_i, p - v_i), normalised by the area so that
    // e0 + e1 + e2 = 1 inside; incremental steps per pixel in x and y.
    let edge = |a: &ScreenVertex, b: &ScreenVertex, px: f32, py: f32| (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x);
    let (sx, sy) = (bx0 as f32 + 0.5, by0 as f32 + 0.5);
    let mut row = [
        edge(&v[1], &v[2], sx, sy) * inv,
        edge(&v[2], &v[0], sx, sy) * inv,
        edge(&v[0], &v[1], sx, sy) * inv,
    ];
    let dx = [-(v[2].y - v[1].y) * inv, -(v[0].y - v[2].y) * inv, -(v[1].y - v[0].y) * inv];
    let dy = [(v[2].x - v[1].x) * inv, (v[0].x - v[2].x) * inv, (v[1].x - v[0].x) * inv];
    const EPS: f32 = -1e-5;
    for y in by0..=by1 {
        let mut e = row;
        for x in bx0..=bx1 {
            if e[0] >= EPS && e[1] >= EPS && e[2] >= EPS {
                f(x, y, e[0], e[1], e[2]);
            }
            e[0] += dx[0];
            e[1] += dx[1];
            e[2] += dx[2];
        }
        row[0] += dy[0];
        row[1] += dy[1];
        row[2] += dy[2];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sv(x: f32, y: f32, z: f32, c: f32) -> ScreenVertex {
        ScreenVertex { x, y, z, color: [c, c, c] }
    }

    #[test]
    fn the_nearer_triangle_wins_whatever_the_drawing_order() {
        for order in [[0, 1], [1, 0]] {
            let mut fb = Framebuffer::new(20, 20, Rgb::WHITE);
            let tris = [
                ([sv(0.0, 0.0, 5.0, 50.0), sv(20.0, 0.0, 5.0, 50.0), sv(0.0, 20.0, 5.0, 50.0)], 1),
                ([sv(0.0, 0.0, 1.0, 200.0), sv(0.0, 20.0, 1.0, 200.0), sv(20.0, 0.0, 1.0, 200.0)], 2),
            ];
            for k in order {
                fb.triangle(&tris[k].0, [0.0, 0.0, 1.0], tris[k].1);
            }
            assert_eq!(fb.image.get(3, 3), Some(Rgb([200, 200, 200])));
            assert_eq!(fb.id[3 * 20 + 3], 2);
            assert_eq!(fb.image.get(18, 18), Some(Rgb::WHITE), "outside both triangles");
        }
    }

    #[test]
    fn translucent_triangles_blend_but_stay_behind_opaque_ones() {
        let mut fb = Framebuffer::new(10, 10, Rgb::WHITE);
        let full = |z| [sv(-1.0, -1.0, z, 0.0), sv(30.0, -1.0, z, 0.0), sv(-1.0, 30.0, z, 0.0)];
        // Opaque black square on the left half at depth 5.
        fb.triangle(&[sv(0.0, 0.0, 5.0, 0.0), sv(5.0, 0.0, 5.0, 0.0), sv(0.0, 10.0, 5.0, 0.0)], [0.0, 0.0, 1.0], 1);
        // A red half-transparent sheet behind it (depth 9) and the result.
        fb.translucent_triangle(&full(9.0), [255.0, 0.0, 0.0], 0.5, 0.0);
        assert_eq!(fb.image.get(1, 1), Some(Rgb::BLACK), "hidden behind the opaque triangle");
        assert_eq!(fb.image.get(8, 1), Some(Rgb([255, 128, 128])), "blended over the background");
    }

    #[test]
    fn outlines_mark_object_borders_only() {
        let mut fb = Framebuffer::new(10, 10, Rgb::WHITE);
        let big = [sv(-5.0, -5.0, 1.0, 200.0), sv(40.0, -5.0, 1.0, 200.0), sv(-5.0, 40.0, 1.0, 200.0)];
        fb.triangle(&big, [0.0, 0.0, 1.0], 1);
        fb.outline(1.0, 0.8, 0.5);
        // The diagonal border x + y = 35 is off-screen: nothing is darkened.
        assert_eq!(fb.image.count_unlike(Rgb([200, 200, 200])), 0);
        let mut fb = Framebuffer::new(10, 10, Rgb::WHITE);
        fb.triangle(&[sv(0.0, 0.0, 1.0, 200.0), sv(5.0, 0.0, 1.0, 200.0), sv(0.0, 10.0, 1.0, 200.0)], [0.0, 0.0, 1.0], 1);
        fb.outline(1.0, 0.8, 0.5);
        assert_eq!(fb.image.get(0, 0), Some(Rgb([200, 200, 200])));
        assert!(fb.image.rgb.chunks(3).any(|p| p == [100, 100, 100]), "the border is darkened");
    }
}
