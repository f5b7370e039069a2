// Per-workgroup partial reduction of the fluid state (mirrors src/solver/cpu/reduce.rs):
// sums of mass, kinetic, potential and internal energy and compression; maxima of compression, speed,
// acceleration and front; the lowest id failing the divergence guard. A fixed binary tree
// in workgroup memory: the result does not depend on scheduling.

#import common
#import reduction

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> acc: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> ids: array<u32>;
@group(0) @binding(6) var<storage, read_write> partials: array<Partial>;
@group(0) @binding(7) var<storage, read> wall: array<WallState>;
@group(0) @binding(8) var<storage, read> wall_pos: array<vec4<f32>>;

var<workgroup> sh: array<Partial, 256>;

@compute @workgroup_size(256)
fn main(
    @builtin(local_invocation_index) t: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let block = block_index(wid, nwg);
    let i = block * RG + t;
    var me = empty();
    if (i < P.n_fluid) {
        let x = pos[i].xyz;
        let v4 = vel[i];
        let v = v4.xyz;
        let phi = v4.w;
        let a = acc[i].xyz;
        let di = dens[i];
        let rho = di.y;
        let m = particle_mass(phi);
        let v2 = dot(v, v);
        let speed = sqrt(v2);
        let compression = max(rho / rest_density(phi) - 1.0, 0.0);
        let front = dot(x, P.front_dir.xyz);
        me.mass = m;
        me.kinetic = 0.5 * m * v2;
        me.potential = -m * dot(P.gravity.xyz, x);
        me.internal = tait_energy(m, rho, rest_density(phi), P.clamp_negative != 0u) * P.pressure_scale;
        // The ambient reference pressure's share of what the scheme conserves (reduce.rs).
        me.internal += reference_pressure(P.gravity.xyz, x) / di.x * P.pressure_scale;
        me.compression_sum = compression;
        me.compression_max = compression;
        me.speed_max = speed;
        me.accel_max = length(a);
        me.front_max = front;
        if (P.two_phase != 0u) {
            me.phi_sum = phi;
            me.air_sum = 1.0 - phi;
            if (phi > 0.05 && phi < 0.95) { me.mixing_volume = 1.0 / di.x; }
            if (phi >= P.core_phi) { me.core_front = front; }
            if (phi >= P.cloud_phi) {
                me.cloud_front = front;
                me.cloud_top = dot(x, P.up.xyz);
            }
            me.phi_min = phi;
            me.phi_max = phi;
        }
        let finite = is_finite(x.x) && is_finite(x.y) && is_finite(x.z)
            && is_finite(v.x) && is_finite(v.y) && is_finite(v.z)
            && is_finite(a.x) && is_finite(a.y) && is_finite(a.z) && is_finite(phi);
        var code = 0u;
        if (!finite) {
            code = 1u;
        } else if (speed > speed_limit(phi)) {
            code = 2u;
        } else {
            let lo = P.domain_min.xyz - vec3<f32>(P.wall_thickness);
            let hi = P.domain_max.xyz + vec3<f32>(P.wall_thickness);
            let out_x = P.periodic.x == 0u && (x.x < lo.x || x.x > hi.x);
            let out_y = P.periodic.y == 0u && (x.y < lo.y || x.y > hi.y);
            let out_z = P.periodic.z == 0u && (x.z < lo.z || x.z > hi.z);
            if (out_x || out_y || out_z) { code = 3u; }
        }
        if (code != 0u) {
            me.bad_id = ids[i];
            me.bad_code = code;
        }
    }
    // Summation walls store elastic energy too: thread i also adds walls i, i + T, ... (T the
    // threads of the blocks that store a partial), a fixed order.
    if (P.conservative != 0u) {
        let stride = ((P.n_fluid + RG - 1u) / RG) * RG;
        for (var k = i; k < P.n_wall; k += stride) {
            let s = wall[k].rho;
            let mw = particle_mass(s.y);
            me.internal += tait_energy(mw, s.x, rest_density(s.y), true) * P.pressure_scale;
            me.internal += reference_pressure(P.gravity.xyz, wall_pos[k].xyz) * mw / s.x * P.pressure_scale;
        }
    }
    sh[t] = me;
    workgroupBarrier();
    for (var stride = RG / 2u; stride > 0u; stride = stride / 2u) {
        if (t < stride) {
            sh[t] = combine(sh[t], sh[t + stride]);
        }
        workgroupBarrier();
    }
    if (t == 0u && block * RG < P.n_fluid) {
        partials[block] = sh[0];
    }
}
