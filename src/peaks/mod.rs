//! `powder peaks LOG`: the maps hazard engineers read from an avalanche run on a terrain
//! (AvaFrame com1DFA, RAMMS and r.avaflow give the same): on the terrain's grid, the peak
//! flow thickness, peak velocity and peak impact pressure (rho v^2) each cell saw over the
//! run, for the dense core and, in a mixture, for the powder cloud; as ESRI ASCII grids with
//! the DEM's georeference and as PNG maps; and the AIMEC runout along a path line.
//!
//! Per frame, a particle counts for the core when its phi is at least the run's `core_phi`
//! (every particle of a single-phase run), for the cloud when phi is in
//! [`cloud_phi`, `core_phi`). In the cell under it (the grid cell holding its x, z):
//! - flow thickness = its distance above the terrain, normal to the surface, plus dx/2 (a
//!   particle's half-spacing), the largest over the particles there;
//! - velocity = |v|; pressure = rho |v|^2 with the particle's own density.
//!
//! Each map keeps the largest value of every frame: the peak is as fine in time as the
//! log's frames (`output.frame_every`).
//!
//! A 2-D run (`domain.dimensions = 2`) gets the same fields along its terrain profile, as a
//! CSV and a plot, and the runout along the profile ([`profile`]).

pub mod profile;
pub mod raster;
pub mod runout;

use crate::record::{LogMessage, LogReader, Topics};
use crate::{Error, Result};
use raster::Raster;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// Arguments of `powder peaks`.
#[derive(clap::Args, Debug)]
#[command(after_help = "Writes LOGSTEM_core_pft.asc (peak flow thickness, m), _core_pfv.asc (peak velocity, m/s) and \
_core_ppr.asc (peak pressure rho v^2, Pa), each also as .png, and _cloud_* for a mixture, into the log's directory \
(or -o DIR). Needs a run on a terrain ([terrain] in the scene). A 2-D run writes LOGSTEM_core_peaks.csv (columns x, \
height, pft, pfv, ppr along the profile, one row per bin of the run's spacing) and .png instead, and prints the \
runout along the profile (no --path).")]
pub struct PeaksArgs {
    /// Log (MCAP) of a run on a terrain.
    pub log: PathBuf,
    /// Directory for the rasters and maps [default: the log's directory].
    #[arg(short, long, value_name = "DIR")]
    pub output: Option<PathBuf>,
    /// Path line for the AIMEC runout, in scene x,z metres: "x0,z0;x1,z1;...".
    #[arg(long, value_name = "X,Z;X,Z...")]
    pub path: Option<String>,
    /// Pressure that defines the runout [Pa].
    #[arg(long, value_name = "PA", default_value_t = 1000.0, allow_hyphen_values = true)]
    pub threshold: f64,
    /// Lateral extent of the path over which the peak pressure is taken [m]
    /// [default: 10 cells].
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub width: Option<f64>,
    /// Overwrite existing rasters and maps.
    #[arg(long)]
    pub force: bool,
}

/// The peak fields of one layer (core or cloud).
#[derive(Clone, Debug)]
pub struct Peaks {
    pub thickness: Raster,
    pub velocity: Raster,
    pub pressure: Raster,
}

/// Peak fields of the core and (for a mixture) the cloud over every frame of `log`.
pub fn compute(log: &LogReader) -> Result<(Peaks, Option<Peaks>)> {
    let shown = log.path().display().to_string();
    let dem = log.terrain()?.ok_or_else(|| {
        Error::input(format!("{shown}: the run has no terrain; peak maps are made on a terrain's grid ([terrain] in the scene)"))
    })?;
    let resolved = log
        .resolved_scene()
        .ok_or_else(|| Error::input(format!("{shown}: the log has no resolved scene")))?;
    let params = &resolved["params"];
    let dx = params["dx"].as_f64().filter(|d| *d > 0.0).ok_or_else(|| Error::input(format!("{shown}: the resolved scene has no spacing")))?;
    let (mixture, core_phi, cloud_phi) = layer_phi(params);
    let empty = || Peaks { thickness: Raster::zeros_like(&dem), velocity: Raster::zeros_like(&dem), pressure: Raster::zeros_like(&dem) };
    let (mut core, mut cloud) = (empty(), mixture.then(empty));
    let mut frames = 0usize;
    log.stream(Topics { frames: true, ..Topics::default() }, None, |m| {
        if let LogMessage::Frame(f) = m {
            frames += 1;
            for i in 0..f.len() {
                let phi = f.phi.get(i).copied().unwrap_or(1.0) as f64;
                let layer = if phi >= core_phi {
                    &mut core
                } else if let Some(c) = cloud.as_mut().filter(|_| phi >= cloud_phi) {
                    c
                } else {
                    continue;
                };
                let [x, y, z] = f.position[i].map(|c| c as f64);
                let Some(cell) = layer.thickness.cell(x, z) else { continue };
                let above = (y - dem.height(x, z)) * dem.normal_y(x, z) + 0.5 * dx;
                let v2 = f.velocity[i].iter().map(|&c| (c as f64) * (c as f64)).sum::<f64>();
                layer.thickness.raise(cell, above.max(0.0));
                layer.velocity.raise(cell, v2.sqrt());
                layer.pressure.raise(cell, f.density[i] as f64 * v2);
            }
        }
        Ok(ControlFlow::Continue(()))
    })?;
    if frames == 0 {
        return Err(Error::input(format!("{shown}: the log holds no particle frames")));
    }
    Ok((core, cloud))
}

/// Whether the run is a mixture, and the phi from which a particle counts for the core and
/// for the cloud (every particle is core in a single-phase run).
fn layer_phi(params: &serde_json::Value) -> (bool, f64, f64) {
    match params.get("mixture").filter(|m| !m.is_null()) {
        Some(m) => (true, m["core_phi"].as_f64().unwrap_or(0.5), m["cloud_phi"].as_f64().unwrap_or(0.01)),
        None => (false, f64::NEG_INFINITY, f64::NEG_INFINITY),
    }
}

/// `powder peaks`.
pub fn run(a: &PeaksArgs) -> Result<()> {
    let path = a.path.as_deref().map(runout::Path::parse).transpose().map_err(|e| Error::input(format!("--path: {e}")))?;
    if !(a.threshold.is_finite() && a.threshold > 0.0) {
        return Err(Error::input(format!("--threshold {}: give a positive pressure in Pa", a.threshold)));
    }
    if let Some(w) = a.width
        && !(w.is_finite() && w > 0.0)
    {
        return Err(Error::input(format!("--width {w}: give a positive width in metres")));
    }
    let dir = a.output.clone().unwrap_or_else(|| a.log.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf());
    if !dir.is_dir() {
        return Err(Error::Io(format!("-o {}: not a directory; create it first", dir.display())));
    }
    let stem = a.log.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into());
    let mut log = LogReader::open(&a.log)?;
    log.skip_damaged(true);
    if log.dimensions() == 2 {
        return profile::run(a, &log, &dir, &stem);
    }
    let (core, cloud) = compute(&log)?;

    let layers: Vec<(&str, &Peaks)> = std::iter::once(("core", &core)).chain(cloud.as_ref().map(|c| ("cloud", c))).collect();
    let mut outputs = Vec::new();
    for (layer, p) in &layers {
        for (key, title, unit, r) in [
            ("pft", "peak flow thickness", "m", &p.thickness),
            ("pfv", "peak velocity", "m/s", &p.velocity),
            ("ppr", "peak pressure rho v^2", "Pa", &p.pressure),
        ] {
            let asc = dir.join(format!("{stem}_{layer}_{key}.asc"));
            let png = asc.with_extension("png");
            for f in [&asc, &png] {
                crate::output::claim(f, a.force, "-o", &[&a.log])?;
            }
            outputs.push((asc, png, format!("{layer} {title}"), unit, r));
        }
    }
    for (asc, png, title, unit, r) in &outputs {
        std::fs::write(asc, r.to_asc()).map_err(|e| Error::Io(format!("cannot write {}: {e}", asc.display())))?;
        r.draw_png(&format!("{stem}: {title} [{unit}]"), unit, png)?;
        let flowed = r.values.iter().filter(|&&v| v > 0.0).count();
        println!("{:<32} max {:>10.4e} {unit:<4} in {flowed} of {} cells -> {}", title, r.max(), r.values.len(), asc.display());
    }
    if let Some(path) = &path {
        let width = a.width.unwrap_or(10.0 * core.pressure.cellsize);
        for (layer, p) in &layers {
            match runout::runout(&p.pressure, path, width, a.threshold) {
                Some(r) => println!(
                    "{layer} runout (peak pressure >= {} Pa within {width} m of the path): s = {:.4} m along it, at x = {:.4} m, z = {:.4} m (easting {:.3}, northing {:.3})",
                    a.threshold,
                    r.s,
                    r.x,
                    r.z,
                    p.pressure.xllcorner + r.x,
                    p.pressure.yllcorner + p.pressure.nrows as f64 * p.pressure.cellsize - r.z
                ),
                None => println!("{layer} runout: the peak pressure reaches {} Pa nowhere along the path", a.threshold),
            }
        }
    }
    Ok(())
}
