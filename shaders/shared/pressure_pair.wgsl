// The pressure term of one pair, shared by forces.wgsl and basal_friction.wgsl (the bed
// normal load is the walls' share of the same force).

#import common

// One pair's pressure contribution to m_i a_i, e the unit vector from j to i, each side's
// volume, density and pressure (mirrors pressure_pair in src/solver/cpu/forces.rs).
// P.conservative picks the variational form (p_a V_a^2 + p_b V_b^2), else Hu & Adams's
// (V_a^2 + V_b^2) with the density-weighted pressure.
fn pressure_pair(dw: f32, e: vec3<f32>, va: f32, rho_a: f32, p_a: f32, vb: f32, rho_b: f32, p_b: f32) -> vec3<f32> {
    if (P.conservative != 0u) {
        return -(va * va * p_a + vb * vb * p_b) * dw * P.pressure_scale * e;
    }
    let p_ij = (rho_b * p_a + rho_a * p_b) / (rho_a + rho_b);
    return -(va * va + vb * vb) * p_ij * dw * P.pressure_scale * e;
}
