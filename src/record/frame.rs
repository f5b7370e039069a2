//! The binary particle frame, layout v2: what one `/particles` (or `/boundary`) message holds.
//!
//! The layout is documented machine-readably in `schemas/particle_frame.json`, and that same
//! JSON is stored as the MCAP schema record of the frame channels, so a reader in any language
//! can decode a frame from the log alone. Keep this file and that JSON in step: the unit tests
//! below check the JSON against the constants here.
//!
//! Layout (all little-endian):
//!
//! | offset | size | field                                      |
//! |--------|------|--------------------------------------------|
//! | 0      | 4    | magic `PWPF`                               |
//! | 4      | 4    | version (u32) = 2                          |
//! | 8      | 4    | count n (u32)                              |
//! | 12     | 4    | reserved (u32) = 0, keeps `t` 8-aligned    |
//! | 16     | 8    | t (f64) simulation time [s]                |
//! | 24     | 8    | step (u64)                                 |
//! | 32     | ...  | planar arrays, each exactly n elements     |
//!
//! Arrays, in order: id u32, x y z f32, vx vy vz f32, density f32, pressure f32, phi f32,
//! phase u8; total size `32 + 41 n` bytes. (Layout v1, still read, had no phi: `32 + 37 n`;
//! its frames decode with phi = 1, the single-phase value.) Every 4-byte array is byte-plane shuffled: the n first
//! (least significant) bytes of all elements, then the n second bytes, and so on. Neighbouring
//! particles have similar exponents and high mantissa bytes, so the shuffled planes are long
//! runs of similar bytes, which is what zstd compresses well (DESIGN.md section 7 measured
//! 0.82 -> ~0.6 of raw size).

use crate::{Error, Result};

/// The first four bytes of every frame; catches a message that is not a frame at all.
pub const MAGIC: [u8; 4] = *b"PWPF";
/// Layout version written by this build. A reader refuses other versions instead of
/// guessing, because a silent misdecode of positions is worse than an error.
pub const VERSION: u32 = 2;
/// Size of the fixed header in bytes.
pub const HEADER_LEN: usize = 32;
/// Bytes per particle over all arrays: 10 arrays of 4 bytes plus the 1-byte phase.
pub const BYTES_PER_PARTICLE: usize = 10 * 4 + 1;
/// Bytes per particle in layout v1 (no phi).
const BYTES_PER_PARTICLE_V1: usize = 9 * 4 + 1;

/// Particle state at one time: structure-of-arrays, one entry per particle, all arrays the
/// same length. Positions in m, velocities in m/s, density in kg/m^3, pressure in Pa.
/// `phase` is the fluid phase index (0-based, in the resolved scene's declaration order);
/// boundary frames use the same struct.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleFrame {
    /// Simulation time [s].
    pub t: f64,
    /// Number of completed time steps at `t`.
    pub step: u64,
    /// Stable particle identifier (the solver may reorder particles; ids let readers follow one).
    pub id: Vec<u32>,
    /// Position [m].
    pub position: Vec<[f32; 3]>,
    /// Velocity [m/s].
    pub velocity: Vec<[f32; 3]>,
    /// Density [kg/m^3].
    pub density: Vec<f32>,
    /// Pressure [Pa].
    pub pressure: Vec<f32>,
    /// Snow volume fraction phi in [0, 1] (1 for a single-phase fluid; boundary frames: the
    /// value extrapolated from the fluid).
    pub phi: Vec<f32>,
    /// Phase index, 0-based.
    pub phase: Vec<u8>,
}

impl ParticleFrame {
    /// Number of particles (length of `id`).
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// True when the frame holds no particles.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Checks that every array has the same length and the count fits the u32 header field.
    /// The writer calls this before encoding, so a solver bug shows as an error, not a
    /// frame that no reader can decode.
    pub fn check(&self) -> Result<()> {
        let n = self.id.len();
        let lens = [
            ("position", self.position.len()),
            ("velocity", self.velocity.len()),
            ("density", self.density.len()),
            ("pressure", self.pressure.len()),
            ("phi", self.phi.len()),
            ("phase", self.phase.len()),
        ];
        for (name, len) in lens {
            if len != n {
                return Err(Error::Internal(format!(
                    "particle frame at step {}: {name} has {len} entries but id has {n}",
                    self.step
                )));
            }
        }
        if u32::try_from(n).is_err() {
            return Err(Error::Internal(format!(
                "particle frame at step {}: {n} particles exceed the u32 count field",
                self.step
            )));
        }
        Ok(())
    }
}

/// Appends `values` (each given as its little-endian bytes) byte-plane shuffled.
fn put_shuffled(out: &mut Vec<u8>, n: usize, bytes_of: impl Fn(usize) -> [u8; 4]) {
    let start = out.len();
    out.resize(start + 4 * n, 0);
    let planes = &mut out[start..];
    for i in 0..n {
        let b = bytes_of(i);
        planes[i] = b[0];
        planes[n + i] = b[1];
        planes[2 * n + i] = b[2];
        planes[3 * n + i] = b[3];
    }
}

/// Reads element `i` of a shuffled 4-byte plane group of `n` elements.
#[inline]
fn get_shuffled(planes: &[u8], n: usize, i: usize) -> [u8; 4] {
    [
        planes[i],
        planes[n + i],
        planes[2 * n + i],
        planes[3 * n + i],
    ]
}

/// Encodes a frame in layout v2.
///
/// # Panics
/// If the arrays differ in length or exceed u32 (see [`ParticleFrame::check`], which the log
/// writer calls first); encoding such a frame would produce bytes no reader can decode.
pub fn encode(frame: &ParticleFrame) -> Vec<u8> {
    if let Err(e) = frame.check() {
        panic!("{e}");
    }
    let n = frame.len();
    let mut out = Vec::with_capacity(HEADER_LEN + BYTES_PER_PARTICLE * n);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(n as u32).to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&frame.t.to_le_bytes());
    out.extend_from_slice(&frame.step.to_le_bytes());
    debug_assert_eq!(out.len(), HEADER_LEN);

    put_shuffled(&mut out, n, |i| frame.id[i].to_le_bytes());
    for c in 0..3 {
        put_shuffled(&mut out, n, |i| frame.position[i][c].to_le_bytes());
    }
    for c in 0..3 {
        put_shuffled(&mut out, n, |i| frame.velocity[i][c].to_le_bytes());
    }
    put_shuffled(&mut out, n, |i| frame.density[i].to_le_bytes());
    put_shuffled(&mut out, n, |i| frame.pressure[i].to_le_bytes());
    put_shuffled(&mut out, n, |i| frame.phi[i].to_le_bytes());
    out.extend_from_slice(&frame.phase);
    debug_assert_eq!(out.len(), HEADER_LEN + BYTES_PER_PARTICLE * n);
    out
}

fn bad(msg: impl std::fmt::Display) -> Error {
    Error::Input(format!("particle frame is not valid: {msg}"))
}

/// Decodes a layout-v2 (or v1) frame. Every length is checked before any array is touched, so
/// garbage input gives an [`Error::Input`], never a panic or a huge allocation.
pub fn decode(bytes: &[u8]) -> Result<ParticleFrame> {
    if bytes.len() < HEADER_LEN {
        return Err(bad(format!(
            "{} bytes, shorter than the {HEADER_LEN}-byte header",
            bytes.len()
        )));
    }
    if bytes[0..4] != MAGIC {
        return Err(bad("wrong magic (expected PWPF)"));
    }
    let u32_at =
        |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let u64_at = |o: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[o..o + 8]);
        u64::from_le_bytes(b)
    };
    let version = u32_at(4);
    if version != VERSION && version != 1 {
        return Err(bad(format!(
            "layout version {version}; this powder reads versions 1 and {VERSION}"
        )));
    }
    let per = if version == 1 { BYTES_PER_PARTICLE_V1 } else { BYTES_PER_PARTICLE };
    let n = u32_at(8) as usize;
    let t = f64::from_bits(u64_at(16));
    let step = u64_at(24);
    // u64 arithmetic: n <= u32::MAX, so 41 n + 32 cannot overflow.
    let expected = HEADER_LEN as u64 + per as u64 * n as u64;
    if bytes.len() as u64 != expected {
        return Err(bad(format!(
            "{} bytes, but a frame of {n} particles has {expected}",
            bytes.len()
        )));
    }

    let body = &bytes[HEADER_LEN..];
    let plane = |k: usize| &body[4 * n * k..4 * n * (k + 1)];
    let ids = plane(0);
    let id = (0..n)
        .map(|i| u32::from_le_bytes(get_shuffled(ids, n, i)))
        .collect();
    let f32s = |k: usize| -> Vec<f32> {
        let p = plane(k);
        (0..n)
            .map(|i| f32::from_le_bytes(get_shuffled(p, n, i)))
            .collect()
    };
    let (x, y, z) = (f32s(1), f32s(2), f32s(3));
    let (vx, vy, vz) = (f32s(4), f32s(5), f32s(6));
    let density = f32s(7);
    let pressure = f32s(8);
    let (phi, phase_at) = if version == 1 { (vec![1.0; n], 9) } else { (f32s(9), 10) };
    let phase = body[4 * n * phase_at..].to_vec();
    let position = (0..n).map(|i| [x[i], y[i], z[i]]).collect();
    let velocity = (0..n).map(|i| [vx[i], vy[i], vz[i]]).collect();
    Ok(ParticleFrame {
        t,
        step,
        id,
        position,
        velocity,
        density,
        pressure,
        phi,
        phase,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(n: usize) -> ParticleFrame {
        ParticleFrame {
            t: 0.125,
            step: 42,
            id: (0..n as u32).collect(),
            position: (0..n)
                .map(|i| [i as f32 * 0.01, -1.5, 2.0e-3 * i as f32])
                .collect(),
            velocity: (0..n)
                .map(|i| [0.0, -(i as f32), f32::MIN_POSITIVE])
                .collect(),
            density: (0..n).map(|i| 1000.0 + i as f32).collect(),
            pressure: (0..n).map(|i| -3.0 * i as f32).collect(),
            phi: (0..n).map(|i| (i % 5) as f32 / 4.0).collect(),
            phase: (0..n).map(|i| (i % 2) as u8).collect(),
        }
    }

    #[test]
    fn roundtrip_and_size() {
        for n in [0, 1, 7, 300] {
            let f = sample(n);
            let b = encode(&f);
            assert_eq!(b.len(), HEADER_LEN + BYTES_PER_PARTICLE * n);
            assert_eq!(decode(&b).unwrap(), f);
        }
    }

    #[test]
    fn reads_layout_v1_without_phi() {
        let f = sample(6);
        let mut b = encode(&f);
        // A v1 frame is the v2 frame without the phi planes.
        let n = f.len();
        let phi_at = HEADER_LEN + 9 * 4 * n;
        b.drain(phi_at..phi_at + 4 * n);
        b[4] = 1;
        let g = decode(&b).unwrap();
        assert_eq!(g.phi, vec![1.0; n]);
        assert_eq!((g.position, g.pressure, g.phase), (f.position, f.pressure, f.phase));
    }

    #[test]
    fn shuffle_puts_low_bytes_first() {
        let mut f = sample(2);
        f.id = vec![0x0403_0201, 0x0807_0605];
        let b = encode(&f);
        assert_eq!(&b[HEADER_LEN..HEADER_LEN + 8], &[1, 5, 2, 6, 3, 7, 4, 8]);
    }

    #[test]
    fn garbage_never_panics() {
        let good = encode(&sample(5));
        for cut in 0..good.len() {
            assert!(decode(&good[..cut]).is_err());
        }
        let mut longer = good.clone();
        longer.push(0);
        assert!(decode(&longer).is_err());
        let mut huge = good.clone();
        huge[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode(&huge).is_err());
        let mut v3 = good;
        v3[4] = 3;
        assert!(decode(&v3).is_err());
    }

    #[test]
    fn layout_json_matches_constants() {
        let v: serde_json::Value =
            serde_json::from_str(crate::record::PARTICLE_LAYOUT_JSON).unwrap();
        assert_eq!(v["layout_version"], VERSION);
        assert_eq!(v["header"]["size"], HEADER_LEN);
        assert_eq!(v["header"]["magic"], "PWPF");
        let names: Vec<&str> = v["arrays"]["fields"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["name"].as_str().unwrap())
            .collect();
        assert_eq!(
            names,
            [
                "id", "x", "y", "z", "vx", "vy", "vz", "density", "pressure", "phi", "phase"
            ]
        );
        let per: u64 = v["arrays"]["fields"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| {
                v["types"][f["type"].as_str().unwrap()]["size"]
                    .as_u64()
                    .unwrap()
            })
            .sum();
        assert_eq!(per as usize, BYTES_PER_PARTICLE);
        let offsets: Vec<u64> = v["header"]["fields"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["offset"].as_u64().unwrap())
            .collect();
        assert_eq!(offsets, [0, 4, 8, 12, 16, 24]);
    }
}
