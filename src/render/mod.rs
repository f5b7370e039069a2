//! `powder render`: pictures (PNG) and animations (GIF) of a run, straight from its log.
//!
//! What it draws: the fluid particles of one `/particles` frame as shaded impostor spheres
//! (depth-tested, so the nearest surface shows), coloured by a field through the viridis
//! colormap; the `/boundary` particles as small translucent grey discs, leaving out the walls
//! whose inside faces away from the camera (the near walls and the lid of a box), so a box
//! reads as a cutaway; with `--cloud`, the particles of low snow fraction phi as soft
//! translucent splats over the dense core; a colour bar with its range on the right, and the
//! simulated time in the top left corner.
//!
//! A 2-D run (particles at z = 0, see [`LogReader::dimensions`]) is drawn by default from
//! the side, orthographically: looking down -z at the x-y plane, x right and y up, framing
//! the domain's x-y extent and the walls (every wall is drawn: in the plane none faces
//! away). Any of --view, --azimuth, --elevation or --distance gives the perspective camera
//! instead, as for a 3-D run, with the named view `side` unless --view says otherwise.
//!
//! The particles are drawn offscreen by wgpu on the project's [`GpuContext`] (Mesa lavapipe
//! included); the colour bar and the text are drawn on the CPU with the bitmap font of the
//! check plot. Determinism: the draw order is a stable sort by depth with ties broken by
//! particle id, the PNG holds no time stamp, and the GIF palette comes from NeuQuant, which
//! is deterministic; so the same log on the same adapter gives the same bytes.

pub mod camera;
mod gpu;

use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::draw::Canvas;
use crate::draw::colormap::{self, Range, Rgb};
use crate::draw::number::sig;
use crate::record::{Field, LogReader, METADATA_RUN, ParticleFrame};
use crate::device::GpuContext;
use crate::{Error, Result};
use camera::{Bounds, Camera, View};
pub use gpu::Instance;

const BACKGROUND: Rgb = [250, 250, 250];
const TEXT: Rgb = [35, 35, 35];
/// Significant digits of the colour bar's labels (and of the range `render` prints).
const LABEL_DIGITS: usize = 4;
const BOUNDARY: [u8; 4] = [120, 120, 120, 110];
/// Most frames one GIF may hold.
const MAX_GIF_FRAMES: usize = 2000;

#[derive(clap::Args, Debug)]
#[command(after_help = "Formats, chosen by the extension of -o: .png a single frame (--at T), \
.gif an animation (--from T0 --to T1 --fps F; frames at T0, T0 + 1/F, ... up to T1, each showing \
the log's frame nearest that time; GIF stores delays in 1/100 s). Times must lie within the log's \
frame times. Colour: --color, default phi when the frames' phi varies (a mixture), else speed; the \
range is that of the rendered frames unless --range LO:HI is given.")]
pub struct RenderArgs {
    /// Log file (MCAP) written by `powder simulate`.
    pub log: PathBuf,
    /// Output image: .png (one frame, with --at) or .gif (animation, with --from/--to/--fps).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Overwrite the output image if it exists (without this an existing file is refused).
    #[arg(long)]
    pub force: bool,
    /// Simulation time of the frame to draw [s] (the log's frame nearest to it).
    #[arg(long, value_name = "T", conflicts_with_all = ["from", "to", "fps"], allow_hyphen_values = true)]
    pub at: Option<f64>,
    /// First time of the animation [s] (default: the first frame).
    #[arg(long, value_name = "T0", allow_hyphen_values = true)]
    pub from: Option<f64>,
    /// Last time of the animation [s] (default: the last frame).
    #[arg(long, value_name = "T1", allow_hyphen_values = true)]
    pub to: Option<f64>,
    /// Animation frames per second of simulated time [default: 10].
    #[arg(long, value_name = "F")]
    pub fps: Option<f64>,
    /// Field that sets the colour [default: phi if it varies, else speed].
    #[arg(long, value_enum)]
    pub color: Option<Field>,
    /// Colour range LO:HI instead of the range of the rendered frames.
    #[arg(long, value_name = "LO:HI", allow_hyphen_values = true)]
    pub range: Option<String>,
    /// Named camera direction [default: oblique; for a 2-D log an orthographic side view
    /// of the x-y plane, unless a camera option is given].
    #[arg(long, value_enum)]
    pub view: Option<View>,
    /// Camera azimuth about +y [deg], from +z towards +x (overrides the view's).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub azimuth: Option<f32>,
    /// Camera elevation above the x-z plane [deg] (overrides the view's).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub elevation: Option<f32>,
    /// Camera distance from the scene's centre [m] (default: fit the fluid and walls).
    #[arg(long, value_name = "M")]
    pub distance: Option<f32>,
    /// Image size in pixels.
    #[arg(long, value_name = "WxH", default_value = "960x540")]
    pub size: String,
    /// Draw particles with phi below --cloud-below as a translucent cloud over the dense core.
    #[arg(long)]
    pub cloud: bool,
    /// The cloud's phi threshold [default: half the frame's largest phi].
    #[arg(long, value_name = "PHI", requires = "cloud")]
    pub cloud_below: Option<f64>,
    /// Flat colour instead of shaded spheres (every particle exactly its colormap colour).
    #[arg(long)]
    pub flat: bool,
    /// Leave out the boundary (wall) particles.
    #[arg(long)]
    pub no_boundary: bool,
}

/// Boundary particles with the direction of the fluid side of their wall (zero where
/// unknown), used to leave out walls that face away from the camera.
#[derive(Clone, Debug, Default)]
pub struct Boundary {
    pub id: Vec<u32>,
    pub position: Vec<[f32; 3]>,
    pub inward: Vec<[f32; 3]>,
}

impl Boundary {
    /// Boundary particles without wall directions: all of them are drawn.
    pub fn without_normals(f: &ParticleFrame) -> Boundary {
        Boundary { id: f.id.clone(), position: f.position.clone(), inward: vec![[0.0; 3]; f.len()] }
    }

    /// Wall directions from the resolved scene (as attached to the log): a particle outside
    /// a non-periodic face of the domain box belongs to that face's wall; one inside the box
    /// to the nearest extra plane wall, whose normal points into the fluid.
    pub fn from_scene(f: &ParticleFrame, resolved: &serde_json::Value, dx: f64) -> Boundary {
        let vec3 = |v: &serde_json::Value| -> Option<Vec3> {
            let a = v.as_array()?;
            (a.len() == 3).then_some(())?;
            Some(Vec3::new(a[0].as_f64()? as f32, a[1].as_f64()? as f32, a[2].as_f64()? as f32))
        };
        let domain = &resolved["scene"]["domain"];
        // A 2-D run's walls are lines in the x-y plane: none faces away from the camera.
        if domain["dimensions"].as_u64() == Some(2) {
            return Boundary::without_normals(f);
        }
        let (Some(min), Some(max)) = (vec3(&domain["min"]), vec3(&domain["max"])) else {
            return Boundary::without_normals(f);
        };
        let periodic: Vec<bool> = (0..3).map(|a| domain["periodic"][a].as_bool().unwrap_or(false)).collect();
        let planes: Vec<(Vec3, Vec3)> = resolved["scene"]["walls"]["plane"]
            .as_array()
            .map(|ps| {
                ps.iter()
                    .filter_map(|p| Some((vec3(&p["point"])?, vec3(&p["normal"])?.normalize_or_zero())))
                    .collect()
            })
            .unwrap_or_default();
        let eps = (0.25 * dx) as f32;
        let inward = f
            .position
            .iter()
            .map(|&p| {
                let p = Vec3::from(p);
                let mut n = Vec3::ZERO;
                for a in (0..3).filter(|&a| !periodic[a]) {
                    if p[a] < min[a] + eps {
                        n[a] += 1.0;
                    } else if p[a] > max[a] - eps {
                        n[a] -= 1.0;
                    }
                }
                if n == Vec3::ZERO {
                    let nearest = planes.iter().min_by(|a, b| {
                        (p - a.0).dot(a.1).abs().total_cmp(&(p - b.0).dot(b.1).abs())
                    });
                    if let Some(&(_, normal)) = nearest {
                        n = normal;
                    }
                }
                n.normalize_or_zero().to_array()
            })
            .collect();
        Boundary { id: f.id.clone(), position: f.position.clone(), inward }
    }
}

/// How particles become pixels.
#[derive(Clone, Debug)]
pub struct Style {
    pub field: Field,
    pub range: Range,
    /// Sphere radius [m] (half the particle spacing by default).
    pub radius: f32,
    /// Lambert shading (false: flat colour).
    pub shaded: bool,
    /// Draw particles with phi below this as the translucent cloud.
    pub cloud_below: Option<f64>,
}

/// Where the camera looks from; the distance is fitted to `bounds` unless given.
#[derive(Clone, Copy, Debug)]
pub struct CameraSpec {
    pub azimuth_deg: f32,
    pub elevation_deg: f32,
    pub distance: Option<f32>,
    pub bounds: Bounds,
    /// An orthographic view down -z framing the x-y extent of `bounds` (the default for a
    /// 2-D run); the angles and the distance are then not used.
    pub orthographic: bool,
}

/// A rendered image: RGB, row-major, top row first.
#[derive(Clone, Debug)]
pub struct Picture {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
    /// The colour bar's pixels: columns `bar[0]..bar[2]`, rows `bar[1]..bar[3]`; the top row
    /// has the colour of the range's top, the bottom row that of its bottom.
    pub bar: [usize; 4],
    /// The part that shows the particles: columns `scene[0]..scene[2]`, rows
    /// `scene[1]..scene[3]` (below the time stamp, left of the colour bar).
    pub scene: [usize; 4],
}

impl Picture {
    pub fn pixel(&self, x: usize, y: usize) -> Rgb {
        let i = 3 * (y * self.width + x);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// Writes an 8-bit RGB PNG.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        Canvas::from_rgb(self.width, self.height, self.rgb.clone()).save(path)
    }
}

/// The background colour of every picture.
pub fn background() -> Rgb {
    BACKGROUND
}

/// Draws frames with one GPU device; build once, render many.
pub struct Renderer {
    gpu: gpu::Gpu,
}

impl Renderer {
    /// Opens the GPU adapter the environment selects (see [`GpuContext::new`]).
    pub fn new() -> Result<Renderer> {
        Ok(Renderer { gpu: gpu::Gpu::new(GpuContext::new()?)? })
    }

    /// One line naming the adapter.
    pub fn describe(&self) -> String {
        self.gpu.describe()
    }

    /// Draws `frame` (and `boundary`) into a `width` x `height` picture.
    pub fn render(
        &self,
        frame: &ParticleFrame,
        boundary: Option<&Boundary>,
        spec: &CameraSpec,
        style: &Style,
        width: usize,
        height: usize,
    ) -> Result<Picture> {
        let scale = if height >= 1000 { 2 } else { 1 };
        let big = if height >= 400 { 2 } else { 1 };
        let (lo, hi) = (sig(style.range.lo, LABEL_DIGITS), sig(style.range.hi, LABEL_DIGITS));
        let mid = sig(0.5 * (style.range.lo + style.range.hi), LABEL_DIGITS);
        let label_w = 8 * scale * lo.len().max(hi.len()).max(mid.len());
        let bar_w = 14 * scale;
        let panel = (12 + bar_w + 8 + label_w + 12).max(8 * scale * style.field.label().len() + 16);
        if width < panel + 64 || height < 100 {
            return Err(Error::input(format!(
                "--size {width}x{height}: too small for the particles and a colour bar; give at least {}x100",
                panel + 64
            )));
        }
        let scene_w = width - panel;
        // The time stamp gets a band of its own above the particles.
        let header = 10 + 8 * big + 4 + 8 * scale + 6;
        let scene_h = height - header;
        let mut cam = match spec.distance {
            _ if spec.orthographic => Camera::fit_orthographic(&spec.bounds, scene_w as f32 / scene_h as f32),
            Some(d) => {
                let mut c = Camera::fit(&spec.bounds, spec.azimuth_deg, spec.elevation_deg, 1.0);
                c.distance = d;
                c
            }
            None => Camera::fit(&spec.bounds, spec.azimuth_deg, spec.elevation_deg, scene_w as f32 / scene_h as f32),
        };
        cam.aspect = scene_w as f32 / scene_h as f32;
        if spec.distance.is_some() && !spec.orthographic {
            cam.scene_radius = cam.scene_radius.max(cam.distance);
        }

        let (spheres, discs, splats) = instances(frame, boundary, &cam, style);
        let lists = gpu::DrawLists { spheres: &spheres, discs: &discs, splats: &splats, shaded: style.shaded, background: BACKGROUND };
        let scene_rgb = self.gpu.draw(&cam, &lists, scene_w as u32, scene_h as u32)?;

        let mut cv = Canvas::new(width, height);
        cv.rect(0, 0, width, height, BACKGROUND);
        for y in 0..scene_h {
            let row = 3 * (header + y) * width;
            cv.px[row..row + 3 * scene_w].copy_from_slice(&scene_rgb[3 * y * scene_w..3 * (y + 1) * scene_w]);
        }
        // Colour bar: the top row is the range's top (t = 1), the bottom row its bottom (t = 0).
        let (bx0, bx1) = (scene_w + 12, scene_w + 12 + bar_w);
        let (by0, by1) = (height / 6, height - height / 6);
        for y in by0..by1 {
            let t = (by1 - 1 - y) as f64 / (by1 - 1 - by0).max(1) as f64;
            cv.rect(bx0, y, bx1, y + 1, colormap::viridis(t));
        }
        let lx = bx1 + 8;
        cv.text_scaled(lx, by0, &hi, TEXT, scale);
        cv.text_scaled(lx, (by0 + by1) / 2 - 4 * scale, &mid, TEXT, scale);
        cv.text_scaled(lx, by1 - 8 * scale, &lo, TEXT, scale);
        let title_y = by0.saturating_sub(8 * scale + 10);
        cv.text_scaled(scene_w + 12, title_y, style.field.label(), TEXT, scale);
        // Time stamp, top left.
        cv.text_scaled(12, 10, &format!("t = {} s", fmt_time(frame.t)), TEXT, big);
        cv.text_scaled(12, 14 + 8 * big, &format!("step {}, {} particles", frame.step, frame.len()), TEXT, scale);
        Ok(Picture { width, height, rgb: cv.px, bar: [bx0, by0, bx1, by1], scene: [0, header, scene_w, height] })
    }
}

/// The time stamp: four decimals (frames are rarely closer than 0.1 ms).
fn fmt_time(t: f64) -> String {
    format!("{t:.4}")
}

/// The draw lists: opaque spheres front to back, translucent boundary discs and cloud
/// splats back to front; every order a stable sort by depth with ties broken by id.
fn instances(
    frame: &ParticleFrame,
    boundary: Option<&Boundary>,
    cam: &Camera,
    style: &Style,
) -> (Vec<Instance>, Vec<Instance>, Vec<Instance>) {
    let mut core: Vec<(f32, u32, Instance)> = Vec::with_capacity(frame.len());
    let mut cloud: Vec<(f32, u32, Instance)> = Vec::new();
    for i in 0..frame.len() {
        let p = frame.position[i];
        if !Vec3::from(p).is_finite() {
            continue;
        }
        let [r, g, b] = style.range.color(style.field.value(frame, i));
        let depth = cam.depth(Vec3::from(p));
        match style.cloud_below {
            Some(thr) if (frame.phi[i] as f64) < thr => {
                let a = 30.0 + 120.0 * (frame.phi[i] as f64 / thr).clamp(0.0, 1.0);
                let inst = Instance { center: p, radius: 2.0 * style.radius, color: [r, g, b, a.round() as u8] };
                cloud.push((depth, frame.id[i], inst));
            }
            _ => core.push((depth, frame.id[i], Instance { center: p, radius: style.radius, color: [r, g, b, 255] })),
        }
    }
    let mut walls: Vec<(f32, u32, Instance)> = Vec::new();
    if let Some(b) = boundary {
        let eye = cam.eye();
        for k in 0..b.position.len() {
            let p = Vec3::from(b.position[k]);
            let n = Vec3::from(b.inward[k]);
            if !p.is_finite() || n.dot(eye - p) < 0.0 {
                continue;
            }
            let inst = Instance { center: b.position[k], radius: 0.6 * style.radius, color: BOUNDARY };
            walls.push((cam.depth(p), b.id[k], inst));
        }
    }
    core.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for list in [&mut walls, &mut cloud] {
        list.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    }
    let strip = |v: Vec<(f32, u32, Instance)>| v.into_iter().map(|x| x.2).collect();
    (strip(core), strip(walls), strip(cloud))
}

/// The log's frame whose time is nearest `t` (ties: the earlier), or an error naming the
/// frame times when `t` lies outside them.
pub fn nearest_frame(times: &[f64], t: f64, flag: &str, log: &Path) -> Result<usize> {
    let (Some(&first), Some(&last)) = (times.first(), times.last()) else {
        return Err(no_frames(log));
    };
    const TOL: f64 = 1e-9;
    if !t.is_finite() || t < first - TOL || t > last + TOL {
        return Err(Error::input(format!(
            "{flag} {t}: outside the particle frames of {} (t = {} to {} s, {} frames); pick a time in that range",
            log.display(),
            sig(first, 6),
            sig(last, 6),
            times.len()
        )));
    }
    let mut best = 0;
    for (i, &ti) in times.iter().enumerate() {
        if (ti - t).abs() < (times[best] - t).abs() {
            best = i;
        }
    }
    Ok(best)
}

fn no_frames(log: &Path) -> Error {
    Error::input(format!(
        "{}: the log has no /particles frames to draw; simulate with a --frame-every shorter than --until",
        log.display()
    ))
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Format {
    Png,
    Gif,
}

fn parse_size(s: &str) -> Result<(usize, usize)> {
    let bad = || Error::input(format!("--size {s}: give WIDTHxHEIGHT in pixels, e.g. 960x540"));
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (usize, usize) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(Error::input(format!("--size {s}: each side must be 1 to 16384 pixels")));
    }
    Ok((w, h))
}

/// Particle spacing of the run: the resolved scene's `params.dx`, else the `powder.run`
/// metadata, else an estimate from the first frame's bounding box.
fn spacing(log: &LogReader, resolved: Option<&serde_json::Value>, first: &ParticleFrame) -> f64 {
    let from_scene = resolved.and_then(|r| r["params"]["dx"].as_f64());
    let from_meta = || log.metadata(METADATA_RUN)?.get("particle_spacing")?.parse::<f64>().ok();
    if let Some(dx) = from_scene.or_else(from_meta).filter(|d| d.is_finite() && *d > 0.0) {
        return dx;
    }
    let mut b = Bounds::empty();
    first.position.iter().for_each(|&p| b.add(p));
    let e = b.max - b.min;
    let n = first.len().max(1) as f64;
    let vol: f64 = [e.x, e.y, e.z].iter().filter(|&&x| x > 0.0).map(|&x| x as f64).product();
    let dims = [e.x, e.y, e.z].iter().filter(|&&x| x > 0.0).count().max(1) as f64;
    let dx = (vol / n).powf(1.0 / dims);
    if dx.is_finite() && dx > 0.0 { dx } else { 1e-2 }
}

/// `powder render`.
pub fn run(a: &RenderArgs) -> Result<()> {
    let ext = a.output.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
    let format = match ext.as_deref() {
        Some("png") => Format::Png,
        Some("gif") => Format::Gif,
        _ => {
            return Err(Error::input(format!(
                "-o {}: powder render writes .png (one frame, --at T) or .gif (animation, --from/--to/--fps); \
                 name the output accordingly",
                a.output.display()
            )));
        }
    };
    let (width, height) = parse_size(&a.size)?;
    let fixed_range = a.range.as_deref().map(Range::parse).transpose()?;
    crate::output::claim(&a.output, a.force, "-o", &[&a.log])?;
    if format == Format::Png && a.at.is_none() {
        return Err(Error::input(format!(
            "-o {}: a PNG is one frame; give --at T (or write a .gif with --from/--to/--fps)",
            a.output.display()
        )));
    }
    if format == Format::Gif && a.at.is_some() {
        return Err(Error::input(format!(
            "--at with -o {}: a GIF is an animation; give --from T0 --to T1 --fps F (or write a .png)",
            a.output.display()
        )));
    }
    if let Some(f) = a.fps
        && !(f.is_finite() && f > 0.0)
    {
        return Err(Error::input(format!("--fps {f}: give a positive number of frames per simulated second")));
    }

    let mut log = LogReader::open(&a.log)?;
    log.skip_damaged(true);
    let times = log.frame_times()?;
    if times.is_empty() {
        return Err(no_frames(&a.log));
    }
    // The log frames to draw, one per output frame.
    let picks: Vec<usize> = match format {
        Format::Png => vec![nearest_frame(&times, a.at.unwrap_or(0.0), "--at", &a.log)?],
        Format::Gif => {
            let t0 = a.from.unwrap_or(times[0]);
            let t1 = a.to.unwrap_or(times[times.len() - 1]);
            nearest_frame(&times, t0, "--from", &a.log)?;
            nearest_frame(&times, t1, "--to", &a.log)?;
            if t1 < t0 {
                return Err(Error::input(format!("--from {t0} --to {t1}: the animation must not end before it starts")));
            }
            let fps = a.fps.unwrap_or(10.0);
            let n = ((t1 - t0) * fps + 1e-6).floor() as usize + 1;
            if n > MAX_GIF_FRAMES {
                return Err(Error::input(format!(
                    "--fps {fps} over {} s gives {n} frames, more than the {MAX_GIF_FRAMES} a GIF may hold here; lower --fps",
                    t1 - t0
                )));
            }
            (0..n)
                .map(|k| nearest_frame(&times, (t0 + k as f64 / fps).min(t1), "--from/--to", &a.log))
                .collect::<Result<_>>()?
        }
    };
    let load = |i: usize| -> Result<ParticleFrame> {
        log.frames_between(times[i], times[i])?.into_iter().next().ok_or_else(|| {
            Error::Input(format!("{}: the particle frame at t = {} s could not be read", a.log.display(), times[i]))
        })
    };

    // First pass over the distinct frames: field ranges, phi's spread, and the bounds.
    let mut distinct = picks.clone();
    distinct.sort_unstable();
    distinct.dedup();
    let mut ranges: Vec<Option<Range>> = vec![None; Field::ALL.len()];
    let mut bounds = Bounds::empty();
    let (mut min_phi, mut max_phi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut first = None;
    for &i in &distinct {
        let f = load(i)?;
        for (k, field) in Field::ALL.iter().enumerate() {
            if let Some(r) = field.range(&f) {
                ranges[k] = Some(match ranges[k] {
                    None => r,
                    Some(q) => Range { lo: q.lo.min(r.lo), hi: q.hi.max(r.hi) },
                });
            }
        }
        f.position.iter().for_each(|&p| bounds.add(p));
        for p in f.phi.iter().map(|&p| p as f64).filter(|p| p.is_finite()) {
            min_phi = min_phi.min(p);
            max_phi = max_phi.max(p);
        }
        if first.is_none() {
            first = Some(f);
        }
    }
    let first = first.ok_or_else(|| no_frames(&a.log))?;
    let phi_varies = max_phi - min_phi > 1e-6;
    let field = a.color.unwrap_or(if phi_varies { Field::Phi } else { Field::Speed });
    let range = match fixed_range {
        Some(r) => r,
        None => {
            let k = Field::ALL.iter().position(|&f| f == field).unwrap_or(0);
            ranges[k].ok_or_else(|| {
                Error::Input(format!("{}: no finite {} values in the frames to draw", a.log.display(), field.label()))
            })?
        }
    };

    let resolved = log.resolved_scene();
    let dx = spacing(&log, resolved.as_ref(), &first);
    let boundary = if a.no_boundary {
        None
    } else {
        log.boundary()?.map(|b| match &resolved {
            Some(r) => Boundary::from_scene(&b, r, dx),
            None => Boundary::without_normals(&b),
        })
    };
    if let Some(b) = &boundary {
        b.position.iter().for_each(|&p| bounds.add(p));
    }
    let radius = (0.5 * dx) as f32;
    // A 2-D run: by default the orthographic side view, framing the domain's x-y extent too
    // (an open top, say, that no particle reaches).
    let planar = log.dimensions() == 2;
    let orthographic = planar && a.view.is_none() && a.azimuth.is_none() && a.elevation.is_none() && a.distance.is_none();
    if orthographic && let Some(r) = &resolved {
        let xy = |v: &serde_json::Value| Some([v[0].as_f64()? as f32, v[1].as_f64()? as f32, 0.0]);
        let domain = &r["scene"]["domain"];
        if let (Some(lo), Some(hi)) = (xy(&domain["min"]), xy(&domain["max"])) {
            bounds.add(lo);
            bounds.add(hi);
        }
    }
    if bounds.is_empty() {
        bounds.add([0.0; 3]);
    }
    let view = a.view.unwrap_or(if planar { View::Side } else { View::Oblique });
    let (az, el) = view.angles();
    let spec = CameraSpec {
        azimuth_deg: a.azimuth.unwrap_or(az),
        elevation_deg: a.elevation.unwrap_or(el),
        distance: a.distance,
        bounds: bounds.grown(radius),
        orthographic,
    };
    if let Some(d) = a.distance
        && !(d.is_finite() && d > 0.0)
    {
        return Err(Error::input(format!("--distance {d}: give a positive distance in metres")));
    }
    let cloud_below = a.cloud.then(|| a.cloud_below.unwrap_or(0.5 * max_phi.max(0.0)));
    let style = Style { field, range, radius, shaded: !a.flat, cloud_below };

    let started = std::time::Instant::now();
    let renderer = Renderer::new()?;
    let summary = |what: String| {
        println!(
            "wrote {}: {what}, {width}x{height}, {} {} to {}, {:.2} s on {}",
            a.output.display(),
            field.label(),
            sig(range.lo, LABEL_DIGITS),
            sig(range.hi, LABEL_DIGITS),
            started.elapsed().as_secs_f64(),
            renderer.describe()
        );
    };
    match format {
        Format::Png => {
            let pic = renderer.render(&first, boundary.as_ref(), &spec, &style, width, height)?;
            pic.save_png(&a.output)?;
            summary(format!("frame at t = {} s", sig(first.t, 6)));
            Ok(())
        }
        Format::Gif => {
            let fps = a.fps.unwrap_or(10.0);
            let err = |e: String| Error::Io(format!("cannot write animation {}: {e}", a.output.display()));
            let (gw, gh) = (u16::try_from(width), u16::try_from(height));
            let (Ok(gw), Ok(gh)) = (gw, gh) else {
                return Err(Error::input(format!("--size {}: a GIF is at most 65535 pixels a side", a.size)));
            };
            let file = std::fs::File::create(&a.output).map_err(|e| err(e.to_string()))?;
            let mut enc = gif::Encoder::new(std::io::BufWriter::new(file), gw, gh, &[]).map_err(|e| err(e.to_string()))?;
            enc.set_repeat(gif::Repeat::Infinite).map_err(|e| err(e.to_string()))?;
            let delay = (100.0 / fps).round().clamp(2.0, 65535.0) as u16;
            let mut cached: Option<(usize, Vec<u8>)> = None;
            for &i in &picks {
                let rgb = match &cached {
                    Some((j, rgb)) if *j == i => rgb.clone(),
                    _ => {
                        let f = if i == distinct[0] { first.clone() } else { load(i)? };
                        renderer.render(&f, boundary.as_ref(), &spec, &style, width, height)?.rgb
                    }
                };
                let mut frame = gif::Frame::from_rgb_speed(gw, gh, &rgb, 10);
                frame.delay = delay;
                enc.write_frame(&frame).map_err(|e| err(e.to_string()))?;
                cached = Some((i, rgb));
            }
            enc.into_inner().map_err(|e| err(e.to_string()))?;
            let (t0, t1) = (times[picks[0]], times[picks[picks.len() - 1]]);
            summary(format!("{} frames from t = {} to {} s", picks.len(), sig(t0, 6), sig(t1, 6)));
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_frame_and_its_errors() {
        let times = [0.0, 0.01, 0.02, 0.03];
        let p = Path::new("run.mcap");
        assert_eq!(nearest_frame(&times, 0.0, "--at", p).unwrap(), 0);
        assert_eq!(nearest_frame(&times, 0.014, "--at", p).unwrap(), 1);
        assert_eq!(nearest_frame(&times, 0.016, "--at", p).unwrap(), 2);
        assert_eq!(nearest_frame(&times, 0.015, "--at", p).unwrap(), 1);
        assert_eq!(nearest_frame(&times, 0.03, "--at", p).unwrap(), 3);
        let e = nearest_frame(&times, 0.031, "--at", p).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("0 to 0.03 s"), "{e}");
        assert!(nearest_frame(&times, -0.5, "--at", p).is_err());
        assert!(nearest_frame(&[], 0.0, "--at", p).is_err());
    }

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("960x540").unwrap(), (960, 540));
        assert!(parse_size("960").is_err());
        assert!(parse_size("0x5").is_err());
    }
}
