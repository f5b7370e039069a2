//! `powder sweep`: ensembles. A sweep file names a base scene and the scene keys to vary
//! (lists, linear or log ranges, seeded Latin-hypercube or random sampling); `powder sweep
//! SWEEP -o DIR` expands it into one scene file per member ([`study`]) and runs the members
//! that need work ([`state`]), each an ordinary `powder simulate` (and `peaks`, `render`),
//! on this machine ([`local`]) or as a Slurm job array ([`slurm`]). `status` says where
//! every member stands; `collect` makes the study's table and probability maps
//! ([`collect`]).

pub mod collect;
pub mod expand;
pub mod local;
pub mod slurm;
pub mod spec;
pub mod state;
pub mod study;

use std::path::PathBuf;

use serde_json::json;

use state::{State, Work};
use study::Study;
use crate::{Error, Result};

/// `powder sweep` on the command line.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub action: Option<Action>,
    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(clap::Subcommand, Debug)]
pub enum Action {
    /// Where every member of a study stands: done, running, failed (with the reason from its
    /// log), interrupted, cut off or missing.
    Status(StatusArgs),
    /// One table of every member (CSV and JSON) and, on a terrain, the probability maps.
    Collect(CollectArgs),
}

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Sweep file (TOML): the base scene, the keys to vary, outputs and resources.
    #[arg(required = true)]
    pub sweep: Option<PathBuf>,
    /// Study directory (created if missing; an existing one of the same sweep is resumed).
    #[arg(short, long, value_name = "DIR", required = true)]
    pub output: Option<PathBuf>,
    /// Run J members at a time on this machine (the default, with J = 1).
    #[arg(long, value_name = "J", conflicts_with = "slurm")]
    pub local: Option<usize>,
    /// Write a Slurm job-array script (DIR/sweep.sbatch) and submit it with sbatch (where
    /// sbatch is on PATH; elsewhere the script is written and the command to submit it said).
    #[arg(long)]
    pub slurm: bool,
    /// With --slurm: write the script and the job list, submit nothing.
    #[arg(long, requires = "slurm")]
    pub dry_run: bool,
    /// With --slurm: wait until every array task has ended (sbatch --wait), then report.
    #[arg(long, requires = "slurm", conflicts_with = "dry_run")]
    pub wait: bool,
    /// Also run again the members that failed (diverged, or a command that failed).
    #[arg(long)]
    pub retry_failed: bool,
    /// No progress bar; only the final report line.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args, Debug)]
pub struct StatusArgs {
    /// Study directory written by `powder sweep -o`.
    pub dir: PathBuf,
    /// The states as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args, Debug)]
pub struct CollectArgs {
    /// Study directory written by `powder sweep -o`.
    pub dir: PathBuf,
}

pub fn run(a: &SweepArgs) -> Result<()> {
    match &a.action {
        Some(Action::Status(s)) => status(s),
        Some(Action::Collect(c)) => {
            let study = Study::open(&c.dir)?;
            let done = collect::collect(&study)?;
            println!(
                "{} of {} members complete -> {}, {}{}{}",
                done.done,
                done.members,
                done.table_csv.display(),
                done.table_json.display(),
                if done.maps.is_empty() { String::new() } else { format!(", {} probability maps", done.maps.len() / 2) },
                if done.plots.is_empty() { String::new() } else { format!(", {} runout plots", done.plots.len()) },
            );
            Ok(())
        }
        None => run_sweep(&a.run),
    }
}

fn run_sweep(a: &RunArgs) -> Result<()> {
    let (Some(sweep), Some(dir)) = (&a.sweep, &a.output) else {
        return Err(Error::input("powder sweep: give the sweep file and -o DIR"));
    };
    if a.local == Some(0) {
        return Err(Error::input("--local 0: give the number of members to run at once (1 or more)"));
    }
    let study = Study::prepare(sweep, dir)?;
    let powder = std::env::current_exe().map_err(|e| Error::Io(format!("cannot find powder's own executable: {e}")))?;
    let states: Vec<State> = study.manifest.members.iter().map(|m| state::of(&study, m)).collect();
    let work: Vec<(study::Member, Work)> = study
        .manifest
        .members
        .iter()
        .zip(&states)
        .map(|(m, s)| (m.clone(), s.work(a.retry_failed)))
        .filter(|(_, w)| *w != Work::Nothing)
        .collect();
    let n = study.manifest.members.len();
    let skipped = n - work.len();
    if a.slurm {
        if work.is_empty() {
            return report(&study, &format!("{n} members, none needs work"));
        }
        let indices: Vec<usize> = work.iter().map(|(m, _)| m.index).collect();
        let res = &study.manifest.resources;
        let script = slurm::write_script(&study, &indices, res.throttle, res)?;
        if a.dry_run {
            println!("{} of {n} members need work -> {} (job list {}); submit it with: sbatch {}", work.len(), script.display(), dir.join(study::JOBS).display(), script.display());
            return Ok(());
        }
        if !slurm::available() && !a.wait {
            println!(
                "{} of {n} members need work -> {}; sbatch is not on PATH here, so nothing was submitted: submit it from a Slurm login node with: sbatch {}",
                work.len(),
                script.display(),
                script.display()
            );
            return Ok(());
        }
        let id = slurm::submit(&script, a.wait)?;
        if !a.wait {
            println!("submitted Slurm job {id}: {} array tasks of {n} members ({skipped} need no work); follow it with: powder sweep status {}", work.len(), dir.display());
            return Ok(());
        }
        return report(&study, &format!("Slurm job {id}"));
    }
    if work.is_empty() {
        return report(&study, &format!("{n} members, none needs work"));
    }
    local::run(&study, &work, a.local.unwrap_or(1), &powder, a.quiet)?;
    report(&study, &format!("ran {} of {n} members here", work.len()))
}

/// The states after a run: one line, and the members not done named (exit 1 when there are
/// any: a study with a failed member is not complete, whether or not anything ran now).
fn report(study: &Study, what: &str) -> Result<()> {
    let states: Vec<State> = study.manifest.members.iter().map(|m| state::of(study, m)).collect();
    println!("{what}: {}", summary(&states));
    let failed: Vec<String> = study
        .manifest
        .members
        .iter()
        .zip(&states)
        .filter(|(_, s)| !matches!(s, State::Done))
        .map(|(m, s)| format!("{} {}{}", m.name, s.word(), s.reason().map(|r| format!(" ({r})")).unwrap_or_default()))
        .collect();
    if failed.is_empty() {
        Ok(())
    } else {
        Err(Error::MembersFailed(format!("sweep: {} of {} members not done: {}", failed.len(), states.len(), failed.join("; "))))
    }
}

/// "3 done, 1 failed".
fn summary(states: &[State]) -> String {
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for s in states {
        match counts.iter_mut().find(|(w, _)| *w == s.word()) {
            Some(c) => c.1 += 1,
            None => counts.push((s.word(), 1)),
        }
    }
    counts.iter().map(|(w, c)| format!("{c} {w}")).collect::<Vec<_>>().join(", ")
}

fn status(a: &StatusArgs) -> Result<()> {
    let study = Study::open(&a.dir)?;
    let rows: Vec<(&study::Member, State)> = study.manifest.members.iter().map(|m| (m, state::of(&study, m))).collect();
    if a.json {
        let members: Vec<_> = rows
            .iter()
            .map(|(m, s)| json!({ "index": m.index, "name": m.name, "state": s.word(), "reason": s.reason() }))
            .collect();
        println!("{}", serde_json::to_string_pretty(&json!({ "members": members })).map_err(|e| Error::Internal(e.to_string()))?);
        return Ok(());
    }
    let width = rows.iter().map(|(m, _)| m.name.len()).max().unwrap_or(4);
    for (m, s) in &rows {
        println!("{:<width$}  {:<15}{}", m.name, s.word(), s.reason().unwrap_or(""));
    }
    let states: Vec<State> = rows.into_iter().map(|(_, s)| s).collect();
    println!("{} members: {}", states.len(), summary(&states));
    Ok(())
}
