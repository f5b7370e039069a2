// The pressure term of one pair, shared by forces.wgsl and basal_friction.wgsl (the bed
// normal load is the walls' share of the same force).

#import common

// One pair's pressure contribution to m_i a_i, e the unit vector from j to i, each side's
// volume, density and pressure, and `unlike` (common.wgsl) of their materials (mirrors
// pressure_pair in src/solver/cpu/forces.rs). P.conservative picks the variational form
// (p_a V_a^2 + p_b V_b^2), each side's pressure moved toward the density-weighted one by
// `unlike`, else Hu & Adams's (V_a^2 + V_b^2) with the density-weighted pressure.
fn pressure_pair(dw: f32, e: vec3<f32>, va: f32, rho_a: f32, p_a: f32, vb: f32, rho_b: f32, p_b: f32, unlike: f32) -> vec3<f32> {
    let p_ij = (rho_b * p_a + rho_a * p_b) / (rho_a + rho_b);
    if (P.conservative != 0u) {
        var pa = p_a;
        var pb = p_b;
        if (unlike > 0.0) {
            pa = p_a + unlike * (p_ij - p_a);
            pb = p_b + unlike * (p_ij - p_b);
        }
        return -(va * va * pa + vb * vb * pb) * dw * P.pressure_scale * e;
    }
    return -(va * va + vb * vb) * p_ij * dw * P.pressure_scale * e;
}
