//! The `simulate` progress bar: sim time, steps, dt, particle-steps per second and ETA.
//! Hidden when stderr is not a terminal or with `--quiet`.

use super::driver::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

pub struct Bar {
    bar: ProgressBar,
    end: f64,
    particles: usize,
    start: Instant,
}

impl Bar {
    pub fn new(end: f64, particles: usize, quiet: bool) -> Bar {
        let bar = ProgressBar::new(1000);
        if quiet || !std::io::stderr().is_terminal() {
            bar.set_draw_target(ProgressDrawTarget::hidden());
        }
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {percent:>3}% {msg} ETA {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Bar { bar, end, particles, start: Instant::now() }
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Progress for Bar {
    fn update(&self, t: f64, step: u64, dt: f64) {
        let secs = self.start.elapsed().as_secs_f64().max(1e-9);
        let rate = step as f64 * self.particles as f64 / secs;
        self.bar.set_position(((t / self.end) * 1000.0).round() as u64);
        self.bar.set_message(format!("t {t:.4}/{:.4} s  step {step}  dt {dt:.2e} s  {rate:.3e} particle-steps/s", self.end));
    }
}
