//! The named studies of `powder bench`: which scenes, at which resolutions, with which
//! solver options, on which backends, scored against what.
//!
//! Each study has a resolution series of its base options (for the convergence order) on
//! every backend asked for, and one run per option variant at the middle resolution (for
//! the speed/accuracy trade of that option). Periodic slab depths are set to a whole number
//! of spacings deep enough for the kernel support at every resolution and smoothing ratio,
//! so the resolution is the only thing a series changes.

use crate::scene::{Formulation, KernelKind, Scene};
use crate::solver::BackendKind;

/// How big a study runs.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Size {
    /// Seconds: two coarse resolutions, short runs (CI).
    Smoke,
    /// Minutes on a laptop: three resolutions.
    Small,
    /// Four resolutions, full run times.
    Full,
}

/// What a run is scored against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Metric {
    /// Largest relative error of the front vs Martin & Moyce (1952); column width a [m].
    DamBreakFront { a: f64 },
    /// Worst layer pressure deviation from rho g (H - y), relative to rho g H.
    Hydrostatic,
    /// RMS phi deviation from the erf solution.
    Diffusion { kappa: f64, period: f64 },
    /// Relative deviation of the lock exchange's front Froude number from Benjamin's 1/2;
    /// tank depth H [m] and reduced gravity g' [m/s^2].
    GravityCurrentFroude { depth: f64, reduced_gravity: f64 },
    /// Largest relative deviation of the Taylor-Green vortex's largest speed from its exact
    /// decay; peak speed U [m/s], viscosity nu [m^2/s], period L [m].
    TaylorGreenSpeed { speed: f64, viscosity: f64, length: f64 },
}

impl Metric {
    pub fn name(&self) -> &'static str {
        match self {
            Metric::DamBreakFront { .. } => "front error vs Martin & Moyce (max rel.)",
            Metric::Hydrostatic => "pressure error vs rho g (H - y) (max, of rho g H)",
            Metric::Diffusion { .. } => "phi error vs erf (rms)",
            Metric::GravityCurrentFroude { .. } => "front Froude number vs Benjamin's 1/2 (rel.)",
            Metric::TaylorGreenSpeed { .. } => "largest speed vs U exp(-8 pi^2 nu t / L^2) (max rel.)",
        }
    }
}

/// One run of a study.
#[derive(Clone, Debug)]
pub struct Case {
    pub study: &'static str,
    /// Short name of the variant: `base` or the option changed.
    pub variant: String,
    pub scene: Scene,
    pub backend: BackendKind,
    /// Resolution as particles across the reference length (a column width, a depth).
    pub across: u32,
    /// Part of the resolution series (else an option variant).
    pub series: bool,
    pub until: f64,
    pub metric: Metric,
}

impl Case {
    pub fn label(&self) -> String {
        format!("{}-{}-{}-n{}", self.study, self.variant, self.backend.name(), self.across)
    }
}

/// Study names, for `--list` and error messages.
pub const STUDIES: [(&str, &str); 7] = [
    ("validation", "all of the below"),
    ("dam-break", "Martin & Moyce dam break: resolution, kernel, smoothing ratio, CFL, viscosity, formulation, sound speed, backend"),
    ("dimensions", "the dam break in 2-D against its 3-D periodic slab (8 layers) at equal in-plane resolution: speed and error"),
    ("hydrostatic", "tank at rest: resolution, CFL, the summed density with artificial viscosity against the carried one, backend"),
    ("diffusion", "Fick mixing of a phi step vs erf: resolution, mixture terms, backend"),
    ("gravity-current", "2-D lock exchange vs Benjamin's Fr = 1/2: resolution, reference pressure, the conservative pressure force, dissipation, backend"),
    ("taylor-green", "Taylor-Green vortex (Re 100) vs its exact decay: resolution, kernel and smoothing ratio, shifting, the summed against the carried density, backend"),
];

const DAM_BREAK: &str = include_str!("../../examples/dam_break.toml");
const DAM_BREAK_2D: &str = include_str!("../../examples/dam_break_2d.toml");
const HYDROSTATIC: &str = include_str!("../../examples/hydrostatic.toml");
const LOCK_EXCHANGE: &str = include_str!("../../examples/lock_exchange.toml");
const TAYLOR_GREEN: &str = include_str!("../../examples/taylor_green.toml");

fn parse(text: &str, name: &str) -> Scene {
    crate::scene::parse(text, name).expect("bundled scenes parse (tests/cli.rs runs them)")
}

/// `base` at particle spacing `dx` (the spacing given, any particle count dropped).
fn at_spacing(base: &Scene, dx: f64) -> Scene {
    let mut s = base.clone();
    s.resolution.spacing = Some(dx);
    s.resolution.particles = None;
    s
}

/// Makes a periodic z axis `layers` spacings deep (domain and fluid blocks alike).
fn slab(scene: &mut Scene, dx: f64, layers: u32) {
    let depth = dx * layers as f64;
    scene.domain.max[2] = scene.domain.min[2] + depth;
    for f in &mut scene.fluid {
        f.min[2] = scene.domain.min[2];
        f.max[2] = scene.domain.max[2];
    }
}

fn resolutions(size: Size, smoke: &[u32], small: &[u32], full: &[u32]) -> Vec<u32> {
    match size {
        Size::Smoke => smoke.to_vec(),
        Size::Small => small.to_vec(),
        Size::Full => full.to_vec(),
    }
}

/// An option variant: name and the change it makes.
type Variant = (&'static str, fn(&mut Scene), Option<BackendKind>);

/// Series on each backend, then variants at the middle resolution. A variant with a
/// backend of its own (the thesis formulation runs on the CPU only) runs only there.
fn cases(
    study: &'static str,
    backends: &[BackendKind],
    series: &[u32],
    make: &dyn Fn(u32) -> Scene,
    variants: &[Variant],
    until: f64,
    metric: &dyn Fn(&Scene) -> Metric,
) -> Vec<Case> {
    let mut out = Vec::new();
    for &b in backends {
        for &n in series {
            let s = make(n);
            out.push(Case { study, variant: "base".into(), metric: metric(&s), scene: s, backend: b, across: n, series: true, until });
        }
    }
    let mid = series[series.len() / 2];
    for (name, change, only) in variants {
        for &b in backends {
            if only.is_some_and(|o| o != b) {
                continue;
            }
            let mut s = make(mid);
            change(&mut s);
            out.push(Case { study, variant: name.to_string(), metric: metric(&s), scene: s, backend: b, across: mid, series: false, until });
        }
        if let Some(o) = only
            && !backends.contains(o)
        {
            // Runs on its own backend even when the study was asked for the other one.
            let mut s = make(mid);
            change(&mut s);
            out.push(Case { study, variant: name.to_string(), metric: metric(&s), scene: s, backend: *o, across: mid, series: false, until });
        }
    }
    out
}

fn dam_break(size: Size, backends: &[BackendKind]) -> Vec<Case> {
    use crate::model::Dissipation;
    let base = parse(DAM_BREAK, "examples/dam_break.toml");
    let a = base.fluid[0].max[0] - base.fluid[0].min[0];
    let make = move |n: u32| {
        let dx = a / n as f64;
        let mut s = at_spacing(&base, dx);
        // 8 layers: the support 2h at smoothing ratio 1.6 spans 6.4 of them.
        slab(&mut s, dx, 8);
        s
    };
    let variants: Vec<Variant> = vec![
        ("cubic-spline", |s| s.numerics.kernel = KernelKind::CubicSpline, None),
        ("h-1.6dx", |s| s.numerics.smoothing_ratio = 1.6, None),
        ("cfl-0.125", |s| s.numerics.cfl = 0.125, None),
        // The example's former dissipation: Monaghan's artificial viscosity, alpha 0.02,
        // where the base has the Riemann dissipation.
        (
            "artificial-viscosity",
            |s| {
                s.numerics.dissipation = Some(Dissipation::ArtificialViscosity);
                s.numerics.artificial_viscosity = 0.02;
            },
            None,
        ),
        ("thesis", |s| s.numerics.formulation = Formulation::Thesis, Some(BackendKind::Cpu)),
        // The divergence-free solve: incompressible, a step from the flow speed; it has no
        // dissipation to scale with a sound speed. Run on the CPU reference, as the study
        // has it (the GPU mirror, src/solver/gpu/dfsph.rs, is tested in tests/dfsph.rs).
        (
            "dfsph",
            |s| {
                s.numerics.formulation = Formulation::Dfsph;
                s.numerics.dissipation = Some(Dissipation::None);
                s.numerics.artificial_viscosity = 0.0;
            },
            Some(BackendKind::Cpu),
        ),
        // The sound speed's trade: half and twice the default c0 = 10 sqrt(2 g H), so
        // (U/c0)^2, the density variation it aims at, is 4 % and 0.25 % against 1 %.
        ("c0-5U", |s| s.numerics.sound_speed_factor = 5.0, None),
        ("c0-20U", |s| s.numerics.sound_speed_factor = 20.0, None),
    ];
    // T = t sqrt(2 g / a): 1.2 (smoke), 2 (small), 3 (full).
    let t_of = |big_t: f64| big_t / (2.0 * 9.81 / a).sqrt();
    let (series, until) = match size {
        Size::Smoke => (resolutions(size, &[8, 10], &[], &[]), t_of(1.2)),
        Size::Small => (resolutions(size, &[], &[10, 14, 20], &[]), t_of(2.0)),
        Size::Full => (resolutions(size, &[], &[], &[10, 14, 20, 28]), t_of(3.0)),
    };
    cases("dam-break", backends, &series, &make, &variants, until, &|_| Metric::DamBreakFront { a })
}

/// The slab's depth in spacings in the `dimensions` study: the dam-break study's 8 layers
/// (a support 2h at h/dx = 1.6 spans 6.4 of them; the bundled slab, 7 at a/20).
pub const SLAB_LAYERS: u32 = 8;

/// The dam break in 2-D (examples/dam_break_2d.toml, variant `2d`, the series) and as the
/// periodic slab of examples/dam_break.toml [`SLAB_LAYERS`] deep (variant `slab`), at the
/// same particles across the column, to T = 1.2 (smoke), 2 (small), 3 (full). What the
/// table compares per resolution: wall time to T, particle-steps/s and the front's error.
fn dimensions(size: Size, backends: &[BackendKind]) -> Vec<Case> {
    let flat = parse(DAM_BREAK_2D, "examples/dam_break_2d.toml");
    let slab_base = parse(DAM_BREAK, "examples/dam_break.toml");
    let a = flat.fluid[0].max[0] - flat.fluid[0].min[0];
    let at = |base: &Scene, n: u32| at_spacing(base, a / n as f64);
    let t_of = |big_t: f64| big_t / (2.0 * 9.81 / a).sqrt();
    let (series, until) = match size {
        Size::Smoke => (vec![8], t_of(1.2)),
        Size::Small => (vec![10, 20], t_of(2.0)),
        Size::Full => (vec![10, 20, 40], t_of(3.0)),
    };
    let mut out = Vec::new();
    for &b in backends {
        for &n in &series {
            let metric = Metric::DamBreakFront { a };
            out.push(Case { study: "dimensions", variant: "2d".into(), scene: at(&flat, n), backend: b, across: n, series: true, until, metric });
            let mut s = at(&slab_base, n);
            slab(&mut s, a / n as f64, SLAB_LAYERS);
            out.push(Case { study: "dimensions", variant: "slab".into(), scene: s, backend: b, across: n, series: false, until, metric });
        }
    }
    out
}

fn hydrostatic(size: Size, backends: &[BackendKind]) -> Vec<Case> {
    let base = parse(HYDROSTATIC, "examples/hydrostatic.toml");
    let depth = base.fluid[0].max[1] - base.fluid[0].min[1];
    let end_time = base.output.end_time;
    let make = move |n: u32| {
        let dx = depth / n as f64;
        let mut s = at_spacing(&base, dx);
        slab(&mut s, dx, 6);
        s
    };
    let variants: Vec<Variant> = vec![
        ("cfl-0.125", |s| s.numerics.cfl = 0.125, None),
        // The example's former scheme: the summed density, with Monaghan's artificial
        // viscosity (alpha 0.1) to damp the ramp's sound, where the base carries the
        // density and has none (tests/continuity.rs).
        ("summation-av", |s| {
            s.numerics.density = crate::model::Density::Summation;
            s.numerics.artificial_viscosity = 0.1;
        }, None),
    ];
    let series = resolutions(size, &[8, 12], &[10, 14, 20], &[10, 14, 20, 28]);
    // The gravity ramp is 0.1 s; the score averages the last 40 %.
    let until = if size == Size::Smoke { 0.2 } else { end_time };
    cases("hydrostatic", backends, &series, &make, &variants, until, &|_| Metric::Hydrostatic)
}

/// The Fick-diffusion box (also tests/mixture.rs's, at n = 20): periodic, 0.4 m long, snow
/// (phi = 1) in the first half with `n` particles across it, ambient air in the second, 6
/// spacings deep and wide, no gravity, no flow, diffusivity `kappa`, one frame at `end`.
pub fn diffusion_text(n: u32, kappa: f64, end: f64) -> String {
    let length = 0.4;
    let dx = 0.5 * length / n as f64;
    let side = 6.0 * dx;
    format!(
        r#"
name = "Fick diffusion of a phi step"
[domain]
min = [0.0, 0.0, 0.0]
max = [{length}, {side}, {side}]
periodic = [true, true, true]
[gravity]
vector = [0.0, 0.0, 0.0]
[mixture]
snow_density = 2.0
snow_viscosity = 1e-4
air_density = 1.0
air_viscosity = 1e-4
diffusivity = {kappa}
coupling = false
log_laplacian = false
ambient_air = true
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [{half}, {side}, {side}]
phi = 1.0
[resolution]
spacing = {dx}
[numerics]
sound_speed = 1.0
[output]
end_time = {end}
frame_every = {end}
"#,
        half = 0.5 * length
    )
}

fn diffusion_scene(n: u32, kappa: f64, end: f64) -> Scene {
    parse(&diffusion_text(n, kappa, end), "bench diffusion scene")
}

fn diffusion(size: Size, backends: &[BackendKind]) -> Vec<Case> {
    let (kappa, end) = (4e-4, 1.0);
    let make = move |n: u32| diffusion_scene(n, kappa, end);
    let variants: Vec<Variant> = vec![(
        "all-terms",
        |s| {
            if let Some(m) = s.mixture.as_mut() {
                m.coupling = true;
                m.log_laplacian = true;
            }
        },
        None,
    )];
    // Particles across the snow half: 10 (dx = 2 cm), 20, 40.
    let series = resolutions(size, &[10, 14], &[10, 20, 40], &[10, 20, 40, 60]);
    cases("diffusion", backends, &series, &make, &variants, end, &|_| Metric::Diffusion { kappa, period: 0.4 })
}

/// The 2-D lock exchange (examples/lock_exchange.toml) at H/n, run to T = t sqrt(g'/H) =
/// 1.5 (smoke) or 2.6: the front's Froude number against Benjamin's 1/2, and what each of
/// the scene's numerics is worth at the middle resolution.
fn gravity_current(size: Size, backends: &[BackendKind]) -> Vec<Case> {
    use crate::model::{Dissipation, PressureForce, ReferencePressure};
    let base = parse(LOCK_EXCHANGE, "examples/lock_exchange.toml");
    let depth = base.domain.max[1] - base.domain.min[1];
    let m = base.mixture.as_ref().expect("the lock exchange is a mixture");
    let reduced_gravity = 9.81 * (m.snow_density - m.air_density) / m.snow_density;
    let make = move |n: u32| at_spacing(&base, depth / n as f64);
    let variants: Vec<Variant> = vec![
        ("no-reference", |s| s.numerics.reference_pressure = ReferencePressure::None, None),
        ("conservative", |s| s.numerics.pressure_force = PressureForce::Conservative, None),
        (
            "artificial-viscosity",
            |s| {
                s.numerics.dissipation = Some(Dissipation::ArtificialViscosity);
                s.numerics.artificial_viscosity = 0.02;
            },
            None,
        ),
    ];
    let t_of = |big_t: f64| big_t * (depth / reduced_gravity).sqrt();
    let (series, until) = match size {
        Size::Smoke => (vec![8, 10], t_of(1.5)),
        Size::Small => (vec![10, 20], t_of(2.6)),
        Size::Full => (vec![10, 20, 40], t_of(2.6)),
    };
    cases("gravity-current", backends, &series, &make, &variants, until, &|_| Metric::GravityCurrentFroude { depth, reduced_gravity })
}

/// The Taylor-Green vortex (examples/taylor_green.toml) at L/n, to t = 0.2 s (smoke) or
/// 2 L/U: the largest speed against its exact decay, the trade the smoothing ratio makes
/// between the particles' noise and the kernel's smoothing of the vortex (the example's cubic
/// spline at h/dx = 1.6 against the default Wendland C2 at 1.3, and Wendland C2 at 1.6),
/// what shifting is worth, and what the carried density is (`summation`: without it).
fn taylor_green(size: Size, backends: &[BackendKind]) -> Vec<Case> {
    use crate::model::Shifting;
    let base = parse(TAYLOR_GREEN, "examples/taylor_green.toml");
    let length = base.domain.max[0] - base.domain.min[0];
    let viscosity = base.material.viscosity;
    let make = move |n: u32| at_spacing(&base, length / n as f64);
    let variants: Vec<Variant> = vec![
        (
            "defaults",
            |s| {
                s.numerics.kernel = KernelKind::default();
                s.numerics.smoothing_ratio = 1.3;
            },
            None,
        ),
        ("wendland-c2", |s| s.numerics.kernel = KernelKind::WendlandC2, None),
        ("no-shifting", |s| s.numerics.shifting = Shifting::None, None),
        ("summation", |s| s.numerics.density = crate::model::Density::Summation, None),
    ];
    // The field's peak speed is 1 m/s (its expressions' amplitude).
    let (series, until) = match size {
        Size::Smoke => (vec![12, 16], 0.2),
        Size::Small => (vec![20, 30, 50], 2.0 * length),
        Size::Full => (vec![20, 30, 50, 100], 2.0 * length),
    };
    cases("taylor-green", backends, &series, &make, &variants, until, &|_| Metric::TaylorGreenSpeed { speed: 1.0, viscosity, length })
}

/// The cases of a study, or `None` for an unknown name.
pub fn study(name: &str, size: Size, backends: &[BackendKind]) -> Option<Vec<Case>> {
    Some(match name {
        "validation" => [
            dam_break(size, backends),
            dimensions(size, backends),
            hydrostatic(size, backends),
            diffusion(size, backends),
            gravity_current(size, backends),
            taylor_green(size, backends),
        ]
        .concat(),
        "dam-break" => dam_break(size, backends),
        "dimensions" => dimensions(size, backends),
        "hydrostatic" => hydrostatic(size, backends),
        "diffusion" => diffusion(size, backends),
        "gravity-current" => gravity_current(size, backends),
        "taylor-green" => taylor_green(size, backends),
        _ => return None,
    })
}
