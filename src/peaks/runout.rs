//! The runout point along a path, as AIMEC defines it (Fischer 2013; AvaFrame's ana3AIMEC):
//! the farthest point along the avalanche path where the peak pressure, taken over the
//! path's lateral extent, still reaches a threshold (1 kPa by default, the usual limit of
//! damage to buildings' windows).

use super::raster::Raster;

/// A path line in scene coordinates (x east, z south) [m], from release to runout zone.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    pub points: Vec<(f64, f64)>,
}

/// Where along the path the field last reached the threshold.
#[derive(Clone, Debug, PartialEq)]
pub struct Runout {
    /// Distance along the path from its first point [m].
    pub s: f64,
    /// The point on the path, scene x and z [m].
    pub x: f64,
    pub z: f64,
}

impl Path {
    /// Parses `x0,z0;x1,z1;...` (at least two points, finite).
    pub fn parse(text: &str) -> Result<Path, String> {
        let points: Vec<(f64, f64)> = text
            .split(';')
            .map(|p| {
                let (x, z) = p.split_once(',').ok_or_else(|| format!("`{p}` is not x,z"))?;
                let (x, z): (f64, f64) = (x.trim().parse().map_err(|_| format!("`{x}` is not a number"))?, z.trim().parse().map_err(|_| format!("`{z}` is not a number"))?);
                if x.is_finite() && z.is_finite() { Ok((x, z)) } else { Err(format!("`{p}` is not finite")) }
            })
            .collect::<Result<_, _>>()?;
        if points.len() < 2 {
            return Err("give at least two points, x0,z0;x1,z1".into());
        }
        Ok(Path { points })
    }

    /// Stations every `step` metres along the path: (s, x, z).
    fn stations(&self, step: f64) -> Vec<(f64, f64, f64)> {
        let mut out = Vec::new();
        let mut s0 = 0.0;
        for w in self.points.windows(2) {
            let ((ax, az), (bx, bz)) = (w[0], w[1]);
            let len = ((bx - ax).powi(2) + (bz - az).powi(2)).sqrt();
            let n = (len / step).ceil().max(1.0) as usize;
            for k in 0..n {
                let f = k as f64 / n as f64;
                out.push((s0 + f * len, ax + f * (bx - ax), az + f * (bz - az)));
            }
            s0 += len;
        }
        let &(x, z) = self.points.last().unwrap_or(&(0.0, 0.0));
        out.push((s0, x, z));
        out
    }
}

/// The AIMEC runout of `field` along `path`: stations every quarter cell; at each, the
/// largest value of the cells whose centres lie within `width / 2` of it (the lateral
/// extent); the last station where that reaches `threshold`. `None` when none does.
pub fn runout(field: &Raster, path: &Path, width: f64, threshold: f64) -> Option<Runout> {
    let cs = field.cellsize;
    let half = 0.5 * width.max(cs);
    let reach = (half / cs).ceil() as i64 + 1;
    let mut last = None;
    for (s, x, z) in path.stations(0.25 * cs) {
        let (c0, r0) = ((x / cs).floor() as i64, (z / cs).floor() as i64);
        let mut peak: f64 = 0.0;
        for r in (r0 - reach).max(0)..=(r0 + reach).min(field.nrows as i64 - 1) {
            for c in (c0 - reach).max(0)..=(c0 + reach).min(field.ncols as i64 - 1) {
                let (cx, cz) = ((c as f64 + 0.5) * cs, (r as f64 + 0.5) * cs);
                if (cx - x).powi(2) + (cz - z).powi(2) <= half * half {
                    peak = peak.max(field.values[r as usize * field.ncols + c as usize]);
                }
            }
        }
        if peak >= threshold {
            last = Some(Runout { s, x, z });
        }
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;

    /// p(x) = P0 (1 - x / L) on a 1 m grid 100 m long: the runout for P0/2 is at L/2,
    /// to within a cell (the field is constant over each cell).
    #[test]
    fn runout_of_a_linear_decay_is_where_it_crosses_the_threshold() {
        let (n, l, p0) = (100, 100.0, 10_000.0);
        let mut values = vec![0.0; n * 5];
        for r in 0..5 {
            for c in 0..n {
                values[r * n + c] = p0 * (1.0 - (c as f64 + 0.5) / l);
            }
        }
        let field = Raster { ncols: n, nrows: 5, cellsize: 1.0, xllcorner: 0.0, yllcorner: 0.0, values };
        let path = Path::parse("0,2.5; 60,2.5; 100,2.5").unwrap();
        let r = runout(&field, &path, 2.0, 0.5 * p0).unwrap();
        assert!((r.s - 50.0).abs() <= 1.0, "{r:?}");
        assert!((r.x - r.s).abs() < 1e-9 && r.z == 2.5);
        assert_eq!(runout(&field, &path, 2.0, 2.0 * p0), None);
        // A path off the grid sees nothing.
        assert_eq!(runout(&field, &Path::parse("0,50;100,50").unwrap(), 2.0, 1.0), None);
        for bad in ["0,0", "0,0;x,1", "0;1,1", "0,0;inf,1"] {
            assert!(Path::parse(bad).is_err(), "{bad}");
        }
    }
}
