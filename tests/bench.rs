//! `powder bench` at its smoke size: every study runs, the table has the rows the study
//! defines, every number is finite, the plots are written. No timing is asserted (shared,
//! noisy machines): only that timings exist and are positive.

use std::path::Path;
use std::process::Command;

fn bench(dir: &Path, args: &[&str]) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(["bench"])
        .args(args)
        .args(["--size", "smoke", "-o", "out", "--quiet"])
        .current_dir(dir)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(dir.join("out/bench.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn rows<'a>(v: &'a serde_json::Value, study: &str) -> Vec<&'a serde_json::Value> {
    v.as_array().unwrap().iter().filter(|r| r["study"] == study).collect()
}

#[test]
fn validation_study_on_the_cpu_gives_every_row_with_finite_values() {
    let dir = tempfile::tempdir().unwrap();
    let v = bench(dir.path(), &["validation", "--backend", "cpu"]);
    // dam-break: 2 resolutions + 8 variants (thesis and dfsph are CPU only); dimensions: 2-D and
    // slab at one resolution; hydrostatic 2 + 2; diffusion 2 + 1; gravity-current 2 + 3;
    // taylor-green 2 + 4.
    assert_eq!(rows(&v, "dam-break").len(), 10);
    assert_eq!(rows(&v, "dimensions").len(), 2);
    assert_eq!(rows(&v, "hydrostatic").len(), 4);
    assert_eq!(rows(&v, "diffusion").len(), 3);
    assert_eq!(rows(&v, "gravity-current").len(), 5);
    assert_eq!(rows(&v, "taylor-green").len(), 6);
    for r in v.as_array().unwrap() {
        for k in ["error", "wall_seconds", "particle_steps_per_second", "bytes_per_particle", "readback_share", "write_share"] {
            let x = r[k].as_f64().unwrap_or(f64::NAN);
            assert!(x.is_finite() && x >= 0.0, "{} {}: {k} = {}", r["study"], r["variant"], r[k]);
        }
        assert!(r["wall_seconds"].as_f64().unwrap() > 0.0 && r["steps"].as_u64().unwrap() > 0);
        // Per-pass costs: both backends time their passes; the seed thesis's solver does not.
        if r["formulation"] != "thesis" {
            assert!(!r["passes"].as_array().unwrap().is_empty(), "per-pass costs measured: {r}");
        }
    }
    let variants: Vec<&str> = rows(&v, "dam-break").iter().map(|r| r["variant"].as_str().unwrap()).collect();
    for want in ["base", "cubic-spline", "h-1.6dx", "cfl-0.125", "artificial-viscosity", "thesis", "dfsph", "c0-5U", "c0-20U"] {
        assert!(variants.contains(&want), "{want} missing from {variants:?}");
    }
    // The sound speed's trade at the middle resolution: half the default c0 takes fewer
    // steps and compresses the fluid more, twice takes more and compresses it less (the
    // density error as c0^-2; tests/sound_speed.rs measures the ratios).
    let at_mid = |name: &str| -> (f64, f64, f64) {
        let r = rows(&v, "dam-break").into_iter().filter(|r| r["variant"] == name).last().unwrap();
        (r["sound_speed"].as_f64().unwrap(), r["steps"].as_f64().unwrap(), r["density_error_max"].as_f64().unwrap())
    };
    let mid = rows(&v, "dam-break").iter().filter(|r| r["variant"] == "c0-5U").map(|r| r["across"].clone()).next().unwrap();
    let base = rows(&v, "dam-break").into_iter().find(|r| r["variant"] == "base" && r["across"] == mid).unwrap();
    let b = (base["sound_speed"].as_f64().unwrap(), base["steps"].as_f64().unwrap(), base["density_error_max"].as_f64().unwrap());
    let (lo, hi) = (at_mid("c0-5U"), at_mid("c0-20U"));
    assert!((lo.0 / b.0 - 0.5).abs() < 1e-9 && (hi.0 / b.0 - 2.0).abs() < 1e-9, "c0: {lo:?} {b:?} {hi:?}");
    assert!(lo.1 < b.1 && b.1 < hi.1, "steps: {lo:?} {b:?} {hi:?}");
    assert!(lo.2 > b.2 && b.2 > hi.2 && hi.2 > 0.0, "density error: {lo:?} {b:?} {hi:?}");
    // The errors are the validation tests' measures. The diffusion error falls with
    // resolution, at the order its central Laplacian gives: measured 0.0117 at 10 across and
    // 0.0054 at 14, order 2.31 (CPU, this machine; deterministic). Above 1.5: an error
    // that falls only at first order (an inconsistent discretisation of the mixing term)
    // fails it, which "falls at all" would let through.
    let d = rows(&v, "diffusion");
    let base: Vec<(f64, f64)> = d.iter().filter(|r| r["variant"] == "base").map(|r| (r["spacing"].as_f64().unwrap(), r["error"].as_f64().unwrap())).collect();
    assert_eq!(base.len(), 2, "{base:?}");
    assert!(base[1].1 < base[0].1, "diffusion error falls with resolution: {base:?}");
    let order = (base[0].1 / base[1].1).ln() / (base[0].0 / base[1].0).ln();
    assert!(order > 1.5, "diffusion error order {order:.2} (measured 2.31): {base:?}");
    // The dam break's front error (the slab, T <= 1.2, a/8 and a/10) stays within the
    // dam-break test's 10 % bound: measured 8.2 % and 8.0 % (base), 8.1 % (cubic spline),
    // 8.6 % (h = 1.6 dx), 8.0 % (cfl 0.125, artificial viscosity), 7.9 % (dfsph, in 32 steps
    // where the base takes 556); a wrong wall or pressure term gives
    // tens of percent. The seed thesis's formulation is the exception, measured 16.9 %: the
    // study exists to show that, so it is bounded on its own, at 25 %.
    for r in rows(&v, "dam-break") {
        let (e, thesis) = (r["error"].as_f64().unwrap(), r["variant"] == "thesis");
        let bound = if thesis { 0.25 } else { 0.10 };
        assert!(e < bound, "dam-break {} at n = {}: front error {:.1} % (bound {:.0} %)", r["variant"], r["across"], e * 100.0, bound * 100.0);
    }
    // The gravity current's error is |Fr/0.5 - 1|: a front that moved and is not faster
    // than Benjamin allows by half (at H/8 and T = 1.5 the fit is rough).
    for r in rows(&v, "gravity-current") {
        let e = r["error"].as_f64().unwrap();
        assert!(e < 0.5, "gravity-current {}: Froude error {e}", r["variant"]);
    }
    let gc: Vec<&str> = rows(&v, "gravity-current").iter().map(|r| r["variant"].as_str().unwrap()).collect();
    for want in ["base", "no-reference", "conservative", "artificial-viscosity"] {
        assert!(gc.contains(&want), "{want} missing from {gc:?}");
    }
    // The Taylor-Green vortex's largest speed against its exact decay, at L/16 to t = 0.2 s
    // (CPU, deterministic): the example's carried density with the cubic spline at h/dx =
    // 1.6 measured 3.7 %, the summed density 10.2 %, the default kernel and smoothing ratio
    // 6.7 %, no shifting 11 %: the trades the study exists to show; a study whose variants
    // did not change the scene, or a score that ignored the noise, fails here.
    let tg: Vec<(&str, f64)> = rows(&v, "taylor-green").iter().map(|r| (r["variant"].as_str().unwrap(), r["error"].as_f64().unwrap())).collect();
    let score = |name: &str| tg.iter().filter(|(v, _)| *v == name).map(|&(_, e)| e).last().unwrap_or_else(|| panic!("{name} missing from {tg:?}"));
    for want in ["base", "wendland-c2", "no-shifting", "summation"] {
        assert!(score(want) < 0.2, "taylor-green {want}: largest-speed error {}", score(want));
    }
    assert!(score("summation") > 2.0 * score("base"), "the carried density's trade: {tg:?}");
    assert!(score("defaults") > 1.5 * score("base"), "the smoothing ratio's trade: {tg:?}");
    let md = std::fs::read_to_string(dir.path().join("out/bench.md")).unwrap();
    assert!(md.contains("| variant | backend | n |") && md.contains("observed convergence order"));
    assert!(md.contains("2-D against the periodic slab") && md.contains("| cpu | 8 | 8.0 |"), "the 2-D/slab ratios: {md}");
    for s in ["dam-break", "dimensions", "hydrostatic", "diffusion", "gravity-current", "taylor-green"] {
        for p in ["pareto", "convergence"] {
            let f = dir.path().join(format!("out/{s}-{p}.png"));
            assert!(std::fs::metadata(&f).map(|m| m.len() > 1000).unwrap_or(false), "{} written", f.display());
        }
    }
    let csv = std::fs::read_to_string(dir.path().join("out/bench.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 30);
}

#[test]
fn diffusion_study_on_the_gpu_path() {
    let dir = tempfile::tempdir().unwrap();
    let v = bench(dir.path(), &["diffusion", "--backend", "gpu"]);
    let r = rows(&v, "diffusion");
    assert_eq!(r.len(), 3);
    for row in r {
        assert_eq!(row["backend"], "gpu");
        assert!(row["error"].as_f64().unwrap() < 0.05, "{row}");
        assert!(row["bytes_per_particle"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn unknown_study_is_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_powder")).args(["bench", "sloshing"]).current_dir(dir.path()).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("no such study") && err.contains("dam-break"), "{err}");
}
