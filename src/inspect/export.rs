//! `powder inspect LOG --frame T --out FILE`: one particle frame as a file other tools open.
//!
//! The format follows the extension:
//! - `.csv`: one row per particle, a header line naming the columns;
//! - `.ply`: binary little-endian PLY, one `vertex` element with x y z and the fields as
//!   extra properties (Blender, MeshLab, CloudCompare, plyfile);
//! - `.vtp`: VTK XML PolyData, one vertex cell per particle (ParaView), and
//! - `.vtu`: the same as an UnstructuredGrid (ParaView, meshio).
//!
//! Every format carries the same fields: id, phase, position, velocity, speed, density,
//! pressure, phi. The VTK files store the frame's time as the `TimeValue` field ParaView
//! reads, and their arrays as base64 binary (UInt64 headers).
//!
//! A frame of a 2-D run has the same columns, with z = 0 and vz = 0 for every particle. The
//! formats with a header say so: the PLY gets a `comment dimensions 2 ...` line, the VTK
//! files a `Dimensions` field array (Int32, 2) beside `TimeValue`; CSV has no place for it
//! (its first line is the column names). A 3-D frame's files are as they were.

use std::io::Write;
use std::path::Path;

use base64::Engine;

use crate::record::ParticleFrame;
use crate::{Error, Result};

/// Export formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Csv,
    Ply,
    Vtp,
    Vtu,
}

impl Format {
    /// From the output's extension; one line naming the choices otherwise.
    pub fn of(path: &Path) -> Result<Format> {
        match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
            Some("csv") => Ok(Format::Csv),
            Some("ply") => Ok(Format::Ply),
            Some("vtp") => Ok(Format::Vtp),
            Some("vtu") => Ok(Format::Vtu),
            _ => Err(Error::input(format!(
                "--out {}: name the file .csv, .ply, .vtp (ParaView PolyData) or .vtu (UnstructuredGrid); \
                 the extension picks the format",
                path.display()
            ))),
        }
    }
}

/// |v| of particle i, as render and replay compute it.
fn speed(f: &ParticleFrame, i: usize) -> f32 {
    crate::record::Field::Speed.value(f, i) as f32
}

/// The frame in `format`, as bytes; `dimensions` is the run's (3, or 2 for a scene in the
/// x-y plane, recorded in the header of the formats that have one).
pub fn encode(f: &ParticleFrame, format: Format, source: &str, dimensions: u32) -> Vec<u8> {
    let planar = dimensions == 2;
    match format {
        Format::Csv => csv(f),
        Format::Ply => ply(f, source, planar),
        Format::Vtp | Format::Vtu => vtk(f, format, planar),
    }
}

/// Writes `f` to `path` in the format its extension names.
pub fn write(f: &ParticleFrame, path: &Path, source: &str, dimensions: u32) -> Result<Format> {
    let format = Format::of(path)?;
    let bytes = encode(f, format, source, dimensions);
    let mut file = std::fs::File::create(path).map_err(|e| Error::Io(format!("cannot write {}: {e}", path.display())))?;
    file.write_all(&bytes)
        .and_then(|_| file.sync_all())
        .map_err(|e| Error::Io(format!("cannot write {}: {e}", path.display())))?;
    Ok(format)
}

fn csv(f: &ParticleFrame) -> Vec<u8> {
    let mut s = String::with_capacity(f.len() * 120 + 80);
    s.push_str("id,phase,x,y,z,vx,vy,vz,speed,density,pressure,phi\n");
    for i in 0..f.len() {
        let p = f.position[i];
        let v = f.velocity[i];
        // f32 Display is the shortest decimal that reads back to the same f32.
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            f.id[i],
            f.phase[i],
            p[0],
            p[1],
            p[2],
            v[0],
            v[1],
            v[2],
            speed(f, i),
            f.density[i],
            f.pressure[i],
            f.phi[i]
        ));
    }
    s.into_bytes()
}

fn ply(f: &ParticleFrame, source: &str, planar: bool) -> Vec<u8> {
    let mut out = Vec::with_capacity(f.len() * 45 + 400);
    let mut header = String::from("ply\nformat binary_little_endian 1.0\n");
    // Comments are single lines; keep the source name to printable text.
    let clean: String = source.chars().map(|c| if c.is_control() { ' ' } else { c }).collect();
    header.push_str(&format!("comment powder particle frame t = {} s, step {}, from {clean}\n", f.t, f.step));
    if planar {
        header.push_str("comment dimensions 2 (x-y plane, z = 0; a slice of unit depth)\n");
    }
    header.push_str(&format!("element vertex {}\n", f.len()));
    for name in ["x", "y", "z", "vx", "vy", "vz", "speed", "density", "pressure", "phi"] {
        header.push_str(&format!("property float {name}\n"));
    }
    header.push_str("property uint id\nproperty uchar phase\nend_header\n");
    out.extend_from_slice(header.as_bytes());
    for i in 0..f.len() {
        let p = f.position[i];
        let v = f.velocity[i];
        for x in [p[0], p[1], p[2], v[0], v[1], v[2], speed(f, i), f.density[i], f.pressure[i], f.phi[i]] {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out.extend_from_slice(&f.id[i].to_le_bytes());
        out.push(f.phase[i]);
    }
    out
}

/// One VTK XML DataArray in base64 binary: an 8-byte length header, then the data.
fn data_array(ty: &str, name: Option<&str>, components: usize, raw: &[u8]) -> String {
    let mut blob = Vec::with_capacity(raw.len() + 8);
    blob.extend_from_slice(&(raw.len() as u64).to_le_bytes());
    blob.extend_from_slice(raw);
    let name = name.map(|n| format!(" Name=\"{n}\"")).unwrap_or_default();
    format!(
        "        <DataArray type=\"{ty}\"{name} NumberOfComponents=\"{components}\" format=\"binary\">{}</DataArray>\n",
        base64::engine::general_purpose::STANDARD.encode(&blob)
    )
}

fn f32s(xs: impl IntoIterator<Item = f32>) -> Vec<u8> {
    xs.into_iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn vtk(f: &ParticleFrame, format: Format, planar: bool) -> Vec<u8> {
    let n = f.len();
    let (kind, cells) = match format {
        Format::Vtp => ("PolyData", "Verts"),
        _ => ("UnstructuredGrid", "Cells"),
    };
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(&format!(
        "<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <{kind}>\n"
    ));
    s.push_str(&format!(
        "    <FieldData>\n      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{:e}</DataArray>\n",
        f.t
    ));
    if planar {
        s.push_str("      <DataArray type=\"Int32\" Name=\"Dimensions\" NumberOfTuples=\"1\" format=\"ascii\">2</DataArray>\n");
    }
    s.push_str("    </FieldData>\n");
    match format {
        Format::Vtp => s.push_str(&format!(
            "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
        )),
        _ => s.push_str(&format!("    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">\n")),
    }
    s.push_str("      <PointData Scalars=\"density\" Vectors=\"velocity\">\n");
    s.push_str(&data_array("Float32", Some("velocity"), 3, &f32s(f.velocity.iter().flatten().copied())));
    s.push_str(&data_array("Float32", Some("speed"), 1, &f32s((0..n).map(|i| speed(f, i)))));
    s.push_str(&data_array("Float32", Some("density"), 1, &f32s(f.density.iter().copied())));
    s.push_str(&data_array("Float32", Some("pressure"), 1, &f32s(f.pressure.iter().copied())));
    s.push_str(&data_array("Float32", Some("phi"), 1, &f32s(f.phi.iter().copied())));
    let ids: Vec<u8> = f.id.iter().flat_map(|x| x.to_le_bytes()).collect();
    s.push_str(&data_array("UInt32", Some("id"), 1, &ids));
    s.push_str(&data_array("UInt8", Some("phase"), 1, &f.phase));
    s.push_str("      </PointData>\n      <Points>\n");
    s.push_str(&data_array("Float32", Some("Points"), 3, &f32s(f.position.iter().flatten().copied())));
    s.push_str(&format!("      </Points>\n      <{cells}>\n"));
    let conn: Vec<u8> = (0..n as i64).flat_map(|i| i.to_le_bytes()).collect();
    let offs: Vec<u8> = (1..=n as i64).flat_map(|i| i.to_le_bytes()).collect();
    s.push_str(&data_array("Int64", Some("connectivity"), 1, &conn));
    s.push_str(&data_array("Int64", Some("offsets"), 1, &offs));
    if format == Format::Vtu {
        // VTK_VERTEX = 1.
        s.push_str(&data_array("UInt8", Some("types"), 1, &vec![1u8; n]));
    }
    s.push_str(&format!("      </{cells}>\n    </Piece>\n  </{kind}>\n</VTKFile>\n"));
    s.into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> ParticleFrame {
        ParticleFrame {
            t: 0.5,
            step: 12,
            id: vec![4, 2],
            position: vec![[0.1, 0.2, 0.3], [1.0, 2.0, 3.0]],
            velocity: vec![[3.0, 4.0, 0.0], [0.0, 0.0, -1.5]],
            density: vec![1000.25, 998.0],
            pressure: vec![12.5, -3.0],
            phi: vec![1.0, 0.125],
            phase: vec![0, 1],
        }
    }

    #[test]
    fn csv_rows_read_back_exactly() {
        let text = String::from_utf8(csv(&frame())).unwrap();
        let rows: Vec<&str> = text.lines().collect();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[0], "id,phase,x,y,z,vx,vy,vz,speed,density,pressure,phi");
        let cols: Vec<f32> = rows[1].split(',').map(|c| c.parse().unwrap()).collect();
        assert_eq!(cols, vec![4.0, 0.0, 0.1, 0.2, 0.3, 3.0, 4.0, 0.0, 5.0, 1000.25, 12.5, 1.0]);
    }

    #[test]
    fn ply_body_has_the_declared_size() {
        let bytes = ply(&frame(), "x.mcap", false);
        let end = b"end_header\n";
        let at = bytes.windows(end.len()).position(|w| w == end).unwrap() + end.len();
        assert_eq!(bytes.len() - at, 2 * (10 * 4 + 4 + 1));
        // The second vertex's z.
        let z = f32::from_le_bytes(bytes[at + 45 + 8..at + 45 + 12].try_into().unwrap());
        assert_eq!(z, 3.0);
    }

    #[test]
    fn vtk_arrays_decode_to_the_frame() {
        let xml = String::from_utf8(vtk(&frame(), Format::Vtp, false)).unwrap();
        let start = xml.find("Name=\"density\"").unwrap();
        let body = &xml[start..];
        let b64 = &body[body.find('>').unwrap() + 1..body.find("</DataArray>").unwrap()];
        let blob = base64::engine::general_purpose::STANDARD.decode(b64).unwrap();
        assert_eq!(u64::from_le_bytes(blob[..8].try_into().unwrap()), 8);
        assert_eq!(f32::from_le_bytes(blob[8..12].try_into().unwrap()), 1000.25);
        assert!(xml.contains("NumberOfVerts=\"2\""));
        assert!(String::from_utf8(vtk(&frame(), Format::Vtu, false)).unwrap().contains("Name=\"types\""));
        assert!(!xml.contains("Dimensions"));
    }

    #[test]
    fn a_2d_frame_says_so_in_the_headers_that_have_one() {
        let ply2 = String::from_utf8_lossy(&ply(&frame(), "x.mcap", true)).into_owned();
        assert!(ply2.contains("\ncomment dimensions 2 (x-y plane"), "{ply2}");
        let vtp = String::from_utf8(vtk(&frame(), Format::Vtp, true)).unwrap();
        assert!(vtp.contains("Name=\"Dimensions\" NumberOfTuples=\"1\" format=\"ascii\">2</DataArray>"));
        // The 3-D files are unchanged by the option, and CSV has no header to carry it.
        assert_eq!(encode(&frame(), Format::Csv, "x.mcap", 2), encode(&frame(), Format::Csv, "x.mcap", 3));
        assert!(!String::from_utf8_lossy(&ply(&frame(), "x.mcap", false)).contains("dimensions"));
    }

    #[test]
    fn unknown_extension_is_one_line() {
        let e = Format::of(Path::new("a.xyz")).unwrap_err().to_string();
        assert!(e.contains(".csv, .ply, .vtp") && !e.contains('\n'), "{e}");
    }
}
