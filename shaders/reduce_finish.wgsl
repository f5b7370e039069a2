// Second reduction level: one workgroup folds the partials in a fixed order, then either
// only stores the result (`finish_diag`, for diagnostics) or also advances the GPU clock
// (`finish_step`): trips the divergence guard, or picks dt = min(stability limit, time left
// to the next sample). Mirrors CpuSolver::step and Params::dt_limit.

#import common
#import reduction

@group(0) @binding(1) var<storage, read> partials: array<Partial>;
@group(0) @binding(2) var<storage, read_write> result: array<Partial>;
@group(0) @binding(3) var<storage, read_write> clock: Clock;

var<workgroup> sh: array<Partial, 256>;

fn fold(t: u32) {
    let n = (P.n_fluid + RG - 1u) / RG;
    var acc = empty();
    for (var k = t; k < n; k += RG) {
        acc = combine(acc, partials[k]);
    }
    sh[t] = acc;
    workgroupBarrier();
    for (var stride = RG / 2u; stride > 0u; stride = stride / 2u) {
        if (t < stride) {
            sh[t] = combine(sh[t], sh[t + stride]);
        }
        workgroupBarrier();
    }
}

fn dt_limit(speed: f32, accel: f32) -> f32 {
    var dt = P.cfl * P.h / (P.c_max + speed);
    if (accel > 0.0) { dt = min(dt, 0.25 * sqrt(P.h / accel)); }
    if (P.nu > 0.0) { dt = min(dt, viscous_dt()); }
    if (P.kappa > 0.0) { dt = min(dt, 0.125 * P.h * P.h / P.kappa); }
    return dt;
}

// Remaining time split into equal steps no larger than `limit` (Params::next_dt).
fn next_dt(remaining: f32, limit: f32) -> f32 {
    if (remaining <= 0.0) { return 0.0; }
    return remaining / max(ceil(remaining / limit), 1.0);
}

@compute @workgroup_size(256)
fn finish_diag(@builtin(local_invocation_index) t: u32) {
    fold(t);
    if (t == 0u) { result[0] = sh[0]; }
}

// The explicit viscosity's step limit 0.125 h^2 / nu (mirrors dfsph::viscous_dt; P.nu > 0).
fn viscous_dt() -> f32 {
    return 0.125 * P.h * P.h / P.nu;
}

// The divergence-free formulation's step from the flow (mirrors dfsph::dfsph_dt): cfl dx /
// max |v|, the body-force limit 0.25 sqrt(h / |a|) and the viscous 0.125 h^2 / nu; at rest
// with nothing acting, cfl h / c0.
fn dfsph_dt(speed: f32, accel: f32) -> f32 {
    var dt = 3.4028234e38;
    var limited = false;
    if (speed > 0.0) { dt = P.dfsph_cfl_dx / speed; limited = true; }
    if (accel > 0.0) { dt = min(dt, 0.25 * sqrt(P.h / accel)); limited = true; }
    if (P.nu > 0.0) { dt = min(dt, viscous_dt()); limited = true; }
    if (!limited) { dt = P.dfsph_rest_dt; }
    return dt;
}

// The density solve's tolerance for a step of `dt` (mirrors dfsph::density_tolerance): where
// the viscous limit sets the step, the setting times dt over the flow's step (cfl dx / max |v|
// and gravity's 0.25 sqrt(h / |g|)), at most the setting; elsewhere the setting. `limit` is
// the step's limit (dfsph_dt), `dt` the step taken.
fn density_tolerance(dt: f32, limit: f32, speed: f32) -> f32 {
    if (P.nu <= 0.0 || limit < viscous_dt()) { return P.dfsph_density_error; }
    var flow = 3.4028234e38;
    var limited = false;
    let g = length(P.gravity.xyz);
    if (speed > 0.0) { flow = P.dfsph_cfl_dx / speed; limited = true; }
    if (g > 0.0) { flow = min(flow, 0.25 * sqrt(P.h / g)); limited = true; }
    if (!limited) { return P.dfsph_density_error; }
    return P.dfsph_density_error * min(dt / flow, 1.0);
}

fn advance_clock(t: u32, dfsph: bool) {
    let r = sh[0];
    result[0] = r;
    var c = clock;
    var dt = 0.0;
    var limit = 0.0;
    if (c.fail_code == 0u) {
        if (r.bad_code != 0u) {
            c.fail_code = r.bad_code;
            c.fail_id = r.bad_id;
            c.fail_steps = c.steps;
        } else if (c.remaining > 0.0) {
            if (dfsph) {
                limit = dfsph_dt(r.speed_max, r.accel_max);
                dt = next_dt(c.remaining, limit);
            } else {
                dt = next_dt(c.remaining, dt_limit(r.speed_max, r.accel_max));
            }
        }
    }
    c.dt = dt;
    c.speed_max = r.speed_max;
    if (dfsph) { c.density_tolerance = density_tolerance(dt, limit, r.speed_max); }
    if (dt > 0.0) {
        c.remaining = c.remaining - dt;
        c.elapsed = c.elapsed + dt;
        c.steps = c.steps + 1u;
        c.last_dt = dt;
    }
    clock = c;
}

// finish_step for the divergence-free formulation: its step follows the flow.
@compute @workgroup_size(256)
fn finish_dfsph_step(@builtin(local_invocation_index) t: u32) {
    fold(t);
    if (t != 0u) { return; }
    advance_clock(t, true);
}

@compute @workgroup_size(256)
fn finish_step(@builtin(local_invocation_index) t: u32) {
    fold(t);
    if (t != 0u) { return; }
    advance_clock(t, false);
}
