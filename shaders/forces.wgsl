// Fluid accelerations (mirrors src/solver/cpu/forces.rs): the pressure force
// (pressure_pair.wgsl: Hu & Adams 2006, or the variational form), Morris laminar viscosity,
// optional Monaghan artificial viscosity or Riemann dissipation, gravity (the buoyant weight
// when pressures are measured from the ambient's, reference_pressure). Walls take part
// with their pressure and volume (wall_pressure.wgsl) and, for no-slip, ghost velocity;
// the Riemann dissipation against a wall sees only the approach along its normal
// (wall_normal).
// With particle shifting, the shift's sums over the same pairs (shared/shifting.wgsl).

#import common
#import kernel
#import pressure_pair
#import fluid_cells
#import wall_cells
#import shifting

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> cells: array<u32>;
@group(0) @binding(5) var<storage, read> wall_pos: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> wall: array<WallState>;
@group(0) @binding(7) var<storage, read> wall_cells: array<u32>;
@group(0) @binding(8) var<storage, read_write> acc: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read> clock: Clock;
// With P.shifting: per particle the shift direction (2i) and velocity correction (2i + 1)
// for the next drift (shared/shifting.wgsl); a single unused vector otherwise.
@group(0) @binding(10) var<storage, read_write> shift_out: array<vec4<f32>>;

struct Side {
    v: f32,     // volume
    rho: f32,
    p: f32,
    u: vec3<f32>, // velocity
    mu: f32,    // dynamic viscosity / laplacian lattice factor
    c: f32,     // sound speed
    rest: f32,  // rest density (a wall takes the fluid particle's)
}

// The Riemann dissipation of one pair as a force on a (mirrors riemann_pair): v the
// velocity difference a - b, e the unit vector from b to a.
fn riemann_pair(dw: f32, e: vec3<f32>, v: vec3<f32>, a: Side, b: Side) -> vec3<f32> {
    let u = -dot(v, e);
    if (u <= 0.0) { return vec3<f32>(0.0); }
    let za = a.rho * a.c;
    let zb = b.rho * b.c;
    let beta = min(3.0 * u / (0.5 * (a.c + b.c)), 1.0);
    let pd = za * zb / (za + zb) * beta * u;
    return -(a.v * a.v + b.v * b.v) * pd * dw * e;
}

// Contribution of one pair to m_i a_i (mirrors pair_force).
fn pair_force(dw: f32, d: vec3<f32>, r: f32, a: Side, b: Side, viscous: bool) -> vec3<f32> {
    if (r <= 0.0) { return vec3<f32>(0.0); }
    let e = d / r;
    var f = pressure_pair(dw, e, a.v, a.rho, a.p, b.v, b.rho, b.p, unlikeness(a.rest, b.rest));
    if (viscous) {
        let v = a.u - b.u;
        let denom = r * r + 0.01 * P.h * P.h;
        f += a.v * b.v * (a.mu + b.mu) * (r * dw) / denom * v;
        let vx = dot(v, d);
        if (P.alpha > 0.0 && vx < 0.0) {
            let mu_ij = P.h * vx / denom;
            let pi_ij = -P.alpha * P.c0 * mu_ij / (0.5 * (a.rho + b.rho));
            f += -(a.rho * a.v) * (b.rho * b.v) * pi_ij * dw * e;
        }
    }
    return f;
}

// The unit normal of the walls around xi, into the fluid: unit(sum_w -dW/dr e_iw)
// (mirrors wall_normal in forces.rs); zero without wall neighbours.
fn wall_normal(xi: vec3<f32>) -> vec3<f32> {
    let ci = cell_coord(xi);
    var n = vec3<f32>(0.0);
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let walls = wall_range(neighbor_cells(ci, o));
        for (var w = walls.x; w < walls.y; w++) {
            let d = separation(xi, wall_pos[w].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                let r = sqrt(r2);
                n -= kernel_dw(r) * d / r;
            }
        }
    }
    let len = length(n);
    if (len > 0.0) { return n / len; }
    return n;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let xi = pos[i].xyz;
    let di = dens[i];
    let vi = vel[i];
    let g = gravity_at(clock.t0 + clock.elapsed);
    // The divergence-free formulation's pressure is its solves' (dfsph_solve.wgsl): this
    // pass gives every other force, as with zero pressures (CpuSolver::evaluate).
    let dfsph = P.dfsph != 0u;
    let me = Side(1.0 / di.x, di.y, select(di.z, 0.0, dfsph) - reference_pressure(g, xi), vi.xyz, particle_mu(vi.w), sound_speed(vi.w), rest_density(vi.w));
    let wall_viscous = P.no_slip != 0u;
    // Without the pressure term the walls act only through the viscous term (no-slip), the
    // Riemann dissipation or the shift; otherwise their pairs are not walked (forces.rs).
    let shifting = P.shifting != 0u;
    let walls_act = !dfsph || wall_viscous || P.riemann != 0u || shifting;
    // The Riemann dissipation needs the walls' normal before the walk: a walk of its own.
    var normal = vec3<f32>(0.0);
    if (P.riemann != 0u) { normal = wall_normal(xi); }
    let ci = cell_coord(xi);
    var f = vec3<f32>(0.0);
    // The kernel's completeness from the number density, whichever density the pressure
    // follows (dens.w = sigma).
    let completeness_i = particle_mass(vi.w) * di.w / rest_density(vi.w);
    var sums = shift_sums(completeness_i);
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let c = neighbor_cells(ci, o);
        let fluid = fluid_range(c);
        for (var j = fluid.x; j < fluid.y; j++) {
            let d = separation(xi, pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2) {
                let r = sqrt(r2);
                let dj = dens[j];
                let vj = vel[j];
                let dw = kernel_dw(r);
                let p_j = select(dj.z, 0.0, dfsph) - reference_pressure(g, pos[j].xyz);
                let other = Side(1.0 / dj.x, dj.y, p_j, vj.xyz, particle_mu(vj.w), sound_speed(vj.w), rest_density(vj.w));
                f += pair_force(dw, d, r, me, other, true);
                if (P.riemann != 0u && r > 0.0) {
                    f += riemann_pair(dw, d / r, me.u - other.u, me, other);
                }
                if (shifting && r > 0.0) {
                    let cj = particle_mass(vj.w) * dj.w / rest_density(vj.w);
                    shifting_pair(&sums, kernel_w(r) * P.inv_w_dx, other.v, dw, d / r, true, cj, vj.xyz - vi.xyz);
                }
            }
        }
        var walls = vec2<u32>(0u);
        if (walls_act) { walls = wall_range(c); }
        for (var w = walls.x; w < walls.y; w++) {
            let d = separation(xi, wall_pos[w].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2) {
                let r = sqrt(r2);
                let s = wall[w];
                let dw = kernel_dw(r);
                let p_w = select(s.vel_p.w, 0.0, dfsph) - reference_pressure(g, wall_pos[w].xyz);
                let other = Side(s.rho.z, s.rho.x, p_w, s.vel_p.xyz, me.mu, me.c, me.rest);
                f += pair_force(dw, d, r, me, other, wall_viscous);
                // The wall stands still (its ghost velocity is for the viscous term only); the
                // pair acts along the walls' normal, e_n = (e . n) n (forces.rs).
                if (P.riemann != 0u && r > 0.0) {
                    f += riemann_pair(dw, dot(d / r, normal) * normal, me.u, me, other);
                }
                if (shifting && r > 0.0) {
                    shifting_pair(&sums, kernel_w(r) * P.inv_w_dx, other.v, dw, d / r, false, 0.0, vec3<f32>(0.0));
                }
            }
        }
    }
    if (shifting) {
        let sd = shifting_direction(sums, completeness_i);
        shift_out[2u * i] = vec4<f32>(sd[0], 0.0);
        shift_out[2u * i + 1u] = vec4<f32>(sd[1], 0.0);
    }
    // Forces act at the end of the step: batch start + time advanced so far.
    // (w: d phi/dt, written by fick_mixing.wgsl when the scene mixes, or d rho/dt by
    // continuity.wgsl.)
    let m = particle_mass(vi.w);
    acc[i] = vec4<f32>(f / m + g * buoyant_share(me.v, m), 0.0);
}
