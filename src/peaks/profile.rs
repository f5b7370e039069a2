//! `powder peaks` on a 2-D run: the peak fields along the terrain profile instead of on a
//! grid, and the runout along the profile (the 2-D form of AIMEC's runout, whose path is
//! the profile itself).
//!
//! The profile is cut into bins of the run's spacing dx along x, from `domain.min[0]` to
//! the snapped `domain.max[0]`: bin j holds x in [x0 + j dx, x0 + (j + 1) dx), its centre is
//! the lattice column x0 + (j + 1/2) dx. Per frame a particle raises the bin under it, with
//! the same values as a grid cell in 3-D (flow thickness = normal distance above the
//! profile + dx/2, |v|, rho |v|^2); each bin keeps its largest value over the frames.

use super::{PeaksArgs, layer_phi};
use crate::draw::chart::{self, Area, LinearAxis, Painted};
use crate::draw::number::sig;
use crate::record::{LogMessage, LogReader, Topics};
use crate::scene::terrain::Profile;
use crate::{Error, Result};
use plotters::prelude::*;
use std::ops::ControlFlow;
use std::path::Path;

/// The peak fields of one layer (core or cloud) along the profile, one value per bin.
#[derive(Clone, Debug, PartialEq)]
pub struct Along {
    /// Bin centres [m].
    pub x: Vec<f64>,
    /// The profile's height at each centre [m].
    pub height: Vec<f64>,
    /// Peak flow thickness normal to the profile [m].
    pub thickness: Vec<f64>,
    /// Peak speed [m/s].
    pub velocity: Vec<f64>,
    /// Peak pressure rho v^2 [Pa].
    pub pressure: Vec<f64>,
    /// The bins' width [m] and the first bin's lower edge.
    pub dx: f64,
    pub x0: f64,
}

/// The runout along the profile.
#[derive(Clone, Debug, PartialEq)]
pub struct Runout {
    /// Centre of the farthest bin downhill whose peak pressure reaches the threshold [m].
    pub x: f64,
    /// The profile's height there [m].
    pub height: f64,
    /// Distance along the profile's surface from the domain's uphill end [m].
    pub s: f64,
    /// That uphill end's x [m].
    pub from: f64,
}

impl Along {
    fn zeros(profile: &Profile, x0: f64, dx: f64, n: usize) -> Along {
        let x: Vec<f64> = (0..n).map(|j| x0 + (j as f64 + 0.5) * dx).collect();
        let height = x.iter().map(|&x| profile.height(x)).collect();
        Along { x, height, thickness: vec![0.0; n], velocity: vec![0.0; n], pressure: vec![0.0; n], dx, x0 }
    }

    /// The bin holding `x`, if it is on the domain.
    pub fn bin(&self, x: f64) -> Option<usize> {
        let j = ((x - self.x0) / self.dx).floor();
        (j >= 0.0 && (j as usize) < self.x.len()).then_some(j as usize)
    }

    /// The CSV text: `x,height,pft,pfv,ppr` (m, m, m, m/s, Pa), one row per bin, 9
    /// significant digits for x and the height, 6 for the peaks (exact zeros where nothing
    /// flowed).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("x,height,pft,pfv,ppr\n");
        for j in 0..self.x.len() {
            s += &format!(
                "{},{},{},{},{}\n",
                sig(self.x[j], 9),
                sig(self.height[j], 9),
                sig(self.thickness[j], 6),
                sig(self.velocity[j], 6),
                sig(self.pressure[j], 6)
            );
        }
        s
    }

    /// Whether the profile falls towards +x over the bins (else the flow runs out towards -x).
    fn downhill_is_plus_x(&self) -> bool {
        self.height.last() <= self.height.first()
    }

    /// The farthest bin downhill (towards the lower end of the domain's profile) whose peak
    /// pressure reaches `threshold`; `None` when none does.
    pub fn runout(&self, profile: &Profile, threshold: f64) -> Option<Runout> {
        let reached = |j: &usize| self.pressure[*j] >= threshold;
        let (lo, hi) = (self.x0, self.x0 + self.x.len() as f64 * self.dx);
        if self.downhill_is_plus_x() {
            let j = (0..self.x.len()).rev().find(reached)?;
            Some(Runout { x: self.x[j], height: self.height[j], s: profile.length(lo, self.x[j]), from: lo })
        } else {
            let j = (0..self.x.len()).find(reached)?;
            Some(Runout { x: self.x[j], height: self.height[j], s: profile.length(self.x[j], hi), from: hi })
        }
    }
}

/// Peak fields of the core and (for a mixture) the cloud along the profile of a 2-D run.
pub fn compute(log: &LogReader) -> Result<(Profile, Along, Option<Along>)> {
    let shown = log.path().display().to_string();
    let profile = log.profile()?.ok_or_else(|| {
        Error::input(format!("{shown}: the run has no terrain; peaks of a 2-D run are taken along its terrain profile ([terrain] file = \"profile.csv\" in the scene)"))
    })?;
    let resolved = log.resolved_scene().ok_or_else(|| Error::input(format!("{shown}: the log has no resolved scene")))?;
    let params = &resolved["params"];
    let dx = params["dx"].as_f64().filter(|d| *d > 0.0).ok_or_else(|| Error::input(format!("{shown}: the resolved scene has no spacing")))?;
    let end = |k: &str| params[k][0].as_f64().ok_or_else(|| Error::input(format!("{shown}: the resolved scene has no {k}")));
    let (x0, x1) = (end("domain_min")?, end("domain_max")?);
    let n = ((x1 - x0) / dx).round().max(1.0) as usize;
    let (mixture, core_phi, cloud_phi) = layer_phi(params);
    let (mut core, mut cloud) = (Along::zeros(&profile, x0, dx, n), mixture.then(|| Along::zeros(&profile, x0, dx, n)));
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
                let [x, y, _] = f.position[i].map(|c| c as f64);
                let Some(j) = layer.bin(x) else { continue };
                let above = (y - profile.height(x)) * profile.normal_y(x) + 0.5 * dx;
                let v2 = f.velocity[i].iter().map(|&c| (c as f64) * (c as f64)).sum::<f64>();
                raise(&mut layer.thickness[j], above.max(0.0));
                raise(&mut layer.velocity[j], v2.sqrt());
                raise(&mut layer.pressure[j], f.density[i] as f64 * v2);
            }
        }
        Ok(ControlFlow::Continue(()))
    })?;
    if frames == 0 {
        return Err(Error::input(format!("{shown}: the log holds no particle frames")));
    }
    Ok((profile, core, cloud))
}

fn raise(slot: &mut f64, v: f64) {
    if v > *slot {
        *slot = v;
    }
}

/// `powder peaks` on a 2-D run: `STEM_core_peaks.csv` and `.png` (and `_cloud_` for a
/// mixture) in `dir`, and the runout of each layer printed.
pub fn run(a: &PeaksArgs, log: &LogReader, dir: &Path, stem: &str) -> Result<()> {
    if a.path.is_some() {
        return Err(Error::input("--path: a 2-D run's path is its terrain profile, along x; remove --path"));
    }
    if a.width.is_some() {
        return Err(Error::input("--width: a 2-D run has no lateral extent to take the peak over; remove --width"));
    }
    let (profile, core, cloud) = compute(log)?;
    let layers: Vec<(&str, &Along)> = std::iter::once(("core", &core)).chain(cloud.as_ref().map(|c| ("cloud", c))).collect();
    let mut outputs = Vec::new();
    for (layer, p) in &layers {
        let csv = dir.join(format!("{stem}_{layer}_peaks.csv"));
        let png = csv.with_extension("png");
        for f in [&csv, &png] {
            crate::output::claim(f, a.force, "-o", &[&a.log])?;
        }
        outputs.push((*layer, *p, csv, png));
    }
    for (layer, p, csv, png) in &outputs {
        std::fs::write(csv, p.to_csv()).map_err(|e| Error::Io(format!("cannot write {}: {e}", csv.display())))?;
        let runout = p.runout(&profile, a.threshold);
        draw_png(p, &format!("{stem}: {layer} peaks along the profile"), a.threshold, runout.as_ref(), png)?;
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        let flowed = p.thickness.iter().filter(|&&v| v > 0.0).count();
        println!(
            "{layer} peaks along the profile: thickness max {:.4e} m, velocity max {:.4e} m/s, pressure max {:.4e} Pa in {flowed} of {} bins of {} m -> {}",
            max(&p.thickness),
            max(&p.velocity),
            max(&p.pressure),
            p.x.len(),
            sig(p.dx, 6),
            csv.display()
        );
        match runout {
            Some(r) => println!(
                "{layer} runout (peak pressure >= {} Pa): x = {:.4} m (height {:.4} m), s = {:.4} m along the profile from x = {:.4} m",
                a.threshold, r.x, r.height, r.s, r.from
            ),
            None => println!("{layer} runout: the peak pressure reaches {} Pa nowhere along the profile", a.threshold),
        }
    }
    Ok(())
}

const INK: RGBColor = RGBColor(20, 20, 20);
const GREY: RGBColor = RGBColor(110, 110, 110);
const GRID: RGBColor = RGBColor(225, 225, 225);
const FINE_GRID: RGBColor = RGBColor(242, 242, 242);
const FLOW: RGBColor = RGBColor(30, 80, 200);
const RUNOUT: RGBColor = RGBColor(210, 30, 30);
const WIDTH: usize = 900;
const PANEL: usize = 170;
const TITLE: usize = 30;

/// The plot: the profile with the peak flow surface over it, then the peak thickness,
/// velocity and pressure over x, the pressure with the threshold and the runout marked.
pub fn draw_png(p: &Along, title: &str, threshold: f64, runout: Option<&Runout>, path: &Path) -> Result<()> {
    let canvas = chart::paint(WIDTH, TITLE + 4 * PANEL, "the peaks plot", |root| {
        let (head, body) = root.split_vertically(TITLE as u32);
        head.draw_text(title, &chart::text(16.0, INK), (10, 7))?;
        let panels = body.split_evenly((4, 1));
        let (x0, x1) = (p.x0, p.x0 + p.x.len() as f64 * p.dx);
        // The surface the flow reached: thickness normal to the profile, drawn vertically.
        let top: Vec<f64> = (0..p.x.len()).map(|j| p.height[j] + p.thickness[j] * (1.0 + slope_at(p, j).powi(2)).sqrt()).collect();
        panel(&panels[0], (x0, x1), "terrain (grey) and peak flow surface [m]", &[(&p.height, GREY), (&top, FLOW)], None)?;
        panel(&panels[1], (x0, x1), "peak flow thickness [m]", &[(&p.thickness, FLOW)], None)?;
        panel(&panels[2], (x0, x1), "peak velocity [m/s]", &[(&p.velocity, FLOW)], None)?;
        panel(&panels[3], (x0, x1), "peak pressure rho v^2 [Pa], threshold and runout in red", &[(&p.pressure, FLOW)], Some((threshold, runout.map(|r| r.x))))
    })?;
    canvas.save(path)
}

/// The profile's slope at bin `j`, from its neighbours' heights.
fn slope_at(p: &Along, j: usize) -> f64 {
    let (a, b) = (j.saturating_sub(1), (j + 1).min(p.x.len() - 1));
    if b > a { (p.height[b] - p.height[a]) / (p.x[b] - p.x[a]) } else { 0.0 }
}

/// One panel over x: each curve of `series` (values at the bin centres, a colour), a
/// dashed threshold line and a runout marker when `marks` is given.
fn panel(area: &Area, (x0, x1): (f64, f64), name: &str, series: &[(&[f64], RGBColor)], marks: Option<(f64, Option<f64>)>) -> Painted {
    let values = series.iter().flat_map(|(v, _)| v.iter().copied()).chain(marks.map(|m| m.0));
    let (lo, hi) = values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
    let (lo, hi) = if lo < hi { (lo - 0.06 * (hi - lo), hi + 0.06 * (hi - lo)) } else if lo.is_finite() { (lo - 1.0, lo + 1.0) } else { (0.0, 1.0) };
    let (xa, ya) = (LinearAxis::new(x0, x1, 8), LinearAxis::new(lo, hi, 4));
    let mut c = ChartBuilder::on(area)
        .margin_left(10)
        .margin_right(24)
        .margin_top(18)
        .margin_bottom(4)
        .x_label_area_size(30)
        .y_label_area_size(80)
        .caption(name, chart::text(13.0, INK))
        .build_cartesian_2d(xa.clone(), ya.clone())?;
    c.configure_mesh()
        .x_label_formatter(&|x| xa.label(x))
        .y_label_formatter(&|y| ya.label(y))
        .x_desc("x [m]")
        .label_style(chart::text(12.0, INK))
        .axis_desc_style(chart::text(12.0, GREY))
        .bold_line_style(GRID)
        .light_line_style(FINE_GRID)
        .axis_style(GREY)
        .draw()?;
    let xs = {
        let n = series.first().map_or(0, |s| s.0.len());
        (0..n).map(|j| x0 + (j as f64 + 0.5) * (x1 - x0) / n as f64).collect::<Vec<f64>>()
    };
    for (v, colour) in series {
        c.draw_series(LineSeries::new(xs.iter().copied().zip(v.iter().copied()), colour.stroke_width(2)))?;
    }
    if let Some((threshold, at)) = marks {
        c.draw_series(DashedLineSeries::new([(x0, threshold), (x1, threshold)], 6, 4, RUNOUT.into()))?;
        if let Some(x) = at {
            c.draw_series(std::iter::once(PathElement::new(vec![(x, lo), (x, hi)], RUNOUT.stroke_width(2))))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A profile falling 0.5 m per metre; a pressure that decays linearly from the top.
    #[test]
    fn the_runout_is_the_farthest_bin_downhill_over_the_threshold() {
        let profile = Profile::new(vec![0.0, 10.0], vec![5.0, 0.0], String::new()).unwrap();
        let mut p = Along::zeros(&profile, 0.0, 1.0, 10);
        for j in 0..10 {
            p.pressure[j] = 1000.0 * (1.0 - j as f64 / 10.0);
        }
        let r = p.runout(&profile, 450.0).unwrap();
        assert_eq!((r.x, r.from), (5.5, 0.0));
        assert!((r.s - 5.5 * 1.25f64.sqrt()).abs() < 1e-12 && (r.height - 2.25).abs() < 1e-12, "{r:?}");
        assert_eq!(p.runout(&profile, 2000.0), None);
        assert_eq!((p.bin(-0.1), p.bin(0.0), p.bin(9.99), p.bin(10.0)), (None, Some(0), Some(9), None));
        let csv = p.to_csv();
        assert!(csv.starts_with("x,height,pft,pfv,ppr\n0.5,4.75,0,0,1000\n1.5,4.25,0,0,900\n"), "{csv}");
        // Uphill towards +x: the runout is the first bin over the threshold, measured from the top end.
        let rising = Profile::new(vec![0.0, 10.0], vec![0.0, 5.0], String::new()).unwrap();
        let mut q = Along::zeros(&rising, 0.0, 1.0, 10);
        q.pressure[3] = 10.0;
        q.pressure[8] = 10.0;
        let r = q.runout(&rising, 5.0).unwrap();
        assert_eq!((r.x, r.from), (3.5, 10.0));
    }
}
