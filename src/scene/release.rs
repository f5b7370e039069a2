//! Release areas: where the snow starts, as a polygon on the terrain (the way AvaFrame,
//! RAMMS and r.avaflow take them), filled with particles to a release thickness measured
//! normal to the surface.
//!
//! A polygon is given either in the scene, as (x, z) points in scene metres, or as a
//! GeoJSON file (RFC 7946 geometry in the terrain grid's map coordinates, easting and
//! northing, the way GIS tools export shapefiles): a Polygon or MultiPolygon, bare or in a
//! Feature or FeatureCollection. Rings are combined by the even-odd rule, so holes work.

use super::terrain::Dem;

/// Polygon rings in scene coordinates: (x, z) [m].
pub type Rings = Vec<Vec<[f64; 2]>>;

/// Whether (x, z) lies inside the rings (even-odd rule; points on an edge count as
/// inside the ring whose lower-left side they are on, so adjacent polygons share none).
pub fn contains(rings: &[Vec<[f64; 2]>], x: f64, z: f64) -> bool {
    let mut inside = false;
    for ring in rings {
        let n = ring.len();
        for k in 0..n {
            let (a, b) = (ring[k], ring[(k + 1) % n]);
            if (a[1] > z) != (b[1] > z) {
                let cross = a[0] + (z - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if x < cross {
                    inside = !inside;
                }
            }
        }
    }
    inside
}

/// Enclosed area [m^2] by the even-odd rule, for rings that do not cross each other
/// (outer rings add, holes inside them subtract: the shoelace formula of each, with the
/// sign of its nesting depth).
pub fn area(rings: &Rings) -> f64 {
    let shoelace = |r: &Vec<[f64; 2]>| {
        let n = r.len();
        0.5 * (0..n).map(|k| r[k][0] * r[(k + 1) % n][1] - r[(k + 1) % n][0] * r[k][1]).sum::<f64>().abs()
    };
    rings
        .iter()
        .enumerate()
        .map(|(i, r)| {
            // Nesting depth: how many other rings contain this ring's first vertex.
            let depth = rings.iter().enumerate().filter(|&(j, o)| j != i && contains(std::slice::from_ref(o), r[0][0], r[0][1])).count();
            if depth % 2 == 0 { shoelace(r) } else { -shoelace(r) }
        })
        .sum()
}

/// The bounding box of the rings: ([x_min, z_min], [x_max, z_max]).
pub fn bounds(rings: &Rings) -> ([f64; 2], [f64; 2]) {
    rings.iter().flatten().fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), p| {
        ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
    })
}

/// Checks one ring: at least three distinct finite points (a closing repeat of the first is
/// dropped). `what` names it in the message.
pub fn check_ring(ring: &[[f64; 2]], what: &str) -> Result<Vec<[f64; 2]>, String> {
    let mut r = ring.to_vec();
    if let Some(i) = r.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(format!("{what}: point {i} is not a pair of finite numbers"));
    }
    if r.len() > 1 && r.first() == r.last() {
        r.pop();
    }
    if r.len() < 3 {
        return Err(format!("{what}: a polygon needs at least 3 distinct points, it has {}", r.len()));
    }
    let twice_area: f64 = (0..r.len()).map(|k| r[k][0] * r[(k + 1) % r.len()][1] - r[(k + 1) % r.len()][0] * r[k][1]).sum();
    if twice_area == 0.0 {
        return Err(format!("{what}: the points enclose no area (all on one line)"));
    }
    Ok(r)
}

/// Reads the polygon rings of a GeoJSON document, converted from the grid's map
/// coordinates (easting, northing) to scene (x, z): x = easting - xllcorner,
/// z = (northing of the grid's north edge) - northing.
pub fn parse_geojson(bytes: &[u8], dem: &Dem) -> Result<Rings, String> {
    let doc: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| format!("not GeoJSON: {e}"))?;
    let north = dem.yllcorner + dem.nrows as f64 * dem.cellsize;
    let mut found = Vec::new();
    collect(&doc, &mut found, "GeoJSON")?;
    let mut rings = Rings::new();
    for (ring, what) in found {
        let scene: Vec<[f64; 2]> = ring.iter().map(|p| [p[0] - dem.xllcorner, north - p[1]]).collect();
        rings.push(check_ring(&scene, &what)?);
    }
    if rings.is_empty() {
        return Err("GeoJSON holds no Polygon or MultiPolygon".into());
    }
    Ok(rings)
}

/// Polygon rings in map coordinates, each with where it was found (for messages).
type Found = Vec<(Vec<[f64; 2]>, String)>;

/// Walks a GeoJSON value, collecting every polygon ring into `ring`.
fn collect(v: &serde_json::Value, ring: &mut Found, at: &str) -> Result<(), String> {
    let kind = v.get("type").and_then(|t| t.as_str()).ok_or_else(|| format!("{at}: an object without a \"type\""))?;
    let coords = || v.get("coordinates").ok_or_else(|| format!("{at}: a {kind} without \"coordinates\""));
    match kind {
        "FeatureCollection" => {
            let features = v.get("features").and_then(|f| f.as_array()).ok_or_else(|| format!("{at}: a FeatureCollection without a \"features\" array"))?;
            for (i, f) in features.iter().enumerate() {
                collect(f, ring, &format!("{at} feature {i}"))?;
            }
            Ok(())
        }
        "Feature" => match v.get("geometry") {
            Some(g) if !g.is_null() => collect(g, ring, at),
            _ => Err(format!("{at}: a Feature without a geometry")),
        },
        "GeometryCollection" => {
            let gs = v.get("geometries").and_then(|g| g.as_array()).ok_or_else(|| format!("{at}: a GeometryCollection without \"geometries\""))?;
            for (i, g) in gs.iter().enumerate() {
                collect(g, ring, &format!("{at} geometry {i}"))?;
            }
            Ok(())
        }
        "Polygon" => polygon(coords()?, ring, at),
        "MultiPolygon" => {
            let polys = coords()?.as_array().ok_or_else(|| format!("{at}: MultiPolygon coordinates are not an array"))?;
            for (i, p) in polys.iter().enumerate() {
                polygon(p, ring, &format!("{at} polygon {i}"))?;
            }
            Ok(())
        }
        other => Err(format!("{at}: a {other}, not an area; release areas are Polygons or MultiPolygons")),
    }
}

fn polygon(v: &serde_json::Value, ring: &mut Found, at: &str) -> Result<(), String> {
    let rings = v.as_array().ok_or_else(|| format!("{at}: Polygon coordinates are not an array of rings"))?;
    for (i, r) in rings.iter().enumerate() {
        let what = format!("{at} ring {i}");
        let points = r.as_array().ok_or_else(|| format!("{what}: not an array of positions"))?;
        let mut pts = Vec::with_capacity(points.len());
        for (k, p) in points.iter().enumerate() {
            let xy = p.as_array().filter(|a| a.len() >= 2).and_then(|a| Some([a[0].as_f64()?, a[1].as_f64()?]));
            pts.push(xy.ok_or_else(|| format!("{what}: position {k} is not [easting, northing]"))?);
        }
        ring.push((pts, what));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x0: f64, z0: f64, s: f64) -> Vec<[f64; 2]> {
        vec![[x0, z0], [x0 + s, z0], [x0 + s, z0 + s], [x0, z0 + s]]
    }

    #[test]
    fn even_odd_rings_make_holes() {
        let rings = vec![square(0.0, 0.0, 4.0), square(1.0, 1.0, 2.0)];
        assert!(contains(&rings, 0.5, 0.5));
        assert!(!contains(&rings, 2.0, 2.0), "inside the hole");
        assert!(!contains(&rings, 5.0, 2.0));
        assert!((area(&rings) - 12.0).abs() < 1e-12);
        assert_eq!(bounds(&rings), ([0.0, 0.0], [4.0, 4.0]));
    }

    #[test]
    fn geojson_is_read_in_map_coordinates() {
        // A 10 x 5 grid of 1 m cells whose south-west corner is at (1000, 2000): its north
        // edge is at northing 2005.
        let dem = Dem { ncols: 10, nrows: 5, cellsize: 1.0, xllcorner: 1000.0, yllcorner: 2000.0, heights: vec![0.0; 50], sha256: String::new() };
        let doc = r#"{"type": "FeatureCollection", "features": [
            {"type": "Feature", "properties": {"name": "rel1"},
             "geometry": {"type": "Polygon", "coordinates": [[[1001, 2004], [1003, 2004], [1003, 2002], [1001, 2002], [1001, 2004]]]}}]}"#;
        let rings = parse_geojson(doc.as_bytes(), &dem).unwrap();
        assert_eq!(rings, vec![vec![[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]]]);
        for (text, why) in [
            (r#"{"type": "Point", "coordinates": [1, 2]}"#, "not an area"),
            (r#"{"type": "Polygon", "coordinates": [[[0, 0], [1, 1]]]}"#, "at least 3"),
            (r#"{"type": "Polygon", "coordinates": [[[0, 0], [1, 1], [2, 2]]]}"#, "no area"),
            (r#"{"type": "Polygon", "coordinates": [[[0, 0], [1, "a"], [2, 2]]]}"#, "position 1"),
            (r#"{"type": "FeatureCollection", "features": []}"#, "no Polygon"),
            ("[1, 2", "not GeoJSON"),
        ] {
            let e = parse_geojson(text.as_bytes(), &dem).unwrap_err();
            assert!(e.contains(why), "{why}: {e}");
        }
    }
}
