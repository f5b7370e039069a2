//! Terrain in 2-D scenes (issue 17): a height profile (CSV, or a grid sampled along a
//! path), release intervals on it, `powder peaks` along it, and the refusals that keep
//! profiles, polygons and intervals in the scenes they belong to. All on the CPU reference.
use crate::common;

use common::*;
use powder::record::ParticleFrame;
use powder::scene::{self, Resolved, resolve::Overrides};
use std::path::Path;
use std::process::{Command, Output};

const G: f64 = 9.81;

fn powder(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder")).args(args).current_dir(dir).output().expect("powder runs")
}

/// A straight profile y = 0.3 - tan(theta) x over x in [0, 0.6] m, as a CSV (two points:
/// the profile is linear between them).
fn slope_csv(theta_deg: f64) -> String {
    format!("distance,height\n0,0.3\n0.6,{:.12}\n", 0.3 - theta_deg.to_radians().tan() * 0.6)
}

/// The inclined slide (examples/inclined_slide.toml) as a 2-D scene on the profile
/// `slope.csv`: a block over x in [0.1, 0.18] filled from the slope up to y = 0.3, free-slip
/// walls with Coulomb coefficient `friction`.
fn slide(friction: f64, viscosity: f64, ramp: f64, spacing: f64, end: f64) -> String {
    format!(
        r#"name = "slide_2d"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.6, 0.4]
[gravity]
vector = [0.0, -9.81]
ramp_time = {ramp}
[material]
density = 1000.0
viscosity = {viscosity:e}
[walls]
slip = "free-slip"
friction = {friction}
[terrain]
file = "slope.csv"
[[fluid]]
min = [0.1, 0.15]
max = [0.18, 0.3]
[resolution]
spacing = {spacing}
[numerics]
artificial_viscosity = 0.02
[output]
end_time = {end}
frame_every = 0.01
"#
    )
}

/// Writes `files` (name, text) and the scene into `dir`, loads and resolves it.
fn load(dir: &Path, scene_text: &str, files: &[(&str, &str)]) -> powder::Result<(scene::SceneFile, Resolved)> {
    for (name, text) in files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let path = dir.join("s.toml");
    std::fs::write(&path, scene_text).unwrap();
    let file = scene::load(&path)?;
    let res = scene::resolve(&file.scene, &Overrides::default())?;
    Ok((file, res))
}

/// Mean position along the slope's down direction (cos theta, -sin theta).
fn along(f: &ParticleFrame, theta: f64) -> f64 {
    f.position.iter().map(|x| x[0] as f64 * theta.cos() - x[1] as f64 * theta.sin()).sum::<f64>() / f.len() as f64
}

/// Mean velocity along the slope.
fn speed_along(f: &ParticleFrame, theta: f64) -> f64 {
    f.velocity.iter().map(|v| v[0] as f64 * theta.cos() - v[1] as f64 * theta.sin()).sum::<f64>() / f.len() as f64
}

/// The lowest normal distance above the profile of any particle centre [m].
fn lowest(f: &ParticleFrame, profile: &powder::scene::terrain::Profile) -> f64 {
    f.position.iter().map(|x| (x[1] as f64 - profile.height(x[0] as f64)) * profile.normal_y(x[0] as f64)).fold(f64::MAX, f64::min)
}

/// (a) On a frictionless straight profile with free-slip walls the only force along the
/// slope is gravity's, so whatever the block does inside (it collapses and spreads), its
/// centre of mass slides at g sin(theta) from rest, gravity on at once:
/// s(t) = s0 + g sin(theta) t^2 / 2.
#[test]
fn a_block_slides_down_a_frictionless_profile_at_g_sin_theta() {
    let theta = 30f64.to_radians();
    let dir = tempfile::tempdir().unwrap();
    let text = slide(0.0, 1.0e-6, 0.0, 0.0025, 0.1);
    let (file, res) = load(dir.path(), &text, &[("slope.csv", &slope_csv(30.0))]).unwrap();
    let profile = file.scene.terrain.as_ref().unwrap().profile.clone().unwrap();
    let plan = scene::resolve::plan(&file.scene, &Overrides::default()).unwrap();
    eprintln!("{} fluid and {} wall particles (planned at most {} and {})", res.fluid_particles, res.wall_particles, plan.fluid, plan.wall);
    assert!(plan.fluid >= res.fluid_particles as u64 && plan.wall >= res.wall_particles as u64);
    assert!(res.fluid_pos.iter().chain(&res.wall_pos).all(|x| x[2] == 0.0), "a 2-D scene's particles sit at z = 0");
    let frames = run_to_log(Which::Cpu, &res, &text, dir.path(), "slide").frames().unwrap();
    let s0 = along(&frames[0], theta);
    let dx = res.params.dx;
    let mut worst: f64 = 0.0;
    for f in &frames {
        let (s, expect) = (along(f, theta) - s0, 0.5 * G * theta.sin() * f.t * f.t);
        let low = lowest(f, &profile);
        eprintln!("t = {:.3}: slid {s:.6} m, frictionless {expect:.6} m ({:+.3} %), lowest centre {:+.3} dx from the profile", f.t, (s / expect - 1.0) * 100.0, low / dx);
        // The tolerance: 1 % of the distance slid, as for the 3-D slide on a plane and on a
        // grid (tests/walls.rs, tests/terrain.rs). Before t = 0.04 s the distance is below
        // 4 mm (1.6 dx) and the start-up compression wave of a block released at rest
        // density under full gravity, which moves the centre of mass by a fixed fraction
        // of a spacing, is not small against it; from 0.04 s on the slope's force alone
        // shows. No particle may get past the first wall layer (normal depth dx/2).
        if f.t >= 0.04 {
            worst = worst.max((s / expect - 1.0).abs());
            assert!((s / expect - 1.0).abs() < 0.01, "slid {s} m at t = {}, frictionless {expect} m", f.t);
        }
        assert!(low > -0.5 * dx, "a centre {:.3} dx below the profile at t = {}", -low / dx, f.t);
    }
    eprintln!("worst deviation from g sin(theta) t^2/2 over t >= 0.04 s: {:.3} %", worst * 100.0);
}

/// Least-squares slope of (t, v) samples.
fn fit(s: &[(f64, f64)]) -> f64 {
    let n = s.len() as f64;
    let (tm, vm) = (s.iter().map(|p| p.0).sum::<f64>() / n, s.iter().map(|p| p.1).sum::<f64>() / n);
    s.iter().map(|p| (p.0 - tm) * (p.1 - vm)).sum::<f64>() / s.iter().map(|p| (p.0 - tm).powi(2)).sum::<f64>()
}

/// (b) With a Coulomb bed mu = tan(delta) < tan(theta) every bed particle that slides
/// downslope feels mu times its load against it, and the loads add up to the weight's
/// normal part, so the centre of mass accelerates at g (sin(theta) - mu cos(theta))
/// whatever the shear inside, as long as the whole bed slides downslope. A slab released
/// on the slope (an interval, 3 cm thick) does, once the viscosity has coupled its bed
/// layer to the rest (within H^2/nu = 0.045 s; tests/basal_friction.rs) and it has settled
/// onto the profile: its lattice columns leave it up to a spacing above the wall, which it
/// falls through unloaded, so over the first 0.03 s it slides as if frictionless, then
/// lands (bed particles stick for a moment). Gravity is ramped over 0.02 s so the load
/// follows the weight without ringing. (The block of test (a) does not: it collapses,
/// and its rear spreads upslope, where friction pushes it downslope; measured +26 %.)
#[test]
fn a_slab_on_a_rough_profile_slides_at_g_sin_minus_mu_cos() {
    let theta = 30f64.to_radians();
    let mu = 0.3;
    let dir = tempfile::tempdir().unwrap();
    let text = slide(mu, 0.02, 0.02, 0.0025, 0.2).replace("[[fluid]]\nmin = [0.1, 0.15]\nmax = [0.18, 0.3]", "[[release]]\ninterval = [0.1, 0.3]\nthickness = 0.03");
    let (file, res) = load(dir.path(), &text, &[("slope.csv", &slope_csv(30.0))]).unwrap();
    let profile = file.scene.terrain.as_ref().unwrap().profile.clone().unwrap();
    let frames = run_to_log(Which::Cpu, &res, &text, dir.path(), "rough").frames().unwrap();
    let coulomb = G * (theta.sin() - mu * theta.cos());
    let dx = res.params.dx;
    let mut samples = Vec::new();
    for f in &frames {
        let v = speed_along(f, theta);
        let bed: Vec<f64> = (0..f.len())
            .filter(|&i| (f.position[i][1] as f64 - profile.height(f.position[i][0] as f64)) * profile.normal_y(f.position[i][0] as f64) < dx)
            .map(|i| f.velocity[i][0] as f64 * theta.cos() - f.velocity[i][1] as f64 * theta.sin())
            .collect();
        let stuck = bed.iter().filter(|v| v.abs() < 1e-3).count();
        eprintln!("t = {:.3}: centre of mass at {v:.5} m/s along the slope, bed layer {:.5} m/s ({stuck} of {} under 1 mm/s)", f.t, bed.iter().sum::<f64>() / bed.len() as f64, bed.len());
        if f.t >= 0.06 - 1e-9 {
            samples.push((f.t, v));
        }
    }
    let a = fit(&samples);
    eprintln!("{} particles: acceleration {a:.4} m/s^2 over t >= 0.06 s, Coulomb g (sin - mu cos) = {coulomb:.4} ({:+.2} %), frictionless {:.4}", res.fluid_particles, (a / coulomb - 1.0) * 100.0, G * theta.sin());
    // 1.5 %, as for the 3-D layer (tests/basal_friction.rs): the load is the walls'
    // pressure force, which carries the weight to within the summation-density error and a
    // residual acoustic oscillation that the fit over 0.14 s averages. Frictionless would
    // be 4.905, +108 %.
    assert!((a / coulomb - 1.0).abs() < 0.015, "accelerates at {a} m/s^2, Coulomb {coulomb}");
}

/// A 2-D scene over a profile whose release is `release` (TOML lines).
fn release_scene(release: &str) -> String {
    format!(
        r#"[domain]
dimensions = 2
min = [0.0, -0.4]
max = [0.6, 0.4]
[terrain]
file = "p.csv"
{release}
[resolution]
spacing = 0.005
[output]
end_time = 0.01
frame_every = 0.01
"#
    )
}

/// (c) An interval release holds the lattice points over [x0, x1) from dx/2 to
/// thickness + dx/2 normal distance above the profile: length along the slope x thickness
/// / dx^2 particles, exactly on flat ground, to the lattice's rounding on a slope.
#[test]
fn an_interval_release_holds_its_slope_length_times_its_thickness() {
    let dir = tempfile::tempdir().unwrap();
    let release = "[[release]]\ninterval = [0.2, 0.4]\nthickness = 0.05\n";
    let (_, flat) = load(dir.path(), &release_scene(release), &[("p.csv", "0,0\n0.6,0\n")]).unwrap();
    assert_eq!(flat.fluid_particles, 40 * 10, "0.2 m x 0.05 m at dx = 0.005 m");
    let (file, res) = load(dir.path(), &release_scene(release), &[("p.csv", &slope_csv(30.0))]).unwrap();
    let profile = file.scene.terrain.as_ref().unwrap().profile.clone().unwrap();
    let dx = res.params.dx;
    let cos = 30f64.to_radians().cos();
    let expect = 0.2 / cos * 0.05 / (dx * dx);
    let got = res.fluid_particles as f64;
    eprintln!("{got} particles, length on the slope x thickness / dx^2 = {expect:.2} ({:+.2} %)", (got / expect - 1.0) * 100.0);
    // A column holds 0.05 / (dx cos 30) = 11.55 points on average, 11 or 12 of them: within
    // half a point per column of the 40 (as the 3-D release on a slope, tests/release.rs).
    assert!((got - expect).abs() <= 40.0 * 0.5, "{got} particles, expected {expect}");
    for x in &res.fluid_pos {
        let s = (x[1] - profile.height(x[0])) * profile.normal_y(x[0]);
        assert!((0.2..0.4).contains(&x[0]) && x[2] == 0.0, "{x:?} outside the interval");
        assert!(s >= 0.5 * dx - 1e-9 && s < 0.05 + 0.5 * dx, "{x:?} at normal distance {s}");
    }
    // The profile's file is attached to the log, its hash is in the resolved scene.
    assert!(file.referenced.iter().any(|(n, _)| n == "p.csv"));
    assert_eq!(file.scene.terrain.as_ref().unwrap().sha256.as_deref(), Some(profile.sha256.as_str()));
    assert!(res.to_json().contains(&profile.sha256));
    // `resolution.particles` counts the interval's area along the slope: asking for the
    // count at 5 mm gives back 5 mm.
    let by_count = release_scene(release).replace("spacing = 0.005", &format!("particles = {}", expect.round()));
    let (_, counted) = load(dir.path(), &by_count, &[]).unwrap();
    assert!((counted.params.dx / 0.005 - 1.0).abs() < 1e-3, "dx = {}", counted.params.dx);
    // The plan bounds what is placed.
    let plan = scene::resolve::plan(&file.scene, &Overrides::default()).unwrap();
    assert!(plan.fluid >= res.fluid_particles as u64 && plan.wall >= res.wall_particles as u64, "{plan:?}");
}

/// The same slope as a DEM (x east, uniform in z) sampled along a path eastwards is the
/// same profile: the same particles as the CSV.
#[test]
fn a_grid_sampled_along_a_path_is_the_same_terrain_as_the_csv() {
    let dir = tempfile::tempdir().unwrap();
    let (cs, ncols, nrows) = (0.01, 60, 3);
    let mut asc = format!("ncols {ncols}\nnrows {nrows}\nxllcorner 2600000\nyllcorner 1200000\ncellsize {cs}\n");
    for _ in 0..nrows {
        let row: Vec<String> = (0..ncols).map(|c| format!("{:.12}", 0.3 - 30f64.to_radians().tan() * (c as f64 + 0.5) * cs)).collect();
        asc += &(row.join(" ") + "\n");
    }
    let release = "[[release]]\ninterval = [0.2, 0.4]\nthickness = 0.05\n";
    let (_, csv) = load(dir.path(), &release_scene(release), &[("p.csv", &slope_csv(30.0))]).unwrap();
    let on_grid = release_scene(release).replace("file = \"p.csv\"", "file = \"g.asc\"\npath = [[0.0, 0.015], [0.6, 0.015]]");
    let (file, grid) = load(dir.path(), &on_grid, &[("g.asc", &asc)]).unwrap();
    assert!(file.scene.terrain.as_ref().unwrap().grid.is_none(), "a 2-D scene's terrain is its profile");
    assert_eq!(grid.fluid_particles, csv.fluid_particles);
    assert_eq!(grid.wall_particles, csv.wall_particles);
    let shift = grid.fluid_pos.iter().chain(&grid.wall_pos).zip(csv.fluid_pos.iter().chain(&csv.wall_pos)).map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f64::max)).fold(0.0, f64::max);
    assert!(shift < 1e-9, "particles moved by {shift} m");
    // A path off the grid is refused.
    let off = on_grid.replace("[0.6, 0.015]", "[0.7, 0.015]");
    let e = load(dir.path(), &off, &[]).unwrap_err().to_string();
    assert!(e.contains("terrain.path[1]") && e.contains("off the grid") && !e.contains('\n'), "{e}");
}

/// (d) What belongs to the other kind of scene is refused by `powder simulate` with one
/// line naming the scene, the key and the fix, and exit status 2.
#[test]
fn profiles_polygons_and_intervals_are_refused_in_the_wrong_scene() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("p.csv"), slope_csv(30.0)).unwrap();
    std::fs::write(d.join("g.asc"), "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n0 0\n0 0\n").unwrap();
    let interval = "[[release]]\ninterval = [0.2, 0.4]\nthickness = 0.05\n";
    let polygon = "[[release]]\npolygon = [[0.2, 0.0], [0.4, 0.0], [0.4, 0.01]]\nthickness = 0.05\n";
    let three_d = |release: &str| {
        release_scene(release).replace("dimensions = 2\nmin = [0.0, -0.4]\nmax = [0.6, 0.4]", "min = [0.0, -0.4, 0.0]\nmax = [0.6, 0.4, 0.03]")
    };
    for (name, text, csv, why) in [
        ("profile_3d", three_d(polygon), None, "terrain.file = \"p.csv\": a height profile (.csv) is for a 2-D scene"),
        ("polygon_2d", release_scene(polygon), None, "release[0].polygon: a 2-D scene's release is an interval"),
        ("interval_3d", three_d(interval).replace("p.csv", "g.asc"), None, "release[0].interval: an interval is a 2-D scene's release"),
        ("grid_2d", release_scene(interval).replace("p.csv", "g.asc"), None, "a 2-D scene's terrain is a profile"),
        ("backwards", release_scene(interval), Some("distance,height\n0,0\n0.3,0\n0.3,1\n0.6,0\n"), "line 4: distance 0.3 does not increase"),
        ("not_a_number", release_scene(interval), Some("0,0\n0.6,zero\n"), "line 2: `zero` is not a finite number"),
        ("too_short", release_scene(interval).replace("max = [0.6, 0.4]", "max = [0.7, 0.4]"), None, "beyond the terrain profile"),
    ] {
        let scene = format!("{name}.toml");
        let text = match csv {
            Some(c) => {
                std::fs::write(d.join(format!("{name}.csv")), c).unwrap();
                text.replace("p.csv", &format!("{name}.csv"))
            }
            None => text,
        };
        std::fs::write(d.join(&scene), &text).unwrap();
        let o = powder(d, &["simulate", &scene, "-o", &format!("{name}.mcap"), "--backend", "cpu", "-q"]);
        let err = String::from_utf8_lossy(&o.stderr);
        eprintln!("{name}: {}", err.trim_end());
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: one line expected: {err}");
        assert!(err.contains(why) && err.contains(&scene) && !err.contains("panicked"), "{name}: `{why}` not in: {err}");
    }
}

/// (e) `powder peaks` on a 2-D run: a 4 cm layer moving at 0.5 m/s over a flat profile,
/// periodic in x, free-slip (the 2-D form of tests/data/moving_layer.toml), translates as a
/// whole, so every bin along the profile sees thickness 0.04 m, velocity 0.5 m/s and
/// pressure rho v^2 = 250 Pa, and the runout (every bin over 100 Pa) is the last bin.
/// Tolerances as in tests/peaks.rs: 2 %, 2 %, 5 % (the start-up acoustic wave of a fluid
/// released at rest density under gravity compresses it by about 1 % and rings at that level).
#[test]
fn peaks_of_a_2d_run_are_written_along_the_profile_with_the_runout() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("flat.csv"), "distance,height\n0,0\n0.1,0\n").unwrap();
    let scene = r#"name = "moving_layer_2d"
[domain]
dimensions = 2
min = [0.0, -0.02]
max = [0.1, 0.1]
periodic = [true, false]
[material]
density = 1000.0
viscosity = 1.0e-6
[walls]
slip = "free-slip"
[terrain]
file = "flat.csv"
[[release]]
interval = [0.0, 0.1]
thickness = 0.04
velocity = [0.5, 0.0]
[resolution]
spacing = 0.005
[output]
end_time = 0.02
frame_every = 0.005
"#;
    std::fs::write(d.join("layer.toml"), scene).unwrap();
    let o = powder(d, &["simulate", "layer.toml", "-o", "layer.mcap", "--backend", "cpu", "-q"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = powder(d, &["peaks", "layer.mcap", "--threshold", "100"]);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    eprintln!("{out}");
    let csv = std::fs::read_to_string(d.join("layer_core_peaks.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("x,height,pft,pfv,ppr"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 20, "one row per bin of dx = 5 mm over 0.1 m");
    let mut worst = [0.0f64; 3];
    for (j, r) in rows.iter().enumerate() {
        assert!((r[0] - (j as f64 + 0.5) * 0.005).abs() < 1e-9 && r[1] == 0.0, "row {j}: {r:?}");
        for (k, (want, tol)) in [(0.04, 0.02), (0.5, 0.02), (250.0, 0.05)].into_iter().enumerate() {
            let dev = (r[2 + k] / want - 1.0).abs();
            worst[k] = worst[k].max(dev);
            assert!(dev < tol, "bin {j} column {}: {}, expected {want}", ["pft", "pfv", "ppr"][k], r[2 + k]);
        }
    }
    eprintln!("worst bins: pft {:.2} %, pfv {:.2} %, ppr {:.2} %", worst[0] * 100.0, worst[1] * 100.0, worst[2] * 100.0);
    assert!(d.join("layer_core_peaks.png").exists());
    assert!(out.contains("core runout (peak pressure >= 100 Pa): x = 0.0975 m") && out.contains("s = 0.0975 m along the profile from x = 0.0000 m"), "{out}");
    // Above every bin's pressure: no runout. --path belongs to 3-D runs; maps are not
    // overwritten without --force.
    let o = powder(d, &["peaks", "layer.mcap", "--force", "--threshold", "1000"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("reaches 1000 Pa nowhere along the profile"));
    for (args, why) in [(&["--path", "0,0;1,0", "--force"][..], "--path: a 2-D run's path is its terrain profile"), (&[][..], "--force")] {
        let o = powder(d, &[&["peaks", "layer.mcap"][..], args].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(why) && err.trim_end().lines().count() == 1, "{err}");
    }
}

/// The bundled example loads, places its release on the parabola, and runs on the CPU
/// reference; peaks along its profile find a runout on the flat.
#[test]
fn the_bundled_2d_slope_runs_and_has_a_runout() {
    let file = scene::load(&repo().join("examples/slope_2d.toml")).unwrap();
    let res = scene::resolve(&file.scene, &Overrides::default()).unwrap();
    let profile = file.scene.terrain.as_ref().unwrap().profile.clone().unwrap();
    let length = profile.length(0.05, 0.25);
    let expect = length * 0.05 / (res.params.dx * res.params.dx);
    eprintln!("{} fluid particles, length x thickness / dx^2 = {expect:.1}; {} wall particles", res.fluid_particles, res.wall_particles);
    assert!((res.fluid_particles as f64 / expect - 1.0).abs() < 0.05);
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("slope.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(["simulate", "examples/slope_2d.toml", "--backend", "cpu", "--until", "0.5", "-q", "-o"])
        .arg(&log)
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = powder(dir.path(), &["peaks", "slope.mcap", "--threshold", "10"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    eprintln!("{out}");
    assert!(out.contains("core runout (peak pressure >= 10 Pa): x = "), "{out}");
}
