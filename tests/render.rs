//! `powder render`: images of the requested size that show something, the same bytes twice,
//! right colours (one colour for a uniform field, colour bar ends at the colormap's ends),
//! the cloud layer, GIF frame counts, and one-line errors with exit 2. Runs on the GPU
//! adapter (Mesa lavapipe in CI, WGPU_BACKEND=vulkan).

use powder::record::{LogWriter, ParticleFrame};
use powder::render::camera::Bounds;
use powder::draw::colormap::{Range, viridis};
use powder::record::Field;
use powder::render::{CameraSpec, Picture, Renderer, Style, background};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::{Command, Output};

/// A tiny closed 3-D box (about 200 fluid particles), so a log takes a fraction of a second.
const BOX: &str = r#"
name = "render_box"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.06]
[material]
density = 1000.0
viscosity = 1.0e-6
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.04, 0.08, 0.05]
[resolution]
spacing = 0.01
[numerics]
artificial_viscosity = 0.05
[output]
end_time = 0.05
frame_every = 0.01
"#;

fn powder(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder")).args(args).current_dir(dir).output().expect("powder runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) {
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(o));
}

/// Exit 2 with exactly one line on stderr containing `expect`, no panic.
fn rejected(o: &Output, expect: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected, got: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains(expect), "`{expect}` not in: {err}");
}

/// Simulates the tiny box (CPU reference) into `dir/box.mcap`: frames at 0, 0.01, ..., 0.05 s.
fn box_log(dir: &Path) {
    std::fs::write(dir.join("box.toml"), BOX).unwrap();
    ok(&powder(dir, &["simulate", "box.toml", "-o", "box.mcap", "--backend", "cpu", "--quiet"]));
}

fn decode_png(path: &Path) -> (usize, usize, Vec<u8>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width as usize, info.height as usize, buf)
}

#[test]
fn png_has_the_requested_size_shows_particles_and_is_reproducible() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    box_log(d);
    ok(&powder(d, &["render", "box.mcap", "--at", "0.05", "-o", "a.png", "--size", "320x200"]));
    ok(&powder(d, &["render", "box.mcap", "--at", "0.05", "-o", "b.png", "--size", "320x200"]));
    let (a, b) = (std::fs::read(d.join("a.png")).unwrap(), std::fs::read(d.join("b.png")).unwrap());
    assert!(a == b, "two renders of the same frame differ");

    let (w, h, px) = decode_png(&d.join("a.png"));
    assert_eq!((w, h), (320, 200));
    let colours: BTreeSet<[u8; 3]> = px.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    assert!(colours.len() >= 20, "only {} distinct colours", colours.len());
    let bg = background();
    let drawn = px.chunks_exact(3).filter(|c| **c != bg).count() as f64 / (w * h) as f64;
    assert!((0.03..0.8).contains(&drawn), "{drawn} of the pixels differ from the background");

    // Another frame, another view: other bytes; and a nearest-frame pick gives the same image.
    ok(&powder(d, &["render", "box.mcap", "--at", "0.0", "-o", "c.png", "--size", "320x200", "--view", "side"]));
    assert!(std::fs::read(d.join("c.png")).unwrap() != a);
    ok(&powder(d, &["render", "box.mcap", "--at", "0.0496", "-o", "e.png", "--size", "320x200"]));
    assert!(std::fs::read(d.join("e.png")).unwrap() == a, "t = 0.0496 should pick the frame at 0.05");
}

#[test]
fn gif_has_one_frame_per_tick_and_the_requested_size() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    box_log(d);
    for (fps, from, to, frames) in [("100", "0", "0.05", 6), ("40", "0.01", "0.05", 2), ("10", "0.02", "0.02", 1)] {
        let o = powder(d, &["render", "box.mcap", "--from", from, "--to", to, "--fps", fps, "-o", "run.gif", "--size", "200x120", "--force"]);
        ok(&o);
        let mut opts = gif::DecodeOptions::new();
        opts.set_color_output(gif::ColorOutput::RGBA);
        let mut dec = opts.read_info(std::fs::File::open(d.join("run.gif")).unwrap()).unwrap();
        assert_eq!((dec.width(), dec.height()), (200, 120));
        let mut n = 0;
        while let Some(f) = dec.read_next_frame().unwrap() {
            assert_eq!((f.width, f.height), (200, 120));
            n += 1;
        }
        assert_eq!(n, frames, "--fps {fps} --from {from} --to {to}");
    }
}

#[test]
fn bad_requests_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    box_log(d);
    rejected(&powder(d, &["render", "box.mcap", "--at", "0.5", "-o", "x.png"]), "outside the particle frames");
    rejected(&powder(d, &["render", "box.mcap", "--at", "-1", "-o", "x.png"]), "outside the particle frames");
    rejected(&powder(d, &["render", "box.mcap", "--from", "0", "--to", "0.2", "-o", "x.gif"]), "--to 0.2");
    rejected(&powder(d, &["render", "box.mcap", "--at", "0.01", "-o", "x.jpg"]), ".png");
    rejected(&powder(d, &["render", "box.mcap", "-o", "x.png"]), "--at");
    rejected(&powder(d, &["render", "box.mcap", "--at", "0", "-o", "x.png", "--size", "12"]), "--size 12");
    rejected(&powder(d, &["render", "missing.mcap", "--at", "0", "-o", "x.png"]), "missing.mcap");
    assert!(!d.join("x.png").exists());

    // A log with no particle frames at all.
    let mut w = LogWriter::create(&d.join("empty.mcap"), &BTreeMap::new(), "s.toml", b"", "{}").unwrap();
    w.write_boundary(&uniform_frame(vec![[0.0; 3]], 0.0, 1.0)).unwrap();
    w.finish().unwrap();
    rejected(&powder(d, &["render", "empty.mcap", "--at", "0", "-o", "x.png"]), "no /particles frames");
}

/// `n` particles on a lattice inside the unit-ish box, every velocity `speed` along x, phi 1.
fn uniform_frame(position: Vec<[f32; 3]>, t: f64, speed: f32) -> ParticleFrame {
    let n = position.len();
    ParticleFrame {
        t,
        step: 7,
        id: (0..n as u32).collect(),
        position,
        velocity: vec![[speed, 0.0, 0.0]; n],
        density: vec![1000.0; n],
        pressure: vec![0.0; n],
        phi: vec![1.0; n],
        phase: vec![0; n],
    }
}

fn lattice(nx: usize, ny: usize, nz: usize, dx: f32, origin: [f32; 3]) -> Vec<[f32; 3]> {
    let mut p = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                p.push([origin[0] + dx * i as f32, origin[1] + dx * j as f32, origin[2] + dx * k as f32]);
            }
        }
    }
    p
}

fn spec(positions: &[[f32; 3]], r: f32, azimuth_deg: f32, elevation_deg: f32) -> CameraSpec {
    let mut b = Bounds::empty();
    positions.iter().for_each(|&p| b.add(p));
    CameraSpec { azimuth_deg, elevation_deg, distance: None, bounds: b.grown(r), orthographic: false }
}

/// The colours of the particle pixels: inside the scene part, not the background.
fn particle_pixels(p: &Picture) -> Vec<[u8; 3]> {
    let bg = background();
    let [x0, y0, x1, y1] = p.scene;
    let mut out = Vec::new();
    for y in y0..y1 {
        for x in x0..x1 {
            let c = p.pixel(x, y);
            if c != bg {
                out.push(c);
            }
        }
    }
    out
}

#[test]
fn a_uniform_field_is_one_colour_and_the_bar_spans_the_colormap() {
    let renderer = Renderer::new().expect("a GPU adapter (CI installs Mesa lavapipe; set WGPU_BACKEND=vulkan)");
    let pos = lattice(6, 4, 3, 0.01, [0.0, 0.0, 0.0]);
    let frame = uniform_frame(pos.clone(), 0.25, 1.0);
    let range = Range { lo: 0.0, hi: 2.0 };
    let mut style = Style { field: Field::Speed, range, radius: 0.005, shaded: false, cloud_below: None };
    let sp = spec(&pos, 0.005, 30.0, 25.0);
    let pic = renderer.render(&frame, None, &sp, &style, 480, 270).unwrap();
    assert_eq!((pic.width, pic.height, pic.rgb.len()), (480, 270, 480 * 270 * 3));

    // Flat: every particle pixel is exactly the colormap's colour for speed 1 in [0, 2].
    let expected = viridis(0.5);
    let px = particle_pixels(&pic);
    assert!(px.len() > 2000, "only {} particle pixels", px.len());
    let colours: BTreeSet<[u8; 3]> = px.iter().copied().collect();
    assert_eq!(colours, BTreeSet::from([expected]));

    // The bar: top row the colormap's top colour, bottom row its bottom colour, monotonic in between.
    let [x0, y0, x1, y1] = pic.bar;
    let xm = (x0 + x1) / 2;
    assert_eq!(pic.pixel(xm, y0), viridis(1.0));
    assert_eq!(pic.pixel(xm, y1 - 1), viridis(0.0));
    assert_eq!(pic.pixel(x0, y0), pic.pixel(x1 - 1, y0));
    assert_eq!(pic.pixel(xm, y0 - 1), background());
    assert_eq!(pic.pixel(xm, y1), background());

    // Shaded: one hue, darker towards the rim; no pixel brighter than the flat colour.
    style.shaded = true;
    let shaded = renderer.render(&frame, None, &sp, &style, 480, 270).unwrap();
    let px = particle_pixels(&shaded);
    assert!(px.iter().all(|c| (0..3).all(|k| c[k] <= expected[k])), "a shaded pixel is brighter than the colour");
    for c in &px {
        // c = s * expected for one shade s: compare the cross ratios (to 8-bit rounding).
        let s = c[1] as f64 / expected[1] as f64;
        for k in [0, 2] {
            assert!((c[k] as f64 - s * expected[k] as f64).abs() <= 2.5, "{c:?} is not a shade of {expected:?}");
        }
    }
    assert!(px.iter().collect::<BTreeSet<_>>().len() > 10, "shading should vary across the spheres");

    // A uniform field with the automatic range: one colour, the colormap's bottom.
    style.shaded = false;
    style.range = Field::Speed.range(&frame).unwrap();
    let auto = renderer.render(&frame, None, &sp, &style, 480, 270).unwrap();
    let colours: BTreeSet<[u8; 3]> = particle_pixels(&auto).into_iter().collect();
    assert_eq!(colours, BTreeSet::from([viridis(0.0)]));
}

#[test]
fn draw_order_does_not_depend_on_particle_order() {
    let renderer = Renderer::new().expect("a GPU adapter");
    let pos = lattice(7, 5, 4, 0.01, [0.0, 0.0, 0.0]);
    let mut frame = uniform_frame(pos.clone(), 0.1, 0.0);
    for i in 0..frame.len() {
        frame.velocity[i] = [i as f32 * 0.01, 0.0, 0.0];
    }
    let style = Style { field: Field::Speed, range: Field::Speed.range(&frame).unwrap(), radius: 0.006, shaded: true, cloud_below: None };
    let sp = spec(&pos, 0.006, -40.0, 35.0);
    let a = renderer.render(&frame, None, &sp, &style, 320, 200).unwrap();
    // The same particles in reverse order (as a solver that reorders them would write them).
    let mut rev = frame.clone();
    rev.id.reverse();
    rev.position.reverse();
    rev.velocity.reverse();
    let b = renderer.render(&rev, None, &sp, &style, 320, 200).unwrap();
    assert!(a.rgb == b.rgb, "the image depends on the particles' order in the frame");
    let again = renderer.render(&frame, None, &sp, &style, 320, 200).unwrap();
    assert!(a.rgb == again.rgb);
}

#[test]
fn cloud_draws_low_phi_translucent_over_the_core() {
    let renderer = Renderer::new().expect("a GPU adapter");
    // A dense core (phi = 1) and a dilute layer (phi = 0.1) above and in front of it.
    let core = lattice(8, 3, 4, 0.01, [0.0, 0.0, 0.0]);
    let cloud = lattice(8, 4, 6, 0.01, [0.0, 0.03, 0.0]);
    let n_core = core.len();
    let mut frame = uniform_frame(core.into_iter().chain(cloud).collect(), 0.5, 1.0);
    for i in n_core..frame.len() {
        frame.phi[i] = 0.1;
    }
    let range = Range { lo: 0.0, hi: 1.0 };
    let mut style = Style { field: Field::Phi, range, radius: 0.005, shaded: false, cloud_below: None };
    let sp = spec(&frame.position, 0.01, 0.0, 30.0);
    let solid = renderer.render(&frame, None, &sp, &style, 480, 270).unwrap();
    style.cloud_below = Some(0.5);
    let layered = renderer.render(&frame, None, &sp, &style, 480, 270).unwrap();

    let (dense, dilute) = (viridis(1.0), viridis(0.1));
    // Without --cloud: exactly two colours, both layers opaque.
    let solid_colours: BTreeSet<[u8; 3]> = particle_pixels(&solid).into_iter().collect();
    assert_eq!(solid_colours, BTreeSet::from([dense, dilute]));
    // With it: the core still shows through, and the cloud is blended with what is behind
    // it (pixels that are neither background, core nor the dilute colour).
    let px = particle_pixels(&layered);
    assert!(px.contains(&dense), "the core is hidden");
    let blended = px.iter().filter(|c| **c != dense).count();
    let opaque = px.iter().filter(|c| **c == dilute).count();
    assert!(opaque * 20 < blended, "{opaque} of {blended} cloud pixels are opaque");
    assert!(blended > 1000, "only {blended} cloud pixels");
    let distinct = px.iter().collect::<BTreeSet<_>>().len();
    assert!(distinct > 20, "the cloud has {distinct} colours; a soft splat layer has many");
}
