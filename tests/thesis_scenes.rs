//! The seed thesis's four scenes (its Figures 5.0.1-5.0.4) run to completion in both
//! formulations at CI size, and show the difference the README describes: in this project's
//! formulation a uniform mixture stays uniform and keeps its mass; in the seed's, the
//! non-difference SPH forms of grad rho and lap rho act at the free surface, so phi drifts
//! away from its uniform value and the mixture's mass changes.
use crate::common;

use common::*;
use powder::record::{LogReader, LogWriter};
use powder::scene::{Formulation, resolve::Overrides};
use powder::simulate::driver;
use powder::solver::BackendKind;
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;

fn run(name: &str, formulation: Formulation, dir: &std::path::Path) -> LogReader {
    let text = std::fs::read_to_string(repo().join("examples").join(name)).unwrap();
    let ov = Overrides { particles: Some(512), until: Some(0.1), formulation: Some(formulation), ..Default::default() };
    let res = resolve(&text, &ov);
    // The powder formulation on the GPU path, the thesis's on the CPU (its only backend).
    let kind = match formulation {
        Formulation::Powder => BackendKind::Gpu,
        Formulation::Thesis => BackendKind::Cpu,
        Formulation::Dfsph => unreachable!("the divergence-free solve refuses a mixture"),
    };
    let mut b = open(kind, &res);
    let path = dir.join(format!("{name}-{formulation:?}.mcap"));
    let log = LogWriter::create(&path, &BTreeMap::new(), name, text.as_bytes(), &res.to_json()).unwrap();
    driver::run(b.as_mut(), &res, log, &driver::NoProgress, &AtomicBool::new(false))
        .unwrap_or_else(|e| panic!("{name} ({formulation:?}) did not complete: {e}"));
    LogReader::open(&path).unwrap()
}

/// Bounds. Powder formulation (GPU, f32): total mass to 1e-6 (f32 sums), phi to 1e-6 of its
/// value (a uniform field has zero difference-form Laplacian; only rounding moves it). Thesis
/// formulation: phi must spread by more than 1e-3 (measured: 0.14-0.37 after 0.1 s), the
/// surface artefact that its conclusion reports as an over-expanding cloud.
#[test]
fn thesis_scenes_run_in_both_formulations() {
    let dir = tempfile::tempdir().unwrap();
    for (name, phi0) in
        [("thesis_fig501.toml", 0.4), ("thesis_fig502.toml", 0.4), ("thesis_fig503.toml", 0.3), ("thesis_fig504.toml", 1.0)]
    {
        for formulation in [Formulation::Powder, Formulation::Thesis] {
            let log = run(name, formulation, dir.path());
            let d = log.diagnostics().unwrap();
            let (first, last) = (&d[0], d.last().unwrap());
            assert!((last.t - 0.1).abs() < 1e-9, "{name} {formulation:?} stopped at {}", last.t);
            let dm = (last.total_mass - first.total_mass) / first.total_mass;
            let (lo, hi) = (last.phi_min.unwrap(), last.phi_max.unwrap());
            eprintln!(
                "{name} {formulation:?}: {} steps, front {:.3} m, mass drift {dm:.2e}, phi in [{lo:.4}, {hi:.4}]",
                last.step, last.core_front.unwrap()
            );
            match formulation {
                Formulation::Powder => {
                    assert!(dm.abs() < 1e-6, "{name}: mass drifted by {dm:.2e}");
                    assert!((lo - phi0).abs() < 1e-6 && (hi - phi0).abs() < 1e-6, "{name}: phi left {phi0}: [{lo}, {hi}]");
                }
                Formulation::Thesis => {
                    assert!(hi - lo > 1e-3, "{name}: the thesis formulation kept phi uniform ([{lo}, {hi}])");
                }
                Formulation::Dfsph => unreachable!(),
            }
        }
    }
}
