//! `simulate --rerun`: the Rerun viewer of `powder replay` as a [`Tap`] on the running
//! solver, so a run can be watched while its log is written. The viewer is a guest: a
//! failure to send is kept and reported when the run is over, never a failed run.

use std::collections::BTreeMap;
use std::time::Duration;

use super::driver::Tap;
use crate::record::{Diagnostics, ParticleFrame};
use crate::record::Field;
use crate::draw::colormap::Range;
use crate::replay::viewer::{self, Coloring, Sink, Space, Viewer};
use crate::scene;
use crate::{Error, Result};

/// The same for a live run, which waits on it: a viewer that stopped answering costs the
/// solver at most this once (the tap then stops sending).
const LIVE_FLUSH_TIMEOUT: Duration = Duration::from_secs(10);

/// The live viewer of `--rerun`, with the scene document already sent. Colours: phi on
/// [0, 1] for a mixture, otherwise speed over the range seen so far.
pub fn open(
    url: &str,
    meta: &BTreeMap<String, String>,
    output: &std::path::Path,
    res: &scene::Resolved,
    scene_name: &str,
    scene_bytes: &[u8],
) -> Result<LiveTap> {
    let mixture = res.params.mixture.is_some();
    let coloring = if mixture {
        Coloring { field: Field::Phi, range: Some(Range { lo: 0.0, hi: 1.0 }) }
    } else {
        Coloring { field: Field::Speed, range: None }
    };
    let v = Viewer::open(
        Sink::Connect(url.to_string()),
        &viewer::recording_id(meta, output),
        &res.scene.name,
        res.params.dx,
        Space::of(res.params.dimensions, Some(res.params.up)),
        coloring,
        mixture,
    )?;
    v.log_scene(meta, Some((scene_name, &String::from_utf8_lossy(scene_bytes))))?;
    if let Some(dem) = res.scene.terrain.as_ref().and_then(|t| t.grid.as_ref()) {
        v.log_terrain(dem)?;
    }
    if let Some(profile) = res.scene.terrain.as_ref().and_then(|t| t.profile.as_ref()) {
        v.log_profile(profile)?;
    }
    Ok(LiveTap::new(v))
}

/// `simulate --rerun`: the viewer as a tap on the running solver. A failure to send is
/// kept (the first one) and reported when the run is over; the log is written regardless.
pub struct LiveTap {
    viewer: Option<Viewer>,
    error: Option<Error>,
    dropped: usize,
}

impl LiveTap {
    pub fn new(mut viewer: Viewer) -> LiveTap {
        viewer.set_flush_timeout(LIVE_FLUSH_TIMEOUT);
        LiveTap { viewer: Some(viewer), error: None, dropped: 0 }
    }

    fn send(&mut self, f: impl FnOnce(&mut Viewer) -> Result<()>) {
        if self.error.is_some() {
            self.dropped += 1;
            return;
        }
        if let Some(v) = self.viewer.as_mut()
            && let Err(e) = f(v)
        {
            self.error = Some(e);
        }
    }

    /// Flushes the viewer; the first error of the run, if any, with how much was not sent.
    pub fn finish(mut self) -> Result<()> {
        let flushed = match self.viewer.take() {
            Some(v) => v.finish(),
            None => Ok(()),
        };
        match self.error {
            Some(e) => Err(Error::Io(format!("{e} ({} later records not sent; the log is complete)", self.dropped))),
            None => flushed,
        }
    }
}

impl Tap for LiveTap {
    fn boundary(&mut self, frame: &ParticleFrame) {
        self.send(|v| v.log_boundary(frame));
    }
    fn diagnostics(&mut self, d: &Diagnostics) {
        self.send(|v| v.log_diagnostics(d));
    }
    fn frame(&mut self, frame: &ParticleFrame) {
        self.send(|v| v.log_frame(frame));
    }
}
