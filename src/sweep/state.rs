//! Where a member stands, read from its files alone (so it works for any executor): its log
//! (outcome, summary, write lock), its done marker and its console text.

use std::path::Path;

use super::study::{Member, Study};
use crate::record::{LogReader, METADATA_OUTCOME};

#[derive(Clone, Debug, PartialEq)]
pub enum State {
    /// Its log is complete (outcome "completed") and so are its outputs.
    Done,
    /// Its log is being written now (a process holds the log's lock).
    Running,
    /// The log is complete but the outputs after it (peaks, render) are not.
    Outputs,
    /// The run stopped on its own: diverged, or failed (the reason from its log or its
    /// console text). Run again only when asked (`--retry-failed`): it would stop again.
    Failed(String),
    /// Stopped by a signal (SIGTERM at a time limit, SIGINT): the log says so.
    Interrupted(String),
    /// A log without outcome that nobody writes: its process was killed (SIGKILL, a lost
    /// node) or it is unreadable.
    CutOff(String),
    /// Not started.
    Missing,
}

impl State {
    pub fn word(&self) -> &'static str {
        match self {
            State::Done => "done",
            State::Running => "running",
            State::Outputs => "outputs missing",
            State::Failed(_) => "failed",
            State::Interrupted(_) => "interrupted",
            State::CutOff(_) => "cut off",
            State::Missing => "missing",
        }
    }

    pub fn reason(&self) -> Option<&str> {
        match self {
            State::Failed(r) | State::Interrupted(r) | State::CutOff(r) => Some(r),
            _ => None,
        }
    }

    /// What a run of the sweep does with a member in this state: run it all, only its
    /// outputs, or nothing.
    pub fn work(&self, retry_failed: bool) -> Work {
        match self {
            State::Done | State::Running => Work::Nothing,
            State::Outputs => Work::Outputs,
            State::Failed(_) if !retry_failed => Work::Nothing,
            _ => Work::All,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Work {
    Nothing,
    Outputs,
    All,
}

/// The state of member `m` of `study`.
pub fn of(study: &Study, m: &Member) -> State {
    let log = study.dir.join(m.log());
    if !log.exists() {
        return match last_line(&study.dir.join(m.out())) {
            Some(line) => State::Failed(line),
            None => State::Missing,
        };
    }
    if crate::output::is_locked(&log) {
        return State::Running;
    }
    let reader = match LogReader::open(&log) {
        Ok(r) => r,
        Err(e) => return State::CutOff(format!("unreadable log: {e}")),
    };
    let Some(outcome) = reader.metadata(METADATA_OUTCOME) else {
        let at = reader.time_range().map(|(_, b)| format!(" at t = {b} s")).unwrap_or_default();
        return State::CutOff(format!("the log ends without an outcome{at} (the process was killed)"));
    };
    let status = outcome.get("status").map(String::as_str).unwrap_or("");
    let reason = outcome.get("reason").cloned().unwrap_or_default();
    match status {
        "completed" => {
            let post = !study.manifest.outputs.is_empty();
            if !post || study.dir.join(m.done()).exists() {
                State::Done
            } else if let Some(line) = last_line(&study.dir.join(m.out())).filter(|l| l.starts_with("powder:")) {
                State::Failed(format!("outputs: {line}"))
            } else {
                State::Outputs
            }
        }
        "interrupted" => State::Interrupted(format!("interrupted by {reason}")),
        "diverged" => State::Failed(format!("diverged: {reason}")),
        other => State::Failed(format!("{other}: {reason}")),
    }
}

/// The last non-empty line of a console text file.
fn last_line(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines().rev().find(|l| !l.trim().is_empty()).map(|l| l.trim().to_string())
}
