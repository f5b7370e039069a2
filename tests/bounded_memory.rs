//! Replay and frame export stream a log: their peak memory must not grow with the number
//! of frames (DESIGN: one chunk plus one frame). Measured as the peak resident set size of
//! the real binary (wait4's ru_maxrss) on two synthetic logs of the same frame size, one
//! with 2 frames and one with 60; memory is not timing, so this is stable enough to assert
//! with a margin.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use powder::record::{LogWriter, ParticleFrame};

/// Particles per frame: 40 000 x 41 bytes = 1.6 MB per frame, 98 MB of frames in the
/// long log, far above what a bounded reader holds.
const N: usize = 40_000;

fn frame(step: u64) -> ParticleFrame {
    let t = step as f64 * 1e-3;
    // Positions on a lattice that drifts with time, so frames differ and do not compress
    // to nothing.
    let position: Vec<[f32; 3]> = (0..N)
        .map(|i| {
            let (x, y, z) = ((i % 40) as f32, ((i / 40) % 40) as f32, (i / 1600) as f32);
            [0.01 * x + 1e-4 * step as f32 * y, 0.01 * y + 1e-5 * (i % 7) as f32, 0.01 * z]
        })
        .collect();
    ParticleFrame {
        t,
        step,
        id: (0..N as u32).collect(),
        velocity: position.iter().map(|p| [p[1], -p[0], 0.5 * p[2]]).collect(),
        density: position.iter().map(|p| 1000.0 + p[1]).collect(),
        pressure: position.iter().map(|p| 9810.0 * (0.4 - p[1])).collect(),
        phi: vec![1.0; N],
        phase: vec![0; N],
        position,
    }
}

fn write_log(path: &Path, frames: u64) {
    let mut w = LogWriter::create(path, &BTreeMap::new(), "s.toml", b"", "{}").unwrap();
    let mut b = frame(0);
    b.position.truncate(100);
    b.velocity.truncate(100);
    b.density.truncate(100);
    b.pressure.truncate(100);
    b.phi.truncate(100);
    b.phase.truncate(100);
    b.id.truncate(100);
    w.write_boundary(&b).unwrap();
    for k in 0..frames {
        w.write_frame(&frame(k)).unwrap();
    }
    w.finish().unwrap();
}

/// Peak resident set size [bytes] of `powder args...`, which must exit 0. The child is
/// reaped by wait4 (which also reports its rusage), not by `Child::wait`.
#[allow(clippy::zombie_processes)]
fn peak_rss(dir: &Path, args: &[&str]) -> u64 {
    let child = Command::new(env!("CARGO_BIN_EXE_powder")).args(args).current_dir(dir).spawn().unwrap();
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: plain FFI call with valid pointers; `rusage` is plain old data.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(r, pid, "wait4");
    assert!(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0, "powder {args:?} failed ({status})");
    usage.ru_maxrss as u64 * 1024 // Linux reports KiB
}

#[test]
fn replay_and_export_memory_does_not_grow_with_the_log() {
    let dir = tempfile::tempdir().unwrap();
    write_log(&dir.path().join("short.mcap"), 2);
    write_log(&dir.path().join("long.mcap"), 60);
    let frame_bytes = (N * powder::record::frame::BYTES_PER_PARTICLE) as u64;
    let long_bytes = std::fs::metadata(dir.path().join("long.mcap")).unwrap().len();
    for (what, args) in [
        ("replay --save", vec!["replay", "LOG", "--save", "out.rrd", "--color", "pressure", "--force"]),
        ("inspect --frame", vec!["inspect", "LOG", "--frame", "0.001", "--out", "f.vtp", "--force"]),
    ] {
        let with = |log: &'static str| -> Vec<&'static str> { args.iter().map(|&a| if a == "LOG" { log } else { a }).collect() };
        let short = peak_rss(dir.path(), &with("short.mcap"));
        let long = peak_rss(dir.path(), &with("long.mcap"));
        eprintln!("{what}: peak RSS {:.1} MB on 2 frames, {:.1} MB on 60 frames ({:.1} MB log, {:.2} MB per frame)",
            short as f64 / 1e6, long as f64 / 1e6, long_bytes as f64 / 1e6, frame_bytes as f64 / 1e6);
        // Bounded: the long log may cost a few frames more (allocator, the viewer SDK's
        // batching), never the 58 extra frames it holds.
        assert!(long < short + 4 * frame_bytes, "{what}: {long} bytes on the long log vs {short} on the short one");
    }
}
