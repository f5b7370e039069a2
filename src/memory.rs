//! Memory a run will need, checked against what the machine has before anything large is
//! allocated: a scene too big for the host is one line naming the need and the limit, not
//! an out-of-memory kill minutes into the set-up (docs/reliability.md).

use crate::{Error, Result};

/// Bytes of memory the kernel says can be allocated without swapping (`MemAvailable` in
/// /proc/meminfo); `None` where that is unknown (then nothing is refused).
pub fn host_available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Refuses `need` bytes for `what` ("the CPU reference solver") when more than the host has
/// available; `alternative` is appended to the advice (", or --backend gpu"). `POWDER_MEMORY_LIMIT` (bytes) replaces the host's figure: a tighter budget on a
/// shared machine, and how the tests exercise this path.
pub fn check_host(need: u64, what: &str, alternative: &str) -> Result<()> {
    let (limit, source) = match std::env::var("POWDER_MEMORY_LIMIT").ok().and_then(|v| v.trim().parse::<u64>().ok()) {
        Some(l) => (l, "POWDER_MEMORY_LIMIT"),
        None => match host_available() {
            Some(l) => (l, "available on this machine"),
            None => return Ok(()),
        },
    };
    if need > limit {
        return Err(Error::input(format!(
            "{what} needs about {} of memory, more than the {} {source}; use fewer particles (--particles or resolution.spacing){alternative}",
            gb(need),
            gb(limit),
        )));
    }
    Ok(())
}

/// Bytes as decimal gigabytes (megabytes below 1 GB), for messages.
pub fn gb(bytes: u64) -> String {
    if bytes >= 1_000_000_000 {
        format!("{:.1} GB", bytes as f64 / 1e9)
    } else {
        format!("{:.1} MB", bytes as f64 / 1e6)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn host_memory_is_read_and_formatted() {
        // Linux CI: /proc/meminfo exists and says something positive.
        assert!(super::host_available().is_some_and(|b| b > 0));
        assert_eq!(super::gb(81_234_000_000), "81.2 GB");
        assert_eq!(super::gb(1_500_000), "1.5 MB");
    }
}
