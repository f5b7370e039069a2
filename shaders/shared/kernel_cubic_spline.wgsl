// Cubic B-spline (M4) kernel in 3-D, support 2h; mirrors src/model/kernel.rs.
// A pass imports it as `#import kernel`: the shader builder (src/solver/gpu/shaders) resolves
// that name to the scene's kernel, so only that kernel is compiled in and no pass branches
// on the choice.

#import common

fn kernel_w(r: f32) -> f32 {
    let q = r / P.h;
    if (q >= 2.0) { return 0.0; }
    if (q < 1.0) { return P.kernel_norm * (1.0 - 1.5 * q * q + 0.75 * q * q * q); }
    let t = 2.0 - q;
    return P.kernel_norm * 0.25 * t * t * t;
}

fn kernel_dw(r: f32) -> f32 {
    let q = r / P.h;
    if (q >= 2.0) { return 0.0; }
    if (q < 1.0) { return P.kernel_norm / P.h * (-3.0 * q + 2.25 * q * q); }
    let t = 2.0 - q;
    return P.kernel_norm / P.h * (-0.75 * t * t);
}
