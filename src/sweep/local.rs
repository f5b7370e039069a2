//! `--local J`: the members that need work, J at a time on this machine, each its ordinary
//! `powder` commands as child processes in the study directory (their console text into
//! NAME.out), with a progress bar over members. SIGINT or SIGTERM to the sweep is passed on
//! to the running members as SIGTERM (each finishes its log, which the next run of the
//! sweep starts again) and no further member starts.

use std::collections::VecDeque;
use std::fs::File;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use indicatif::{ProgressBar, ProgressStyle};

use super::state::Work;
use super::study::{Member, Study};
use crate::{Error, Result};

/// How one member's run ended.
pub struct Ran {
    pub index: usize,
    /// None: every command succeeded; else the first that did not, with its status.
    pub failure: Option<String>,
}

/// Runs `work` (member, what to run) with `jobs` members at a time; returns each member's
/// result in member order.
pub fn run(study: &Study, work: &[(Member, Work)], jobs: usize, powder: &Path, quiet: bool) -> Result<Vec<Ran>> {
    let queue: Mutex<VecDeque<&(Member, Work)>> = Mutex::new(work.iter().collect());
    let results = Mutex::new(Vec::new());
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(work.len() as u64) };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} members {msg}")
            .map_err(|e| Error::Internal(e.to_string()))?
            .progress_chars("=> "),
    );
    let running = Mutex::new(Vec::<String>::new());
    let interrupt = Arc::new(AtomicBool::new(false));
    crate::simulate::signals::install(&interrupt);
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1).min(work.len().max(1)) {
            s.spawn(|| {
                loop {
                    if interrupt.load(Ordering::SeqCst) {
                        break;
                    }
                    let Some((m, w)) = queue.lock().unwrap().pop_front() else { break };
                    {
                        let mut r = running.lock().unwrap();
                        r.push(m.name.clone());
                        bar.set_message(r.join(" "));
                    }
                    let failure = run_member(study, m, *w, powder, &interrupt).err();
                    if let Some(f) = &failure {
                        bar.println(format!("powder: sweep: member {} failed: {f}", m.name));
                    }
                    results.lock().unwrap().push(Ran { index: m.index, failure });
                    let mut r = running.lock().unwrap();
                    r.retain(|n| *n != m.name);
                    bar.set_message(r.join(" "));
                    bar.inc(1);
                }
            });
        }
    });
    bar.finish_and_clear();
    if interrupt.load(Ordering::SeqCst) {
        return Err(Error::Interrupted(crate::simulate::signals::received()));
    }
    let mut results = results.into_inner().unwrap();
    results.sort_by_key(|r| r.index);
    Ok(results)
}

/// Runs one member's commands in order, stopping at the first that fails (its status and
/// the last line of its console text are the error).
fn run_member(study: &Study, m: &Member, work: Work, powder: &Path, interrupt: &AtomicBool) -> std::result::Result<(), String> {
    let (simulate, post) = study.commands(m, powder);
    let out_path = study.dir.join(m.out());
    let done = study.dir.join(m.done());
    let _ = std::fs::remove_file(&done);
    let mut commands = Vec::new();
    if work == Work::All {
        commands.push(simulate);
    }
    commands.extend(post.iter().cloned());
    for (i, c) in commands.iter().enumerate() {
        // The first command starts the console text afresh, the others append to it.
        let out = if i == 0 { File::create(&out_path) } else { File::options().append(true).open(&out_path) }
            .map_err(|e| format!("{}: {e}", out_path.display()))?;
        let err = out.try_clone().map_err(|e| e.to_string())?;
        let mut child = Command::new(&c[0])
            .args(&c[1..])
            .current_dir(&study.dir)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", c[0]))?;
        let mut told = false;
        let status = loop {
            match child.try_wait().map_err(|e| e.to_string())? {
                Some(s) => break s,
                None => {
                    if interrupt.load(Ordering::SeqCst) && !told {
                        // SAFETY: a signal to our own child, by its pid; no memory is passed.
                        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
                        told = true;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(50));
                }
            }
        };
        if !status.success() {
            let text = std::fs::read_to_string(&out_path).unwrap_or_default();
            let last = text.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("").trim().to_string();
            let code = status.code().map_or_else(|| "killed by a signal".to_string(), |c| format!("exit status {c}"));
            return Err(format!("powder {} ({code}): {last}", c[1]));
        }
    }
    if !post.is_empty() {
        std::fs::write(&done, b"").map_err(|e| format!("{}: {e}", done.display()))?;
    }
    Ok(())
}
