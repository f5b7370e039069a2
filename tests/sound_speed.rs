//! The sound speed's trade (issue 20): c0 = `sound_speed_factor` times the expected speed U
//! (the free fall over the fluid's height), aiming at a density variation of about
//! (U/c0)^2. `powder inspect` reports the rule, the aim and the largest density error the
//! run reached; here the 2-D Martin & Moyce dam break at a/10 to T = 3.7 (through the
//! surge against the far wall) at c0 = 5, 10 and 20 U shows what c0 buys and costs.

use std::process::Command;

/// The 2-D dam break at a/10 and c0 = `factor` U, with `dissipation` in place of the
/// example's (`None`: the example's own, the Riemann dissipation).
fn run(dir: &std::path::Path, factor: f64, dissipation: Option<&str>) -> serde_json::Value {
    let scene = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/dam_break_2d.toml"))
        .unwrap()
        .replace("sound_speed_factor = 10.0", &format!("sound_speed_factor = {factor:?}"))
        .replace("spacing = 0.00142875", "spacing = 0.005715");
    let scene = match dissipation {
        Some(d) => scene.replace("dissipation = \"riemann\"", d),
        None => scene,
    };
    let tag = if dissipation.is_some() { "alt" } else { "ex" };
    let (path, log) = (dir.join(format!("c{factor}_{tag}.toml")), dir.join(format!("c{factor}_{tag}.mcap")));
    std::fs::write(&path, scene).unwrap();
    let powder = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_powder")).args(args).output().unwrap();
    let o = powder(&["simulate", path.to_str().unwrap(), "-o", log.to_str().unwrap(), "--backend", "cpu", "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = powder(&["inspect", log.to_str().unwrap(), "--json"]);
    let text = powder(&["inspect", log.to_str().unwrap()]);
    let line = String::from_utf8_lossy(&text.stdout).lines().find(|l| l.starts_with("sound")).map(String::from);
    assert!(line.as_deref().is_some_and(|l| l.contains(&format!("{factor} x the expected speed")) && l.contains("the largest reached")), "{line:?}");
    serde_json::from_slice(&o.stdout).unwrap()
}

/// The largest density error and the steps at c0 = 5, 10 and 20 U.
fn series(dir: &std::path::Path, dissipation: Option<&str>) -> (Vec<f64>, Vec<f64>) {
    // U = sqrt(2 g H), H = the column's 0.1143 m plus one spacing (the particles' extent).
    let u = (2.0f64 * 9.81 * (0.1143)).sqrt();
    let mut reached = Vec::new();
    let mut steps = Vec::new();
    for f in [5.0, 10.0, 20.0] {
        let r = run(dir, f, dissipation);
        let c = &r["sound_speed"];
        assert_eq!(c["from"], "factor");
        assert!((c["speed_scale"].as_f64().unwrap() / u - 1.0).abs() < 1e-3, "{c}");
        assert!((c["c0"].as_f64().unwrap() - f * c["speed_scale"].as_f64().unwrap()).abs() < 1e-9, "{c}");
        assert!((c["aimed_density_error"].as_f64().unwrap() - 1.0 / (f * f)).abs() < 1e-12, "{c}");
        let e = c["density_error_max"]["value"].as_f64().unwrap();
        // Each within 4 times its aim, so the aim reads as what a user gets.
        assert!(e < 4.0 / (f * f), "{dissipation:?}, c0 = {f} U: reached {e}, aimed {}", 1.0 / (f * f));
        reached.push(e);
        steps.push(r["outcome"]["final_step"].as_str().unwrap().parse::<f64>().unwrap());
    }
    eprintln!("{dissipation:?}: largest density error {reached:?}, steps {steps:?}");
    assert!(reached[0] > reached[1] && reached[1] > reached[2], "{reached:?}");
    // The acoustic CFL step as 1/c0: 4x the steps over the factor 4, less the share of
    // the step the flow's own speed takes.
    assert!((3.0..4.5).contains(&(steps[2] / steps[0])), "steps vs c0: {steps:?}");
    (reached, steps)
}

/// Weak compressibility says the density error goes as c0^-2 (16x over the factor 4). With
/// Monaghan's artificial viscosity (alpha = 0.02, the example's dissipation before
/// 2026-12-21) the largest error does: measured (CPU reference, deterministic) 10.9 %,
/// 2.17 %, 0.610 % (2.7, 2.2 and 2.4 times the aim: the largest is one particle in the
/// surge, not the mean), 17.9x; 983, 1787, 3393 steps (0.698 % and 15.6x with the third
/// wall layer, which that particle came close enough to feel). Bound 10-25x. With the example's
/// Riemann dissipation, which acts on each pair's approach in the surge, the surge's peak
/// falls less steeply: 3.56 %, 1.33 %, 0.647 %, 5.5x (0.9, 1.3 and 2.6 times the aim);
/// bound 4-8x, so a change that made it follow c0 less or more is seen.
#[test]
fn the_density_error_falls_as_the_square_of_the_sound_speed_and_the_steps_grow_with_it() {
    let d = tempfile::tempdir().unwrap();
    let (av, _) = series(d.path(), Some("artificial_viscosity = 0.02"));
    assert!((10.0..25.0).contains(&(av[0] / av[2])), "density error vs c0 with artificial viscosity: {av:?}");
    let (riemann, _) = series(d.path(), None);
    assert!((4.0..8.0).contains(&(riemann[0] / riemann[2])), "density error vs c0 with the Riemann dissipation: {riemann:?}");
}
