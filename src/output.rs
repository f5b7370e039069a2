//! Files powder writes, under one rule for every command (docs/reliability.md):
//!
//! - an existing regular file is replaced only with `--force`, so a typo in `-o` never costs
//!   a long run's log or a hand-made golden;
//! - an output is never one of the command's own inputs, `--force` or not (truncating a log
//!   while it is memory-mapped for reading would crash the reader);
//! - a directory, a missing parent directory or a file that cannot be created is reported
//!   before any work is done. Devices and pipes (`/dev/null`, `/dev/stdout`) are written as
//!   they are: nothing on them can be lost.
//!
//! Errors name the option, the path and what to do, in one line.
//!
//! A log being written is held under an exclusive advisory lock (`flock`) for as long as its
//! writer has it open ([`create_locked`]): a second run refuses to overwrite a log another
//! run is writing, and `powder sweep status` tells a running member ([`is_locked`]) from
//! one whose run was killed (the kernel drops the lock with the process, SIGKILL included).

use crate::{Error, Result};
use std::fs::{File, OpenOptions};
use std::io::ErrorKind;
use std::path::Path;

/// Checks that `path` may be written by the option `flag` ("-o", "--csv"): not a directory,
/// not an existing regular file unless `force`, not one of `inputs`, and in a directory that
/// exists. Creates nothing.
pub fn claim(path: &Path, force: bool, flag: &str, inputs: &[&Path]) -> Result<()> {
    let shown = path.display();
    if let Some(input) = inputs.iter().find(|i| same_file(path, i)) {
        return Err(Error::input(format!(
            "{flag} {shown}: this is the input {}; name another output file",
            input.display()
        )));
    }
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => {
            return Err(Error::input(format!("{flag} {shown}: is a directory; name a file (for example {}/out)", path.display())));
        }
        Ok(m) if m.is_file() && !force => {
            return Err(Error::input(format!(
                "{flag} {shown}: the file exists; pass --force to overwrite it, or name another file"
            )));
        }
        // --force, or a device or pipe.
        Ok(_) => return Ok(()),
        Err(e) if e.kind() == ErrorKind::NotFound => {}
        Err(e) => return Err(Error::Io(format!("{flag} {shown}: cannot use this path: {e}"))),
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    match std::fs::metadata(parent) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(Error::Io(format!("{flag} {shown}: {} is not a directory", parent.display()))),
        Err(e) if e.kind() == ErrorKind::NotFound => Err(Error::Io(format!(
            "{flag} {shown}: the directory {} does not exist; create it first",
            parent.display()
        ))),
        Err(e) => Err(Error::Io(format!("{flag} {shown}: cannot use the directory {}: {e}", parent.display()))),
    }
}

/// [`claim`], then creates the file (truncating it only where `claim` allowed that), so an
/// unwritable place fails here rather than after the work. `read` also opens it for reading.
pub fn create(path: &Path, force: bool, flag: &str, inputs: &[&Path], read: bool) -> Result<File> {
    claim(path, force, flag, inputs)?;
    open(path, flag, read, true).map(|(file, _)| file)
}

/// [`create`] for a file that stays locked while it is written: opened without truncating,
/// locked exclusively (refused if another process holds the lock, before a byte of its file
/// is touched), then truncated. The lock lives as long as the returned `File` (and every
/// handle duplicated from it).
pub fn create_locked(path: &Path, force: bool, flag: &str, inputs: &[&Path], read: bool) -> Result<File> {
    claim(path, force, flag, inputs)?;
    let (file, existing) = open(path, flag, read, false)?;
    // Devices and pipes (`-o /dev/null`, shared by any number of runs) are not locked.
    let regular = existing.as_ref().is_none_or(|m| m.is_file());
    if regular && !lock(&file, true) {
        return Err(Error::input(format!(
            "{flag} {}: another powder process is writing this file now (it holds the file's lock); wait for it to finish or name another file",
            path.display()
        )));
    }
    if existing.is_some_and(|m| m.is_file()) {
        file.set_len(0).map_err(|e| Error::Io(format!("{flag} {}: cannot truncate the file: {e}", path.display())))?;
    }
    Ok(file)
}

/// Opens a path [`claim`] allowed for writing, with what was there before it: an existing
/// regular file (truncated when `truncate`), a device or pipe as it is, or a new file
/// created atomically (one that appeared since `claim` is not overwritten).
fn open(path: &Path, flag: &str, read: bool, truncate: bool) -> Result<(File, Option<std::fs::Metadata>)> {
    let mut o = OpenOptions::new();
    o.read(read).write(true);
    let existing = std::fs::metadata(path).ok();
    match &existing {
        Some(m) => o.truncate(truncate && m.is_file()),
        None => o.create_new(true),
    };
    let file = o.open(path).map_err(|e| match e.kind() {
        ErrorKind::AlreadyExists => {
            Error::input(format!("{flag} {}: the file exists; pass --force to overwrite it, or name another file", path.display()))
        }
        _ => Error::Io(format!("{flag} {}: cannot create the file: {e}", path.display())),
    })?;
    Ok((file, existing))
}

/// Whether a process holds `path`'s write lock now (a run writing that log). False for a
/// missing file or one nobody writes; a file system without locks reads as unlocked.
pub fn is_locked(path: &Path) -> bool {
    match File::open(path) {
        Ok(f) => !lock(&f, false),
        Err(_) => false,
    }
}

/// Takes `file`'s advisory lock without waiting (exclusive or shared); false when another
/// open file description holds a conflicting one. A shared probe's lock is released when
/// its `File` is dropped.
fn lock(file: &File, exclusive: bool) -> bool {
    use std::os::fd::AsRawFd;
    let op = if exclusive { libc::LOCK_EX } else { libc::LOCK_SH } | libc::LOCK_NB;
    // SAFETY: flock on a file descriptor this `File` owns; no memory is passed.
    let rc = unsafe { libc::flock(file.as_raw_fd(), op) };
    rc == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::EWOULDBLOCK)
}

/// Whether two paths name one file (the same device and inode); false if either is missing.
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.is_file() && x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_being_written_is_locked_and_not_overwritten_by_a_second_writer() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run.mcap");
        let mut first = create_locked(&out, false, "-o", &[], true).unwrap();
        std::io::Write::write_all(&mut first, b"first run").unwrap();
        assert!(is_locked(&out));
        let e = create_locked(&out, true, "-o", &[], true).unwrap_err().to_string();
        assert!(e.contains("another powder process is writing"), "{e}");
        assert_eq!(std::fs::read(&out).unwrap(), b"first run", "the refused writer truncated nothing");
        drop(first);
        assert!(!is_locked(&out), "the lock goes with the writer");
        let again = create_locked(&out, true, "-o", &[], true).unwrap();
        assert_eq!(again.metadata().unwrap().len(), 0, "--force truncates once the lock is free");
        // Devices are shared by any number of writers.
        let _a = create_locked(Path::new("/dev/null"), true, "-o", &[], false).unwrap();
        let _b = create_locked(Path::new("/dev/null"), true, "-o", &[], false).unwrap();
        assert!(!is_locked(&dir.path().join("missing.mcap")));
    }

    #[test]
    fn existing_files_need_force_and_inputs_are_never_outputs() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run.mcap");
        assert!(claim(&out, false, "-o", &[]).is_ok());
        std::fs::write(&out, b"old").unwrap();
        let e = claim(&out, false, "-o", &[]).unwrap_err().to_string();
        assert!(e.contains("-o") && e.contains("--force"), "{e}");
        assert!(create(&out, false, "-o", &[], false).is_err());
        assert_eq!(std::fs::read(&out).unwrap(), b"old", "a refused output is not touched");
        create(&out, true, "-o", &[], false).unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), b"", "--force truncates");
        let e = claim(&out, true, "--csv", &[&out]).unwrap_err().to_string();
        assert!(e.contains("is the input"), "{e}");
        let e = claim(dir.path(), true, "-o", &[]).unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        let e = claim(&dir.path().join("no/such/x.mcap"), false, "-o", &[]).unwrap_err().to_string();
        assert!(e.contains("does not exist"), "{e}");
        // Devices are written as they are.
        assert!(claim(Path::new("/dev/null"), false, "-o", &[]).is_ok());
    }
}
