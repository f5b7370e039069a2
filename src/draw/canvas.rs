//! An RGB picture in memory: what `powder render` composes its particle pictures on (the
//! GPU's scene, a colour bar, labels), what `peaks` draws its maps on, and what the plots
//! drawn by `plotters` land in before they are written.
//!
//! Labels use the public-domain 8x8 bitmap font of the `font8x8` crate: no font lookup and
//! no anti-aliasing, so a label is the same pixels everywhere.

use std::path::Path;

use super::colormap::Rgb;
use crate::{Error, Result};

/// An RGB image drawn on the CPU.
pub struct Canvas {
    pub(crate) w: usize,
    pub(crate) h: usize,
    /// Row-major RGB, 3 bytes per pixel.
    pub(crate) px: Vec<u8>,
}

impl Canvas {
    /// A white `w` x `h` canvas.
    pub fn new(w: usize, h: usize) -> Canvas {
        Canvas { w, h, px: vec![255; w * h * 3] }
    }

    /// A canvas holding `px` (row-major RGB, `3 w h` bytes).
    pub(crate) fn from_rgb(w: usize, h: usize, px: Vec<u8>) -> Canvas {
        debug_assert_eq!(px.len(), 3 * w * h);
        Canvas { w, h, px }
    }

    fn set(&mut self, x: usize, y: usize, c: Rgb) {
        if x < self.w && y < self.h {
            let i = (y * self.w + x) * 3;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }

    /// Fills columns `x0..x1` of rows `y0..y1` (clipped to the canvas).
    pub fn rect(&mut self, x0: usize, y0: usize, x1: usize, y1: usize, c: Rgb) {
        for y in y0..y1.min(self.h) {
            for x in x0..x1.min(self.w) {
                self.set(x, y, c);
            }
        }
    }

    /// ASCII text in the 8x8 font, top-left at (x, y); other characters print as `?`.
    pub fn text(&mut self, x: usize, y: usize, s: &str, c: Rgb) {
        self.text_scaled(x, y, s, c, 1);
    }

    /// ASCII text in the 8x8 font magnified `scale` times (each glyph `8 scale` pixels
    /// square), top-left at (x, y).
    pub fn text_scaled(&mut self, x: usize, y: usize, s: &str, c: Rgb, scale: usize) {
        let scale = scale.max(1);
        for (k, ch) in s.chars().enumerate() {
            let code = if ch.is_ascii() { ch as usize } else { b'?' as usize };
            let glyph = font8x8::legacy::BASIC_LEGACY[code];
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        let (gx, gy) = (x + scale * (8 * k + col), y + scale * row);
                        self.rect(gx, gy, gx + scale, gy + scale, c);
                    }
                }
            }
        }
    }

    /// Writes the image as an 8-bit RGB PNG (no time or text chunks, so the same pixels give
    /// the same bytes).
    pub fn save(&self, path: &Path) -> Result<()> {
        let err = |e: String| Error::Io(format!("cannot write image {}: {e}", path.display()));
        let file = std::fs::File::create(path).map_err(|e| err(e.to_string()))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), self.w as u32, self.h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| err(e.to_string()))?;
        w.write_image_data(&self.px).map_err(|e| err(e.to_string()))?;
        w.finish().map_err(|e| err(e.to_string()))
    }
}
