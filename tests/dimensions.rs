//! 2-D scenes against their 3-D periodic slabs, and the 2-D rest lattice.
//!
//! A 2-D run models the plane a periodic slab models with many layers: on the same scene
//! at the same in-plane spacing, the two must tell the same story per metre of depth. They
//! are not the same discretisation (the slab's kernel is the 3-D one summed over its
//! layers, not the 2-D one), so they agree to the discretisation's error, not to rounding.
use crate::common;

use common::*;
use powder::model::{KernelKind, kernel::Kernel};
use powder::record::Diagnostics;
use powder::scene::resolve::Overrides;

const A: f64 = 0.05715;

/// The dam break at a/`across` as a 2-D scene and as the slab of examples/dam_break.toml
/// `layers` spacings deep (2-D: examples/dam_break_2d.toml), on the CPU reference, to
/// T = t sqrt(2g/a) = 2.
fn dam_break_pair(across: u32, layers: u32) -> (Vec<Diagnostics>, Vec<Diagnostics>, f64, f64) {
    let dx = A / across as f64;
    let depth = dx * layers as f64;
    let until = Overrides { until: Some(2.0 / (2.0 * 9.81 / A).sqrt()), ..Default::default() };
    let flat = scene_text("dam_break_2d.toml", &[("spacing = 0.00142875", &format!("spacing = {dx}"))]);
    let slab = scene_text(
        "dam_break.toml",
        &[
            ("spacing = 0.0028575", &format!("spacing = {dx}")),
            ("max = [0.28575, 0.142875, 0.02]", &format!("max = [0.28575, 0.142875, {depth}]")),
            ("max = [0.05715, 0.1143, 0.02]", &format!("max = [0.05715, 0.1143, {depth}]")),
        ],
    );
    let dir = tempfile::tempdir().unwrap();
    let (r2, r3) = (resolve(&flat, &until), resolve(&slab, &until));
    assert_eq!((r2.params.dimensions, r3.params.dimensions), (2, 3));
    assert_eq!(r3.fluid_particles, r2.fluid_particles * layers as usize, "the slab is the plane's lattice, layer by layer");
    let d2 = run_to_log(Which::Cpu, &r2, &flat, dir.path(), "plane").diagnostics().unwrap();
    let d3 = run_to_log(Which::Cpu, &r3, &slab, dir.path(), "slab").diagnostics().unwrap();
    (d2, d3, depth, dx)
}

#[test]
fn a_2d_run_agrees_with_its_periodic_slab() {
    let (d2, d3, depth, dx) = dam_break_pair(12, 8);
    assert_eq!(d2.len(), d3.len(), "both sample at the same times");
    let m2 = d2[0].total_mass;
    let m3 = d3[0].total_mass / depth;
    // Mass per metre of depth: both hold rho0 V0 per particle, V0 the inverse kernel sum on
    // the rest lattice; the square and cubic lattice sums at h/dx = 1.3 differ by 0.1 %
    // (1.0105 and 1.0095 dx^-D).
    let mass = (m2 - m3) / m3;
    eprintln!("mass per metre: 2-D {m2:.6} kg/m, slab {m3:.6} kg/m ({:+.3} %)", mass * 100.0);
    assert!(mass.abs() < 0.002, "mass per metre differs by {:.3} %", mass * 100.0);

    let (mut front, mut speed, mut energy, mut compression) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let v_scale = (2.0 * 9.81 * 2.0 * A).sqrt();
    for (a, b) in d2.iter().zip(&d3) {
        assert!((a.t - b.t).abs() < 1e-12);
        front = front.max((a.front_position - b.front_position).abs() / dx);
        speed = speed.max((a.max_speed - b.max_speed).abs() / v_scale);
        // Kinetic energy per unit mass, against the free-fall scale g (2a).
        let (ea, eb) = (a.kinetic_energy / a.total_mass, b.kinetic_energy / b.total_mass);
        energy = energy.max((ea - eb).abs() / (9.81 * 2.0 * A));
        compression = compression.max((a.density_error_max - b.density_error_max).abs());
    }
    eprintln!(
        "2-D vs slab, worst over the run: front {front:.3} dx, top speed {:.2} % of sqrt(2 g 2a), specific kinetic energy {:.3} % of g 2a, density error max {compression:.2e}",
        speed * 100.0,
        energy * 100.0
    );
    // Bounds, from the measured differences (a/12, 8 layers: front 0.16 dx, specific
    // kinetic energy 0.16 % of g 2a, top speed 5.4 %, density error 5.5e-3) with a margin of
    // two to three; see the module doc for why they are not rounding-sized. The top speed
    // and the largest compression are single particles at the splashing tip, hence wider.
    // A 2-D kernel with the 3-D normalisation, or a walk that misses cells, is off by tens
    // of percent in every one.
    assert!(front < 0.5, "fronts differ by {front:.2} dx");
    assert!(speed < 0.12, "top speeds differ by {:.2} %", speed * 100.0);
    assert!(energy < 0.005, "specific kinetic energies differ by {:.2} % of g 2a", energy * 100.0);
    assert!(compression < 0.01, "density errors differ by {compression:.2e}");
}

/// The 2-D kernels on the square rest lattice: their sum is the continuum's 1/dx^2 to the
/// lattice's sampling (1 % at h/dx = 1.3), and the particle volume 1 / that sum makes a
/// fluid at rest start exactly at rest density on both backends: an interior particle's
/// summation density is rho0.
#[test]
fn the_2d_rest_lattice_starts_at_rest_density() {
    let dx = 0.01;
    for kind in [KernelKind::WendlandC2, KernelKind::CubicSpline] {
        let s = Kernel::new(kind, 1.3 * dx, 2).lattice_sum(dx) * dx * dx;
        eprintln!("{kind:?}: 2-D lattice sum x dx^2 = {s:.5}");
        assert!((s - 1.0).abs() < 0.015, "{kind:?}: {s}");
    }
    let text = r#"
name = "rest"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.1, 0.1]
periodic = [true, true]
[gravity]
vector = [0.0, 0.0]
[[fluid]]
min = [0.0, 0.0]
max = [0.1, 0.1]
[resolution]
spacing = 0.005
[numerics]
sound_speed = 1.0
[output]
end_time = 0.01
frame_every = 0.01
"#;
    let res = resolve(text, &Overrides::default());
    assert_eq!(res.fluid_particles, 400);
    for (which, tol) in [(Which::Cpu, 1e-12), (Which::Gpu, 1e-6)] {
        let mut b = backend(which, &res);
        let a = b.advance(0.0, 1.0, 1).unwrap();
        assert!(a.failure.is_none());
        let f = b.frame(0.0, 0).unwrap();
        let worst = f.density.iter().map(|&r| (r as f64 / res.params.rho0 - 1.0).abs()).fold(0.0, f64::max);
        eprintln!("{which:?}: periodic 2-D box at rest, worst |rho/rho0 - 1| = {worst:.2e}");
        // f64: rounding only; f32: a 20-term sum in single precision.
        assert!(worst < tol, "{which:?}: density off rest by {worst:.2e}");
    }
}

/// A 3-D scene turned into its 2-D counterpart: the x-y plane of a scene periodic in z.
fn flatten(mut s: powder::scene::Scene) -> powder::scene::Scene {
    s.domain.dimensions = 2;
    s.domain.min[2] = 0.0;
    s.domain.max[2] = 0.0;
    s.domain.periodic[2] = false;
    for b in &mut s.fluid {
        (b.min[2], b.max[2]) = (0.0, 0.0);
        b.velocity.0[2] = powder::scene::velocity::Component::Value(0.0);
    }
    s
}

/// Every bundled slab (a scene periodic in z, without a 3-D terrain) has a 2-D twin that
/// resolves, passes validation and steps cleanly on both backends (the thesis formulation
/// on the CPU, where it runs), with every particle kept in the plane: the mixture's terms,
/// ambient air, tilted gravity and inclined planes included.
#[test]
fn every_slab_example_runs_in_2d() {
    let mut ran = Vec::new();
    for entry in std::fs::read_dir(repo().join("examples")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let scene = powder::scene::load(&path).unwrap().scene;
        if !scene.domain.periodic[2] || scene.terrain.is_some() {
            continue;
        }
        let flat = flatten(scene);
        let text = toml::to_string(&flat).unwrap();
        let res = resolve(&text, &Overrides { particles: Some(400), ..Default::default() });
        assert_eq!(res.params.dimensions, 2);
        // dx follows from the blocks' areas; a block cut by a plane holds fewer particles
        // than its box (the inclined slide keeps about half).
        let n = res.fluid_particles as f64;
        let lo = if flat.walls.plane.is_empty() { 300.0 } else { 150.0 };
        assert!((lo..=520.0).contains(&n), "{}: --particles 400 counts particles in the plane, got {n}", path.display());
        let kinds: &[Which] = if flat.numerics.formulation == powder::scene::Formulation::Thesis { &[Which::Cpu] } else { &[Which::Cpu, Which::Gpu] };
        for &which in kinds {
            let mut b = backend(which, &res);
            let a = b.advance(0.0, res.end_time, 20).unwrap();
            assert!(a.failure.is_none(), "{} on {which:?}: {:?}", path.display(), a.failure);
            let f = b.frame(a.elapsed, a.steps as u64).unwrap();
            assert!(f.position.iter().zip(&f.velocity).all(|(x, v)| x[2] == 0.0 && v[2] == 0.0), "{} on {which:?}: a particle left the plane", path.display());
        }
        ran.push(path.file_name().unwrap().to_string_lossy().into_owned());
    }
    ran.sort();
    eprintln!("ran in 2-D: {ran:?}");
    // dam_break, hydrostatic, inclined_slide, poiseuille, powder_cloud (the lock exchange is
    // a 2-D scene itself).
    assert!(ran.len() >= 5, "the slab examples: {ran:?}");
}

/// The slab's refusal that 2-D removes: `--particles 2000` on the dam break asks for a
/// slab thinner than two kernel supports; in 2-D it is 2000 particles in the plane.
#[test]
fn particles_count_the_plane() {
    let text = scene_text("dam_break.toml", &[]);
    let s = powder::scene::parse(&text, "dam_break.toml").unwrap();
    let err = powder::scene::resolve(&s, &Overrides { particles: Some(2000), ..Default::default() }).unwrap_err().to_string();
    assert!(err.contains("periodic axis 2"), "{err}");
    let flat = scene_text("dam_break_2d.toml", &[]);
    let res = resolve(&flat, &Overrides { particles: Some(2000), ..Default::default() });
    // One column a x 2a: sqrt(2 a^2 / 2000) spacing, so exactly 2000 when it divides, up to
    // a row or column of rounding otherwise.
    assert!((res.fluid_particles as i64 - 2000).abs() <= 64, "{} particles", res.fluid_particles);
}

/// What a 2-D scene refuses, each with one line naming the key and the fix.
#[test]
fn a_2d_scene_refuses_what_leaves_the_plane() {
    let dir = tempfile::tempdir().unwrap();
    let base = scene_text("dam_break_2d.toml", &[]);
    for (from, to, key) in [
        ("dimensions = 2", "dimensions = 4", "domain.dimensions = 4"),
        ("max = [0.05715, 0.1143]", "max = [0.05715, 0.1143, 0.01]", "fluid[0].max[2]"),
        ("vector = [0.0, -9.81]", "vector = [0.0, -9.81, 1.0]", "gravity.vector[2]"),
        ("max = [0.28575, 0.142875]", "max = [0.28575, 0.142875]\nperiodic = [false, false, true]", "domain.periodic[2]"),
        ("min = [0.0, 0.0]\nmax = [0.28575", "min = [0.0]\nmax = [0.28575", "a vector of 1 numbers"),
        ("dimensions = 2\n", "", "domain.dimensions = 2"),
    ] {
        let text = base.replacen(from, to, 1);
        assert_ne!(text, base, "{from}");
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, &text).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_powder"))
            .args(["simulate", path.to_str().unwrap(), "-o", dir.path().join("x.mcap").to_str().unwrap(), "--backend", "cpu"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{key}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{key}: one line, got {err}");
        assert!(err.contains(key), "{key}: {err}");
    }
}
