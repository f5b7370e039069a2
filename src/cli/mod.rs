//! The command-line interface (DESIGN.md section 3). Every failure becomes one line on
//! stderr and the documented exit status; nothing here panics on bad input.

mod progress;
mod simulate;

use crate::Result;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// SPH simulation of snow avalanches on the GPU, recorded as reproducible MCAP logs.
#[derive(Parser, Debug)]
#[command(name = "powder", version, about, long_about = None)]
#[command(after_help = "Exit status: 0 success; 1 diverged run or failed check; 2 unusable input \
(bad scene, unreadable log, no GPU); 130 interrupted (the log is finished).")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scene and record it as an MCAP log.
    Simulate(SimulateArgs),
    /// Summarise a log: channels, run facts, final and extreme diagnostics, drift.
    Inspect(InspectArgs),
    /// Compare a log's diagnostic curves with a golden file: exit 0 inside every band, 1 not.
    Check(crate::check::CheckArgs),
    /// Write a golden file (reference curves with tolerance bands) from a log.
    Golden(crate::check::GoldenArgs),
    /// Draw a frame of a log as a PNG (--at T) or an animation as a GIF (--from/--to/--fps).
    Render(crate::render::RenderArgs),
    /// Peak flow thickness, velocity and pressure maps of a run on a terrain (.asc, .png),
    /// and the AIMEC runout along a path.
    Peaks(crate::peaks::PeaksArgs),
    /// Send a log to the Rerun viewer (a running one, a spawned one, or an .rrd file).
    Replay(crate::replay::ReplayArgs),
    /// Measure speed against accuracy: a named study of scenes, resolutions and options.
    Bench(crate::bench::BenchArgs),
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendKind {
    /// wgpu compute shaders (f32); any Vulkan/Metal/DX12 adapter, or Mesa lavapipe.
    Gpu,
    /// The CPU reference solver (f64, rayon).
    Cpu,
}

#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// Scene file (TOML), e.g. examples/dam_break.toml.
    pub scene: PathBuf,
    /// Output log (MCAP).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Simulated time to run [s] (overrides output.end_time).
    #[arg(long, value_name = "SECONDS")]
    pub until: Option<f64>,
    /// Rescale the resolution to about N fluid particles.
    #[arg(long, value_name = "N")]
    pub particles: Option<u64>,
    /// Solver backend.
    #[arg(long, value_enum, default_value = "gpu")]
    pub backend: BackendKind,
    /// Interval between particle frames [s] (overrides output.frame_every).
    #[arg(long, value_name = "SECONDS")]
    pub frame_every: Option<f64>,
    /// Discretisation (overrides numerics.formulation): this project's, or the seed
    /// thesis's algorithm for comparison (CPU only).
    #[arg(long, value_enum)]
    pub formulation: Option<crate::scene::Formulation>,
    /// After the run, take N more steps timing every pass (GPU timestamp queries, or the
    /// wall clock on the CPU) and print each pass's cost per step. The log is not changed.
    #[arg(long, value_name = "N")]
    pub profile: Option<u32>,
    /// Also stream the run live to a Rerun viewer over gRPC while writing the log (default
    /// URL rerun+http://127.0.0.1:9876/proxy; start the viewer first with `rerun`).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = crate::replay::viewer::DEFAULT_URL)]
    pub rerun: Option<String>,
    /// Also write every particle frame as a protobuf foxglove.PointCloud on
    /// /foxglove/particles, so Foxglove and Rerun's MCAP import open the log without powder.
    #[arg(long)]
    pub foxglove: bool,
    /// Overwrite the output log if it exists (without this an existing file is refused).
    #[arg(long)]
    pub force: bool,
    /// No progress bar, no summary line.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args, Debug)]
pub struct InspectArgs {
    /// Log file (MCAP) written by `powder simulate`.
    pub log: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also write every diagnostics sample as CSV to FILE.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Export the particle frame nearest to this time [s] (with --out).
    #[arg(long, value_name = "T", requires = "out", allow_hyphen_values = true)]
    pub frame: Option<f64>,
    /// File for --frame: .csv, .ply, .vtp (ParaView PolyData) or .vtu (UnstructuredGrid).
    #[arg(long, value_name = "FILE", requires = "frame")]
    pub out: Option<PathBuf>,
    /// Overwrite the --csv and --out files if it exists (without this an existing file is refused).
    #[arg(long)]
    pub force: bool,
}

/// Parses the command line and runs it; returns the process exit status.
pub fn main() -> i32 {
    // A file size limit (`ulimit -f`) then makes writes fail with EFBIG, which is reported
    // like a full disk, instead of killing the process with SIGXFSZ.
    // SAFETY: setting a signal's disposition to SIG_IGN before any thread is started.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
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

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate(a) => simulate::run(&a),
        Command::Inspect(a) => {
            crate::inspect::run(&a.log, a.json, a.csv.as_deref(), a.frame.zip(a.out.as_deref()), a.force)
        }
        Command::Check(a) => crate::check::run_check(&a),
        Command::Golden(a) => crate::check::run_golden(&a),
        Command::Render(a) => crate::render::run(&a),
        Command::Replay(a) => crate::replay::run(&a),
        Command::Peaks(a) => crate::peaks::run(&a),
        Command::Bench(a) => crate::bench::run(&a),
    }
}

/// The command line as recorded in logs: arguments after the program name, so the same
/// command gives the same bytes wherever the binary lives.
pub(crate) fn command_line() -> String {
    std::env::args().skip(1).collect::<Vec<_>>().join(" ")
}
