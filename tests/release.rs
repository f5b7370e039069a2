//! Release areas on a terrain (`[[release]]`, src/scene/release.rs): the volume they hold,
//! GeoJSON in map coordinates, holes, refusals, and the bundled example terrains that
//! scripts/make_terrain.py writes.
use crate::common;

use common::*;
use powder::scene::{self, Resolved, resolve::Overrides};
use std::path::Path;
use std::process::Command;

/// A grid of `ncols` x `nrows` cells of 2 cm whose heights are h(x) = -tan(slope) x (x at
/// cell centres), south-west corner at easting 500000, northing 4000000.
fn grid(ncols: usize, nrows: usize, slope_deg: f64) -> String {
    let cs = 0.02;
    let mut s = format!("ncols {ncols}\nnrows {nrows}\nxllcorner 500000\nyllcorner 4000000\ncellsize {cs}\n");
    for _ in 0..nrows {
        let row: Vec<String> = (0..ncols).map(|c| format!("{:.9}", -slope_deg.to_radians().tan() * (c as f64 + 0.5) * cs)).collect();
        s += &(row.join(" ") + "\n");
    }
    s
}

/// A scene over a 1 x 0.5 m grid, the release given by `release` (TOML lines).
fn scene(y: (f64, f64), release: &str) -> String {
    format!(
        r#"[domain]
min = [0.0, {}, 0.0]
max = [1.0, {}, 0.5]
[terrain]
file = "g.asc"
{release}
[resolution]
spacing = 0.02
[output]
end_time = 0.01
frame_every = 0.01
"#,
        y.0, y.1
    )
}

fn load(dir: &Path, grid_text: &str, scene_text: &str) -> powder::Result<(scene::SceneFile, Resolved)> {
    std::fs::write(dir.join("g.asc"), grid_text).unwrap();
    let path = dir.join("s.toml");
    std::fs::write(&path, scene_text).unwrap();
    let file = scene::load(&path)?;
    let res = scene::resolve(&file.scene, &Overrides::default())?;
    Ok((file, res))
}

const SQUARE: &str = "[[release]]\npolygon = [[0.2, 0.1], [0.6, 0.1], [0.6, 0.3], [0.2, 0.3]]\nthickness = 0.1\n";

/// On a flat grid the lattice is aligned with the surface: a 0.4 x 0.2 m square, 0.1 m
/// thick, holds exactly (0.4 / dx)(0.2 / dx)(0.1 / dx) particles, all in it.
#[test]
fn a_release_on_flat_ground_holds_area_times_thickness() {
    let dir = tempfile::tempdir().unwrap();
    let (_, res) = load(dir.path(), &grid(50, 25, 0.0), &scene((-0.1, 0.3), SQUARE)).unwrap();
    assert_eq!(res.fluid_particles, 20 * 10 * 5);
    for x in &res.fluid_pos {
        assert!((0.2..0.6).contains(&x[0]) && (0.1..0.3).contains(&x[2]) && (0.0..0.11).contains(&x[1]), "{x:?} outside the release");
    }
}

/// On a 30-degree grid the thickness is normal to the slope: the volume is the area on the
/// slope (map area / cos 30) times the thickness, sampled by lattice columns dx apart
/// horizontally; every centre lies between dx/2 and thickness + dx/2 from the surface.
#[test]
fn a_release_on_a_slope_holds_its_slope_area_times_its_normal_thickness() {
    let dir = tempfile::tempdir().unwrap();
    let (file, res) = load(dir.path(), &grid(50, 25, 30.0), &scene((-0.7, 0.3), SQUARE)).unwrap();
    let dem = file.scene.terrain.as_ref().unwrap().grid.clone().unwrap();
    let dx = res.params.dx;
    let cos = 30f64.to_radians().cos();
    let expect = 0.4 * 0.2 / cos * 0.1 / dx.powi(3);
    let got = res.fluid_particles as f64;
    eprintln!("{got} particles, area on the slope x thickness / dx^3 = {expect:.1} ({:+.2} %)", (got / expect - 1.0) * 100.0);
    // One lattice layer of the square's 200 columns either way (a column holds
    // 0.1 / (dx cos 30) = 5.77 points on average, 5 or 6 of them).
    assert!((got - expect).abs() <= 200.0 * 0.5, "{got} particles, expected {expect}");
    for x in &res.fluid_pos {
        let s = (x[1] - dem.height(x[0], x[2])) * dem.normal_y(x[0], x[2]);
        assert!(s >= 0.5 * dx - 1e-9 && s < 0.1 + 0.5 * dx, "{x:?} at normal distance {s}");
    }
}

/// The same square as GeoJSON in the grid's map coordinates (easting = 500000 + x,
/// northing = north edge - z, the north edge at 4000000 + 25 x 0.02 = 4000000.5) gives the
/// same particles; a hole takes its share away; the file is attached to the log.
#[test]
fn geojson_in_map_coordinates_is_the_same_release() {
    let dir = tempfile::tempdir().unwrap();
    let g = grid(50, 25, 0.0);
    let (_, inline) = load(dir.path(), &g, &scene((-0.1, 0.3), SQUARE)).unwrap();
    let ring = |x0: f64, z0: f64, x1: f64, z1: f64| {
        let p = |x: f64, z: f64| format!("[{}, {}]", 500000.0 + x, 4000000.5 - z);
        format!("[{}, {}, {}, {}, {}]", p(x0, z0), p(x1, z0), p(x1, z1), p(x0, z1), p(x0, z0))
    };
    let geo = format!(r#"{{"type": "Feature", "properties": {{}}, "geometry": {{"type": "Polygon", "coordinates": [{}]}}}}"#, ring(0.2, 0.1, 0.6, 0.3));
    std::fs::write(dir.path().join("r.geojson"), &geo).unwrap();
    let from_file = "[[release]]\nfile = \"r.geojson\"\nthickness = 0.1\n";
    let (file, mapped) = load(dir.path(), &g, &scene((-0.1, 0.3), from_file)).unwrap();
    assert_eq!(mapped.fluid_pos, inline.fluid_pos);
    assert!(file.referenced.iter().any(|(n, b)| n == "r.geojson" && b == geo.as_bytes()), "the outline travels with the log");
    assert!(file.scene.release[0].sha256.as_deref().is_some_and(|h| h.len() == 64));

    // A 0.2 x 0.1 m hole in the middle: 10 x 5 columns of 5 particles fewer.
    let holed = format!(r#"{{"type": "MultiPolygon", "coordinates": [[{}, {}]]}}"#, ring(0.2, 0.1, 0.6, 0.3), ring(0.3, 0.15, 0.5, 0.25));
    std::fs::write(dir.path().join("r.geojson"), holed).unwrap();
    let (_, with_hole) = load(dir.path(), &g, &scene((-0.1, 0.3), from_file)).unwrap();
    assert_eq!(with_hole.fluid_particles, inline.fluid_particles - 10 * 5 * 5);
}

#[test]
fn bad_release_areas_are_refused_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let g = grid(50, 25, 0.0);
    let no_terrain = scene((-0.1, 0.3), SQUARE).replace("[terrain]\nfile = \"g.asc\"\n", "");
    std::fs::write(dir.path().join("outside.geojson"), "{}").unwrap();
    for (text, why) in [
        (no_terrain, "add a [terrain] section"),
        (scene((-0.1, 0.3), "[[release]]\npolygon = [[0.2, 0.1], [0.6, 0.1]]\nthickness = 0.1\n"), "at least 3 distinct points"),
        (scene((-0.1, 0.3), "[[release]]\nthickness = 0.1\n"), "give the outline"),
        (scene((-0.1, 0.3), "[[release]]\npolygon = [[0, 0], [1, 0], [1, 1]]\nfile = \"r.geojson\"\nthickness = 0.1\n"), "not both"),
        (scene((-0.1, 0.3), "[[release]]\npolygon = [[0, 0], [1, 0], [1, 1]]\nthickness = 0\n"), "release[0].thickness = 0"),
        (scene((-0.1, 0.3), "[[release]]\nfile = \"../outside.geojson\"\nthickness = 0.1\n"), "climbs out"),
        (scene((-0.1, 0.3), "[[release]]\nfile = \"missing.geojson\"\nthickness = 0.1\n"), "release[0].file"),
        (scene((-0.1, 0.3), "[[release]]\npolygon = [[5, 5], [6, 5], [6, 6]]\nthickness = 0.1\n"), "hold no particle"),
    ] {
        let sub = dir.path().join("scene");
        std::fs::create_dir_all(&sub).unwrap();
        let e = load(&sub, &g, &text).unwrap_err().to_string();
        assert!(e.contains(why) && !e.contains('\n'), "{why}: {e}");
    }
}

/// The committed example terrains are what scripts/make_terrain.py writes, and the
/// GeoJSON example's release lands in its cirque and is recorded in the log.
#[test]
fn example_terrains_match_their_script_and_the_gully_release_is_logged() {
    let o = Command::new("python3").arg(repo().join("scripts/make_terrain.py")).arg("--check").output().expect("python3 runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("gully.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(["simulate", "examples/alpine_gully.toml", "--backend", "cpu", "--until", "0.002", "-o"])
        .arg(&log)
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = Command::new(env!("CARGO_BIN_EXE_powder")).arg("inspect").arg(&log).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("terrain/alpine_gully_release.geojson") && text.contains("terrain/alpine_gully.asc"), "{text}");
    let file = scene::load(&repo().join("examples/alpine_gully.toml")).unwrap();
    let res = scene::resolve(&file.scene, &Overrides::default()).unwrap();
    // The cirque's outline is an ellipse of semi-axes 0.09 and 0.12 m around (0.17, 0.4).
    for x in &res.fluid_pos {
        let (u, v) = ((x[0] - 0.17) / 0.09, (x[2] - 0.4) / 0.12);
        assert!(u * u + v * v <= 1.0 + 1e-9, "{x:?} outside the cirque's outline");
    }
    assert!(res.fluid_particles > 300, "{} particles", res.fluid_particles);
}
