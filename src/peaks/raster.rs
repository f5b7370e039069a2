//! Peak fields on a terrain's grid: the largest value each cell saw over a run, written as
//! ESRI ASCII grids with the terrain's own georeference (so GIS tools and AvaFrame's
//! comparisons overlay them on the DEM) and drawn as PNG maps.

use crate::draw::Canvas;
use crate::draw::colormap::viridis;
use crate::scene::terrain::Dem;
use crate::Result;
use std::path::Path;

/// One peak field on the grid of a [`Dem`]: `values[row * ncols + col]`, row 0 north.
#[derive(Clone, Debug, PartialEq)]
pub struct Raster {
    pub ncols: usize,
    pub nrows: usize,
    pub cellsize: f64,
    pub xllcorner: f64,
    pub yllcorner: f64,
    pub values: Vec<f64>,
}

impl Raster {
    /// Zero everywhere (no flow), on the grid of `dem`.
    pub fn zeros_like(dem: &Dem) -> Raster {
        Raster {
            ncols: dem.ncols,
            nrows: dem.nrows,
            cellsize: dem.cellsize,
            xllcorner: dem.xllcorner,
            yllcorner: dem.yllcorner,
            values: vec![0.0; dem.ncols * dem.nrows],
        }
    }

    /// The cell holding scene point (x, z), if it is on the grid.
    pub fn cell(&self, x: f64, z: f64) -> Option<usize> {
        let (c, r) = ((x / self.cellsize).floor(), (z / self.cellsize).floor());
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.ncols && (r as usize) < self.nrows).then(|| r as usize * self.ncols + c as usize)
    }

    /// Keeps the larger of the cell's value and `v`.
    pub fn raise(&mut self, cell: usize, v: f64) {
        if v > self.values[cell] {
            self.values[cell] = v;
        }
    }

    /// The largest value.
    pub fn max(&self) -> f64 {
        self.values.iter().copied().fold(0.0, f64::max)
    }

    /// The ESRI ASCII grid text: the terrain's header, then the rows north first, each
    /// value with 6 significant digits (exact zeros where nothing flowed).
    pub fn to_asc(&self) -> String {
        let mut s = format!(
            "ncols {}\nnrows {}\nxllcorner {}\nyllcorner {}\ncellsize {}\nNODATA_value -9999\n",
            self.ncols, self.nrows, self.xllcorner, self.yllcorner, self.cellsize
        );
        for r in 0..self.nrows {
            let row: Vec<String> = self.values[r * self.ncols..(r + 1) * self.ncols]
                .iter()
                .map(|&v| if v == 0.0 { "0".to_string() } else { format!("{v:.6e}") })
                .collect();
            s.push_str(&row.join(" "));
            s.push('\n');
        }
        s
    }

    /// A map of the field: each cell a square of pixels (north up, east right), viridis
    /// over [0, max], cells without flow white, with the title and a labelled colour bar.
    pub fn draw_png(&self, title: &str, unit: &str, path: &Path) -> Result<()> {
        self.draw_png_over(title, unit, self.max(), path)
    }

    /// [`Raster::draw_png`] with the colour bar over [0, `hi`] (1 for a probability map,
    /// whatever its largest cell).
    pub fn draw_png_over(&self, title: &str, unit: &str, hi: f64, path: &Path) -> Result<()> {
        let px = (640 / self.ncols.max(1)).clamp(1, 16).min((480 / self.nrows.max(1)).clamp(1, 16));
        let (mw, mh) = (self.ncols * px, self.nrows * px);
        let (left, top, bar) = (10, 30, 90);
        let mut c = Canvas::new((left + mw + bar + 10).max(360), top + mh.max(120) + 20);
        c.text(left, 8, title, [0, 0, 0]);
        for r in 0..self.nrows {
            for col in 0..self.ncols {
                let v = self.values[r * self.ncols + col];
                let rgb = if v > 0.0 && hi > 0.0 { viridis((v / hi).min(1.0)) } else { [255, 255, 255] };
                c.rect(left + col * px, top + r * px, left + (col + 1) * px, top + (r + 1) * px, rgb);
            }
        }
        // Colour bar: 0 at the bottom, the peak at the top.
        let (bx, bh) = (left + mw + 12, mh.max(120));
        for y in 0..bh {
            c.rect(bx, top + y, bx + 14, top + y + 1, viridis(1.0 - y as f64 / (bh - 1).max(1) as f64));
        }
        c.text(bx + 18, top, &format!("{hi:.3e}"), [0, 0, 0]);
        c.text(bx + 18, top + bh - 8, "0", [0, 0, 0]);
        c.text(bx + 18, top + bh / 2, unit, [0, 0, 0]);
        c.save(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asc_text_has_the_terrain_georeference_and_rows_north_first() {
        let mut r = Raster { ncols: 3, nrows: 2, cellsize: 5.0, xllcorner: 1000.0, yllcorner: 2000.0, values: vec![0.0; 6] };
        // (x, z) = (12, 1): column 2, row 0 (the north row).
        let cell = r.cell(12.0, 1.0).unwrap();
        assert_eq!(cell, 2);
        r.raise(cell, 3.5);
        r.raise(cell, 1.0);
        assert_eq!(r.cell(15.0, 1.0), None);
        assert_eq!(r.cell(-0.1, 1.0), None);
        let text = r.to_asc();
        assert!(text.starts_with("ncols 3\nnrows 2\nxllcorner 1000\nyllcorner 2000\ncellsize 5\nNODATA_value -9999\n"), "{text}");
        assert!(text.ends_with("0 0 3.500000e0\n0 0 0\n"), "{text}");
        // The same text reads back as a terrain grid.
        let d = Dem::parse_asc(text.as_bytes()).unwrap();
        assert_eq!(d.heights, r.values);
    }
}
