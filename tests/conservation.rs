//! Conservation laws of the inviscid scheme (issue 22), with the variational pressure force
//! (`numerics.pressure_force = "conservative"`), no viscosity, no artificial viscosity, no
//! gravity:
//!
//! - linear momentum in a periodic box with a sheared, drifting initial velocity field;
//! - angular momentum about the centre of mass of a free, rigidly rotating blob far from
//!   the walls (in a periodic box it is not conserved: the images' forces have a torque);
//! - the total energy's drift falling as dt^2 with the time step (kick-drift-kick leapfrog).
//!
//! On the CPU the f64 state is not in the log (frames are f32), so the tests drive
//! `CpuSolver` step by step and integrate its accelerations (`CpuSolver::accelerations`)
//! with the same operations as `integrate::kick_drift` and `kick`: the replayed state is the
//! solver's to the bit, which is checked against every frame taken. The GPU's are read from
//! the f32 frames of its log.
use crate::common;

use common::*;
use powder::model::Params;
use powder::record::ParticleFrame;
use powder::scene::Resolved;
use powder::scene::resolve::Overrides;
use powder::solver::Backend;
use powder::solver::cpu::CpuSolver;

/// The periodic unit square (20 x 20 = 400 particles, h = 0.065 m), c0 = 10 m/s, u = 0.2 +
/// 0.5 sin(2 pi y), v = 0.1 + 0.3 cos(2 pi x): a shear flow with a net drift (momentum
/// (0.2, 0.1) M), largest speed 0.8 m/s, Mach 0.08.
fn box_scene(cfl: f64, end: f64) -> String {
    format!(
        r#"
name = "periodic_box"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [1.0, 1.0]
periodic = [true, true]
[gravity]
vector = [0.0, 0.0]
[material]
density = 1000.0
viscosity = 0.0
[[fluid]]
min = [0.0, 0.0]
max = [1.0, 1.0]
velocity = ["0.2 + 0.5*sin(2*PI*y)", "0.1 + 0.3*cos(2*PI*x)"]
[resolution]
spacing = 0.05
[numerics]
sound_speed = 10.0
cfl = {cfl}
artificial_viscosity = 0.0
dissipation = "none"
clamp_negative_pressure = false
pressure_force = "conservative"
[output]
end_time = {end}
frame_every = {frame}
diagnostics_every = {diag}
"#,
        frame = end / 10.0,
        diag = end / 20.0
    )
}

/// A free blob of water turning rigidly about its centre, the origin, in a closed box,
/// no gravity (a free surface all round), c0 = 5 m/s. 2-D: a 0.2 m square (20 x 20 = 400
/// particles, dx = 1 cm) in a 1 m box, omega = 2 rad/s about z (rim speed 0.28 m/s). 3-D: a
/// 0.12 m cube (6^3 = 216 particles, dx = 2 cm) in a 0.5 m box, omega = (1, 1.5, 2) rad/s, an
/// axis off every lattice direction (rim speed 0.28 m/s). Centred on the origin, so the f32
/// coordinates of the GPU are fine where the particles are (see the GPU test).
fn blob_scene(dims: u32, viscosity: f64, end: f64) -> String {
    let (domain, block, velocity, dx) = match dims {
        2 => (
            "dimensions = 2\nmin = [-0.5, -0.5]\nmax = [0.5, 0.5]",
            "min = [-0.1, -0.1]\nmax = [0.1, 0.1]",
            r#"["-2*y", "2*x"]"#,
            0.01,
        ),
        _ => (
            "min = [-0.25, -0.25, -0.25]\nmax = [0.25, 0.25, 0.25]",
            "min = [-0.06, -0.06, -0.06]\nmax = [0.06, 0.06, 0.06]",
            r#"["1.5*z - 2*y", "2*x - 1*z", "1*y - 1.5*x"]"#,
            0.02,
        ),
    };
    format!(
        r#"
name = "rotating_blob"
[domain]
{domain}
[gravity]
vector = [0.0, 0.0, 0.0]
[material]
density = 1000.0
viscosity = {viscosity}
[[fluid]]
{block}
velocity = {velocity}
[walls]
slip = "free-slip"
[resolution]
spacing = {dx}
[numerics]
sound_speed = 5.0
artificial_viscosity = 0.0
dissipation = "none"
pressure_force = "conservative"
[output]
end_time = {end}
frame_every = {frame}
diagnostics_every = {frame}
"#,
        frame = end / 10.0
    )
}

/// The CPU solver with its f64 state replayed beside it (see the module's comment).
struct Replay {
    solver: CpuSolver,
    params: Params,
    x: Vec<[f64; 3]>,
    v: Vec<[f64; 3]>,
    a: Vec<[f64; 3]>,
    t: f64,
    steps: u64,
}

fn accelerations(s: &CpuSolver) -> Vec<[f64; 3]> {
    s.accelerations().into_iter().map(|a| [a[0], a[1], a[2]]).collect()
}

impl Replay {
    fn new(res: &Resolved) -> Replay {
        let solver = CpuSolver::new(res);
        let a = accelerations(&solver);
        Replay {
            solver,
            params: res.params.clone(),
            x: res.fluid_pos.clone(),
            v: res.fluid_vel.clone(),
            a,
            t: 0.0,
            steps: 0,
        }
    }

    /// One solver step towards `end`, replayed; false once there.
    fn step(&mut self, end: f64) -> bool {
        let dt = self.solver.step(end - self.t).expect("the run does not diverge");
        if dt <= 0.0 {
            return false;
        }
        let (lo, len) = (self.params.domain_min, self.params.domain_len());
        for ((x, v), a) in self.x.iter_mut().zip(&mut self.v).zip(&self.a) {
            for c in 0..3 {
                // integrate::kick_drift without shifting (dr = dv = 0), operation for operation.
                v[c] += 0.5 * dt * a[c];
                x[c] += dt * v[c] + 0.0;
                v[c] += 0.0;
                if self.params.periodic[c] {
                    x[c] = lo[c] + (x[c] - lo[c]).rem_euclid(len[c]);
                }
            }
        }
        self.t += dt;
        self.steps += 1;
        self.a = accelerations(&self.solver);
        for (v, a) in self.v.iter_mut().zip(&self.a) {
            for c in 0..3 {
                v[c] += 0.5 * dt * a[c];
            }
        }
        true
    }

    /// The solver's frame is the replayed state rounded to f32, every particle.
    fn check_frame(&mut self) {
        let f = self.solver.frame(self.t, self.steps).unwrap();
        for i in 0..self.x.len() {
            assert_eq!(
                f.position[i],
                self.x[i].map(|c| c as f32),
                "t = {}: particle {i}'s position, solver against replay",
                self.t
            );
            assert_eq!(
                f.velocity[i],
                self.v[i].map(|c| c as f32),
                "t = {}: particle {i}'s velocity, solver against replay",
                self.t
            );
        }
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Momentum sum m v and its scale sum m |v|.
fn momentum(m: f64, v: &[[f64; 3]]) -> ([f64; 3], f64) {
    let mut p = [0.0; 3];
    for v in v {
        for c in 0..3 {
            p[c] += m * v[c];
        }
    }
    (p, v.iter().map(|v| m * norm(*v)).sum())
}

/// Angular momentum about the centre of mass, sum m (x - x_c) x v, and its scale
/// sum m |x - x_c| |v|.
fn angular_momentum(m: f64, x: &[[f64; 3]], v: &[[f64; 3]]) -> ([f64; 3], f64) {
    let n = x.len() as f64;
    let xc: [f64; 3] = std::array::from_fn(|c| x.iter().map(|x| x[c]).sum::<f64>() / n);
    let (mut l, mut scale) = ([0.0; 3], 0.0);
    for (x, v) in x.iter().zip(v) {
        let r = [x[0] - xc[0], x[1] - xc[1], x[2] - xc[2]];
        let t = cross(r, *v);
        for c in 0..3 {
            l[c] += m * t[c];
        }
        scale += m * norm(r) * norm(*v);
    }
    (l, scale)
}

fn widen(f: &ParticleFrame) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    (f.position.iter().map(|p| p.map(f64::from)).collect(), f.velocity.iter().map(|v| v.map(f64::from)).collect())
}

fn diff(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]])
}

/// CPU, periodic box, 0.5 s (333 steps, the flow's pressure waves crossing the box 5
/// times): sum m v stays at its start to 1e-12 of sum m |v|. The pair forces are
/// antisymmetric, so sum m a = 0 to rounding and the kicks keep the sum; a force that is
/// not (a one-sided term, a pair weighted with different volumes from its two ends, the
/// lattice factor applied on one side only) leaves a net force of the order of the pair
/// forces' asymmetry, every step, far above rounding. The flow is not at rest: velocities
/// change by a good part of themselves (measured: up to 0.44 m/s), so there is a force to
/// get wrong. Measured drift 2.8e-15 over 333 steps.
#[test]
fn cpu_conserves_linear_momentum_in_a_periodic_box() {
    let res = resolve(&box_scene(0.25, 0.5), &Overrides::default());
    let m = res.params.particle_mass(1.0);
    let mut run = Replay::new(&res);
    let (p0, _) = momentum(m, &run.v);
    let v0 = run.v.clone();
    let mut worst = 0.0f64;
    while run.step(0.5) {
        let (p, scale) = momentum(m, &run.v);
        worst = worst.max(diff(p, p0) / scale);
        if run.steps % 50 == 0 {
            run.check_frame();
        }
    }
    run.check_frame();
    let changed = run.v.iter().zip(&v0).map(|(a, b)| diff(*a, *b)).fold(0.0, f64::max);
    eprintln!(
        "CPU box: {} steps, momentum {p0:?} kept to {worst:.1e} of sum m|v|; velocities changed by up to {changed:.3} m/s",
        run.steps
    );
    assert!(
        (p0[0] - 0.2 * 400.0 * m).abs() < 1e-9 * m && (p0[1] - 0.1 * 400.0 * m).abs() < 1e-9 * m,
        "the drift: {p0:?}"
    );
    assert!(changed > 0.05, "the flow hardly changed ({changed} m/s): nothing tested");
    assert!(worst < 1e-12, "momentum moved by {worst:.2e} of sum m|v|");
}

/// The GPU's f32 frames of the same box: sum m v at each frame within 1e-6 of sum m |v| of
/// the start. Measured: 6.0e-8, which is the frames' own resolution (each velocity rounded
/// to f32, 2^-24 = 6e-8 relative): whatever the f32 kicks and the f32 pair sums lose is
/// below it. The bound leaves 16x for other adapters' rounding (fused multiply-adds, sum
/// orders); a non-antisymmetric force as above drifts every step.
#[test]
fn gpu_conserves_linear_momentum_in_a_periodic_box() {
    let text = box_scene(0.25, 0.5);
    let res = resolve(&text, &Overrides::default());
    let m = res.params.particle_mass(1.0);
    let dir = tempfile::tempdir().unwrap();
    let frames = run_to_log(Which::Gpu, &res, &text, dir.path(), "box").frames().unwrap();
    assert_eq!(frames.len(), 11);
    let (p0, s0) = momentum(m, &widen(&frames[0]).1);
    let mut worst = 0.0f64;
    for f in &frames {
        let (p, _) = momentum(m, &widen(f).1);
        worst = worst.max(diff(p, p0) / s0);
    }
    eprintln!("GPU box: momentum kept to {worst:.1e} of sum m|v| over {} frames", frames.len());
    assert!(worst < 1e-6, "GPU momentum moved by {worst:.2e} of sum m|v|");
}

/// A blob run on the CPU to 0.25 s, replayed: the largest change of the angular momentum
/// about the centre of mass over sum m |x - x_c| |v|, L at the start, how far the farthest
/// particle moved out, the smallest distance of a particle to the box, and the steps.
fn cpu_blob(dims: u32, viscosity: f64) -> (f64, [f64; 3], f64, f64, u64) {
    let res = resolve(&blob_scene(dims, viscosity, 0.25), &Overrides::default());
    assert_eq!(res.fluid_pos.len(), if dims == 2 { 400 } else { 216 });
    let m = res.params.particle_mass(1.0);
    let mut run = Replay::new(&res);
    let (l0, _) = angular_momentum(m, &run.x, &run.v);
    let mut worst = 0.0f64;
    while run.step(0.25) {
        let (l, scale) = angular_momentum(m, &run.x, &run.v);
        worst = worst.max(diff(l, l0) / scale);
        if run.steps % 100 == 0 {
            run.check_frame();
        }
    }
    run.check_frame();
    let reach = |x: &[[f64; 3]]| x.iter().map(|x| norm(*x)).fold(0.0, f64::max);
    let spread = reach(&run.x) - reach(&res.fluid_pos);
    let (lo, hi) = (res.params.domain_min, res.params.domain_max);
    let clearance = run
        .x
        .iter()
        .flat_map(|x| (0..dims as usize).map(move |a| (x[a] - lo[a]).min(hi[a] - x[a])))
        .fold(f64::MAX, f64::min);
    (worst, l0, spread, clearance, run.steps)
}

/// CPU, the rotating blobs (2-D and 3-D), 0.25 s (about 400 and 200 steps; the corners fly
/// out by 1.6 and 0.8 cm, the surface waves): sum m (x - x_c) x v within 1e-12 of
/// sum m |x - x_c| |v| (measured: 6.3e-16 in 2-D, 8.4e-16 in 3-D). Without viscosity every
/// pair force is along x_ij: the variational pressure pair (p_i V_i^2 + p_j V_j^2) grad W_ij,
/// and leapfrog keeps angular momentum exactly for central forces, so only rounding is left.
/// What is not central: Morris's viscosity, along v_ij, which the last run shows (with
/// nu = 1e-3 m^2/s the 2-D blob's angular momentum moves by 6e-2), and the free-slip
/// wall's push along the wall normal, a wall term the blob never comes near (asserted: it
/// stays more than two supports from the box). A force with a tangential part, or a kick
/// and drift that disagree, breaks the bound by orders of magnitude.
#[test]
fn cpu_conserves_angular_momentum_of_a_free_rotating_blob() {
    for dims in [2, 3] {
        let (worst, l0, spread, clearance, steps) = cpu_blob(dims, 0.0);
        eprintln!(
            "CPU blob {dims}-D: {steps} steps, L = ({:.3e}, {:.3e}, {:.3e}) kept to {worst:.1e} of sum m|r||v|; reach out by {:.1} mm; {clearance:.3} m from the box",
            l0[0],
            l0[1],
            l0[2],
            1e3 * spread
        );
        assert!(norm(l0) > 0.0 && spread > 1e-3, "the blob turned and deformed");
        assert!(clearance > 2.0 * 2.6 * if dims == 2 { 0.01 } else { 0.02 }, "the blob came near the walls");
        assert!(worst < 1e-12, "{dims}-D: angular momentum moved by {worst:.2e} of sum m|r||v|");
    }
    // The check can fail: Morris's (non-central) viscosity turns the blob's angular momentum.
    let (viscous, ..) = cpu_blob(2, 1e-3);
    eprintln!("CPU blob with nu = 1e-3: angular momentum moved by {viscous:.1e}");
    assert!(
        viscous > 1e-6,
        "Morris's viscosity kept angular momentum ({viscous:.1e}): is it central now? then update this test"
    );
}

/// The GPU's f32 frames of the blobs: angular momentum about the centre of mass within 2e-6
/// of sum m |x - x_c| |v| (measured: 4.5e-7 in 2-D, 2.8e-7 in 3-D: margin 4x). What f32
/// allows: the positions are rounded at every drift to half an ulp, 3.7e-9 m below 0.125 m
/// and 7.5e-9 m beyond, against lever arms of 0.02-0.14 m; the error grows steadily
/// (measured: linearly in time), the 2-D blob reaching 4.5e-7 at 0.25 s. The same blob
/// centred at (0.5, 0.5) instead, where f32 positions are 8x coarser (3e-8 m), reached
/// 3.2e-6: the error scales with the coordinates' ulp, so it is the rounding, not the
/// forces. (On the CPU, the viscous blob, a force with a tangential part, moves it by
/// 6e-2.)
#[test]
fn gpu_conserves_angular_momentum_of_a_free_rotating_blob() {
    for dims in [2, 3] {
        let text = blob_scene(dims, 0.0, 0.25);
        let res = resolve(&text, &Overrides::default());
        let m = res.params.particle_mass(1.0);
        let dir = tempfile::tempdir().unwrap();
        let frames = run_to_log(Which::Gpu, &res, &text, dir.path(), "blob").frames().unwrap();
        assert_eq!(frames.len(), 11);
        let (x0, v0) = widen(&frames[0]);
        let (l0, s0) = angular_momentum(m, &x0, &v0);
        let mut worst = 0.0f64;
        for f in &frames {
            let (x, v) = widen(f);
            let (l, _) = angular_momentum(m, &x, &v);
            worst = worst.max(diff(l, l0) / s0);
        }
        eprintln!(
            "GPU blob {dims}-D: angular momentum kept to {worst:.1e} of sum m|r||v| over {} frames",
            frames.len()
        );
        assert!(worst < 2e-6, "GPU {dims}-D: angular momentum moved by {worst:.2e}");
    }
}

/// The periodic box to 0.5 s on the CPU at cfl 0.25, 0.125 and 0.0625: the total energy's
/// largest departure from its start falls as dt^2 (kick-drift-kick leapfrog is second
/// order). Bound: an observed order above 1.5 at both halvings (measured: drift 1.11e-6,
/// 2.75e-7, 7.1e-8 of E0 over 340, 680, 1340 steps: orders 2.01 and 1.95), and the drift
/// at cfl 0.25 below 1e-5 E0 (9x the measured). A first-order integrator (kick and drift
/// with the same velocity, a missing half kick, the acceleration of the wrong step in a
/// kick) would give order 1; energy drift of the discretisation in space (a non-variational
/// force) does not fall with dt at all, which the adami run at the end shows.
#[test]
fn total_energy_drift_falls_as_dt_squared() {
    let mut drift = Vec::new();
    for cfl in [0.25, 0.125, 0.0625] {
        let text = box_scene(cfl, 0.5);
        let res = resolve(&text, &Overrides::default());
        let dir = tempfile::tempdir().unwrap();
        let d = run_to_log(Which::Cpu, &res, &text, dir.path(), "box").diagnostics().unwrap();
        let e0 = d[0].total_energy;
        let worst = d.iter().map(|s| (s.total_energy - e0).abs()).fold(0.0, f64::max) / e0;
        let steps = d.last().unwrap().step;
        eprintln!("cfl {cfl}: {steps} steps, total energy drift {worst:.3e} of E0");
        drift.push(worst);
    }
    let orders: Vec<f64> = drift.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("observed orders {orders:.2?}");
    for (k, &q) in orders.iter().enumerate() {
        assert!(q > 1.5, "halving #{k}: total energy drift fell with order {q:.2} ({drift:?})");
    }
    assert!(drift[0] < 1e-5, "total energy drift {:.2e} of E0 at cfl 0.25", drift[0]);
    // The check can fail: with the (non-variational) adami pair force the same box's drift
    // does not fall with dt (measured: 1.5e-6 at cfl 0.25, 2.2e-6 at 0.125, order -0.6).
    let adami: Vec<f64> = [0.25, 0.125]
        .map(|cfl| {
            let text = box_scene(cfl, 0.5).replace("pressure_force = \"conservative\"", "pressure_force = \"adami\"");
            let res = resolve(&text, &Overrides::default());
            let dir = tempfile::tempdir().unwrap();
            let d = run_to_log(Which::Cpu, &res, &text, dir.path(), "adami").diagnostics().unwrap();
            let e0 = d[0].total_energy;
            d.iter().map(|s| (s.total_energy - e0).abs()).fold(0.0, f64::max) / e0
        })
        .to_vec();
    let q = (adami[0] / adami[1]).log2();
    eprintln!("adami: drift {:.2e} and {:.2e}, order {q:.2}", adami[0], adami[1]);
    assert!(
        q < 1.0,
        "the adami pair force's energy drift now falls with order {q:.2}: is it conservative? then update this test"
    );
}
