// Wendland C2 kernel in 3-D, support 2h; mirrors src/model/kernel.rs.
// A pass imports it as `#import kernel`: the shader builder (src/solver/gpu/shaders) resolves
// that name to the scene's kernel, so only that kernel is compiled in and no pass branches
// on the choice.

#import common

fn kernel_w(r: f32) -> f32 {
    let q = r / P.h;
    if (q >= 2.0) { return 0.0; }
    let t = 1.0 - 0.5 * q;
    return P.kernel_norm * t * t * t * t * (2.0 * q + 1.0);
}

fn kernel_dw(r: f32) -> f32 {
    let q = r / P.h;
    if (q >= 2.0) { return 0.0; }
    let t = 1.0 - 0.5 * q;
    return P.kernel_norm / P.h * (-5.0 * q * t * t * t);
}
