//! The real-looking DEM example (examples/alpine_gully.toml, issue 8), run whole at its CI
//! size on the CPU reference and turned into hazard maps: the avalanche from the cirque
//! must stop in the valley, keep its mass, stay above the terrain, and give peak maps on
//! the DEM's grid with a runout along the gully.
use crate::common;

use common::*;
use powder::scene::{self, resolve::Overrides, terrain::Dem};
use std::process::Command;

#[test]
fn the_gully_avalanche_stops_in_the_valley_and_maps_its_peaks() {
    let file = scene::load(&repo().join("examples/alpine_gully.toml")).unwrap();
    let res = scene::resolve(&file.scene, &Overrides::default()).unwrap();
    let dem = file.scene.terrain.as_ref().unwrap().grid.clone().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let log_path = dir.path().join("gully.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(["simulate", "examples/alpine_gully.toml", "--backend", "cpu", "-q", "-o"])
        .arg(&log_path)
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let log = powder::record::LogReader::open(&log_path).unwrap();
    let (frames, diags) = (log.frames().unwrap(), log.diagnostics().unwrap());

    let m0 = diags[0].total_mass;
    assert!(diags.iter().all(|d| d.total_mass == m0), "total mass changed");
    assert!(frames.iter().all(|f| f.position.len() == res.fluid_particles));
    let dx = res.params.dx;
    // Through the terrain: below its wall (terrain_wall_layers x dx deep), where nothing holds a
    // particle any more; none may be. Inside the wall's first spacing is where a thin
    // deposit settles (see below).
    let thickness = res.params.terrain_wall_layers as f64 * dx;
    let (mut lowest, mut through) = (f64::MAX, 0usize);
    for f in &frames {
        for x in &f.position {
            let (x0, z) = (x[0] as f64, x[2] as f64);
            let s = (x[1] as f64 - dem.height(x0, z)) * dem.normal_y(x0, z);
            lowest = lowest.min(s);
            through += (s < -thickness) as usize;
        }
    }
    let ke_max = diags.iter().map(|d| d.kinetic_energy).fold(0.0, f64::max);
    let end = diags.last().unwrap();
    eprintln!("lowest centre {:+.3} dx, {through} through; kinetic energy {:.2e} J at 2 s, peak {ke_max:.3} J; front {:.3} m", lowest / dx, end.kinetic_energy, end.front_position);
    assert_eq!(through, 0, "{through} particle positions below the terrain's wall");
    // Measured -0.70 dx, in the thin tail that stops on the 38-degree upper slope: a layer
    // one or two particles thick has a deficient summation density (nothing above it), so
    // it sinks into the wall until the wall particles complete its kernel sum; the grid's
    // vertical wall columns are also sparser along so steep a slope. Bounded at one dx
    // (the first wall layer lies at dx/2, the second 1.5 dx down).
    assert!(lowest > -dx, "a particle {:.3} dx below the surface", -lowest / dx);
    // Stopped: measured 1.5e-5 of the peak; the valley floor still tilts 1.7 degrees
    // eastwards, below the bed's 27, so nothing keeps it going.
    assert!(end.kinetic_energy < 1e-3 * ke_max, "still moving at 2 s: {} J", end.kinetic_energy);
    // In the valley, short of the grid's east edge (1.2 m): measured 1.007 m; a point mass
    // from the cirque (0.38 m above the valley) on a mu = 0.5 bed runs 0.76 m. The CPU
    // reference is deterministic (the same front, 1.007 m, in three runs here), so the
    // bound is the measured value +-3 % (0.03 m, two particle spacings): room for another
    // machine's rounding and a particle-scale shift, where the former 0.6-1.15 m let the
    // front move by 0.4 m.
    assert!((end.front_position - 1.007).abs() < 0.03, "front at {} m, measured 1.007 m", end.front_position);

    let o = Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(["peaks", "gully.mcap", "--path", "0.17,0.4;0.6,0.4;1.1,0.45", "--threshold", "50"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    eprintln!("{out}");
    let raster = |key: &str| Dem::parse_asc(&std::fs::read(dir.path().join(format!("gully_core_{key}.asc"))).unwrap()).unwrap();
    let (pft, pfv, ppr) = (raster("pft"), raster("pfv"), raster("ppr"));
    for r in [&pft, &pfv, &ppr] {
        assert_eq!((r.ncols, r.nrows, r.cellsize, r.xllcorner, r.yllcorner), (dem.ncols, dem.nrows, dem.cellsize, dem.xllcorner, dem.yllcorner));
    }
    let max = |r: &Dem| r.heights.iter().copied().fold(0.0, f64::max);
    let v_max = diags.iter().map(|d| d.max_speed).fold(0.0, f64::max);
    // The maps' peaks against the run's own: velocity at most the largest speed of any
    // particle; pressure at most rho v^2 of it (a particle's density is within 2 % of the
    // rest density here); thickness at least the release's 4 cm somewhere (the cirque).
    assert!(max(&pfv) <= v_max * (1.0 + 1e-6) && max(&pfv) > 0.5 * v_max, "peak velocity {} vs the run's {v_max}", max(&pfv));
    assert!(max(&ppr) <= 1.02 * 300.0 * v_max * v_max, "peak pressure {}", max(&ppr));
    assert!(max(&pft) >= 0.04 && max(&pft) < 0.2, "peak thickness {}", max(&pft));
    // The cells the flow reached include the cirque and the valley, not the far ridges.
    let at = |r: &Dem, x: f64, z: f64| r.heights[(z / r.cellsize) as usize * r.ncols + (x / r.cellsize) as usize];
    assert!(at(&ppr, 0.17, 0.4) > 0.0 && at(&ppr, 0.8, 0.42) > 0.0);
    assert_eq!(at(&ppr, 0.6, 0.05), 0.0);
    let runout: f64 = out.lines().find(|l| l.contains("core runout")).and_then(|l| l.split("s = ").nth(1)).and_then(|s| s.split(' ').next()).and_then(|s| s.parse().ok()).expect("a runout line");
    // Along the path from the cirque; measured 0.8977 m (CPU reference, deterministic). The
    // runout is the farthest reached cell's place along the path, so it moves in steps of
    // about a cell (0.02 m); +-0.03 m (3 %) is that step and a half: it allows the farthest
    // cell to change by one, and catches what the front bound above does for the maps (a
    // wrong threshold, a cell misplaced on the grid, a shorter or longer run).
    assert!((runout - 0.8977).abs() < 0.03, "runout {runout} m along the path, measured 0.898 m");
}
