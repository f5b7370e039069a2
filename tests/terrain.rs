//! Terrain from a DEM (issue 8): a plane given as an ESRI ASCII grid must hold a flow the
//! way the same plane given as an analytic wall does, no particle may pass through it, and
//! a scene cannot make powder read a grid outside its own directory.
use crate::common;

use common::*;
use powder::record::ParticleFrame;
use powder::scene::{self, resolve::Overrides};
use std::path::Path;

/// The inclined slide's 30-degree floor, y = 0.3 - tan(30) x, as a grid of 1 cm cells over
/// x in [0, 0.6] m (60 columns) and z in [0, 0.03] m (3 rows); georeferenced at an
/// arbitrary corner to check that only the grid's own axes matter.
fn slope_asc() -> String {
    let (cs, ncols, nrows) = (0.01, 60, 3);
    let mut s = format!("ncols {ncols}\nnrows {nrows}\nxllcorner 2600000\nyllcorner 1200000\ncellsize {cs}\nNODATA_value -9999\n");
    for _ in 0..nrows {
        let row: Vec<String> = (0..ncols).map(|c| format!("{:.9}", 0.3 - 30f64.to_radians().tan() * (c as f64 + 0.5) * cs)).collect();
        s += &(row.join(" ") + "\n");
    }
    s
}

const PLANE: &str = "[[walls.plane]]\npoint = [0.0, 0.3, 0.0]\nnormal = [0.5, 0.8660254037844386, 0.0]\n";

/// The inclined slide with its plane replaced by the grid, written with the grid into `dir`.
fn dem_scene(dir: &Path) -> std::path::PathBuf {
    let text = scene_text("inclined_slide.toml", &[(PLANE, ""), ("[resolution]", "[terrain]\nfile = \"slope.asc\"\n\n[resolution]")]);
    std::fs::write(dir.join("slope.asc"), slope_asc()).unwrap();
    let path = dir.join("dem_slide.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn along_slope(f: &ParticleFrame) -> f64 {
    let t = 30f64.to_radians();
    f.position.iter().map(|x| x[0] as f64 * t.cos() - x[1] as f64 * t.sin()).sum::<f64>() / f.position.len() as f64
}

#[test]
fn a_plane_given_as_a_grid_holds_the_slide_like_the_analytic_plane() {
    let dir = tempfile::tempdir().unwrap();
    let analytic_text = scene_text("inclined_slide.toml", &[]);
    let analytic = resolve(&analytic_text, &Overrides::default());
    let file = scene::load(&dem_scene(dir.path())).unwrap();
    let dem = scene::resolve(&file.scene, &Overrides::default()).unwrap();
    let grid = file.scene.terrain.as_ref().unwrap().grid.clone().unwrap();
    // Same fluid (the plane and the grid exclude the same lattice points), and the size
    // plan bounds the grid's wall particles.
    assert_eq!(dem.fluid_particles, analytic.fluid_particles);
    let plan = scene::resolve::plan(&file.scene, &Overrides::default()).unwrap();
    assert!(plan.wall >= dem.wall_particles as u64, "planned {} walls, placed {}", plan.wall, dem.wall_particles);
    assert_eq!(file.scene.terrain.as_ref().unwrap().sha256.as_deref(), Some(grid.sha256.as_str()));
    let dem_text = String::from_utf8(file.bytes.clone()).unwrap();
    let runs = [
        ("analytic, CPU", run_to_log(Which::Cpu, &analytic, &analytic_text, dir.path(), "a")),
        ("grid, CPU", run_to_log(Which::Cpu, &dem, &dem_text, dir.path(), "b")),
        ("grid, GPU", run_to_log(Which::Gpu, &dem, &dem_text, dir.path(), "c")),
    ];
    let frames: Vec<Vec<ParticleFrame>> = runs.iter().map(|(_, l)| l.frames().unwrap()).collect();
    let g = 9.81 * 30f64.to_radians().sin();
    for k in 0..frames[0].len() {
        let t = frames[0][k].t;
        let s: Vec<f64> = frames.iter().map(|f| along_slope(&f[k]) - along_slope(&f[0])).collect();
        let expect = 0.5 * g * t * t;
        eprintln!("t = {t:.3}: analytic plane {:.5} m, grid {:.5} m (CPU), {:.5} m (GPU), frictionless {expect:.5} m", s[0], s[1], s[2]);
        if t >= 0.04 {
            // 1 % against the frictionless slide, as for the analytic plane (tests/walls.rs);
            // the grid's wall stacks columns vertically instead of along the slope, which
            // changes where the wall particles sit but not the wall's kernel sum.
            for (i, (name, _)) in runs.iter().enumerate() {
                assert!((s[i] / expect - 1.0).abs() < 0.01, "{name}: slid {} m at t = {t}, frictionless {expect} m", s[i]);
            }
            // And 1 % between the grid and the analytic plane on the same backend.
            assert!((s[1] / s[0] - 1.0).abs() < 0.01, "grid {} m vs analytic plane {} m at t = {t}", s[1], s[0]);
        }
        // Normal distance of each particle above the surface (the same plane for all runs).
        for (i, f) in frames.iter().enumerate() {
            let depth: Vec<f64> = f[k]
                .position
                .iter()
                .map(|x| (x[1] as f64 - grid.height(x[0] as f64, x[2] as f64)) * grid.normal_y(x[0] as f64, x[2] as f64))
                .collect();
            let lowest = depth.iter().copied().fold(f64::MAX, f64::min);
            let below = depth.iter().filter(|&&d| d < 0.0).count();
            let through = depth.iter().filter(|&&d| d < -0.5 * dem.params.dx).count();
            eprintln!("   {}: lowest centre {:+.3} dx from the surface, {below} below it, {through} past the first wall layer", runs[i].0, lowest / dem.params.dx);
            // Passing through the terrain means getting past its first wall layer (normal
            // depth dx/2): none may. The grid's top layer is sparser along the slope than the
            // plane's (columns dx apart horizontally are dx / cos 30 apart along it), so
            // centres dip a little below the surface line there: measured 0.15 dx at most,
            // where the analytic plane keeps them above it; bounded at 0.25 dx.
            assert_eq!(through, 0, "{}: {through} particles past the first wall layer at t = {t}", runs[i].0);
            assert!(lowest > -0.25 * dem.params.dx, "{}: a centre {:.3} dx below the surface at t = {t}", runs[i].0, -lowest / dem.params.dx);
        }
    }
}

#[test]
fn a_scene_cannot_reach_a_grid_outside_its_directory() {
    let top = tempfile::tempdir().unwrap();
    let dir = top.path().join("scenes");
    std::fs::create_dir(&dir).unwrap();
    let path = dem_scene(&dir);
    std::fs::write(top.path().join("outside.asc"), slope_asc()).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    for (file, why) in [("../outside.asc", "climbs out"), ("/etc/passwd", "absolute path"), ("missing.asc", "cannot open")] {
        std::fs::write(&path, text.replace("\"slope.asc\"", &format!("\"{file}\""))).unwrap();
        let e = scene::load(&path).unwrap_err().to_string();
        assert!(e.contains("terrain.file") && e.contains(why) && !e.contains('\n'), "{file}: {e}");
    }
    // A hole in the grid, and a domain beyond it, are refused with the reason.
    std::fs::write(&path, &text).unwrap();
    std::fs::write(dir.join("slope.asc"), slope_asc().replacen("0.297113249", "-9999", 1)).unwrap();
    let e = scene::load(&path).unwrap_err().to_string();
    assert!(e.contains("NODATA"), "{e}");
    std::fs::write(dir.join("slope.asc"), slope_asc()).unwrap();
    std::fs::write(&path, text.replace("max = [0.6, 0.4, 0.03]", "max = [0.8, 0.4, 0.03]")).unwrap();
    let e = scene::load(&path).unwrap_err().to_string();
    assert!(e.contains("beyond the terrain grid"), "{e}");
}

/// The slope as a 16-bit PNG height map (elevation [-0.05, 0.3] m: steps of 5.3 um) places
/// the same fluid and, to the quantisation, the same walls as the ESRI grid; a log of a
/// run on it gives the grid back (what `replay` and `peaks` read).
#[test]
fn a_16_bit_png_height_map_is_the_same_terrain_as_the_grid() {
    let dir = tempfile::tempdir().unwrap();
    let asc_scene = dem_scene(dir.path());
    let asc = scene::load(&asc_scene).unwrap();
    let grid = asc.scene.terrain.as_ref().unwrap().grid.clone().unwrap();
    let (lo, hi) = (-0.05, 0.3);
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, grid.ncols as u32, grid.nrows as u32);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Sixteen);
        let data: Vec<u8> = grid.heights.iter().flat_map(|h| (((h - lo) / (hi - lo) * 65535.0).round() as u16).to_be_bytes()).collect();
        enc.write_header().unwrap().write_image_data(&data).unwrap();
    }
    std::fs::write(dir.path().join("slope.png"), &png_bytes).unwrap();
    let text = std::fs::read_to_string(&asc_scene).unwrap().replace(
        "file = \"slope.asc\"",
        "file = \"slope.png\"\ncellsize = 0.01\nelevation = [-0.05, 0.3]\norigin = [2600000, 1200000]",
    );
    let png_scene = dir.path().join("png_slide.toml");
    std::fs::write(&png_scene, &text).unwrap();
    let png = scene::load(&png_scene).unwrap();
    let png_grid = png.scene.terrain.as_ref().unwrap().grid.clone().unwrap();
    assert_eq!((png_grid.ncols, png_grid.nrows, png_grid.xllcorner, png_grid.yllcorner), (grid.ncols, grid.nrows, grid.xllcorner, grid.yllcorner));
    let worst = grid.heights.iter().zip(&png_grid.heights).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst <= 0.5 * (hi - lo) / 65535.0 + 1e-12, "heights differ by {worst} m");
    let (a, b) = (scene::resolve(&asc.scene, &Overrides::default()).unwrap(), scene::resolve(&png.scene, &Overrides::default()).unwrap());
    assert_eq!(a.fluid_pos, b.fluid_pos);
    assert_eq!(a.wall_pos.len(), b.wall_pos.len());
    let shift = a.wall_pos.iter().zip(&b.wall_pos).map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f64::max)).fold(0.0, f64::max);
    assert!(shift < 1e-5, "walls moved by {shift} m");
    // An ESRI grid refuses the PNG keys; a PNG without them is refused.
    std::fs::write(&png_scene, text.replace("slope.png", "slope.asc")).unwrap();
    let e = scene::load(&png_scene).unwrap_err().to_string();
    assert!(e.contains("terrain.cellsize is for PNG height maps"), "{e}");
    std::fs::write(&png_scene, text.replace("cellsize = 0.01\n", "")).unwrap();
    let e = scene::load(&png_scene).unwrap_err().to_string();
    assert!(e.contains("needs terrain.cellsize"), "{e}");
    // The log carries the map, and reads it back as the same grid.
    std::fs::write(&png_scene, &text).unwrap();
    let res = scene::resolve(&png.scene, &Overrides { until: Some(0.002), ..Default::default() }).unwrap();
    let path = dir.path().join("png.mcap");
    let mut log = powder::record::LogWriter::create(&path, &Default::default(), "png_slide.toml", text.as_bytes(), &res.to_json()).unwrap();
    for (name, bytes) in &png.referenced {
        log.attach_referenced(name, bytes).unwrap();
    }
    let mut cpu = powder::solver::cpu::CpuSolver::new(&res);
    powder::simulate::driver::run(&mut cpu, &res, log, &powder::simulate::driver::NoProgress, &std::sync::atomic::AtomicBool::new(false)).unwrap();
    let back = powder::record::LogReader::open(&path).unwrap().terrain().unwrap().unwrap();
    assert_eq!(back.heights, png_grid.heights);
}
