//! 2-D decorations drawn over a rendered tile: scale bar, axis triad and non-overlapping labels.

use super::camera::Camera;
use super::font::{draw_text, draw_text_halo, text_height, text_width};
use super::image::{Image, Rgb};
use super::raster::Framebuffer;
use nalgebra::Vector3;

/// Depth for 2-D overlays: nearer than anything in the scene, so always visible.
const ON_TOP: f32 = -1.0e30;

/// The longest "nice" length (1, 2 or 5 x 10^k mm) not above `target_mm` (at least 1e-3 mm).
pub fn nice_length(target_mm: f64) -> f64 {
    if !(target_mm.is_finite() && target_mm > 1e-3) {
        return 1e-3;
    }
    let p = 10f64.powf(target_mm.log10().floor());
    for m in [5.0, 2.0, 1.0] {
        if m * p <= target_mm * (1.0 + 1e-9) {
            return m * p;
        }
    }
    p
}

/// `mm` written without trailing zeros plus the unit, e.g. `20 mm`, `0.5 mm`.
pub fn format_mm(mm: f64) -> String {
    let s = format!("{mm:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s} mm")
}

/// Draws a scale bar about a quarter of the tile wide with its left end at (`x`, `y`) (bar
/// centre line); returns the bar length in mm.
pub fn scale_bar(fb: &mut Framebuffer, cam: &Camera, x: f64, y: f64, tile_w: f64) -> f64 {
    let mm = nice_length(0.25 * tile_w / cam.px_per_mm);
    let len = (mm * cam.px_per_mm) as f32;
    let (x, y) = (x as f32, y as f32);
    let far = ON_TOP;
    fb.line((x, y, far), (x + len, y, far), 3.0, Rgb::INK, 1.0, 1.0);
    fb.line((x, y - 4.0, far), (x, y + 4.0, far), 1.5, Rgb::INK, 1.0, 1.0);
    fb.line((x + len, y - 4.0, far), (x + len, y + 4.0, far), 1.5, Rgb::INK, 1.0, 1.0);
    let text = format_mm(mm);
    draw_text(&mut fb.image, (x + len + 6.0) as i64, (y - 3.0) as i64, &text, 1, Rgb::INK);
    mm
}

/// Draws the world X (red), Y (green) and Z (blue) axes as a small triad centred at (`cx`, `cy`).
pub fn axis_triad(fb: &mut Framebuffer, cam: &Camera, cx: f64, cy: f64, size: f64) {
    let axes = [
        (Vector3::x(), Rgb([200, 40, 40]), "X"),
        (Vector3::y(), Rgb([30, 150, 50]), "Y"),
        (Vector3::z(), Rgb([40, 70, 210]), "Z"),
    ];
    let far = ON_TOP;
    for (axis, color, name) in axes {
        let (dx, dy) = (axis.dot(&cam.right) * size, -axis.dot(&cam.up) * size);
        let (x0, y0) = (cx as f32, cy as f32);
        if dx.hypot(dy) < 3.0 {
            // Pointing at (or away from) the viewer: a dot, the letter beside it.
            fb.disc(x0, y0, 2.5, color, 0.0, color);
            draw_text(&mut fb.image, cx as i64 + 4, cy as i64 + 3, name, 1, color);
            continue;
        }
        let (x1, y1) = (x0 + dx as f32, y0 + dy as f32);
        fb.line((x0, y0, far), (x1, y1, far), 1.5, color, 1.0, 1.0);
        let l = dx.hypot(dy);
        let (tx, ty) = (cx + dx * (l + 6.0) / l, cy + dy * (l + 6.0) / l);
        draw_text(&mut fb.image, tx as i64 - 2, ty as i64 - 3, name, 1, color);
    }
}

/// Places labels so that they do not overlap each other, nudging each one down (then up) in
/// steps of one line until it is free, and draws them with a light halo.
#[derive(Default)]
pub struct LabelPlacer {
    taken: Vec<(i64, i64, i64, i64)>,
}

impl LabelPlacer {
    /// Reserves a rectangle (e.g. the view name) that no label may cover.
    pub fn reserve(&mut self, x: i64, y: i64, w: i64, h: i64) {
        self.taken.push((x, y, w, h));
    }

    /// Draws `text` near (`x`, `y`) (its top-left corner, clamped into the image) in `color`.
    pub fn place(&mut self, img: &mut Image, x: i64, y: i64, text: &str, color: Rgb) {
        let (w, h) = (text_width(text, 1) + 2, text_height(1) + 2);
        let x = x.clamp(1, (img.width as i64 - w - 1).max(1));
        let y0 = y.clamp(1, (img.height as i64 - h - 1).max(1));
        let free = |taken: &[(i64, i64, i64, i64)], y: i64| {
            taken.iter().all(|&(tx, ty, tw, th)| x + w <= tx || tx + tw <= x || y + h <= ty || ty + th <= y)
        };
        let mut y = y0;
        for k in 0..24i64 {
            let step = (k + 1) / 2 * (h + 1);
            let cand = if k % 2 == 0 { y0 + step } else { y0 - step };
            let cand = if k == 0 { y0 } else { cand };
            if cand >= 1 && cand + h < img.height as i64 && free(&self.taken, cand) {
                y = cand;
                break;
            }
        }
        self.taken.push((x, y, w, h));
        draw_text_halo(img, x + 1, y + 1, text, 1, color, Rgb::WHITE);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_lengths_step_through_one_two_five() {
        assert_eq!(nice_length(27.0), 20.0);
        assert_eq!(nice_length(50.0), 50.0);
        assert_eq!(nice_length(9.99), 5.0);
        assert!((nice_length(0.7) - 0.5).abs() < 1e-12);
        assert_eq!(format_mm(20.0), "20 mm");
        assert_eq!(format_mm(0.5), "0.5 mm");
    }

    #[test]
    fn labels_never_overlap() {
        let mut img = Image::new(200, 100, Rgb::WHITE);
        let mut p = LabelPlacer::default();
        for _ in 0..4 {
            p.place(&mut img, 50, 40, "holder", Rgb::BLACK);
        }
        for (i, a) in p.taken.iter().enumerate() {
            for b in &p.taken[i + 1..] {
                let apart = a.0 + a.2 <= b.0 || b.0 + b.2 <= a.0 || a.1 + a.3 <= b.1 || b.1 + b.3 <= a.1;
                assert!(apart, "{a:?} overlaps {b:?}");
            }
        }
    }
}
