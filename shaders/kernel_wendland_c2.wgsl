// Wendland C2 kernel in 3-D, support 2h; mirrors src/model/kernel.rs.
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
