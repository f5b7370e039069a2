// Delta-plus particle shifting (mirrors src/solver/cpu/shifting.rs, which explains the
// scheme): forces.wgsl accumulates the sums over the pairs it visits and stores the shift
// direction and velocity correction; kick_drift.wgsl scales them by the step's largest
// speed and moves the particle.

#import common

// The anti-pairing weight R, the isolated and free-surface kernel completeness thresholds
// and the cap on one step's shift in particle spacings (shifting.rs: R, ISOLATED, SURFACE,
// MAX_SHIFT).
const SHIFT_R: f32 = 0.2;
const SHIFT_ISOLATED: f32 = 0.55;
const SHIFT_SURFACE: f32 = 0.9;

struct ShiftSums {
    s: vec3<f32>,        // sum_j V_j (1 + R (W_ij/W(dx))^4) grad W_ij
    n: vec3<f32>,        // sum_j V_j grad W_ij
    completeness_min: f32,
    gv0: vec3<f32>,      // f_G grad v_x, grad v_y, grad v_z (fluid neighbours)
    gv1: vec3<f32>,
    gv2: vec3<f32>,
}

fn shift_sums(completeness_i: f32) -> ShiftSums {
    return ShiftSums(vec3<f32>(0.0), vec3<f32>(0.0), completeness_i, vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
}

// Adds a pair (mirrors shifting_pair): w_ratio = W(r)/W(dx), vj the neighbour's volume,
// dw = dW/dr, e the unit vector from j to i; `fluid` with the neighbour's completeness and
// v_j - v_i, false for a wall.
fn shifting_pair(sums: ptr<function, ShiftSums>, w_ratio: f32, vj: f32, dw: f32, e: vec3<f32>, fluid: bool, completeness_j: f32, dv: vec3<f32>) {
    let w2 = w_ratio * w_ratio;
    let b = vj * dw;
    (*sums).s += b * (1.0 + SHIFT_R * w2 * w2) * e;
    (*sums).n += b * e;
    if (fluid) {
        (*sums).completeness_min = min((*sums).completeness_min, completeness_j);
        (*sums).gv0 += b * dv.x * e;
        (*sums).gv1 += b * dv.y * e;
        (*sums).gv2 += b * dv.z * e;
    }
}

// The shift direction (free-surface rules applied) and the velocity change per unit of it
// (mirrors shifting_direction), as two vectors.
fn shifting_direction(sums: ShiftSums, completeness_i: f32) -> array<vec3<f32>, 2> {
    var dir = sums.s;
    let nn = dot(sums.n, sums.n);
    if (completeness_i < SHIFT_ISOLATED) {
        dir = vec3<f32>(0.0);
    } else if (sums.completeness_min < SHIFT_SURFACE && nn > 0.0) {
        dir = sums.s - dot(sums.s, sums.n) / nn * sums.n;
    }
    let dv = vec3<f32>(dot(sums.gv0, dir), dot(sums.gv1, dir), dot(sums.gv2, dir)) * P.pressure_scale;
    return array<vec3<f32>, 2>(dir, dv);
}

// The shift and velocity change of a step whose largest speed is speed_max (mirrors shift):
// -D dir and -D dv, D = shift_scale speed_max, capped so that |dr| <= shift_cap.
fn shift(dir: vec3<f32>, dv: vec3<f32>, speed_max: f32) -> array<vec3<f32>, 2> {
    var d = P.shift_scale * speed_max;
    let len = d * length(dir);
    if (len > P.shift_cap) { d = d * P.shift_cap / len; }
    return array<vec3<f32>, 2>(-d * dir, -d * dv);
}
