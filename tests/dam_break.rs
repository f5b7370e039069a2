//! Dam break on the GPU path against the experiment of Martin & Moyce (1952), "An
//! experimental study of the collapse of liquid columns on a rigid horizontal plane",
//! Phil. Trans. R. Soc. Lond. A 244(882) 312-324, Table 2 (n^2 = 2, a = 2.25 in), as
//! transcribed in tests/data/martin_moyce_1952_front.csv.
//!
//! Dimensionless front Z = x_front / a against T = t sqrt(2 g / a). The experiment's gate
//! took time to lift, so its clock starts early: as is common practice (see the data file),
//! the simulated time is shifted by dT = +0.175 before comparing, i.e. Z_sim(T - 0.175) is
//! compared with Z_exp(T). Without the shift the simulated front leads by up to ~17 %.
mod common;

use common::*;
use powder::scene::resolve::Overrides;

use powder::bench::reference::{GATE_SHIFT, interp, martin_moyce};

#[test]
fn front_follows_martin_moyce() {
    // Test resolution a/16 (the bundled example runs at a/20).
    let text = scene_text("dam_break.toml", &[("spacing = 0.0028575", "spacing = 0.00357188")]);
    let a: f64 = 0.05715;
    let g: f64 = 9.81;
    let t_scale = (2.0 * g / a).sqrt();
    let res = resolve(&text, &Overrides { until: Some(3.05 / t_scale), ..Default::default() });
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(Which::Gpu, &res, &text, dir.path(), "dam_break");
    let diags = log.diagnostics().unwrap();
    let front: Vec<(f64, f64)> = diags.iter().map(|d| (d.t * t_scale, d.front_position / a)).collect();

    let mut worst: f64 = 0.0;
    const SHIFT: f64 = GATE_SHIFT;
    for (t_exp, z_exp) in martin_moyce().into_iter().filter(|&(t, _)| t > SHIFT && t <= 3.0) {
        let z = interp(&front, t_exp - SHIFT);
        let err = (z - z_exp) / z_exp;
        eprintln!("T = {t_exp:.2}: Z sim {z:.3}, experiment {z_exp:.2}, error {:+.1} %", err * 100.0);
        worst = worst.max(err.abs());
    }
    // 10 %: the bound at test resolution; the front of a 16-particle-wide column is
    // resolved to one spacing (a/16 = 6 % of a), and the experiment's own scatter is ~5 %.
    assert!(worst < 0.10, "front deviates from Martin & Moyce by {:.1} %", worst * 100.0);
}
