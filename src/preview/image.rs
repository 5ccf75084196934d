//! An 8-bit RGB image: pixel access, blits, PNG encoding and safe saving.

use std::path::Path;

use super::PreviewError;

/// An sRGB colour, 8 bits per channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgb(pub [u8; 3]);

impl Rgb {
    /// Pure white (the page background).
    pub const WHITE: Rgb = Rgb([255, 255, 255]);
    /// Pure black.
    pub const BLACK: Rgb = Rgb([0, 0, 0]);
    /// The dark grey used for text and outlines.
    pub const INK: Rgb = Rgb([40, 40, 48]);
    /// The light grey-blue tile background.
    pub const BACKGROUND: Rgb = Rgb([238, 241, 246]);

    /// This colour scaled by `f` (0 = black, 1 = unchanged), clamped to 0..=255.
    pub fn scaled(self, f: f32) -> Rgb {
        Rgb(self.0.map(|c| (c as f32 * f).round().clamp(0.0, 255.0) as u8))
    }

    /// `self` painted over `under` with opacity `alpha` (0 = invisible, 1 = opaque).
    pub fn over(self, under: Rgb, alpha: f32) -> Rgb {
        let a = alpha.clamp(0.0, 1.0);
        let mut out = [0u8; 3];
        for k in 0..3 {
            out[k] = (self.0[k] as f32 * a + under.0[k] as f32 * (1.0 - a)).round() as u8;
        }
        Rgb(out)
    }
}

/// An RGB image, rows top to bottom, `rgb.len() == 3 * width * height`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels, 3 bytes each, row-major from the top-left corner.
    pub rgb: Vec<u8>,
}

impl Image {
    /// A `width` x `height` image filled with `fill`.
    pub fn new(width: u32, height: u32, fill: Rgb) -> Image {
        let n = width as usize * height as usize;
        let mut rgb = Vec::with_capacity(3 * n);
        for _ in 0..n {
            rgb.extend_from_slice(&fill.0);
        }
        Image { width, height, rgb }
    }

    /// The pixel at (`x`, `y`), or `None` outside the image.
    pub fn get(&self, x: i64, y: i64) -> Option<Rgb> {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        Some(Rgb([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]))
    }

    /// Sets the pixel at (`x`, `y`); coordinates outside the image are ignored.
    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        self.rgb[i..i + 3].copy_from_slice(&c.0);
    }

    /// Blends `c` with opacity `alpha` over the pixel at (`x`, `y`) (ignored outside the image).
    pub fn blend(&mut self, x: i64, y: i64, c: Rgb, alpha: f32) {
        if let Some(under) = self.get(x, y) {
            self.set(x, y, c.over(under, alpha));
        }
    }

    /// Fills the rectangle with top-left (`x`, `y`) and size `w` x `h` (clipped).
    pub fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, c: Rgb) {
        for yy in y.max(0)..(y + h).min(self.height as i64) {
            for xx in x.max(0)..(x + w).min(self.width as i64) {
                self.set(xx, yy, c);
            }
        }
    }

    /// Copies `src` so that its top-left corner lands at (`x`, `y`) (clipped).
    pub fn blit(&mut self, src: &Image, x: i64, y: i64) {
        for sy in 0..src.height as i64 {
            let dy = y + sy;
            if dy < 0 || dy >= self.height as i64 {
                continue;
            }
            let x0 = x.max(0);
            let x1 = (x + src.width as i64).min(self.width as i64);
            if x1 <= x0 {
                continue;
            }
            let s = 3 * (sy as usize * src.width as usize + (x0 - x) as usize);
            let d = 3 * (dy as usize * self.width as usize + x0 as usize);
            let n = 3 * (x1 - x0) as usize;
            self.rgb[d..d + n].copy_from_slice(&src.rgb[s..s + n]);
        }
    }

    /// True when every pixel has the same colour (nothing was drawn, or the image is empty).
    pub fn is_blank(&self) -> bool {
        match self.rgb.get(0..3) {
            None => true,
            Some(first) => self.rgb.chunks_exact(3).all(|p| p == first),
        }
    }

    /// Number of pixels whose colour differs from `c`.
    pub fn count_unlike(&self, c: Rgb) -> usize {
        self.rgb.chunks_exact(3).filter(|p| *p != c.0).count()
    }

    /// The image as PNG bytes (8-bit RGB, fast compression, adaptive row filters).
    pub fn encode_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width.max(1), self.height.max(1));
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            // Fast deflate with a filter chosen per row: 28 % smaller than without the filter
            // at the same speed (the mug job's gallery: 1.23 -> 0.88 MB in 24 ms; the default
            // level saves 16 % more but takes 13 times as long).
            enc.set_compression(png::Compression::Fast);
            enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
            // Writing into a Vec cannot fail for I/O reasons; the only failure is a size mismatch,
            // which `Image`'s invariant (and the 1x1 fallback for empty images) rules out.
            let data: Vec<u8> = if self.width == 0 || self.height == 0 {
                vec![255, 255, 255]
            } else {
                self.rgb.clone()
            };
            let mut w = enc.write_header().expect("PNG header into memory");
            w.write_image_data(&data).expect("PNG data into memory (rgb.len() == 3*w*h)");
        }
        out
    }

    /// Writes the image as a PNG file through [`crate::fsout`] (atomic; an existing file is only
    /// replaced with `force`).
    pub fn save_png(&self, path: &Path, force: bool) -> Result<(), PreviewError> {
        if self.rgb.len() != 3 * self.width as usize * self.height as usize {
            return Err(PreviewError::BadImage {
                width: self.width,
                height: self.height,
                bytes: self.rgb.len(),
            });
        }
        crate::fsout::write_atomic(path, &self.encode_png(), force)?;
        Ok(())
    }

    /// Decodes an 8-bit RGB or RGBA PNG (alpha is dropped), e.g. to check a written file or a
    /// browser screenshot.
    pub fn decode_png(bytes: &[u8]) -> Result<Image, PreviewError> {
        let mut dec = png::Decoder::new(bytes);
        dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = dec.read_info().map_err(PreviewError::BadPng)?;
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).map_err(PreviewError::BadPng)?;
        let (w, h) = (info.width, info.height);
        let channels = match info.color_type {
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            png::ColorType::Grayscale => 1,
            png::ColorType::GrayscaleAlpha => 2,
            other => return Err(PreviewError::PngColour(format!("{other:?}"))),
        };
        let mut rgb = Vec::with_capacity(3 * w as usize * h as usize);
        for px in buf[..info.buffer_size()].chunks_exact(channels) {
            match channels {
                1 | 2 => rgb.extend_from_slice(&[px[0]; 3]),
                _ => rgb.extend_from_slice(&px[..3]),
            }
        }
        Ok(Image { width: w, height: h, rgb })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trip_keeps_every_pixel() {
        let mut im = Image::new(7, 5, Rgb::BACKGROUND);
        im.set(3, 2, Rgb([200, 10, 30]));
        im.fill_rect(0, 4, 2, 1, Rgb::BLACK);
        let back = Image::decode_png(&im.encode_png()).unwrap();
        assert_eq!(back, im);
        assert!(!back.is_blank());
        assert!(Image::new(4, 4, Rgb::WHITE).is_blank());
    }

    #[test]
    fn blit_clips_at_the_borders() {
        let mut dst = Image::new(4, 4, Rgb::WHITE);
        let src = Image::new(3, 3, Rgb::BLACK);
        dst.blit(&src, 2, -1);
        assert_eq!(dst.count_unlike(Rgb::WHITE), 4);
        assert_eq!(dst.get(3, 1), Some(Rgb::BLACK));
        assert_eq!(dst.get(1, 1), Some(Rgb::WHITE));
    }
}
