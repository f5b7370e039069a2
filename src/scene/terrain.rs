//! Terrain from a digital elevation model: an ESRI ASCII grid (`.asc`, the format AvaFrame,
//! RAMMS and r.avaflow exchange), read into heights on the scene's axes; and, for a 2-D
//! scene, a [`Profile`]: heights along x from a CSV, or a grid sampled along a path.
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

/// The terrain of a 2-D scene: a profile, the height h(x) at strictly increasing
/// distances x [m] (scene x, horizontal), linear between them and extended with the end
/// segments' slope beyond them, as a grid is beyond its outermost centres. Read from a CSV
/// of `distance,height` rows, or sampled from a DEM along a path ([`Profile::along`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    pub x: Vec<f64>,
    pub h: Vec<f64>,
    /// SHA-256 of the file it was read from (the CSV, or the DEM a path samples).
    pub sha256: String,
}

impl Profile {
    /// A profile of the points (x, h): at least 2, finite, x strictly increasing.
    pub fn new(x: Vec<f64>, h: Vec<f64>, sha256: String) -> Result<Profile, String> {
        if x.len() < 2 || x.len() != h.len() {
            return Err(format!("{} points; a profile needs at least 2", x.len().min(h.len())));
        }
        if let Some(k) = (1..x.len()).find(|&k| x[k] <= x[k - 1]) {
            return Err(format!("point {k}: distance {} does not increase on {} before it; give distances strictly increasing", x[k], x[k - 1]));
        }
        Ok(Profile { x, h, sha256 })
    }

    /// Reads a CSV profile: one `distance,height` row per point [m], distance the
    /// horizontal scene x, strictly increasing; a header line first is allowed, as are
    /// blank lines and `#` comments. Each error names the line.
    pub fn parse_csv(bytes: &[u8]) -> Result<Profile, String> {
        let text = std::str::from_utf8(bytes).map_err(|_| "not a CSV profile: the file is not text".to_string())?;
        let (mut x, mut h) = (Vec::new(), Vec::new());
        let mut first = true;
        for (n, raw) in text.lines().enumerate() {
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let numbers: Vec<Option<f64>> = fields.iter().map(|f| f.parse::<f64>().ok()).collect();
            if std::mem::take(&mut first) && numbers.iter().all(Option::is_none) {
                continue; // the header
            }
            let at = n + 1;
            if fields.len() != 2 {
                return Err(format!("line {at}: `{line}` has {} fields; give `distance,height` in m", fields.len()));
            }
            let mut pair = [0.0; 2];
            for (k, (f, v)) in fields.iter().zip(&numbers).enumerate() {
                pair[k] = v.filter(|v| v.is_finite()).ok_or_else(|| format!("line {at}: `{f}` is not a finite number"))?;
            }
            let [d, z] = pair;
            if z.abs() > 1.0e5 || d.abs() > 1.0e7 {
                return Err(format!("line {at}: ({d}, {z}) is not within 10 000 km along and 100 km in height"));
            }
            if let Some(&prev) = x.last()
                && d <= prev
            {
                return Err(format!("line {at}: distance {d} does not increase on the line before ({prev}); give distances strictly increasing"));
            }
            x.push(d);
            h.push(z);
        }
        if x.len() < 2 {
            return Err(format!("a profile needs at least 2 `distance,height` rows, the file has {}", x.len()));
        }
        Profile::new(x, h, sha256_hex(bytes))
    }

    /// The profile of `dem` along a polyline of scene (x, z) points on the grid: the height
    /// at every path point and every quarter cell between them, at x = the horizontal
    /// distance along the path from its first point.
    pub fn along(dem: &Dem, path: &[[f64; 2]]) -> Result<Profile, String> {
        let (ex, ez) = dem.extent();
        if let Some(k) = path.iter().position(|p| !(p[0] >= 0.0 && p[0] <= ex && p[1] >= 0.0 && p[1] <= ez)) {
            return Err(format!(
                "terrain.path[{k}] = [{}, {}] is off the grid, which covers x in [0, {ex}] and z in [0, {ez}] m from its north-west corner",
                path[k][0], path[k][1]
            ));
        }
        let (mut x, mut h) = (vec![0.0], vec![dem.height(path[0][0], path[0][1])]);
        let mut s0 = 0.0;
        for w in path.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let n = (len / (0.25 * dem.cellsize)).ceil().max(1.0) as usize;
            for k in 1..=n {
                let f = k as f64 / n as f64;
                x.push(s0 + f * len);
                h.push(dem.height(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])));
            }
            s0 += len;
        }
        Profile::new(x, h, dem.sha256.clone())
    }

    /// The first and last distance [m].
    pub fn extent(&self) -> (f64, f64) {
        (self.x[0], self.x[self.x.len() - 1])
    }

    /// The segment [x_k, x_k+1] that holds `x` (the one to the right at a point, the end
    /// segments beyond the ends).
    fn segment(&self, x: f64) -> usize {
        self.x.partition_point(|&p| p <= x).saturating_sub(1).min(self.x.len() - 2)
    }

    /// The height at `x`, linear between the points, extended beyond the ends.
    pub fn height(&self, x: f64) -> f64 {
        let k = self.segment(x);
        self.h[k] + self.slope_of(k) * (x - self.x[k])
    }

    /// The slope dh/dx at `x` (of the segment to the right at a point).
    pub fn slope(&self, x: f64) -> f64 {
        self.slope_of(self.segment(x))
    }

    fn slope_of(&self, k: usize) -> f64 {
        (self.h[k + 1] - self.h[k]) / (self.x[k + 1] - self.x[k])
    }

    /// The y component of the unit upward normal at `x`: 1 / sqrt(1 + h'^2).
    pub fn normal_y(&self, x: f64) -> f64 {
        let s = self.slope(x);
        1.0 / (1.0 + s * s).sqrt()
    }

    /// The smallest normal y component of any segment (the steepest).
    pub fn steepest_normal_y(&self) -> f64 {
        (0..self.x.len() - 1).map(|k| 1.0 / (1.0 + self.slope_of(k).powi(2)).sqrt()).fold(1.0, f64::min)
    }

    /// The length along the surface between distances `a` <= `b` [m] (exact: the profile
    /// is straight between its points).
    pub fn length(&self, a: f64, b: f64) -> f64 {
        let mut cuts: Vec<f64> = vec![a];
        cuts.extend(self.x.iter().copied().filter(|&p| p > a && p < b));
        cuts.push(b);
        cuts.windows(2).map(|w| (w[1] - w[0]) * (1.0 + self.slope(0.5 * (w[0] + w[1])).powi(2)).sqrt()).sum()
    }

    /// The lowest and highest point.
    pub fn height_range(&self) -> (f64, f64) {
        self.h.iter().fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)))
    }
}

/// The solid surface a scene sits on: a DEM (3-D) or a profile (2-D, independent of z).
#[derive(Clone, Debug)]
pub enum Ground {
    Dem(std::sync::Arc<Dem>),
    Profile(std::sync::Arc<Profile>),
}

impl Ground {
    /// The surface height under scene (x, z).
    pub fn height(&self, x: f64, z: f64) -> f64 {
        match self {
            Ground::Dem(d) => d.height(x, z),
            Ground::Profile(p) => p.height(x),
        }
    }

    /// The y component of the unit upward surface normal at (x, z).
    pub fn normal_y(&self, x: f64, z: f64) -> f64 {
        match self {
            Ground::Dem(d) => d.normal_y(x, z),
            Ground::Profile(p) => p.normal_y(x),
        }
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

    #[test]
    fn a_csv_profile_is_piecewise_linear_and_extended_beyond_its_ends() {
        let csv = "distance,height\n0, 1\n# a kink\n2,0\n\n3,0.5\n";
        let p = super::Profile::parse_csv(csv.as_bytes()).unwrap();
        assert_eq!((p.x.clone(), p.h.clone()), (vec![0.0, 2.0, 3.0], vec![1.0, 0.0, 0.5]));
        for (x, want) in [(-1.0, 1.5), (0.0, 1.0), (1.0, 0.5), (2.0, 0.0), (2.5, 0.25), (4.0, 1.0)] {
            assert!((p.height(x) - want).abs() < 1e-12, "h({x}) = {}, want {want}", p.height(x));
        }
        assert!((p.normal_y(1.0) - 1.0 / 1.25f64.sqrt()).abs() < 1e-12);
        assert!((p.length(1.0, 2.5) - (1.25f64.sqrt() + 0.5 * 1.25f64.sqrt())).abs() < 1e-12);
        assert_eq!(p.extent(), (0.0, 3.0));
        assert!((p.steepest_normal_y() - 1.0 / 1.25f64.sqrt()).abs() < 1e-12);
        // Without a header, with Windows line ends.
        assert_eq!(super::Profile::parse_csv(b"0,1\r\n1,2\r\n").unwrap().h, vec![1.0, 2.0]);
        for (text, why) in [
            ("x,h\n0,1\n0,2\n", "line 3: distance 0 does not increase"),
            ("0,1\n1,abc\n", "line 2: `abc` is not a finite number"),
            ("0,1\n1,2,3\n", "line 2: `1,2,3` has 3 fields"),
            ("0,1\n", "the file has 1"),
            ("0,1\n1,nan\n", "not a finite number"),
        ] {
            let e = super::Profile::parse_csv(text.as_bytes()).unwrap_err();
            assert!(e.contains(why), "{why}: {e}");
        }
    }

    #[test]
    fn a_grid_sampled_along_a_path_is_its_profile() {
        let d = Dem::parse_asc(plane_asc().as_bytes()).unwrap();
        // Along z = 0.6 eastwards the plane h = 2 - 0.5 x + 0.25 z falls 0.5 per metre; then
        // southwards along x = 1.5 it rises 0.25 per metre.
        let p = super::Profile::along(&d, &[[0.2, 0.6], [1.5, 0.6], [1.5, 1.4]]).unwrap();
        assert!((p.extent().1 - 2.1).abs() < 1e-12);
        for s in [0.0, 0.7, 1.3, 1.8, 2.1] {
            let (x, z) = if s <= 1.3 { (0.2 + s, 0.6) } else { (1.5, 0.6 + s - 1.3) };
            assert!((p.height(s) - (2.0 - 0.5 * x + 0.25 * z)).abs() < 1e-9, "s = {s}");
        }
        let e = super::Profile::along(&d, &[[0.2, 0.6], [2.5, 0.6]]).unwrap_err();
        assert!(e.contains("terrain.path[1]") && e.contains("off the grid"), "{e}");
    }
}
