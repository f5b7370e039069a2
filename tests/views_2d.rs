//! Every reader of logs on a 2-D run (`domain.dimensions = 2`: particles at z = 0, masses
//! and energies per metre of depth): `inspect` says so and prints per-metre units, `export`
//! writes z = 0 and records the dimension in the headers that have one, `render` draws the
//! x-y plane from the side by default, and `replay --save` holds a 2-D view of Points2D.
//! A 3-D log next to it keeps its old output. Tiny scenes on the CPU reference; render runs
//! on the GPU adapter (Mesa lavapipe in CI, WGPU_BACKEND=vulkan).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::{Command, Output};

use rerun::external::arrow::array::{Array, AsArray};
use rerun::external::re_log_encoding::DecoderApp;
use rerun::external::re_log_types::LogMsg;

/// A 2-D tank, 0.1 m by 0.1 m, half full: 20 x 10 = 200 fluid particles at 5 mm.
const TANK_2D: &str = r#"
name = "tank-2d"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.1, 0.1]
[gravity]
vector = [0.0, -9.81]
[[fluid]]
min = [0.0, 0.0]
max = [0.1, 0.05]
[resolution]
spacing = 0.005
[numerics]
artificial_viscosity = 0.1
[output]
end_time = 0.02
frame_every = 0.01
"#;

/// A tiny 3-D box, to check that its output is what it was.
const BOX_3D: &str = r#"
name = "box-3d"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.06]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.04, 0.08, 0.05]
[resolution]
spacing = 0.01
[numerics]
artificial_viscosity = 0.05
[output]
end_time = 0.02
frame_every = 0.01
"#;

fn powder(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder")).args(args).current_dir(dir).output().expect("powder runs")
}

fn ok(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Simulates `scene` (CPU reference) into `dir/NAME.mcap`.
fn simulate(dir: &Path, name: &str, scene: &str) {
    std::fs::write(dir.join(format!("{name}.toml")), scene).unwrap();
    let log = format!("{name}.mcap");
    ok(&powder(dir, &["simulate", &format!("{name}.toml"), "-o", &log, "--backend", "cpu", "--quiet"]));
}

#[test]
fn inspect_says_the_dimension_and_per_metre_units() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    simulate(d, "tank", TANK_2D);
    assert_eq!(powder::record::LogReader::open(&d.join("tank.mcap")).unwrap().dimensions(), 2);
    let text = ok(&powder(d, &["inspect", "tank.mcap"]));
    assert!(text.contains("\ndimensions 2 (x-y plane; masses and energies per metre of depth)\n"), "{text}");
    let drift: Vec<&str> = text.lines().skip_while(|l| !l.starts_with("drift")).take(2).collect();
    assert!(drift.len() == 2 && drift[0].contains(" kg/m, relative"), "{drift:?}");
    assert!(drift[1].contains(" J/m, change ") && drift[1].contains(" J/m, relative"), "{drift:?}");
    let json: serde_json::Value = serde_json::from_str(&ok(&powder(d, &["inspect", "tank.mcap", "--json"]))).unwrap();
    assert_eq!(json["dimensions"], 2);

    // A 3-D log: no such line or key, and the units it always had.
    simulate(d, "box", BOX_3D);
    let text = ok(&powder(d, &["inspect", "box.mcap"]));
    assert!(!text.contains("dimensions"), "{text}");
    assert!(text.contains(" kg, relative") && text.contains(" J, change "), "{text}");
    let json: serde_json::Value = serde_json::from_str(&ok(&powder(d, &["inspect", "box.mcap", "--json"]))).unwrap();
    assert!(json.get("dimensions").is_none());
}

#[test]
fn export_of_a_2d_frame_has_z_zero_and_says_2d_in_its_headers() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    simulate(d, "tank", TANK_2D);
    for ext in ["csv", "ply", "vtp", "vtu"] {
        let o = powder(d, &["inspect", "tank.mcap", "--frame", "0.02", "--out", &format!("f.{ext}")]);
        ok(&o);
        assert!(String::from_utf8_lossy(&o.stderr).contains("a 2-D run: z = 0"), "{ext}");
    }
    let csv = std::fs::read_to_string(d.join("f.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv.lines().skip(1).map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 200);
    // Columns id,phase,x,y,z,vx,vy,vz: z and vz are 0, x and y span the fluid.
    assert!(rows.iter().all(|r| r[4] == 0.0 && r[7] == 0.0));
    let span = |k: usize| rows.iter().map(|r| r[k]).fold(f64::NEG_INFINITY, f64::max) - rows.iter().map(|r| r[k]).fold(f64::INFINITY, f64::min);
    assert!(span(2) > 0.08 && span(3) > 0.03, "x span {} y span {}", span(2), span(3));

    let ply = std::fs::read(d.join("f.ply")).unwrap();
    let end = ply.windows(11).position(|w| w == b"end_header\n").unwrap();
    let header = String::from_utf8_lossy(&ply[..end]);
    assert!(header.contains("\ncomment dimensions 2 (x-y plane, z = 0"), "{header}");
    for ext in ["vtp", "vtu"] {
        let xml = std::fs::read_to_string(d.join(format!("f.{ext}"))).unwrap();
        assert!(xml.contains("Name=\"Dimensions\" NumberOfTuples=\"1\" format=\"ascii\">2</DataArray>"), "{ext}");
    }
}

/// Pixels of the fluid in a PNG written by `powder render`: coloured (viridis), unlike the
/// grey background, walls and text, left of `x_max` (the colour bar's panel).
fn fluid_pixels(path: &Path, x_max: usize) -> (usize, usize, BTreeSet<(usize, usize)>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    let (w, h) = (info.width as usize, info.height as usize);
    let mut out = BTreeSet::new();
    for y in 0..h {
        for x in 0..x_max.min(w) {
            let p = &buf[3 * (y * w + x)..3 * (y * w + x) + 3];
            let chroma = p.iter().max().unwrap() - p.iter().min().unwrap();
            if chroma > 30 {
                out.insert((x, y));
            }
        }
    }
    (w, h, out)
}

/// (bounding box width, height, how far the top edge of the fluid drops from its left
/// quarter to its right quarter, in pixels).
fn fluid_shape(px: &BTreeSet<(usize, usize)>) -> (usize, usize, i64) {
    let (x0, x1) = (px.iter().map(|p| p.0).min().unwrap(), px.iter().map(|p| p.0).max().unwrap());
    let (y0, y1) = (px.iter().map(|p| p.1).min().unwrap(), px.iter().map(|p| p.1).max().unwrap());
    let top = |xa: usize, xb: usize| px.iter().filter(|p| (xa..xb).contains(&p.0)).map(|p| p.1).min().unwrap() as i64;
    let q = (x1 - x0) / 4;
    (x1 - x0 + 1, y1 - y0 + 1, top(x1 - q, x1 + 1) - top(x0, x0 + q))
}

#[test]
fn render_of_a_2d_log_shows_the_x_y_plane_from_the_side_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    simulate(d, "tank", TANK_2D);
    let args = ["render", "tank.mcap", "--at", "0.02", "--size", "320x240", "--range", "0:1", "--flat"];
    ok(&powder(d, &[&args[..], &["-o", "side.png"]].concat()));
    // The panel with the colour bar and labels 0, 0.5, 1 is about 104 pixels wide.
    let (w, h, px) = fluid_pixels(&d.join("side.png"), 200);
    assert_eq!((w, h), (320, 240));
    let (fw, fh, drop) = fluid_shape(&px);
    // The fluid is 0.1 m wide and 0.05 m tall: a wide, level block filling much of the
    // frame (not the thin line an edge-on view would give, nor the tilted sheet of the
    // 3-D default, the oblique perspective).
    assert!(fw > 100 && fh > 45, "fluid bounding box {fw} x {fh} px");
    let aspect = fw as f64 / fh as f64;
    assert!((1.7..2.3).contains(&aspect), "fluid bounding box {fw} x {fh} px, aspect {aspect}");
    assert!(drop.abs() <= 2, "the fluid's top edge drops {drop} px across: not a side view");

    // An explicit camera still wins: the oblique perspective tilts the block.
    ok(&powder(d, &[&args[..], &["-o", "oblique.png", "--view", "oblique"]].concat()));
    let (_, _, px) = fluid_pixels(&d.join("oblique.png"), 200);
    let (_, _, drop) = fluid_shape(&px);
    assert!(drop.abs() > 4, "--view oblique on a 2-D log should tilt the fluid's top edge (drop {drop} px)");
}

/// What a recording holds: for each store kind ("recording" or "blueprint"), entity path
/// -> column name -> the column's string values (empty for non-string columns).
type Contents = BTreeMap<String, BTreeMap<String, BTreeMap<String, Vec<String>>>>;

fn rrd_contents(path: &Path) -> Contents {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut out = Contents::new();
    for msg in DecoderApp::decode_eager(file).unwrap() {
        let LogMsg::ArrowMsg(store, arrow) = msg.unwrap() else { continue };
        let kind = if store.is_blueprint() { "blueprint" } else { "recording" };
        let batch = &arrow.batch;
        let schema = batch.schema();
        let entity = schema.metadata().get("rerun:entity_path").cloned().unwrap_or_default();
        let columns = out.entry(kind.into()).or_default().entry(entity).or_default();
        for (field, col) in schema.fields().iter().zip(batch.columns()) {
            let values = columns.entry(field.name().clone()).or_default();
            if let Some(list) = col.as_list_opt::<i32>()
                && let Some(strings) = list.values().as_string_opt::<i32>()
            {
                values.extend((0..strings.len()).filter(|&i| strings.is_valid(i)).map(|i| strings.value(i).to_string()));
            }
        }
    }
    out
}

/// The class of the view called `name` in the blueprint ("2D", "3D", "TimeSeries", ...).
fn view_class(c: &Contents, name: &str) -> Vec<String> {
    c["blueprint"]
        .values()
        .filter(|cols| cols.iter().any(|(k, v)| k.ends_with("display_name") && v.iter().any(|s| s == name)))
        .flat_map(|cols| cols.iter().filter(|(k, _)| k.ends_with("class_identifier")).flat_map(|(_, v)| v.clone()))
        .collect()
}

fn has_column(c: &Contents, entity: &str, column: &str) -> bool {
    c["recording"].get(entity).is_some_and(|cols| cols.keys().any(|k| k.ends_with(column)))
}

#[test]
fn replay_of_a_2d_log_uses_a_2d_view_of_points2d() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    simulate(d, "tank", TANK_2D);
    ok(&powder(d, &["replay", "tank.mcap", "--save", "tank.rrd"]));
    let c = rrd_contents(&d.join("tank.rrd"));
    assert_eq!(view_class(&c, "Particles"), ["2D"], "the particles' view: {:?}", c["blueprint"]);
    for entity in ["/particles", "/boundary"] {
        assert!(has_column(&c, entity, "Points2D:positions"), "{entity}: {:?}", c["recording"].get(entity));
        assert!(!has_column(&c, entity, "Points3D:positions"), "{entity}");
        // y up: the static flip into the 2-D view's y-down space.
        assert!(has_column(&c, entity, "Transform3D:scale"), "{entity}");
    }
    // The per-metre units in the plot titles; the plots themselves as before.
    assert_eq!(view_class(&c, "Energy [J/m]"), ["TimeSeries"]);
    assert!(has_column(&c, "/diagnostics/kinetic_energy", "Scalars:scalars"));

    assert!(!c["recording"].contains_key("/terrain"), "no terrain without one");

    // A 2-D run on a terrain profile: the profile is a line in the same 2-D view, flipped
    // as the particles are.
    let scene = std::fs::read_to_string(repo.join("examples/slope_2d.toml")).unwrap();
    std::fs::create_dir_all(d.join("terrain")).unwrap();
    std::fs::copy(repo.join("examples/terrain/slope_2d.csv"), d.join("terrain/slope_2d.csv")).unwrap();
    std::fs::write(d.join("slope.toml"), scene).unwrap();
    ok(&powder(d, &["simulate", "slope.toml", "-o", "slope.mcap", "--backend", "cpu", "--quiet", "--until", "0.02"]));
    ok(&powder(d, &["replay", "slope.mcap", "--save", "slope.rrd"]));
    let c = rrd_contents(&d.join("slope.rrd"));
    assert!(has_column(&c, "/terrain", "LineStrips2D:strips"), "/terrain: {:?}", c["recording"].get("/terrain"));
    assert!(has_column(&c, "/terrain", "Transform3D:scale"));

    // A 3-D log keeps its 3-D view of Points3D.
    simulate(d, "box", BOX_3D);
    ok(&powder(d, &["replay", "box.mcap", "--save", "box.rrd"]));
    let c = rrd_contents(&d.join("box.rrd"));
    assert_eq!(view_class(&c, "Particles"), ["3D"]);
    assert_eq!(view_class(&c, "Energy [J]"), ["TimeSeries"]);
    assert!(has_column(&c, "/particles", "Points3D:positions") && !has_column(&c, "/particles", "Points2D:positions"));
    assert!(!has_column(&c, "/particles", "Transform3D:scale"));
}
