//! The command-line interface (DESIGN.md section 3). Every failure becomes one line on
//! stderr and the documented exit status; nothing here panics on bad input.

use crate::Result;
use clap::{Parser, Subcommand};

/// SPH simulation of snow avalanches on the GPU, recorded as reproducible MCAP logs.
#[derive(Parser, Debug)]
#[command(name = "powder", version, about, long_about = None)]
#[command(after_help = "Exit status: 0 success; 1 diverged run or failed check; 2 unusable input \
(bad scene, unreadable log, no GPU); 130 / 143 interrupted by SIGINT / SIGTERM (the log is finished).")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scene and record it as an MCAP log.
    Simulate(crate::simulate::SimulateArgs),
    /// Summarise a log: channels, run facts, final and extreme diagnostics, drift.
    Inspect(crate::inspect::InspectArgs),
    /// Compare a log's diagnostic curves with a golden file: exit 0 inside every band, 1 not.
    Check(crate::check::CheckArgs),
    /// Write a golden file (reference curves with tolerance bands) from a log.
    Golden(crate::check::GoldenArgs),
    /// Draw a frame of a log as a PNG (--at T) or an animation as a GIF (--from/--to/--fps).
    Render(crate::render::RenderArgs),
    /// Peak flow thickness, velocity and pressure maps of a run on a terrain (.asc, .png),
    /// and the AIMEC runout along a path; along the profile of a 2-D run (.csv, .png).
    Peaks(crate::peaks::PeaksArgs),
    /// Send a log to the Rerun viewer (a running one, a spawned one, or an .rrd file).
    Replay(crate::replay::ReplayArgs),
    /// Measure speed against accuracy: a named study of scenes, resolutions and options.
    Bench(crate::bench::BenchArgs),
    /// Ensembles: expand a sweep file into member scenes and run them here (--local J) or as
    /// a Slurm job array (--slurm); `sweep status DIR`, `sweep collect DIR`.
    Sweep(crate::sweep::SweepArgs),
}

/// Parses the command line and runs it; returns the process exit status.
pub fn main() -> i32 {
    // A file size limit (`ulimit -f`) then makes writes fail with EFBIG, which is reported
    // like a full disk, instead of killing the process with SIGXFSZ.
    // SAFETY: setting a signal's disposition to SIG_IGN before any thread is started.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    quiet_vulkan_device_select();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("powder: {e}");
            e.exit_code()
        }
    }
}

/// Mesa's implicit Vulkan layer `VK_LAYER_MESA_device_select` connects to a Wayland display
/// while the adapters are enumerated, and without a usable `XDG_RUNTIME_DIR` (a server, a
/// container, CI) libwayland prints "error: XDG_RUNTIME_DIR is invalid or not set" for each
/// enumeration, on a run that is fine. Where there is no such directory there is no Wayland
/// session for the layer to consult either, so powder turns it off (`NODEVICE_SELECT=1`,
/// the layer's own switch) unless the user set that variable. The adapter is still chosen
/// by powder (`WGPU_ADAPTER_NAME`, power preference), not by the layer's ordering.
fn quiet_vulkan_device_select() {
    let runtime_dir = std::env::var_os("XDG_RUNTIME_DIR").map(std::path::PathBuf::from);
    if runtime_dir.is_some_and(|d| d.is_dir()) || std::env::var_os("NODEVICE_SELECT").is_some() {
        return;
    }
    // SAFETY: called from `main` before any thread is started, so no other thread reads
    // the environment while it changes.
    unsafe {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
}

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate(a) => crate::simulate::run(&a),
        Command::Inspect(a) => {
            crate::inspect::run(&a.log, a.json, a.csv.as_deref(), a.frame.zip(a.out.as_deref()), a.force)
        }
        Command::Check(a) => crate::check::run_check(&a),
        Command::Golden(a) => crate::check::run_golden(&a),
        Command::Render(a) => crate::render::run(&a),
        Command::Replay(a) => crate::replay::run(&a),
        Command::Peaks(a) => crate::peaks::run(&a),
        Command::Bench(a) => crate::bench::run(&a),
        Command::Sweep(a) => crate::sweep::run(&a),
    }
}
