// The divergence-free formulation's pressure solves (mirrors solve and conjugate_gradients
// in src/solver/cpu/dfsph.rs): the vector operations and scalars of the preconditioned
// conjugate gradients and of the active set around them, one entry point each. The
// operator's two halves are passes of their own (pressure_push.wgsl, then
// density_rate.wgsl of the push); the host records them in the CPU reference's order
// (GpuSolver, src/solver/gpu/dfsph.rs) and reads the record `cg` back only to learn
// whether the iterations and the active set's passes are done.
//
// Determinism: the inner products are summed in a fixed tree, per workgroup of 256 into
// `partials`, then by one workgroup in a fixed order (as reduce_partials / reduce_finish);
// no atomics. The scalars (alpha, beta, the stopping test) are computed here, on one
// workgroup, so no value goes through the host. The entry points that follow a stopped
// iteration (cg.done = STOPPED) write nothing, so recording a few iterations too many changes no
// bit.
//
// Every entry point shares one explicit bind group layout (all storage read_write), so
// one bind group serves them all.

#import common
#import kernel
#import dfsph

// What one solve is doing; laid out as GpuSolve in src/solver/gpu/params.rs.
struct Solve {
    kind: u32,        // 0: the density solve, 1: the divergence solve
    tolerance: f32,
    budget: u32,      // this pass's iteration limit (what the earlier passes left)
    iterations: u32,  // this pass's iterations
    total: u32,       // every pass's
    done: u32,        // RUNNING, STOPPED (this pass's conjugate gradients) or SETTLED (its
                      // starting pressure already met the tolerance: the solve is done)
    changed: u32,     // 1: the last pass changed the active set
    passes: u32,
    error: f32,       // the mean error left, per particle of the fluid (relative)
    rz: f32,          // r . z
    step: f32,        // the iteration's step along the direction
    beta: f32,
}

// Solve.done; the host reads the same values (GpuSolve::SETTLED, src/solver/gpu/params.rs).
const RUNNING: u32 = 0u;
const STOPPED: u32 = 1u;
const SETTLED: u32 = 2u;

@group(0) @binding(1) var<storage, read_write> clock: Clock;
@group(0) @binding(2) var<storage, read_write> dens: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> alpha: array<f32>;
// density_rate.wgsl's output: of the velocities, or of a push.
@group(0) @binding(4) var<storage, read_write> rate: array<f32>;
@group(0) @binding(5) var<storage, read_write> residual: array<f32>;
@group(0) @binding(6) var<storage, read_write> preconditioned: array<f32>;
@group(0) @binding(7) var<storage, read_write> direction: array<f32>;
@group(0) @binding(8) var<storage, read_write> image: array<f32>;
// The pressure pi = p / rho^2 of the solve under way.
@group(0) @binding(9) var<storage, read_write> pressure: array<f32>;
// pressure_push.wgsl's output.
@group(0) @binding(10) var<storage, read_write> push: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read_write> vel: array<vec4<f32>>;
// The velocities before the solve: each pass of the active set starts from them.
@group(0) @binding(12) var<storage, read_write> start: array<vec4<f32>>;
// 1: the particle's pressure is free (inside the fluid, not held at zero).
@group(0) @binding(13) var<storage, read_write> free_set: array<u32>;
@group(0) @binding(14) var<storage, read_write> partials: array<vec2<f32>>;
@group(0) @binding(15) var<storage, read_write> cg: Solve;
// The last density (x) and divergence (y) solves' pressures, kept from step to step (the
// warm starts), and the sort's gather of them.
@group(0) @binding(16) var<storage, read_write> pressures: array<vec2<f32>>;
@group(0) @binding(17) var<storage, read_write> pressures_sorted: array<vec2<f32>>;
@group(0) @binding(18) var<storage, read_write> perm: array<u32>;

const SG: u32 = 256u;

var<workgroup> sh: array<vec2<f32>, 256>;

fn particle(t: u32, wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return block_index(wid, nwg) * SG + t;
}

// The workgroup's sum of v in a fixed tree, into partials[block] (every invocation calls it).
fn reduce_block(t: u32, wid: vec3<u32>, nwg: vec3<u32>, v: vec2<f32>) {
    sh[t] = v;
    workgroupBarrier();
    for (var stride = SG / 2u; stride > 0u; stride = stride / 2u) {
        if (t < stride) {
            sh[t] = sh[t] + sh[t + stride];
        }
        workgroupBarrier();
    }
    if (t == 0u) { partials[block_index(wid, nwg)] = sh[0]; }
}

// The sum of every partial, in a fixed order, on a single workgroup (every invocation
// calls it; the result is sh[0]).
fn fold(t: u32) -> vec2<f32> {
    let blocks = (P.n_fluid + SG - 1u) / SG;
    var acc = vec2<f32>(0.0);
    for (var k = t; k < blocks; k += SG) {
        acc += partials[k];
    }
    sh[t] = acc;
    workgroupBarrier();
    for (var stride = SG / 2u; stride > 0u; stride = stride / 2u) {
        if (t < stride) {
            sh[t] = sh[t] + sh[t + stride];
        }
        workgroupBarrier();
    }
    return sh[0];
}

// The density solve's error offset rho_i / rho0 - 1 (the summed density brought to rest),
// the divergence solve's 0.
fn offset(i: u32) -> f32 {
    if (cg.kind == 0u) { return dens[i].y / P.rho0 - 1.0; }
    return 0.0;
}

fn inside(i: u32) -> bool {
    return inside_fluid(dens[i].w);
}

// The system's scale dt^2 / rho0: the error a pressure pi takes out is f D(G pi).
fn scale() -> f32 {
    return clock.dt * clock.dt / P.rho0;
}

// The error e_i = offset_i + dt D rho_i/Dt / rho0 of the velocities whose rate is `rate`.
fn error_of(i: u32) -> f32 {
    return offset(i) + clock.dt * rate[i] / P.rho0;
}

fn begin(kind: u32, tolerance: f32) {
    var s: Solve;
    s.kind = kind;
    s.tolerance = tolerance;
    cg = s;
}

// A solve starts (one invocation): the density solve, before the drift.
@compute @workgroup_size(256)
fn begin_density(@builtin(local_invocation_index) t: u32) {
    if (t == 0u) { begin(0u, clock.density_tolerance); }
}

// The divergence solve, after the drift and the new density.
@compute @workgroup_size(256)
fn begin_divergence(@builtin(local_invocation_index) t: u32) {
    if (t == 0u) { begin(1u, P.dfsph_divergence_error); }
}

// The warm start: the last step's pressure of this solve; the velocities kept.
@compute @workgroup_size(256)
fn solve_start(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    if (i >= P.n_fluid) { return; }
    let pp = pressures[i];
    pressure[i] = select(pp.y, pp.x, cg.kind == 0u);
    start[i] = vel[i];
}

// Each particle's error e_i under the velocities (dfsph::errors).
@compute @workgroup_size(256)
fn errors(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    if (i >= P.n_fluid) { return; }
    residual[i] = error_of(i);
}

// The set starts with the particles inside the fluid that compress and those the last
// step's pressure held; the others' pressure is zero.
@compute @workgroup_size(256)
fn select_free(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    if (i >= P.n_fluid) { return; }
    let f = inside(i) && (residual[i] > 0.0 || pressure[i] > 0.0);
    free_set[i] = u32(f);
    pressure[i] = select(0.0, max(WARM_START * pressure[i], 0.0), f);
}

// A pass of the active set starts: its conjugate gradients may take what the earlier
// passes left of max_iterations, at least one.
@compute @workgroup_size(256)
fn pass_begin(@builtin(local_invocation_index) t: u32) {
    if (t != 0u) { return; }
    var s = cg;
    s.budget = max(select(0u, P.dfsph_max_iterations - s.total, P.dfsph_max_iterations > s.total), 1u);
    s.iterations = 0u;
    s.done = RUNNING;
    s.changed = 0u;
    cg = s;
}

// The starting pressure's kick, v -= dt push.
@compute @workgroup_size(256)
fn kick(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    if (i >= P.n_fluid) { return; }
    let v = vel[i];
    vel[i] = vec4<f32>(v.xyz - clock.dt * push[i].xyz, v.w);
}

// Every particle's error, the compression at the free particles, the sum of max(e, 0)
// there (dfsph::error_left), and inside the whole fluid (dfsph::compression_left).
@compute @workgroup_size(256)
fn starting_errors(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    var v = 0.0;
    var all = 0.0;
    if (i < P.n_fluid) {
        let e = error_of(i);
        residual[i] = e;
        if (free_set[i] != 0u) { v = max(e, 0.0); }
        all = left(i);
    }
    reduce_block(t, wid, nwg, vec2<f32>(v, all));
}

// The starting error, per particle of the fluid: settled (done = SETTLED) if the starting
// pressure, >= 0 at every pass's start, leaves a mean compression within the tolerance
// inside the whole fluid; else done if the free particles' is.
@compute @workgroup_size(256)
fn first_error(@builtin(local_invocation_index) t: u32) {
    let s = fold(t);
    if (t != 0u) { return; }
    let n = f32(max(P.n_fluid, 1u));
    let e = s.x / n;
    let all = s.y / n;
    if (all <= cg.tolerance) {
        cg.error = all;
        cg.done = SETTLED;
        return;
    }
    cg.error = e;
    if (e <= cg.tolerance) { cg.done = STOPPED; }
}

// z = r alpha / f at the free particles (alpha = 1 / D_i, the inverse of the diagonal
// over f), 0 elsewhere, and r . z.
@compute @workgroup_size(256)
fn precondition(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    var v = 0.0;
    if (i < P.n_fluid && cg.done == RUNNING) {
        let z = select(0.0, residual[i] * alpha[i] / scale(), free_set[i] != 0u);
        preconditioned[i] = z;
        v = residual[i] * z;
    }
    reduce_block(t, wid, nwg, vec2<f32>(v, 0.0));
}

@compute @workgroup_size(256)
fn first_rz(@builtin(local_invocation_index) t: u32) {
    let s = fold(t);
    if (t == 0u && cg.done == RUNNING) { cg.rz = s.x; }
}

@compute @workgroup_size(256)
fn first_direction(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    if (i >= P.n_fluid || cg.done != RUNNING) { return; }
    direction[i] = preconditioned[i];
}

// q = A d, f D(G d) (the push of d and its rate, just computed), at every particle, so the
// residuals outside the set stay current too (d is zero there), and d . q.
@compute @workgroup_size(256)
fn apply(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    var v = 0.0;
    if (i < P.n_fluid && cg.done == RUNNING) {
        let q = scale() * rate[i];
        image[i] = q;
        v = direction[i] * q;
    }
    reduce_block(t, wid, nwg, vec2<f32>(v, 0.0));
}

// The step r.z / d.q; a direction without curvature stops the iterations.
@compute @workgroup_size(256)
fn step_size(@builtin(local_invocation_index) t: u32) {
    let s = fold(t);
    if (t != 0u || cg.done != RUNNING) { return; }
    if (s.x <= 0.0) {
        cg.done = STOPPED;
    } else {
        cg.step = cg.rz / s.x;
    }
}

// pi += step d, v -= dt step G d, r -= step q, and the compression at the free
// particles, the sum of max(r, 0) there.
@compute @workgroup_size(256)
fn update(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    var v = 0.0;
    if (i < P.n_fluid && cg.done == RUNNING) {
        let a = cg.step;
        pressure[i] += a * direction[i];
        let u = vel[i];
        vel[i] = vec4<f32>(u.xyz - clock.dt * a * push[i].xyz, u.w);
        let r = residual[i] - a * image[i];
        residual[i] = r;
        if (free_set[i] != 0u) { v = max(r, 0.0); }
    }
    reduce_block(t, wid, nwg, vec2<f32>(v, 0.0));
}

// The iteration is counted; done once the mean error is within the tolerance or the
// budget is spent.
@compute @workgroup_size(256)
fn iteration_error(@builtin(local_invocation_index) t: u32) {
    let s = fold(t);
    if (t != 0u || cg.done != RUNNING) { return; }
    let e = s.x / f32(max(P.n_fluid, 1u));
    cg.iterations += 1u;
    cg.error = e;
    if (e <= cg.tolerance || cg.iterations >= cg.budget) { cg.done = STOPPED; }
}

@compute @workgroup_size(256)
fn next_rz(@builtin(local_invocation_index) t: u32) {
    let s = fold(t);
    if (t != 0u || cg.done != RUNNING) { return; }
    cg.beta = s.x / cg.rz;
    cg.rz = s.x;
}

// d = z + beta d.
@compute @workgroup_size(256)
fn next_direction(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    if (i >= P.n_fluid || cg.done != RUNNING) { return; }
    direction[i] = preconditioned[i] + cg.beta * direction[i];
}

// The error a particle leaves, per particle of the fluid (dfsph::compression_left): its
// compression max(e, 0) inside the fluid (the free particles are inside), nothing on the
// surface.
fn left(i: u32) -> f32 {
    if (inside(i)) { return max(residual[i], 0.0); }
    return 0.0;
}

// After a pass (residual = every particle's error): the pressures below zero are held at
// zero, the particles left out that the pressure now compresses join; the error left and
// the number of changes.
@compute @workgroup_size(256)
fn active_set(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    var v = vec2<f32>(0.0);
    if (i < P.n_fluid) {
        if (free_set[i] != 0u && pressure[i] < 0.0) {
            pressure[i] = 0.0;
            free_set[i] = 0u;
            v.y = 1.0;
        } else if (free_set[i] == 0u && inside(i) && residual[i] > cg.tolerance) {
            free_set[i] = 1u;
            v.y = 1.0;
        }
        v.x = left(i);
    }
    reduce_block(t, wid, nwg, v);
}

@compute @workgroup_size(256)
fn pass_end(@builtin(local_invocation_index) t: u32) {
    let s = fold(t);
    if (t != 0u) { return; }
    cg.error = s.x / f32(max(P.n_fluid, 1u));
    cg.total += cg.iterations;
    cg.passes += 1u;
    cg.changed = u32(s.y > 0.0);
}

// After the last pass, the negative pressures still left are clamped (the kick is then
// redone from the start).
@compute @workgroup_size(256)
fn clamp_negative(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    if (i >= P.n_fluid) { return; }
    pressure[i] = max(pressure[i], 0.0);
}

@compute @workgroup_size(256)
fn compression(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    var v = 0.0;
    if (i < P.n_fluid) { v = left(i); }
    reduce_block(t, wid, nwg, vec2<f32>(v, 0.0));
}

@compute @workgroup_size(256)
fn clamp_end(@builtin(local_invocation_index) t: u32) {
    let s = fold(t);
    if (t == 0u) { cg.error = s.x / f32(max(P.n_fluid, 1u)); }
}

// The solve's pressure is kept for the next step's warm start.
@compute @workgroup_size(256)
fn solve_end(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    if (i >= P.n_fluid) { return; }
    var pp = pressures[i];
    if (cg.kind == 0u) { pp.x = pressure[i]; } else { pp.y = pressure[i]; }
    pressures[i] = pp;
}

// The step's pressure, both solves', p = (pi_density + pi_divergence) rho^2: for the record
// and the walls (wall_pressure.wgsl); the force pass leaves it out (P.dfsph).
@compute @workgroup_size(256)
fn record_pressure(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    if (i >= P.n_fluid) { return; }
    let pp = pressures[i];
    var d = dens[i];
    d.z = (pp.x + pp.y) * d.y * d.y;
    dens[i] = d;
}

// The sort's gather of the kept pressures (reorder.wgsl's, for these two arrays).
@compute @workgroup_size(256)
fn reorder_pressures(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = particle(t, wid, nwg);
    if (i >= P.n_fluid) { return; }
    pressures_sorted[i] = pressures[perm[i]];
}
