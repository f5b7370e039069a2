//! Terrain from a digital elevation model: an ESRI ASCII grid (`.asc`, the format AvaFrame,
//! RAMMS and r.avaflow exchange), read into heights on the scene's axes.
//!
//! Axes: scene x is easting from the grid's west edge, scene z is the distance south of
//! its north edge (the grid's first row), scene y is the elevation. That keeps the scene
//! right-handed with y up: x east, y up, z south. Heights between cell centres are bilinear;
//! beyond the outermost centres (the last half cell, and the wall layers outside the
//! domain) the edge cells' slope is extended, so a grid of a plane is that plane everywhere.

use sha2::{Digest, Sha256};

/// The first bytes of every PNG file.
pub const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

/// The SHA-256 of `bytes` as lowercase hex (what a scene records of the files it reads).
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// A height grid: `z[row * ncols + col]`, row 0 the northernmost.
#[derive(Clone, Debug, PartialEq)]
pub struct Dem {
    pub ncols: usize,
    pub nrows: usize,
    /// Cell size [m] (square cells).
    pub cellsize: f64,
    /// Easting and northing of the grid's lower-left (south-west) corner [m].
    pub xllcorner: f64,
    pub yllcorner: f64,
    pub heights: Vec<f64>,
    /// SHA-256 of the file's bytes (recorded in the resolved scene, so the scene hash
    /// covers the terrain).
    pub sha256: String,
}

impl Dem {
    /// Parses an ESRI ASCII grid: the header keys `ncols`, `nrows`, `xllcorner` or
    /// `xllcenter`, `yllcorner` or `yllcenter`, `cellsize`, optional `NODATA_value`
    /// (any case), then `nrows` x `ncols` numbers, north row first. A NODATA cell is refused:
    /// a hole in the terrain would let the flow fall through.
    pub fn parse_asc(bytes: &[u8]) -> Result<Dem, String> {
        let text = std::str::from_utf8(bytes).map_err(|_| "not an ESRI ASCII grid: the file is not text".to_string())?;
        let mut tokens = text.split_whitespace().peekable();
        let mut header = std::collections::BTreeMap::new();
        const KEYS: [&str; 8] = ["ncols", "nrows", "cellsize", "xllcorner", "xllcenter", "yllcorner", "yllcenter", "nodata_value"];
        while let Some(t) = tokens.peek() {
            if t.parse::<f64>().is_ok() {
                break;
            }
            if !KEYS.contains(&t.to_ascii_lowercase().as_str()) {
                if header.contains_key("ncols") && header.contains_key("nrows") {
                    break; // the data begins with something that is not a number
                }
                return Err(format!("unknown header key `{t}`"));
            }
            let key = tokens.next().unwrap_or_default().to_ascii_lowercase();
            let value = tokens.next().ok_or_else(|| format!("header key `{key}` has no value"))?;
            let v: f64 = value.parse().map_err(|_| format!("header `{key} {value}`: not a number"))?;
            if header.insert(key.clone(), v).is_some() {
                return Err(format!("header key `{key}` given twice"));
            }
        }
        let get = |k: &str| header.get(k).copied();
        let count = |k: &str| -> Result<usize, String> {
            let v = get(k).ok_or_else(|| format!("header lacks `{k}`"))?;
            if v.fract() != 0.0 || !(2.0..=1.0e6).contains(&v) {
                return Err(format!("`{k} {v}`: give a whole number of at least 2 (and at most 1e6)"));
            }
            Ok(v as usize)
        };
        let (ncols, nrows) = (count("ncols")?, count("nrows")?);
        let cellsize = get("cellsize").ok_or("header lacks `cellsize`")?;
        if !(cellsize.is_finite() && cellsize > 0.0) {
            return Err(format!("`cellsize {cellsize}`: give a positive size in metres"));
        }
        let corner = |c: &str, centre: &str| -> Result<f64, String> {
            match (get(c), get(centre)) {
                (Some(v), None) if v.is_finite() => Ok(v),
                (None, Some(v)) if v.is_finite() => Ok(v - 0.5 * cellsize),
                (None, None) => Err(format!("header lacks `{c}` (or `{centre}`)")),
                _ => Err(format!("give either `{c}` or `{centre}`, finite, not both")),
            }
        };
        let (xllcorner, yllcorner) = (corner("xllcorner", "xllcenter")?, corner("yllcorner", "yllcenter")?);
        let nodata = get("nodata_value");
        let mut heights = Vec::with_capacity(ncols * nrows);
        for t in tokens {
            let v: f64 = t.parse().map_err(|_| format!("cell {} (row {}, column {}): `{t}` is not a number", heights.len(), heights.len() / ncols, heights.len() % ncols))?;
            let (row, col) = (heights.len() / ncols, heights.len() % ncols);
            if nodata == Some(v) {
                return Err(format!("cell at row {row}, column {col} is NODATA; fill the grid (a hole would let the flow through)"));
            }
            if !v.is_finite() || v.abs() > 1.0e5 {
                return Err(format!("cell at row {row}, column {col}: elevation {v} is not a finite height within 100 km"));
            }
            heights.push(v);
        }
        if heights.len() != ncols * nrows {
            return Err(format!("{} heights for {nrows} rows x {ncols} columns = {}", heights.len(), ncols * nrows));
        }
        let sha256 = sha256_hex(bytes);
        Ok(Dem { ncols, nrows, cellsize, xllcorner, yllcorner, heights, sha256 })
    }

    /// Reads a grayscale PNG height map (8 or 16 bits, optionally with alpha): pixel
    /// (row, col) is the cell centre, row 0 the northernmost (the image's top); grey level
    /// g of a b-bit image is the elevation lo + (hi - lo) g / (2^b - 1). A transparent
    /// pixel is a hole and refused, as NODATA is in a grid. `origin` is the easting and
    /// northing of the image's south-west corner.
    pub fn parse_png(bytes: &[u8], cellsize: f64, [lo, hi]: [f64; 2], origin: [f64; 2]) -> Result<Dem, String> {
        let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        // 16-bit samples kept as they are (big-endian), palettes refused below.
        decoder.set_transformations(png::Transformations::IDENTITY);
        let mut reader = decoder.read_info().map_err(|e| format!("not a readable PNG: {e}"))?;
        let (color, depth) = reader.output_color_type();
        let channels = match color {
            png::ColorType::Grayscale => 1,
            png::ColorType::GrayscaleAlpha => 2,
            other => return Err(format!("a {other:?} PNG; a height map is grayscale (8 or 16 bits): convert it, e.g. `gdal_translate -ot UInt16` or an image editor's grayscale mode")),
        };
        let bits = match depth {
            png::BitDepth::Eight => 8,
            png::BitDepth::Sixteen => 16,
            other => return Err(format!("a {other:?}-bit PNG; a height map has 8 or 16 bits per sample")),
        };
        let size = reader.output_buffer_size().ok_or("the PNG is too large to decode")?;
        let mut buf = vec![0u8; size];
        let info = reader.next_frame(&mut buf).map_err(|e| format!("the PNG's pixels cannot be decoded: {e}"))?;
        let (ncols, nrows) = (info.width as usize, info.height as usize);
        if ncols < 2 || nrows < 2 {
            return Err(format!("a {ncols} x {nrows} image; a height map needs at least 2 x 2 pixels"));
        }
        let full = ((1u32 << bits) - 1) as f64;
        let sample = |row: &[u8], k: usize| -> u32 {
            if bits == 16 { u16::from_be_bytes([row[2 * k], row[2 * k + 1]]) as u32 } else { row[k] as u32 }
        };
        let mut heights = Vec::with_capacity(ncols * nrows);
        for r in 0..nrows {
            let row = &buf[r * info.line_size..(r + 1) * info.line_size];
            for c in 0..ncols {
                if channels == 2 && sample(row, 2 * c + 1) == 0 {
                    return Err(format!("pixel at row {r}, column {c} is transparent; fill the height map (a hole would let the flow through)"));
                }
                heights.push(lo + (hi - lo) * sample(row, channels * c) as f64 / full);
            }
        }
        Ok(Dem { ncols, nrows, cellsize, xllcorner: origin[0], yllcorner: origin[1], heights, sha256: sha256_hex(bytes) })
    }

    /// Extent of the grid on the scene's x and z axes [m].
    pub fn extent(&self) -> (f64, f64) {
        (self.ncols as f64 * self.cellsize, self.nrows as f64 * self.cellsize)
    }

    /// Bilinear height at scene (x, z), extended linearly beyond the outermost centres.
    pub fn height(&self, x: f64, z: f64) -> f64 {
        let (i, s) = Self::cell(x / self.cellsize - 0.5, self.ncols);
        let (j, t) = Self::cell(z / self.cellsize - 0.5, self.nrows);
        let h = |r: usize, c: usize| self.heights[r * self.ncols + c];
        let top = h(j, i) * (1.0 - s) + h(j, i + 1) * s;
        let bottom = h(j + 1, i) * (1.0 - s) + h(j + 1, i + 1) * s;
        top * (1.0 - t) + bottom * t
    }

    /// The slope (dh/dx, dh/dz) at (x, z), from central differences of `height` half a
    /// cell either side.
    pub fn gradient(&self, x: f64, z: f64) -> (f64, f64) {
        let d = 0.5 * self.cellsize;
        let hx = (self.height(x + d, z) - self.height(x - d, z)) / (2.0 * d);
        let hz = (self.height(x, z + d) - self.height(x, z - d)) / (2.0 * d);
        (hx, hz)
    }

    /// The y component of the unit upward surface normal at (x, z): 1 / sqrt(1 + |grad h|^2).
    pub fn normal_y(&self, x: f64, z: f64) -> f64 {
        let (hx, hz) = self.gradient(x, z);
        1.0 / (1.0 + hx * hx + hz * hz).sqrt()
    }

    /// The cell pair below fractional index `f` on an axis of `n` centres and the weight of
    /// the second: clamped to the outermost pair, so the weight leaves [0, 1] outside.
    fn cell(f: f64, n: usize) -> (usize, f64) {
        let i = (f.floor().max(0.0) as usize).min(n - 2);
        (i, f - i as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::Dem;

    fn plane_asc() -> String {
        // h = 2 - 0.5 x + 0.25 z at cell centres ((c + 1/2) 0.5, (r + 1/2) 0.5).
        let mut s = String::from("ncols 4\nnrows 3\nxllcorner 1000\nyllcorner 5000\ncellsize 0.5\nNODATA_value -9999\n");
        for r in 0..3 {
            let row: Vec<String> = (0..4).map(|c| format!("{}", 2.0 - 0.5 * (c as f64 + 0.5) * 0.5 + 0.25 * (r as f64 + 0.5) * 0.5)).collect();
            s += &(row.join(" ") + "\n");
        }
        s
    }

    #[test]
    fn a_grid_of_a_plane_is_that_plane_everywhere() {
        let d = Dem::parse_asc(plane_asc().as_bytes()).unwrap();
        assert_eq!((d.ncols, d.nrows, d.xllcorner, d.yllcorner), (4, 3, 1000.0, 5000.0));
        assert_eq!(d.extent(), (2.0, 1.5));
        for (x, z) in [(0.0, 0.0), (0.3, 0.7), (1.9, 1.4), (-0.2, 1.8), (2.5, -0.3)] {
            let want = 2.0 - 0.5 * x + 0.25 * z;
            assert!((d.height(x, z) - want).abs() < 1e-12, "({x}, {z}): {} vs {want}", d.height(x, z));
        }
        let ny = 1.0 / (1.0f64 + 0.25 + 0.0625).sqrt();
        assert!((d.normal_y(0.8, 0.6) - ny).abs() < 1e-12);
    }

    /// Encodes heights as a 16-bit grayscale PNG (with an alpha channel when `alpha`).
    fn png16(w: u32, h: u32, grey: impl Fn(u32, u32) -> u16, alpha: Option<(u32, u32)>) -> Vec<u8> {
        let mut out = Vec::new();
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(if alpha.is_some() { png::ColorType::GrayscaleAlpha } else { png::ColorType::Grayscale });
        enc.set_depth(png::BitDepth::Sixteen);
        let mut wr = enc.write_header().unwrap();
        let mut data = Vec::new();
        for r in 0..h {
            for c in 0..w {
                data.extend_from_slice(&grey(r, c).to_be_bytes());
                if let Some(hole) = alpha {
                    data.extend_from_slice(&(if hole == (r, c) { 0u16 } else { 65535 }).to_be_bytes());
                }
            }
        }
        wr.write_image_data(&data).unwrap();
        drop(wr);
        out
    }

    #[test]
    fn a_16_bit_png_height_map_is_read_row_by_row_from_the_north() {
        // Grey rises eastwards by 1000 per pixel and southwards by 10: elevations
        // lo + (hi - lo) g / 65535 with [lo, hi] = [100, 165.535] are 100 + g / 1000 m.
        let bytes = png16(4, 3, |r, c| (1000 * c + 10 * r) as u16, None);
        let d = Dem::parse_png(&bytes, 2.0, [100.0, 165.535], [7000.0, 3000.0]).unwrap();
        assert_eq!((d.ncols, d.nrows, d.cellsize, d.xllcorner, d.yllcorner), (4, 3, 2.0, 7000.0, 3000.0));
        for r in 0..3 {
            for c in 0..4 {
                let want = 100.0 + (1000 * c + 10 * r) as f64 / 1000.0;
                assert!((d.heights[r * 4 + c] - want).abs() < 1e-9, "row {r} col {c}: {} vs {want}", d.heights[r * 4 + c]);
            }
        }
        // Pixel centres: the first at (1, 1) m from the north-west corner.
        assert!((d.height(1.0, 1.0) - 100.0).abs() < 1e-9);
        let e = Dem::parse_png(&png16(3, 3, |_, _| 5, Some((1, 2))), 1.0, [0.0, 1.0], [0.0, 0.0]).unwrap_err();
        assert!(e.contains("row 1, column 2 is transparent"), "{e}");
        let mut rgb = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut rgb, 2, 2);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.write_header().unwrap().write_image_data(&[0; 12]).unwrap();
        }
        let e = Dem::parse_png(&rgb, 1.0, [0.0, 1.0], [0.0, 0.0]).unwrap_err();
        assert!(e.contains("grayscale"), "{e}");
        let e = Dem::parse_png(&bytes[..40], 1.0, [0.0, 1.0], [0.0, 0.0]).unwrap_err();
        assert!(e.contains("PNG"), "{e}");
    }

    #[test]
    fn bad_grids_are_refused_with_the_reason() {
        let plane = plane_asc();
        for (text, why) in [
            (plane.replace("ncols 4", "ncols 1"), "at least 2"),
            (plane.replace("cellsize 0.5", "cellsize -1"), "positive size"),
            (plane.replace("xllcorner 1000", "xllcenter 1000\nxllcorner 1"), "not both"),
            (plane.replace("nrows 3\n", ""), "lacks `nrows`"),
            (plane.replace("1.9375", "-9999"), "NODATA"),
            (plane.replace("1.9375", "abc"), "not a number"),
            (plane + "7\n", "13 heights"),
            ("ncols 2 bogus 1 nrows 2 cellsize 1 xllcorner 0 yllcorner 0 1 1 1 1".to_string(), "unknown header key"),
        ] {
            let e = Dem::parse_asc(text.as_bytes()).unwrap_err();
            assert!(e.contains(why), "{why}: {e}");
        }
    }
}
