//! Contact sheets: several captioned images in a grid.

use super::font::{draw_text, fit_text, text_width};
use super::image::{Image, Rgb};

/// Gap between cells, pixels.
const GAP: u32 = 8;
/// Height of the caption strip under each image, pixels.
pub const CAPTION_H: u32 = 22;

/// Lays `images` out in a grid of `columns` (at least 1), each cell as large as the largest
/// image, with its caption centred underneath (shortened with `..` when too long). An empty
/// list gives a small blank sheet.
pub fn contact_sheet(images: &[(String, Image)], columns: usize) -> Image {
    let cols = columns.max(1).min(images.len().max(1)) as u32;
    let rows = (images.len() as u32).div_ceil(cols).max(1);
    let cw = images.iter().map(|(_, i)| i.width).max().unwrap_or(64).max(32);
    let ch = images.iter().map(|(_, i)| i.height).max().unwrap_or(48) + CAPTION_H;
    let (w, h) = (GAP + cols * (cw + GAP), GAP + rows * (ch + GAP));
    let mut out = Image::new(w, h, Rgb::WHITE);
    for (k, (caption, img)) in images.iter().enumerate() {
        let (c, r) = (k as u32 % cols, k as u32 / cols);
        let (x, y) = ((GAP + c * (cw + GAP)) as i64, (GAP + r * (ch + GAP)) as i64);
        out.blit(img, x + (cw - img.width) as i64 / 2, y);
        let scale = if text_width(caption, 2) <= cw as i64 - 4 { 2 } else { 1 };
        let text = fit_text(caption, scale, cw as i64 - 4);
        let tx = x + (cw as i64 - text_width(&text, scale)) / 2;
        draw_text(&mut out, tx, y + img.height as i64 + 4, &text, scale, Rgb::INK);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sheet_of_five_in_three_columns_has_two_rows() {
        let imgs: Vec<(String, Image)> =
            (0..5).map(|i| (format!("c{i}"), Image::new(40 + i, 30, Rgb::BLACK))).collect();
        let s = contact_sheet(&imgs, 3);
        assert_eq!(s.width, GAP + 3 * (44 + GAP));
        assert_eq!(s.height, GAP + 2 * (30 + CAPTION_H + GAP));
        // The fifth image sits in row 2, column 2.
        let (x, y) = (GAP + (44 + GAP) + 2, GAP + (30 + CAPTION_H + GAP) + 15);
        assert_eq!(s.get(x as i64 + 10, y as i64), Some(Rgb::BLACK));
        assert_eq!(s.get((GAP + 2 * (44 + GAP)) as i64 + 20, y as i64), Some(Rgb::WHITE));
    }
}
