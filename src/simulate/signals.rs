//! SIGINT and SIGTERM end a run the same way: the driver notices the flag between batches,
//! finishes the log with its summary and an `interrupted` outcome naming the signal, and the
//! process exits with 128 + the signal (130, 143). SIGTERM is what Slurm and most other
//! schedulers send at a time limit (before SIGKILL), so a cut-off cluster job leaves a log
//! that says why it stopped; a killed one (SIGKILL) leaves every complete chunk.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

pub use signal_hook::consts::{SIGINT, SIGTERM};

/// The last signal received (0: none).
static RECEIVED: AtomicI32 = AtomicI32::new(0);

/// Sets `flag` (and records the signal) on SIGINT and on SIGTERM. Installing again (tests
/// that run twice in one process) adds handlers beside the earlier ones, which is harmless:
/// each only stores to atomics.
pub fn install(flag: &Arc<AtomicBool>) {
    for signal in [SIGINT, SIGTERM] {
        let flag = flag.clone();
        let action = move || {
            RECEIVED.store(signal, Ordering::SeqCst);
            flag.store(true, Ordering::SeqCst);
        };
        // SAFETY: the action only stores to atomics, which is async-signal-safe.
        if let Err(e) = unsafe { signal_hook::low_level::register(signal, action) } {
            eprintln!("powder: warning: cannot handle {} ({e}); it will kill the run without finishing the log", crate::error::signal_name(signal));
        }
    }
}

/// The signal that stopped the run: the one received, or SIGINT when the flag was set
/// some other way (a caller of the driver setting it itself).
pub fn received() -> i32 {
    match RECEIVED.load(Ordering::SeqCst) {
        0 => SIGINT,
        s => s,
    }
}
