//! A log's diagnostics as named curves, with the run facts `golden` and `check` need.
//! Built on the public reader API only; any numeric field of the `/diagnostics` messages
//! is a curve, so diagnostics added later need no change here.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::record::{LogReader, METADATA_OUTCOME, METADATA_RUN};
use crate::{Error, Result};

/// The diagnostics of one log, column by column.
#[derive(Clone, Debug)]
pub struct LogCurves {
    /// The log file.
    pub path: PathBuf,
    /// The `powder.run` metadata (empty when missing).
    pub run: BTreeMap<String, String>,
    /// The `powder.outcome` metadata, `None` for a run killed before it finished the log.
    pub outcome: Option<BTreeMap<String, String>>,
    /// The resolved scene attachment, parsed; `None` when missing or unreadable.
    pub resolved: Option<Value>,
    /// Sample times [s], strictly increasing.
    pub t: Vec<f64>,
    /// Every numeric diagnostic except `t`, in diagnostics order, one value per time.
    pub columns: Vec<(String, Vec<f64>)>,
}

impl LogCurves {
    /// Reads the log's diagnostics (never its particle frames).
    pub fn read(path: &Path) -> Result<LogCurves> {
        let reader = LogReader::open(path)?;
        let diags = reader.diagnostics()?;
        let shown = path.display();
        if diags.is_empty() {
            return Err(Error::Input(format!(
                "{shown} has no /diagnostics samples; was the run killed before its first sample?"
            )));
        }
        let rows: Vec<serde_json::Map<String, Value>> = diags
            .iter()
            .map(|d| match serde_json::to_value(d) {
                Ok(Value::Object(m)) => Ok(m),
                _ => Err(Error::Internal(
                    "diagnostics do not serialise to an object".into(),
                )),
            })
            .collect::<Result<_>>()?;
        // Column order: the diagnostics schema's order, then anything else by name.
        let mut names: Vec<String> = crate::record::diagnostics::columns();
        for k in rows[0].keys() {
            if !names.contains(k) {
                names.push(k.clone());
            }
        }
        names.retain(|n| n != "t" && rows[0].get(n).is_some_and(Value::is_number));

        let mut t = Vec::with_capacity(rows.len());
        let mut columns: Vec<(String, Vec<f64>)> = names
            .iter()
            .map(|n| (n.clone(), Vec::with_capacity(rows.len())))
            .collect();
        for row in &rows {
            let ti = row.get("t").and_then(Value::as_f64).ok_or_else(|| {
                Error::Input(format!("{shown}: a /diagnostics sample has no time t"))
            })?;
            // A sample at the same time as the previous one (a frame time that is also a
            // diagnostics time) adds nothing; samples out of order would be damage.
            if t.last().is_some_and(|&last| ti <= last) {
                continue;
            }
            t.push(ti);
            for (name, col) in columns.iter_mut() {
                col.push(row.get(name).and_then(Value::as_f64).unwrap_or(f64::NAN));
            }
        }
        let resolved = reader.resolved_scene();
        Ok(LogCurves {
            path: path.to_path_buf(),
            run: reader.metadata(METADATA_RUN).unwrap_or_default(),
            outcome: reader.metadata(METADATA_OUTCOME),
            resolved,
            t,
            columns,
        })
    }

    /// The curve called `name`.
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// Names of all curves, in order.
    pub fn names(&self) -> Vec<&str> {
        self.columns.iter().map(|(n, _)| n.as_str()).collect()
    }

    /// A `powder.run` value, or "" when missing.
    pub fn run_value(&self, key: &str) -> &str {
        self.run.get(key).map(String::as_str).unwrap_or("")
    }

    /// A `powder.run` count, or 0 when missing.
    pub fn run_count(&self, key: &str) -> u64 {
        self.run_value(key).parse().unwrap_or(0)
    }

    /// How the run ended: `completed`, `diverged`, `interrupted`, `failed`, or `unfinished`
    /// when the log has no outcome record (the process was killed).
    pub fn status(&self) -> &str {
        self.outcome
            .as_ref()
            .and_then(|o| o.get("status"))
            .map(String::as_str)
            .unwrap_or("unfinished")
    }

    /// The outcome's reason (divergence message), or "".
    pub fn reason(&self) -> &str {
        self.outcome
            .as_ref()
            .and_then(|o| o.get("reason"))
            .map(String::as_str)
            .unwrap_or("")
    }

    /// The simulate command that made the log, without the output path and `--quiet`:
    /// what a user runs to make the same log again.
    pub fn simulate_command(&self) -> String {
        let line = self.run_value("command_line");
        if line.is_empty() {
            return String::new();
        }
        let mut out = vec!["powder".to_string()];
        let mut words = line.split_whitespace();
        while let Some(w) = words.next() {
            match w {
                "-o" | "--output" => {
                    words.next();
                }
                "-q" | "--quiet" => {}
                _ if w.starts_with("--output=") => {}
                _ => out.push(w.to_string()),
            }
        }
        out.join(" ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simulate_command_drops_output_and_quiet() {
        let mut run = BTreeMap::new();
        run.insert(
            "command_line".to_string(),
            "simulate examples/dam_break.toml -o /tmp/x/dam.mcap --particles 3000 --quiet --until 0.03".to_string(),
        );
        let c = LogCurves {
            path: PathBuf::new(),
            run,
            outcome: None,
            resolved: None,
            t: vec![],
            columns: vec![],
        };
        assert_eq!(
            c.simulate_command(),
            "powder simulate examples/dam_break.toml --particles 3000 --until 0.03"
        );
        assert_eq!(c.status(), "unfinished");
    }
}
