//! The scene file format. Every field is documented with its unit; defaults are the robust
//! choices of DESIGN.md section 5. `#[serde(deny_unknown_fields)]` everywhere so a typo is an
//! error, not a silently ignored key.

use serde::{Deserialize, Serialize};

use crate::model::is_zero;
pub use crate::model::choices::{Density, DfsphSettings, Dissipation, Formulation, KernelKind, PressureForce, ReferencePressure, Shifting, Slip, Stiffness};
pub use crate::model::mixture::Mixture;

/// A complete scene. See `examples/*.toml` and the README's scene reference.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Free-form name, recorded in the log.
    #[serde(default)]
    pub name: String,
    pub domain: Domain,
    #[serde(default)]
    pub gravity: Gravity,
    /// The single-phase fluid's material (ignored, and refused, when `mixture` is given).
    #[serde(default)]
    pub material: Material,
    /// The two-phase snow/air mixture model; absent: a single-phase fluid of `material`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mixture: Option<Mixture>,
    /// Blocks of fluid, filled with particles on the scene lattice.
    #[serde(default)]
    pub fluid: Vec<FluidBlock>,
    /// Release areas on the terrain: polygons (intervals in 2-D) filled with snow to a thickness.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub release: Vec<Release>,
    #[serde(default)]
    pub walls: Walls,
    /// Terrain from a digital elevation model (a profile in 2-D): solid below its surface.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terrain: Option<Terrain>,
    pub resolution: Resolution,
    #[serde(default)]
    pub numerics: Numerics,
    pub output: Output,
}

/// The simulation box [m]. Every non-periodic face is a wall.
///
/// With `dimensions = 2` the scene lives in the x-y plane: particles at z = 0 that never
/// leave it, kernels normalised in 2-D, a 9-cell neighbour walk, and every quantity per
/// metre of depth. Every vector of a 2-D scene may then be written with two components
/// (`min = [0, 0]`); a third, if given, must be 0.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// 3 (default) or 2 (the x-y plane). Written into the resolved scene only when 2, so a
    /// 3-D scene resolves to the same JSON, and the same hash, as before 2-D existed.
    #[serde(default = "default_dimensions", skip_serializing_if = "is_three")]
    pub dimensions: u32,
    #[serde(with = "xyz")]
    pub min: [f64; 3],
    #[serde(with = "xyz")]
    pub max: [f64; 3],
    /// Axes (x, y, z) that wrap around instead of ending in a wall.
    #[serde(default, with = "xyz_bool")]
    pub periodic: [bool; 3],
}

fn default_dimensions() -> u32 {
    3
}

pub(crate) fn is_three(d: &u32) -> bool {
    *d == 3
}

impl Domain {
    /// The axes a scene models: x, y (and z in 3-D).
    pub fn axes(&self) -> std::ops::Range<usize> {
        0..self.dimensions.clamp(2, 3) as usize
    }

    pub fn is_2d(&self) -> bool {
        self.dimensions == 2
    }
}

/// A vector given with 3 components, or with 2 (then z = 0): a 2-D scene's points, velocities
/// and directions lie in the x-y plane. Always written back with 3.
mod xyz {
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<S: Serializer>(v: &[f64; 3], s: S) -> Result<S::Ok, S::Error> {
        serde::Serialize::serialize(v, s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
        let v = Vec::<f64>::deserialize(d)?;
        match v[..] {
            [x, y] => Ok([x, y, 0.0]),
            [x, y, z] => Ok([x, y, z]),
            _ => Err(D::Error::custom(format!("a vector of {} numbers; give [x, y, z] (or [x, y] in a 2-D scene)", v.len()))),
        }
    }
}

/// Optional form of [`xyz`].
mod xyz_opt {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &Option<[f64; 3]>, s: S) -> Result<S::Ok, S::Error> {
        serde::Serialize::serialize(v, s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 3]>, D::Error> {
        #[derive(Deserialize)]
        struct W(#[serde(with = "super::xyz")] [f64; 3]);
        Ok(Option::<W>::deserialize(d)?.map(|w| w.0))
    }
}

/// [`xyz`] for the periodic flags (a missing z is `false`).
mod xyz_bool {
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<S: Serializer>(v: &[bool; 3], s: S) -> Result<S::Ok, S::Error> {
        serde::Serialize::serialize(v, s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[bool; 3], D::Error> {
        let v = Vec::<bool>::deserialize(d)?;
        match v[..] {
            [x, y] => Ok([x, y, false]),
            [x, y, z] => Ok([x, y, z]),
            _ => Err(D::Error::custom(format!("{} flags; give [x, y, z] (or [x, y] in a 2-D scene)", v.len()))),
        }
    }
}

/// Gravity, either as a vector or as a magnitude tilted about the z axis (the thesis's
/// "tilted box": tilting gravity by theta is the same as tilting the box by -theta).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gravity {
    /// Acceleration vector [m/s^2]. Mutually exclusive with `magnitude`/`tilt_deg`.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "xyz_opt")]
    pub vector: Option<[f64; 3]>,
    /// Magnitude [m/s^2]; gravity points along -y rotated by `tilt_deg` towards +x.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magnitude: Option<f64>,
    /// Tilt [degrees] in (-90, 90).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt_deg: Option<f64>,
    /// Time [s] over which gravity is switched on smoothly, (1 - cos(pi t/T))/2. A fluid
    /// that starts at rest with zero pressure otherwise rings with an acoustic wave as
    /// strong as its hydrostatic pressure; ramping over a few acoustic periods 4H/c0
    /// loads it quasi-statically. 0: gravity acts in full from t = 0 (a sudden release).
    #[serde(default)]
    pub ramp_time: f64,
}

impl Default for Gravity {
    fn default() -> Self {
        Gravity { vector: Some([0.0, -9.81, 0.0]), magnitude: None, tilt_deg: None, ramp_time: 0.0 }
    }
}

impl Gravity {
    /// The acceleration vector [m/s^2].
    pub fn acceleration(&self) -> [f64; 3] {
        if let Some(v) = self.vector {
            return v;
        }
        let g = self.magnitude.unwrap_or(9.81);
        let t = self.tilt_deg.unwrap_or(0.0).to_radians();
        [g * t.sin(), -g * t.cos(), 0.0]
    }
}

/// The fluid's material.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Rest density [kg/m^3].
    #[serde(default = "default_density")]
    pub density: f64,
    /// Kinematic viscosity [m^2/s] (water: 1e-6). Zero is allowed (inviscid).
    #[serde(default = "default_viscosity")]
    pub viscosity: f64,
}

fn default_density() -> f64 {
    1000.0
}
fn default_viscosity() -> f64 {
    1.0e-6
}

impl Default for Material {
    fn default() -> Self {
        Material { density: default_density(), viscosity: default_viscosity() }
    }
}


/// An axis-aligned block of fluid [m], with an initial velocity [m/s] (uniform, or a field:
/// see [`super::velocity`]).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FluidBlock {
    #[serde(with = "xyz")]
    pub min: [f64; 3],
    #[serde(with = "xyz")]
    pub max: [f64; 3],
    #[serde(default)]
    pub velocity: super::velocity::Velocity,
    /// Snow volume fraction phi in [0, 1] of a mixture scene (default 1: pure snow). Only
    /// with a `[mixture]` section.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi: Option<f64>,
}

/// A release area on the terrain (see [`super::release`]): the lattice points above the
/// polygon whose normal distance from the surface is within `thickness` (beyond the dx/2
/// every fluid keeps from a wall), so the released volume is the polygon's area on the
/// slope times the thickness. Needs `[terrain]`. A 2-D scene's release is an `interval`
/// of x instead, and holds the interval's length along the profile times the thickness.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Release {
    /// The outline as (x, z) points in scene metres (x east, z south from the grid's
    /// north-west corner); the first point may be repeated at the end. Or `file`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polygon: Option<Vec<[f64; 2]>>,
    /// A 2-D scene's release: [x0, x1] in scene metres along x (instead of an outline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interval: Option<[f64; 2]>,
    /// A GeoJSON file (Polygon or MultiPolygon, bare or in Features) in the terrain grid's
    /// map coordinates (easting, northing), relative to the scene file's directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// SHA-256 of `file`, filled in when the scene is loaded.
    #[serde(default, skip_deserializing, skip_serializing_if = "Option::is_none")]
    pub sha256: Option<String>,
    /// Release thickness [m], measured normal to the terrain (AvaFrame's convention).
    pub thickness: f64,
    /// Initial velocity [m/s].
    #[serde(default, with = "xyz")]
    pub velocity: [f64; 3],
    /// Snow volume fraction of a mixture scene (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi: Option<f64>,
    /// The rings of `file` in scene coordinates, read when the scene is loaded.
    #[serde(skip)]
    pub rings: Option<std::sync::Arc<super::release::Rings>>,
}

impl Release {
    /// The outline's rings in scene (x, z), or why there are none yet (a `file` not read).
    pub fn outline(&self) -> Result<super::release::Rings, String> {
        match (&self.polygon, &self.rings) {
            (Some(p), _) => Ok(vec![p.clone()]),
            (None, Some(r)) => Ok(r.as_ref().clone()),
            (None, None) => Err(format!(
                "file = \"{}\": the polygon is read when the scene is loaded from its file",
                self.file.as_deref().unwrap_or("")
            )),
        }
    }
}

/// Wall behaviour and extra wall geometry.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct Walls {
    /// Tangential condition at every wall.
    #[serde(default)]
    pub slip: Slip,
    /// Extra planar walls (an inclined floor): solid on the side opposite the normal.
    #[serde(default)]
    pub plane: Vec<Plane>,
    /// Coulomb friction coefficient mu = tan(delta) of the bed (every wall, plane and
    /// terrain), delta the bed friction angle. A particle pressed onto a wall with normal
    /// load N slides against a tangential force mu N, and sticks while the other forces
    /// along the wall stay below mu N (snow on snow: about 0.15-0.6; AvaFrame's com1DFA
    /// default 0.155). 0: frictionless. Needs `slip = "free-slip"`: the friction law is
    /// the bed's whole tangential stress. See `solver::cpu::basal_friction`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub friction: f64,
    /// Voellmy's turbulent friction coefficient xi [m/s^2] of the bed: beside the Coulomb
    /// part, a basal shear stress rho g u^2 / xi that grows with the square of the slip
    /// speed u (the Voellmy law of RAMMS and AvaFrame's com1DFA; practitioners calibrate mu
    /// and xi together, xi typically 400-4000 m/s^2 for snow avalanches). A layer h deep on a
    /// slope theta then slides at most at sqrt(xi h (sin(theta) - mu cos(theta))). 0: no
    /// turbulent part (the default). Needs `slip = "free-slip"`, like `friction`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub voellmy_xi: f64,
}

/// Terrain from a digital elevation model (see [`super::terrain`] for the axes: x east,
/// y up = elevation, z south, from the grid's north-west corner). Gravity must point down -y.
/// A 2-D scene's terrain is a profile h(x): a `.csv` of `distance,height` rows, or a grid
/// sampled along `path`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Terrain {
    /// ESRI ASCII grid (.asc) or grayscale PNG height map (8 or 16 bits), relative to the
    /// scene file's directory and inside it; in a 2-D scene also a profile (.csv).
    pub file: String,
    /// A 2-D scene on a grid: the polyline of scene (x, z) points [m] along which the grid
    /// is sampled; the horizontal distance along it from its first point is the scene's x.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<Vec<[f64; 2]>>,
    /// A PNG height map's pixel size [m] (an ESRI grid carries its own `cellsize`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cellsize: Option<f64>,
    /// A PNG height map's elevations of black and of full white [m]; grey levels between
    /// map linearly (16 bits: steps of (max - min) / 65535).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elevation: Option<[f64; 2]>,
    /// A PNG height map's georeference: easting and northing of its south-west corner [m]
    /// (the rasters `powder peaks` writes carry it). Default [0, 0].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<[f64; 2]>,
    /// SHA-256 of the grid file, filled in when the scene is loaded (so the resolved scene,
    /// and its hash, name the terrain's content).
    #[serde(default, skip_deserializing, skip_serializing_if = "Option::is_none")]
    pub sha256: Option<String>,
    /// The grid of a 3-D scene, read when the scene file is loaded.
    #[serde(skip)]
    pub grid: Option<std::sync::Arc<super::terrain::Dem>>,
    /// The profile of a 2-D scene, read (or sampled along `path`) when the scene file is loaded.
    #[serde(skip)]
    pub profile: Option<std::sync::Arc<super::terrain::Profile>>,
}

impl Terrain {
    /// Reads the grid from the file's bytes: a PNG height map (by its signature) with this
    /// section's `cellsize`, `elevation` and `origin`, or an ESRI ASCII grid, which refuses
    /// those keys (it has its own header).
    pub fn read_grid(&self, bytes: &[u8]) -> Result<super::terrain::Dem, String> {
        if bytes.starts_with(super::terrain::PNG_SIGNATURE) {
            let cellsize = self.cellsize.ok_or("a PNG height map needs terrain.cellsize, the pixel size in m")?;
            let elevation = self.elevation.ok_or("a PNG height map needs terrain.elevation = [black, white], the heights in m of grey levels 0 and full")?;
            super::terrain::Dem::parse_png(bytes, cellsize, elevation, self.origin.unwrap_or([0.0, 0.0]))
        } else {
            for (key, given) in [("cellsize", self.cellsize.is_some()), ("elevation", self.elevation.is_some()), ("origin", self.origin.is_some())] {
                if given {
                    return Err(format!("terrain.{key} is for PNG height maps; an ESRI ASCII grid's header gives it, remove terrain.{key}"));
                }
            }
            super::terrain::Dem::parse_asc(bytes)
        }
    }

    /// Whether `file` is a profile, by its extension `.csv` (any case).
    pub fn is_profile_file(&self) -> bool {
        std::path::Path::new(&self.file).extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"))
    }

    /// Reads a 2-D scene's profile from the file's bytes: a CSV profile, or the grid
    /// ([`Self::read_grid`]) sampled along `path`.
    pub fn read_profile(&self, bytes: &[u8]) -> Result<super::terrain::Profile, String> {
        if self.is_profile_file() {
            return super::terrain::Profile::parse_csv(bytes);
        }
        let path = self.path.as_deref().ok_or("a 2-D scene samples a grid along terrain.path = [[x0, z0], [x1, z1], ...]; add it, or give a .csv profile")?;
        super::terrain::Profile::along(&self.read_grid(bytes)?, path)
    }

    /// The surface that was read: the grid, or the profile.
    pub fn ground(&self) -> Option<super::terrain::Ground> {
        match (&self.grid, &self.profile) {
            (Some(d), _) => Some(super::terrain::Ground::Dem(d.clone())),
            (None, Some(p)) => Some(super::terrain::Ground::Profile(p.clone())),
            (None, None) => None,
        }
    }
}


/// A planar wall through `point` with `normal` pointing into the fluid [m].
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Plane {
    #[serde(with = "xyz")]
    pub point: [f64; 3],
    #[serde(with = "xyz")]
    pub normal: [f64; 3],
}

/// Particle resolution: exactly one of `spacing` or `particles`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Resolution {
    /// Particle spacing dx [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing: Option<f64>,
    /// Target number of fluid particles; dx follows from the fluid volume.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particles: Option<u64>,
}



/// Numerical choices. Defaults are the robust ones.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    /// The discretisation (`powder` or the seed's `thesis`).
    #[serde(default)]
    pub formulation: Formulation,
    /// The settings of `formulation = "dfsph"`: its CFL factor and the errors at which its
    /// two solves stop (`[numerics.dfsph]`; the defaults when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dfsph: Option<DfsphSettings>,
    /// The thesis formulation's fixed time step [s]. Default: the acoustic CFL limit
    /// cfl h / c at rest, taken once.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step: Option<f64>,
    #[serde(default)]
    pub kernel: KernelKind,
    /// Smoothing length over particle spacing, h/dx. The kernel support is 2h.
    #[serde(default = "default_smoothing_ratio")]
    pub smoothing_ratio: f64,
    /// Acoustic CFL factor: dt <= cfl * h / (c0 + max speed).
    #[serde(default = "default_cfl")]
    pub cfl: f64,
    /// Artificial sound speed c0 [m/s]. Default: `sound_speed_factor` times the largest
    /// expected speed, max(sqrt(2 |g| H), |v0|), H the fluid's height along gravity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sound_speed: Option<f64>,
    /// c0 over the largest expected flow speed (10 keeps density errors near 1 %).
    #[serde(default = "default_sound_speed_factor")]
    pub sound_speed_factor: f64,
    /// Tait exponent gamma.
    #[serde(default = "default_gamma")]
    pub eos_exponent: f64,
    /// Monaghan artificial viscosity coefficient alpha (0 = laminar viscosity only).
    #[serde(default)]
    pub artificial_viscosity: f64,
    /// `"none"`, `"artificial-viscosity"` (Monaghan's, with `artificial_viscosity` = alpha)
    /// or `"riemann"` (the Mach-limited Riemann dissipation). Default: artificial viscosity
    /// when `artificial_viscosity` > 0, else none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dissipation: Option<Dissipation>,
    /// Clamp negative pressure to zero. Summation density is deficient at a free surface;
    /// the resulting tension is an artefact, not physics.
    #[serde(default = "default_true")]
    pub clamp_negative_pressure: bool,
    /// The pressure force's discretisation: `adami` (the default: interface-averaged pairs,
    /// extrapolated wall pressure) or `conservative` (variational pairs, walls with their own
    /// summation density: keeps the total energy). See README, "Energy budget".
    #[serde(default, skip_serializing_if = "PressureForce::is_default")]
    pub pressure_force: PressureForce,
    /// Particle regularisation: `none` (the default) or `delta-plus` (Sun et al. 2017
    /// particle shifting, which keeps the particles ordered where the flow would cluster or
    /// tear them; tangential only near a free surface). See README, "Particle shifting".
    #[serde(default, skip_serializing_if = "Shifting::is_default")]
    pub shifting: Shifting,
    /// How density is known: `summation` (the default: summed from the neighbours every
    /// step) or `continuity` (carried by each particle, integrated from the continuity
    /// equation with density diffusion). See README, "A carried density".
    #[serde(default, skip_serializing_if = "Density::is_default")]
    pub density: Density,
    /// With `density = "continuity"`: Molteni & Colagrossi's density diffusion coefficient
    /// delta (the diffusion is delta h c0 sum_j ...). 0.3: at the literature's 0.1 (meant
    /// for a renormalised form) the tank at rest and the Taylor-Green vortex diverge here.
    #[serde(default = "default_density_diffusion", skip_serializing_if = "is_default_density_diffusion")]
    pub density_diffusion: f64,
    /// The Tait stiffness of a mixture's phases: `common` (the default: one B set by the
    /// heaviest phase, so the light phase's sound speed sets the step) or `per-phase` (each
    /// particle's own B = rho c0^2 / gamma: one sound speed c0 for all, unlike particles
    /// meeting at the impedance-weighted pressure). See README, "One sound speed per phase".
    #[serde(default, skip_serializing_if = "Stiffness::is_default")]
    pub stiffness: Stiffness,
    /// What the pressure force measures pressure from: `none` (the default: the pressure
    /// itself) or `ambient` (less the still ambient air's hydrostatic pressure, each particle
    /// given its buoyant weight; needs `mixture.ambient_air`). See README, "Gravity currents".
    #[serde(default, skip_serializing_if = "ReferencePressure::is_default")]
    pub reference_pressure: ReferencePressure,
    /// Speed [m/s] above which the run is declared diverged. Default: c0 (a flow faster
    /// than the artificial sound speed has left the weakly compressible regime); in a
    /// mixture under the common stiffness each particle's own sound speed,
    /// c0 sqrt(rho0 / its rest density).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f64>,
}

fn default_smoothing_ratio() -> f64 {
    1.3
}
fn default_cfl() -> f64 {
    0.25
}
fn default_sound_speed_factor() -> f64 {
    10.0
}
fn default_gamma() -> f64 {
    7.0
}
fn default_true() -> bool {
    true
}
fn default_density_diffusion() -> f64 {
    0.3
}
pub(super) fn is_default_density_diffusion(d: &f64) -> bool {
    *d == default_density_diffusion()
}

impl Default for Numerics {
    fn default() -> Self {
        Numerics {
            formulation: Formulation::default(),
            dfsph: None,
            time_step: None,
            kernel: KernelKind::default(),
            smoothing_ratio: default_smoothing_ratio(),
            cfl: default_cfl(),
            sound_speed: None,
            sound_speed_factor: default_sound_speed_factor(),
            eos_exponent: default_gamma(),
            artificial_viscosity: 0.0,
            dissipation: None,
            clamp_negative_pressure: true,
            pressure_force: PressureForce::default(),
            shifting: Shifting::default(),
            density: Density::default(),
            density_diffusion: default_density_diffusion(),
            stiffness: Stiffness::default(),
            reference_pressure: ReferencePressure::default(),
            max_speed: None,
        }
    }
}

/// What is recorded, and for how long the run goes.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Simulated time to run [s].
    pub end_time: f64,
    /// Interval between particle frames [s].
    pub frame_every: f64,
    /// Interval between diagnostics samples [s]; default frame_every / 10.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diagnostics_every: Option<f64>,
    /// Direction along which `front_position` is measured.
    #[serde(default = "default_front", with = "xyz")]
    pub front_direction: [f64; 3],
    /// Mixture scenes: particles with phi at least this are the dense core
    /// (`core_front`). Default: half the largest initial phi.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub core_phi: Option<f64>,
    /// Mixture scenes: particles with phi at least this (and below `core_phi`) are the
    /// powder cloud (`cloud_front`, `cloud_height`). Default: 1 % of the largest initial phi.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cloud_phi: Option<f64>,
}

fn default_front() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}
