//! What a powder run looks like in the Rerun viewer: one [`Viewer`] turns frames,
//! diagnostics and the scene into Rerun entities on the `sim_time` and `step` timelines.
//! `powder replay` feeds it from a log, `powder simulate --rerun` from the running solver.
//!
//! Entities:
//! - `particles`: Points3D coloured by one field through viridis, radii half the particle
//!   spacing, and the raw per-particle values (`density`, `pressure`, `phi`, `speed`, `id`,
//!   `phase`) as extra components, so hovering a point shows them. For a 2-D run
//!   ([`Space::Plane`]) Points2D of (x, y) instead, shown in a 2-D view.
//! - `boundary`: the wall particles, static, light grey (Points2D for a 2-D run).
//! - `terrain`: for a scene on a DEM, the grid as a shaded triangle mesh through its cell
//!   centres, static, under the particles; for a 2-D run on a profile, the profile as a
//!   line in the plane.
//! - `diagnostics/<name>`: one scalar series per diagnostic (`step` and `t` are the timelines).
//! - `scene`: the run facts and the scene file, a markdown document, static.
//! - `legend`: which field the colours show and the value range they span.

use std::collections::BTreeMap;
use std::net::{TcpStream, ToSocketAddrs};
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel, Spatial2DView, Spatial3DView,
    Tabs, TextDocumentView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::external::arrow::array::{ArrayRef, Float32Array, UInt8Array, UInt32Array};
use rerun::{
    AnyValues, Color, LineStrips2D, Mesh3D, Points2D, Points3D, RecordingStream, RecordingStreamBuilder, Scalars, TextDocument,
    Transform3D,
};

use crate::draw::colormap::Range;
use crate::draw::number::sig;
use crate::record::ParticleFrame;
use crate::record::Field;
use crate::record::Diagnostics;
use crate::record::diagnostics::unit;
use crate::{Error, Result};

/// The viewer's default gRPC address (rerun's own default port).
pub const DEFAULT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";
/// Application id of every powder recording.
const APP_ID: &str = "powder";
/// How long a flush may take before undelivered data is reported (replay).
const FLUSH_TIMEOUT: Duration = Duration::from_secs(60);
const BOUNDARY_COLOR: [u8; 4] = [170, 170, 170, 90];
/// Terrain: a pale rock grey-brown, distinct from the viridis particles.
const TERRAIN_COLOR: [u8; 3] = [176, 160, 140];

/// Where the recording goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Sink {
    /// A running viewer (or `rerun --serve`) at this gRPC URL.
    Connect(String),
    /// Start a viewer (`rerun` from PATH) and stream to it.
    Spawn,
    /// An .rrd file.
    Save(std::path::PathBuf),
}

impl Sink {
    /// For messages: where the data went.
    pub fn describe(&self) -> String {
        match self {
            Sink::Connect(url) => format!("the viewer at {url}"),
            Sink::Spawn => "a spawned viewer".into(),
            Sink::Save(p) => p.display().to_string(),
        }
    }
}

/// Checks a gRPC URL and that something listens there, so a missing viewer is one clear
/// line before any work rather than data silently dropped at the end. `flag` names the
/// option in the message.
pub fn check_url(url: &str, flag: &str) -> Result<()> {
    let rest = ["rerun+http://", "rerun+https://", "rerun://"]
        .iter()
        .find_map(|p| url.strip_prefix(p))
        .ok_or_else(|| {
            Error::input(format!(
                "{flag} {url}: not a Rerun gRPC URL; give one like {DEFAULT_URL}"
            ))
        })?;
    let authority = rest.split('/').next().unwrap_or("");
    let with_port =
        if authority.rsplit_once(':').is_some_and(|(_, p)| p.parse::<u16>().is_ok()) { authority.to_string() } else { format!("{authority}:9876") };
    let addrs: Vec<_> = with_port
        .to_socket_addrs()
        .map_err(|e| Error::input(format!("{flag} {url}: cannot resolve {authority}: {e}")))?
        .collect();
    let reachable = addrs.iter().any(|a| TcpStream::connect_timeout(a, Duration::from_secs(3)).is_ok());
    if !reachable {
        return Err(Error::input(format!(
            "{flag} {url}: no Rerun viewer is listening there; start one with `rerun` \
             (pip install rerun-sdk==0.36.3), or use --spawn or --save OUT.rrd"
        )));
    }
    Ok(())
}

/// Where the particles live, which picks the default view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Space {
    /// A 3-D run: Points3D in a 3-D view, whose up is the domain axis nearest `up` (the unit
    /// vector against gravity, from the resolved scene) when it is known.
    Volume { up: Option<[f64; 3]> },
    /// A 2-D run (every particle at z = 0): Points2D of (x, y) in a 2-D view, with y up.
    ///
    /// Rerun's 2-D views draw y down (image convention) and take no view coordinates, so
    /// `particles` and `boundary` each get a static `Transform3D` scaling y by -1 into the
    /// view's space: the points keep their true (x, y) as logged (hovering one shows the
    /// scene's coordinates) and are drawn with y growing upwards. The view's initial bounds
    /// are Rerun's default, the bounding box of what it shows: the fluid and the walls.
    Plane,
}

impl Space {
    /// The space of a run of `dimensions` (2 or 3) whose up vector is `up`.
    pub fn of(dimensions: u32, up: Option<[f64; 3]>) -> Space {
        if dimensions == 2 { Space::Plane } else { Space::Volume { up } }
    }
}

/// The transform from `particles` and `boundary` into a 2-D view's space: y flipped, so y
/// is up on screen (see [`Space::Plane`]).
const Y_UP: [f32; 3] = [1.0, -1.0, 1.0];

/// The colour field and its range.
#[derive(Clone, Copy, Debug)]
pub struct Coloring {
    pub field: Field,
    /// Fixed range; `None`: widen as values arrive (live streaming, where the whole run
    /// is not known yet).
    pub range: Option<Range>,
}

/// An open recording and what it needs to draw frames.
pub struct Viewer {
    rec: RecordingStream,
    sink: Sink,
    coloring: Coloring,
    /// Range used so far when it grows with the data.
    running: Option<Range>,
    radius: f32,
    /// A 2-D run: Points2D of (x, y) in a 2-D view.
    planar: bool,
    legend_logged: bool,
    flush_timeout: Duration,
}

fn rerun_error(sink: &Sink, e: impl std::fmt::Display) -> Error {
    match sink {
        Sink::Save(p) => Error::Io(format!("cannot write {}: {e}", p.display())),
        Sink::Spawn => Error::input(format!(
            "--spawn: cannot start the Rerun viewer ({e}); install it with `pip install rerun-sdk==0.36.3` \
             so `rerun` is on PATH, or use --save OUT.rrd"
        )),
        Sink::Connect(url) => Error::Io(format!("cannot stream to the Rerun viewer at {url}: {e}")),
    }
}

impl Viewer {
    /// Opens a recording on `sink`. `recording_id` ties replays of the same run together;
    /// `spacing` [m] sets the point radii; `space` picks the 3-D view (oriented by the run's
    /// up vector) or, for a 2-D run, the 2-D view.
    pub fn open(sink: Sink, recording_id: &str, name: &str, spacing: f64, space: Space, coloring: Coloring, mixture: bool) -> Result<Viewer> {
        // An explicit id turns the recording's properties off; its name is one of them.
        let builder = RecordingStreamBuilder::new(APP_ID)
            .recording_id(recording_id.to_string())
            .recording_name(name)
            .send_properties(true);
        let rec = match &sink {
            Sink::Connect(url) => builder.connect_grpc_opts(url.clone()),
            Sink::Spawn => builder.spawn(),
            Sink::Save(p) => builder.save(p),
        }
        .map_err(|e| rerun_error(&sink, e))?;
        let v = Viewer {
            rec,
            sink,
            coloring,
            running: coloring.range,
            radius: (0.5 * spacing) as f32,
            planar: space == Space::Plane,
            legend_logged: false,
            flush_timeout: FLUSH_TIMEOUT,
        };
        v.send_blueprint(mixture)?;
        match space {
            Space::Volume { up } => {
                if let Some(coords) = up.and_then(view_coordinates) {
                    v.rec.log_static("/", &coords).map_err(|e| rerun_error(&v.sink, e))?;
                }
            }
            Space::Plane => {
                for entity in ["particles", "boundary"] {
                    v.rec.log_static(entity, &Transform3D::from_scale(Y_UP)).map_err(|e| rerun_error(&v.sink, e))?;
                }
            }
        }
        Ok(v)
    }

    fn send_blueprint(&self, mixture: bool) -> Result<()> {
        let series = |title: &str, names: &[&str]| -> ContainerLike {
            TimeSeriesView::new(title).with_contents(names.iter().map(|n| format!("/diagnostics/{n}"))).into()
        };
        // A 2-D run's masses and energies are per metre of depth (J/m, kg/m).
        let dims = if self.planar { 2 } else { 3 };
        let energy = format!("Energy [{}]", unit("kinetic_energy", dims));
        let mut plots = vec![
            series(&energy, &["kinetic_energy", "potential_energy", "internal_energy", "total_energy"]),
            series("Density error [-]", &["density_error_max", "density_error_mean"]),
        ];
        if mixture {
            plots.push(series("Fronts and cloud height [m]", &["front_position", "core_front", "cloud_front", "cloud_height"]));
            plots.push(series(&format!("Mass [{}]", unit("snow_mass", dims)), &["snow_mass", "air_mass"]));
        } else {
            plots.push(series("Front [m]", &["front_position"]));
            plots.push(series("Speed [m/s]", &["max_speed"]));
        }
        let docs: ContainerLike = Tabs::new([
            TextDocumentView::new("Legend").with_origin("/legend").into(),
            TextDocumentView::new("Scene").with_origin("/scene").into(),
        ])
        .into();
        let right: ContainerLike = Vertical::new(plots.into_iter().chain([docs])).into();
        let space: ContainerLike = if self.planar {
            Spatial2DView::new("Particles").with_origin("/").with_contents(["/particles", "/boundary", "/terrain"]).into()
        } else {
            Spatial3DView::new("Particles").with_origin("/").with_contents(["/particles", "/boundary", "/terrain"]).into()
        };
        let root = Horizontal::new([space, right]).with_column_shares([0.62, 0.38]);
        // The data gets the room: the blueprint and selection panels start collapsed.
        Blueprint::new(root)
            .with_time_panel(TimePanel::new().with_timeline("sim_time"))
            .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
            .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
            .send(&self.rec, BlueprintActivation::default())
            .map_err(|e| rerun_error(&self.sink, e))
    }

    fn at(&self, t: f64, step: u64) {
        self.rec.set_duration_secs("sim_time", t);
        self.rec.set_time_sequence("step", i64::try_from(step).unwrap_or(i64::MAX));
    }

    /// The scene as a static markdown document: run facts, then the scene file.
    pub fn log_scene(&self, run: &BTreeMap<String, String>, scene_file: Option<(&str, &str)>) -> Result<()> {
        let mut md = String::from("# powder run\n\n| | |\n|---|---|\n");
        for (k, v) in run {
            md.push_str(&format!("| {k} | {} |\n", v.replace('|', "\\|")));
        }
        if let Some((name, text)) = scene_file {
            md.push_str(&format!("\n## {name}\n\n```toml\n{text}\n```\n"));
        }
        self.rec.log_static("scene", &TextDocument::from_markdown(md)).map_err(|e| rerun_error(&self.sink, e))
    }

    /// The terrain grid as a mesh: a vertex at each cell centre (scene axes: x east, y the
    /// elevation, z south), two triangles per square of four centres, vertex normals from the
    /// grid's slope, static.
    pub fn log_terrain(&self, dem: &crate::scene::terrain::Dem) -> Result<()> {
        let (nc, nr, cs) = (dem.ncols, dem.nrows, dem.cellsize);
        let centre = |r: usize, c: usize| ((c as f64 + 0.5) * cs, (r as f64 + 0.5) * cs);
        let mut positions = Vec::with_capacity(nc * nr);
        let mut normals = Vec::with_capacity(nc * nr);
        for r in 0..nr {
            for c in 0..nc {
                let (x, z) = centre(r, c);
                positions.push([x as f32, dem.heights[r * nc + c] as f32, z as f32]);
                let (hx, hz) = dem.gradient(x, z);
                let n = (1.0 + hx * hx + hz * hz).sqrt();
                normals.push([(-hx / n) as f32, (1.0 / n) as f32, (-hz / n) as f32]);
            }
        }
        let at = |r: usize, c: usize| (r * nc + c) as u32;
        let mut triangles = Vec::with_capacity(2 * (nc - 1) * (nr - 1));
        for r in 0..nr - 1 {
            for c in 0..nc - 1 {
                // Wound so the faces look up (+y) in the right-handed scene frame.
                triangles.push([at(r, c), at(r + 1, c), at(r, c + 1)]);
                triangles.push([at(r, c + 1), at(r + 1, c), at(r + 1, c + 1)]);
            }
        }
        let mesh = Mesh3D::new(positions)
            .with_triangle_indices(triangles)
            .with_vertex_normals(normals)
            .with_albedo_factor(rerun::datatypes::Rgba32::from_rgb(TERRAIN_COLOR[0], TERRAIN_COLOR[1], TERRAIN_COLOR[2]));
        self.rec.log_static("terrain", &mesh).map_err(|e| rerun_error(&self.sink, e))
    }

    /// A 2-D run's terrain profile, height over x, as a line through its points in the
    /// terrain's colour, static, with the particles' y flip so it lies under them.
    pub fn log_profile(&self, profile: &crate::scene::terrain::Profile) -> Result<()> {
        let line: Vec<[f32; 2]> = profile.x.iter().zip(&profile.h).map(|(&x, &h)| [x as f32, h as f32]).collect();
        let color = Color::from_rgb(TERRAIN_COLOR[0], TERRAIN_COLOR[1], TERRAIN_COLOR[2]);
        let strips = LineStrips2D::new([line]).with_colors([color]).with_radii([0.5 * self.radius]);
        self.rec.log_static("terrain", &Transform3D::from_scale(Y_UP)).map_err(|e| rerun_error(&self.sink, e))?;
        self.rec.log_static("terrain", &strips).map_err(|e| rerun_error(&self.sink, e))
    }

    /// The wall particles, once, static.
    pub fn log_boundary(&self, b: &ParticleFrame) -> Result<()> {
        let color = Color::from_unmultiplied_rgba(BOUNDARY_COLOR[0], BOUNDARY_COLOR[1], BOUNDARY_COLOR[2], BOUNDARY_COLOR[3]);
        let r = if self.planar {
            let pts = Points2D::new(b.position.iter().map(|p| [p[0], p[1]])).with_radii([self.radius]).with_colors([color]);
            self.rec.log_static("boundary", &pts)
        } else {
            let pts = Points3D::new(b.position.iter().copied()).with_radii([self.radius]).with_colors([color]);
            self.rec.log_static("boundary", &pts)
        };
        r.map_err(|e| rerun_error(&self.sink, e))
    }

    /// One diagnostics sample: a scalar per field (the mixture fields where present).
    pub fn log_diagnostics(&self, d: &Diagnostics) -> Result<()> {
        self.at(d.t, d.step);
        let value = serde_json::to_value(d).map_err(|e| Error::Internal(e.to_string()))?;
        if let Some(map) = value.as_object() {
            for (k, v) in map {
                if k == "t" || k == "step" {
                    continue;
                }
                if let Some(x) = v.as_f64() {
                    self.rec.log(format!("diagnostics/{k}"), &Scalars::single(x)).map_err(|e| rerun_error(&self.sink, e))?;
                }
            }
        }
        Ok(())
    }

    /// One particle frame.
    pub fn log_frame(&mut self, f: &ParticleFrame) -> Result<()> {
        let field = self.coloring.field;
        let range = match (self.coloring.range, field.range(f)) {
            (Some(r), _) => r,
            (None, Some(r)) => {
                let grown = match self.running {
                    None => r,
                    Some(q) => Range { lo: q.lo.min(r.lo), hi: q.hi.max(r.hi) },
                };
                if self.running.is_some_and(|q| q.lo != grown.lo || q.hi != grown.hi) {
                    self.legend_logged = false;
                }
                self.running = Some(grown);
                grown
            }
            (None, None) => self.running.unwrap_or(Range { lo: 0.0, hi: 1.0 }),
        }
        .widened();
        self.at(f.t, f.step);
        if !self.legend_logged {
            self.log_legend(range)?;
        }
        let colors: Vec<Color> = (0..f.len())
            .map(|i| {
                let [r, g, b] = range.color(field.value(f, i));
                Color::from_rgb(r, g, b)
            })
            .collect();
        let speed: Vec<f32> = (0..f.len()).map(|i| Field::Speed.value(f, i) as f32).collect();
        let arr = |a: Vec<f32>| -> ArrayRef { Arc::new(Float32Array::from(a)) };
        let values = AnyValues::default()
            .with_component_from_data("density", arr(f.density.clone()))
            .with_component_from_data("pressure", arr(f.pressure.clone()))
            .with_component_from_data("phi", arr(f.phi.clone()))
            .with_component_from_data("speed", arr(speed))
            .with_component_from_data("id", Arc::new(UInt32Array::from(f.id.clone())) as ArrayRef)
            .with_component_from_data("phase", Arc::new(UInt8Array::from(f.phase.clone())) as ArrayRef);
        let r = if self.planar {
            let pts = Points2D::new(f.position.iter().map(|p| [p[0], p[1]])).with_radii([self.radius]).with_colors(colors);
            self.rec.log("particles", &[&pts as &dyn rerun::AsComponents, &values])
        } else {
            let pts = Points3D::new(f.position.iter().copied()).with_radii([self.radius]).with_colors(colors);
            self.rec.log("particles", &[&pts as &dyn rerun::AsComponents, &values])
        };
        r.map_err(|e| rerun_error(&self.sink, e))?;
        // Hand the frame to the sink before the next one is decoded: without this the SDK
        // queues frames as fast as the log is read, and memory grows with the log.
        self.rec.flush_with_timeout(self.flush_timeout).map_err(|e| rerun_error(&self.sink, e))
    }

    fn log_legend(&mut self, range: Range) -> Result<()> {
        let how = if self.coloring.range.is_some() {
            "over the whole log (or as given by --range)"
        } else {
            "of the frames so far (it widens as the run goes on)"
        };
        let md = format!(
            "**Colour: {}**, viridis: dark purple = **{}**, yellow = **{}**, the range {how}.\n\n\
             Hover a particle for its density, pressure, phi, speed, id and phase.\n",
            self.coloring.field.label(),
            sig(range.lo, 6),
            sig(range.hi, 6)
        );
        let doc = TextDocument::from_markdown(md);
        let r = if self.coloring.range.is_some() { self.rec.log_static("legend", &doc) } else { self.rec.log("legend", &doc) };
        r.map_err(|e| rerun_error(&self.sink, e))?;
        self.legend_logged = true;
        Ok(())
    }

    /// How long [`Viewer::finish`] waits for undelivered data (a live run waits on it, so
    /// it gives up sooner than a replay).
    pub fn set_flush_timeout(&mut self, timeout: Duration) {
        self.flush_timeout = timeout;
    }

    /// Flushes everything to the sink; undelivered data is an error naming the sink.
    pub fn finish(self) -> Result<()> {
        self.rec.flush_with_timeout(self.flush_timeout).map_err(|e| rerun_error(&self.sink, e))?;
        // Dropping the stream closes the sink (a file sink writes its end marker).
        drop(self.rec);
        Ok(())
    }
}

/// Rerun's view coordinates (right-handed) whose up is the domain axis nearest `up`.
fn view_coordinates(up: [f64; 3]) -> Option<rerun::ViewCoordinates> {
    let axis = (0..3).max_by(|&a, &b| up[a].abs().total_cmp(&up[b].abs()))?;
    match (axis, up[axis] > 0.0) {
        (1, true) => Some(rerun::ViewCoordinates::RIGHT_HAND_Y_UP()),
        (1, false) => Some(rerun::ViewCoordinates::RIGHT_HAND_Y_DOWN()),
        (2, true) => Some(rerun::ViewCoordinates::RIGHT_HAND_Z_UP()),
        (2, false) => Some(rerun::ViewCoordinates::RIGHT_HAND_Z_DOWN()),
        (_, true) => Some(rerun::ViewCoordinates::RIGHT_HAND_X_UP()),
        (_, false) => Some(rerun::ViewCoordinates::RIGHT_HAND_X_DOWN()),
    }
}

/// A stable recording id for a log: the same run replayed twice lands in one recording.
pub fn recording_id(run: &BTreeMap<String, String>, path: &Path) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    for k in ["scene_hash", "created", "git_commit", "command_line"] {
        h.update(run.get(k).map(String::as_str).unwrap_or("").as_bytes());
        h.update([0]);
    }
    if run.is_empty() {
        h.update(path.to_string_lossy().as_bytes());
    }
    let d = h.finalize();
    let hex: String = d.iter().take(8).map(|b| format!("{b:02x}")).collect();
    format!("powder-{hex}")
}
