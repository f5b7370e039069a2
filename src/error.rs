//! One error type for the whole tool, so every failure maps to one clear line and the exit
//! status the command-line contract promises (DESIGN.md section 3).

use std::fmt;

/// What went wrong, classified by what the user has to do about it.
#[derive(Debug)]
pub enum Error {
    /// Unusable input: bad scene, unreadable log, bad flag value. Exit status 2.
    Input(String),
    /// No usable GPU adapter (or it lacks a needed limit). Exit status 2.
    Gpu(String),
    /// An I/O failure while writing output (disk full, permissions). Exit status 2.
    Io(String),
    /// The simulation diverged (NaN, runaway speed); the log was finished. Exit status 1.
    Diverged(String),
    /// A check found a curve outside its band. Exit status 1.
    CheckFailed(String),
    /// Members of a sweep failed (each named with its reason; the others completed). Exit
    /// status 1.
    MembersFailed(String),
    /// SIGINT or SIGTERM (the signal's number): the log was finished properly. Exit status
    /// 128 + the signal (130, 143).
    Interrupted(i32),
    /// A bug in powder itself. Exit status 1.
    Internal(String),
}

impl Error {
    /// Exit status for this error, as documented in the README.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) | Error::Gpu(_) | Error::Io(_) => 2,
            Error::Diverged(_) | Error::CheckFailed(_) | Error::MembersFailed(_) | Error::Internal(_) => 1,
            Error::Interrupted(signal) => 128 + signal,
        }
    }

    /// Shorthand for [`Error::Input`].
    pub fn input(msg: impl Into<String>) -> Self {
        Error::Input(msg.into())
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Input(m) | Error::Gpu(m) | Error::Io(m) | Error::Diverged(m) => f.write_str(m),
            Error::CheckFailed(m) | Error::MembersFailed(m) => f.write_str(m),
            Error::Interrupted(signal) => write!(f, "interrupted by {}; the log was finished", signal_name(*signal)),
            Error::Internal(m) => write!(f, "internal error (please report): {m}"),
        }
    }
}

impl std::error::Error for Error {}

/// A stopping signal's name, as the log's outcome and the error line say it.
pub fn signal_name(signal: i32) -> &'static str {
    match signal {
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        _ => "a signal",
    }
}

pub type Result<T> = std::result::Result<T, Error>;
