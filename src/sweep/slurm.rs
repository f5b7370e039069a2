//! `--slurm`: a job-array script, one array task per member that needs work, each running
//! its line of the job list; submitted with `sbatch` when it is on PATH (`--dry-run` only
//! writes it). Slurm sends SIGTERM at a task's time limit, which `powder simulate` answers
//! by finishing its log, so the next `powder sweep` runs that member again.

use std::path::Path;
use std::process::Command;

use super::study::{JOBS, Study, quote};
use crate::{Error, Result};

pub const SCRIPT: &str = "sweep.sbatch";
pub const LOGS: &str = "slurm";

/// Writes `DIR/sweep.sbatch` for the members `indices` and returns its path.
pub fn write_script(study: &Study, indices: &[usize], throttle: Option<u32>, resources: &super::spec::Resources) -> Result<std::path::PathBuf> {
    let dir = study.dir.canonicalize().map_err(|e| Error::Io(format!("{}: {e}", study.dir.display())))?;
    let logs = dir.join(LOGS);
    std::fs::create_dir_all(&logs).map_err(|e| Error::Io(format!("{}: {e}", logs.display())))?;
    let name = study.manifest.sweep.trim_end_matches(".toml");
    let mut s = String::from("#!/bin/bash\n");
    s.push_str(&format!("# powder sweep: {} members of {} need work; one array task each runs its line of {JOBS}.\n", indices.len(), study.manifest.sweep));
    s.push_str(&format!("#SBATCH --job-name=powder-{}\n", name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '-' }).collect::<String>()));
    s.push_str(&format!("#SBATCH --array={}{}\n", ranges(indices), throttle.map(|t| format!("%{t}")).unwrap_or_default()));
    s.push_str(&format!("#SBATCH --chdir={}\n", dir.display()));
    s.push_str(&format!("#SBATCH --output={}/%x-%A_%a.out\n", logs.display()));
    s.push_str("#SBATCH --ntasks=1\n");
    if let Some(c) = resources.cpus {
        s.push_str(&format!("#SBATCH --cpus-per-task={c}\n"));
    }
    for (flag, v) in [("mem", &resources.memory), ("time", &resources.time), ("partition", &resources.partition), ("gres", &resources.gres)] {
        if let Some(v) = v {
            s.push_str(&format!("#SBATCH --{flag}={v}\n"));
        }
    }
    for l in &resources.sbatch {
        s.push_str(&format!("#SBATCH {l}\n"));
    }
    s.push_str("set -euo pipefail\n");
    s.push_str(&format!("line=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" {})\n", quote(&dir.join(JOBS).display().to_string())));
    s.push_str("exec bash -c \"$line\"\n");
    let path = dir.join(SCRIPT);
    std::fs::write(&path, s).map_err(|e| Error::Io(format!("{}: {e}", path.display())))?;
    Ok(path)
}

/// Whether `sbatch` can be run here (it is on PATH).
pub fn available() -> bool {
    std::env::var_os("PATH").is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("sbatch").is_file()))
}

/// Submits the script; `wait` blocks until every task has ended (`sbatch --wait`).
/// Returns the job id.
pub fn submit(script: &Path, wait: bool) -> Result<String> {
    let mut c = Command::new("sbatch");
    c.arg("--parsable");
    if wait {
        c.arg("--wait");
    }
    c.arg(script);
    let out = c.output().map_err(|e| {
        Error::input(format!(
            "--slurm: cannot run sbatch ({e}); run this on a Slurm login node, or pass --dry-run and submit {} yourself",
            script.display()
        ))
    })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let id = stdout.lines().next().unwrap_or("").split(';').next().unwrap_or("").trim().to_string();
    // With --wait sbatch exits non-zero when a task failed; the members' states say which.
    if id.is_empty() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(Error::input(format!("--slurm: sbatch refused the job: {}", err.trim().replace('\n', " "))));
    }
    Ok(id)
}

/// "0-3,5,7-9": member indices as an `--array` list.
pub fn ranges(indices: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let start = indices[i];
        let mut end = start;
        while i + 1 < indices.len() && indices[i + 1] == end + 1 {
            i += 1;
            end = indices[i];
        }
        parts.push(if start == end { start.to_string() } else { format!("{start}-{end}") });
        i += 1;
    }
    parts.join(",")
}

#[cfg(test)]
mod tests {
    #[test]
    fn array_lists_are_compact() {
        assert_eq!(super::ranges(&[0, 1, 2, 3, 5, 7, 8, 9]), "0-3,5,7-9");
        assert_eq!(super::ranges(&[4]), "4");
    }
}
