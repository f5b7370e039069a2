// The reduction record shared by reduce_partials.wgsl and reduce_finish.wgsl (mirrors
// src/solver/reduction.rs; laid out as GpuPartial in src/solver/gpu/params.rs, checked by
// tests/shaders.rs), its combine rule and its identity element.

struct Partial {
    mass: f32,
    kinetic: f32,
    potential: f32,
    compression_sum: f32,
    compression_max: f32,
    speed_max: f32,
    accel_max: f32,
    front_max: f32,
    // The mixture (zero/empty for one phase): sums of phi and 1 - phi, mixing-zone volume,
    // core/cloud fronts, cloud top, phi range.
    phi_sum: f32,
    air_sum: f32,
    mixing_volume: f32,
    core_front: f32,
    cloud_front: f32,
    cloud_top: f32,
    phi_min: f32,
    phi_max: f32,
    bad_id: u32,
    bad_code: u32,
    internal: f32, // elastic energy over the gradient lattice factor
    _pad1: u32,
}

const RG: u32 = 256u;
const NONE: u32 = 0xffffffffu;

fn is_finite(x: f32) -> bool {
    // NaN fails every comparison; infinities exceed the largest finite f32.
    return abs(x) <= 3.4028234e38;
}

fn combine(a: Partial, b: Partial) -> Partial {
    var r: Partial;
    r.mass = a.mass + b.mass;
    r.kinetic = a.kinetic + b.kinetic;
    r.potential = a.potential + b.potential;
    r.internal = a.internal + b.internal;
    r.compression_sum = a.compression_sum + b.compression_sum;
    r.compression_max = max(a.compression_max, b.compression_max);
    r.speed_max = max(a.speed_max, b.speed_max);
    r.accel_max = max(a.accel_max, b.accel_max);
    r.front_max = max(a.front_max, b.front_max);
    r.phi_sum = a.phi_sum + b.phi_sum;
    r.air_sum = a.air_sum + b.air_sum;
    r.mixing_volume = a.mixing_volume + b.mixing_volume;
    r.core_front = max(a.core_front, b.core_front);
    r.cloud_front = max(a.cloud_front, b.cloud_front);
    r.cloud_top = max(a.cloud_top, b.cloud_top);
    r.phi_min = min(a.phi_min, b.phi_min);
    r.phi_max = max(a.phi_max, b.phi_max);
    if (b.bad_id < a.bad_id) {
        r.bad_id = b.bad_id;
        r.bad_code = b.bad_code;
    } else {
        r.bad_id = a.bad_id;
        r.bad_code = a.bad_code;
    }
    return r;
}

fn empty() -> Partial {
    var e: Partial;
    e.front_max = -3.4028234e38;
    e.core_front = -3.4028234e38;
    e.cloud_front = -3.4028234e38;
    e.cloud_top = -3.4028234e38;
    e.phi_min = 3.4028234e38;
    e.phi_max = -3.4028234e38;
    e.bad_id = NONE;
    return e;
}

