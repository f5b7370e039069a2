//! `powder peaks` (issue 8): peak maps on a terrain's grid against a flow whose peaks are
//! known exactly, and the runout along a path.
use crate::common;

use common::*;
use powder::scene::terrain::Dem;
use std::process::{Command, Output};

fn powder(dir: &std::path::Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder")).args(args).current_dir(dir).output().expect("powder runs")
}

/// A 4 cm layer moving at 0.5 m/s over flat terrain, periodic, free-slip: it translates as a
/// whole, so every cell sees thickness H = 0.04 m (the top centre at H - dx/2, plus dx/2),
/// velocity v0 and pressure rho v0^2 = 250 Pa. Tolerances: 2 % on thickness and velocity,
/// 5 % on pressure (the start-up acoustic wave of a fluid released at rest density under
/// gravity compresses it by about 1 % and rings at that level).
#[test]
fn a_translating_layer_has_its_known_peaks_in_every_cell() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for f in ["moving_layer.toml", "flat_10x5.asc"] {
        std::fs::copy(repo().join("tests/data").join(f), d.join(f)).unwrap();
    }
    let o = powder(d, &["simulate", "moving_layer.toml", "-o", "layer.mcap", "--backend", "cpu", "-q"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = powder(d, &["peaks", "layer.mcap", "--path", "0,0.025;0.1,0.025", "--threshold", "100"]);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let grid = Dem::parse_asc(&std::fs::read(d.join("flat_10x5.asc")).unwrap()).unwrap();
    for (key, want, tol) in [("pft", 0.04, 0.02), ("pfv", 0.5, 0.02), ("ppr", 250.0, 0.05)] {
        let text = std::fs::read_to_string(d.join(format!("layer_core_{key}.asc"))).unwrap();
        // The terrain's own georeference.
        assert!(text.starts_with("ncols 10\nnrows 5\nxllcorner 600000\nyllcorner 5100000\ncellsize 0.01\n"), "{text}");
        let r = Dem::parse_asc(text.as_bytes()).unwrap();
        assert_eq!((r.ncols, r.nrows, r.cellsize, r.xllcorner, r.yllcorner), (grid.ncols, grid.nrows, grid.cellsize, grid.xllcorner, grid.yllcorner));
        let worst = r.heights.iter().map(|v| (v / want - 1.0).abs()).fold(0.0, f64::max);
        eprintln!("core {key}: worst cell {:+.2} % from {want}", worst * 100.0);
        for (i, v) in r.heights.iter().enumerate() {
            assert!((v / want - 1.0).abs() < tol, "{key} cell {i}: {v}, expected {want}");
        }
        assert!(d.join(format!("layer_core_{key}.png")).exists());
    }
    // The whole path is above 100 Pa: the runout is its end.
    assert!(out.contains("core runout") && out.contains("s = 0.1000 m"), "{out}");
    // Existing maps are kept without --force; a run without terrain has no maps.
    let o = powder(d, &["peaks", "layer.mcap"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    let o = powder(d, &["simulate", repo().join("tests/data/tiny_dam_break.toml").to_str().unwrap(), "-o", "box.mcap", "--backend", "cpu", "-q"]);
    assert!(o.status.success());
    let o = powder(d, &["peaks", "box.mcap"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no terrain") && err.lines().count() == 1, "{err}");
    for (args, why) in [(&["--path", "0,0"][..], "at least two points"), (&["--threshold", "-1"][..], "--threshold -1")] {
        let o = powder(d, &[&["peaks", "layer.mcap", "--force"][..], args].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(why), "{err}");
    }
}

/// A mixture's core and cloud get their own maps: two layers translating together over
/// flat terrain (tests/data/moving_layers_mixture.toml), the core 2 cm thick, the cloud's
/// top 4 cm above the ground (a cloud's flow height is its top's height above the
/// terrain), both at 0.5 m/s, pressures rho v^2 with each layer's density. Tolerances as
/// for the single layer, the cloud's pressure 5 % too (its light particles ring at the
/// same ~1 % compression).
#[test]
fn a_mixture_has_core_and_cloud_maps_with_their_own_peaks() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for f in ["moving_layers_mixture.toml", "flat_10x5.asc"] {
        std::fs::copy(repo().join("tests/data").join(f), d.join(f)).unwrap();
    }
    let o = powder(d, &["simulate", "moving_layers_mixture.toml", "-o", "mix.mcap", "--backend", "cpu", "-q"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = powder(d, &["peaks", "mix.mcap"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cloud_rho = 0.05 * 300.0 + 0.95 * 1.2;
    for (layer, key, want, tol) in [
        ("core", "pft", 0.02, 0.02),
        ("core", "pfv", 0.5, 0.02),
        ("core", "ppr", 300.0 * 0.25, 0.05),
        ("cloud", "pft", 0.04, 0.02),
        ("cloud", "pfv", 0.5, 0.02),
        ("cloud", "ppr", cloud_rho * 0.25, 0.05),
    ] {
        let r = Dem::parse_asc(&std::fs::read(d.join(format!("mix_{layer}_{key}.asc"))).unwrap()).unwrap();
        let worst = r.heights.iter().map(|v| (v / want - 1.0).abs()).fold(0.0, f64::max);
        eprintln!("{layer} {key}: worst cell {:+.2} % from {want}", worst * 100.0);
        assert!(worst < tol, "{layer} {key}: a cell {:.2} % from {want}", worst * 100.0);
        assert!(d.join(format!("mix_{layer}_{key}.png")).exists());
    }
}
