//! Range checks for every scene value. Each failure is one line: the key, the value, the
//! allowed range, and what to do.

use super::format::*;

type Check = std::result::Result<(), String>;

fn finite(key: &str, v: f64) -> Check {
    if v.is_finite() { Ok(()) } else { Err(format!("{key} = {v} must be a finite number")) }
}

/// `lo < v <= hi` (open below) or `lo <= v <= hi` (closed), with a hint.
fn range(key: &str, v: f64, lo: f64, hi: f64, open_lo: bool, hint: &str) -> Check {
    finite(key, v)?;
    let ok_lo = if open_lo { v > lo } else { v >= lo };
    if ok_lo && v <= hi {
        return Ok(());
    }
    let lb = if open_lo { "(" } else { "[" };
    let hi_s = if hi == f64::MAX { "inf".to_string() } else { hi.to_string() };
    Err(format!("{key} = {v} is out of range {lb}{lo}, {hi_s}]; {hint}"))
}

fn vec3(key: &str, v: [f64; 3]) -> Check {
    for (i, c) in v.iter().enumerate() {
        finite(&format!("{key}[{i}]"), *c)?;
    }
    Ok(())
}

/// The bed friction laws the scene switches on, by key: Coulomb's (`walls.friction`) and
/// Voellmy's turbulent part (`walls.voellmy_xi`), which need the same walls.
fn bed_laws(s: &Scene) -> impl Iterator<Item = (&'static str, &'static str)> {
    [("walls.friction", "Coulomb", s.walls.friction), ("walls.voellmy_xi", "Voellmy", s.walls.voellmy_xi)]
        .into_iter()
        .filter(|&(_, _, v)| v > 0.0)
        .map(|(key, law, _)| (key, law))
}

pub(super) fn validate(s: &Scene) -> Check {
    let d = &s.domain;
    if d.dimensions != 2 && d.dimensions != 3 {
        return Err(format!("domain.dimensions = {}: give 3 (a volume) or 2 (the x-y plane)", d.dimensions));
    }
    vec3("domain.min", d.min)?;
    vec3("domain.max", d.max)?;
    for a in d.axes() {
        if d.max[a] <= d.min[a] {
            let hint = if a == 2 { "; for a scene in the x-y plane set domain.dimensions = 2" } else { "" };
            return Err(format!(
                "domain.max[{a}] = {} must be greater than domain.min[{a}] = {}{hint}",
                d.max[a], d.min[a]
            ));
        }
    }
    if d.is_2d() {
        in_plane(s)?;
    }

    let g = &s.gravity;
    if g.vector.is_some() && (g.magnitude.is_some() || g.tilt_deg.is_some()) {
        return Err("gravity: give either `vector` or `magnitude`/`tilt_deg`, not both".into());
    }
    if let Some(v) = g.vector {
        vec3("gravity.vector", v)?;
        let m = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        range("|gravity.vector|", m, 0.0, 1.0e3, false, "use m/s^2 (Earth: 9.81)")?;
    }
    if let Some(m) = g.magnitude {
        range("gravity.magnitude", m, 0.0, 1.0e3, false, "use m/s^2 (Earth: 9.81)")?;
    }
    range("gravity.ramp_time", g.ramp_time, 0.0, 1.0e6, false, "seconds over which gravity is switched on (0: at once)")?;
    if let Some(t) = g.tilt_deg {
        finite("gravity.tilt_deg", t)?;
        if t.abs() >= 90.0 {
            return Err(format!("gravity.tilt_deg = {t} is out of range (-90, 90) degrees"));
        }
    }

    let m = &s.material;
    range("material.density", m.density, 0.0, 1.0e5, true, "rest density in kg/m^3 (water: 1000)")?;
    range("material.viscosity", m.viscosity, 0.0, 1.0e3, false, "kinematic viscosity in m^2/s (water: 1e-6)")?;
    if let Some(mx) = &s.mixture {
        if *m != Material::default() {
            return Err("material: a [mixture] scene takes its densities and viscosities from [mixture]; remove [material]".into());
        }
        mixture(mx)?;
    }
    if s.mixture.is_none()
        && let Some(i) = s.fluid.iter().position(|b| b.phi.is_some())
    {
        return Err(format!("fluid[{i}].phi: a volume fraction needs a [mixture] section (snow and air properties); add one or remove phi"));
    }

    if s.fluid.is_empty() && s.release.is_empty() {
        return Err("fluid: at least one [[fluid]] block (or [[release]] area on a terrain) is needed".into());
    }
    for (i, r) in s.release.iter().enumerate() {
        let key = format!("release[{i}]");
        if s.terrain.is_none() {
            return Err(format!("{key}: a release area lies on the terrain; add a [terrain] section (or use a [[fluid]] block)"));
        }
        if d.is_2d() {
            if r.polygon.is_some() || r.file.is_some() {
                let what = if r.polygon.is_some() { "polygon" } else { "file" };
                return Err(format!("{key}.{what}: a 2-D scene's release is an interval of its profile; give interval = [x0, x1] (scene metres along x) instead"));
            }
            let [x0, x1] = r.interval.ok_or_else(|| format!("{key}: give the release as interval = [x0, x1] (scene metres along x) in a 2-D scene"))?;
            finite(&format!("{key}.interval[0]"), x0)?;
            finite(&format!("{key}.interval[1]"), x1)?;
            if x1 <= x0 {
                return Err(format!("{key}.interval = [{x0}, {x1}]: give [x0, x1] with x1 > x0"));
            }
        } else if r.interval.is_some() {
            return Err(format!("{key}.interval: an interval is a 2-D scene's release (domain.dimensions = 2); give a 3-D release as polygon = [[x, z], ...] or file (GeoJSON)"));
        }
        match (&r.polygon, &r.file) {
            _ if d.is_2d() => {}
            (Some(_), Some(_)) => return Err(format!("{key}: give `polygon` or `file`, not both")),
            (None, None) => return Err(format!("{key}: give the outline as `polygon` = [[x, z], ...] (scene metres) or `file` (GeoJSON)")),
            (Some(p), None) => {
                super::release::check_ring(p, &format!("{key}.polygon"))?;
            }
            (None, Some(_)) => {}
        }
        range(&format!("{key}.thickness"), r.thickness, 0.0, 1.0e4, true, "release thickness in m, normal to the terrain")?;
        vec3(&format!("{key}.velocity"), r.velocity)?;
        if let Some(phi) = r.phi {
            if s.mixture.is_none() {
                return Err(format!("{key}.phi: a volume fraction needs a [mixture] section (snow and air properties); add one or remove phi"));
            }
            range(&format!("{key}.phi"), phi, 0.0, 1.0, false, "snow volume fraction: 0 is air, 1 is snow")?;
        }
    }
    for (i, b) in s.fluid.iter().enumerate() {
        vec3(&format!("fluid[{i}].min"), b.min)?;
        vec3(&format!("fluid[{i}].max"), b.max)?;
        b.velocity.compile(&format!("fluid[{i}].velocity"))?;
        if let Some(phi) = b.phi {
            range(&format!("fluid[{i}].phi"), phi, 0.0, 1.0, false, "snow volume fraction: 0 is air, 1 is snow")?;
        }
        for a in d.axes() {
            if b.max[a] <= b.min[a] {
                return Err(format!(
                    "fluid[{i}].max[{a}] = {} must be greater than fluid[{i}].min[{a}] = {}",
                    b.max[a], b.min[a]
                ));
            }
            if b.min[a] < d.min[a] - 1e-12 || b.max[a] > d.max[a] + 1e-12 {
                return Err(format!(
                    "fluid[{i}] spans [{}, {}] on axis {a}, outside the domain [{}, {}]; move it inside",
                    b.min[a], b.max[a], d.min[a], d.max[a]
                ));
            }
        }
    }

    if let Some(t) = &s.terrain {
        let file = &t.file;
        match (d.is_2d(), t.is_profile_file(), &t.path) {
            (false, true, _) => {
                return Err(format!("terrain.file = \"{file}\": a height profile (.csv) is for a 2-D scene (domain.dimensions = 2); give a 3-D scene an ESRI grid (.asc) or a PNG height map"));
            }
            (false, false, Some(_)) => {
                return Err("terrain.path: sampling the grid along a path makes a 2-D scene's profile; remove terrain.path, or set domain.dimensions = 2".into());
            }
            (true, false, None) => {
                return Err(format!("terrain.file = \"{file}\": a 2-D scene's terrain is a profile, height over x; give a .csv of distance,height rows, or add terrain.path = [[x0, z0], [x1, z1], ...] to sample this grid along a line"));
            }
            (true, true, Some(_)) => return Err(format!("terrain.path: \"{file}\" is a profile already; remove terrain.path (it samples a grid)")),
            (true, true, None) => {
                for (key, given) in [("cellsize", t.cellsize.is_some()), ("elevation", t.elevation.is_some()), ("origin", t.origin.is_some())] {
                    if given {
                        return Err(format!("terrain.{key} is for PNG height maps; a CSV profile gives distances and heights in m, remove terrain.{key}"));
                    }
                }
            }
            (true, false, Some(p)) => {
                if p.len() < 2 {
                    return Err(format!("terrain.path has {} point(s); give at least two, [[x0, z0], [x1, z1], ...]", p.len()));
                }
                for (k, q) in p.iter().enumerate() {
                    finite(&format!("terrain.path[{k}][0]"), q[0])?;
                    finite(&format!("terrain.path[{k}][1]"), q[1])?;
                    if k > 0 && *q == p[k - 1] {
                        return Err(format!("terrain.path[{k}] = [{}, {}] repeats the point before it; give distinct consecutive points", q[0], q[1]));
                    }
                }
            }
            (false, false, None) => {}
        }
        if let Some(c) = t.cellsize {
            range("terrain.cellsize", c, 0.0, 1.0e5, true, "a PNG height map's pixel size in m")?;
        }
        if let Some([lo, hi]) = t.elevation {
            finite("terrain.elevation[0]", lo)?;
            finite("terrain.elevation[1]", hi)?;
            if hi <= lo || lo.abs() > 1.0e5 || hi.abs() > 1.0e5 {
                return Err(format!("terrain.elevation = [{lo}, {hi}]: give [black, white] heights in m within 100 km, white above black"));
            }
        }
        if let Some(o) = t.origin {
            finite("terrain.origin[0]", o[0])?;
            finite("terrain.origin[1]", o[1])?;
        }
    }
    range("walls.friction", s.walls.friction, 0.0, 10.0, false, "Coulomb coefficient tan(delta) of the bed; 0 is frictionless, snow on snow 0.15-0.6")?;
    range("walls.voellmy_xi", s.walls.voellmy_xi, 0.0, 1e6, false, "Voellmy's turbulent friction coefficient xi in m/s^2; 0 is none, snow avalanches 400-4000")?;
    for (key, law) in bed_laws(s) {
        if s.walls.slip != Slip::FreeSlip {
            return Err(format!("{key}: a {law} bed is the walls' whole tangential stress; set walls.slip = \"free-slip\" (no-slip would hold the fluid at the wall whatever the friction)"));
        }
    }
    for (i, p) in s.walls.plane.iter().enumerate() {
        vec3(&format!("walls.plane[{i}].point"), p.point)?;
        vec3(&format!("walls.plane[{i}].normal"), p.normal)?;
        let n = p.normal;
        if (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() < 1e-12 {
            return Err(format!("walls.plane[{i}].normal = {n:?} must be a non-zero vector"));
        }
    }

    let r = &s.resolution;
    match (r.spacing, r.particles) {
        (Some(_), Some(_)) => return Err("resolution: give `spacing` or `particles`, not both".into()),
        (None, None) => return Err("resolution: give `spacing` [m] or `particles` (a count)".into()),
        (Some(dx), None) => range("resolution.spacing", dx, 0.0, f64::MAX, true, "particle spacing in m")?,
        (None, Some(n)) => {
            if n == 0 {
                return Err("resolution.particles = 0 is out of range [1, 100000000]; ask for at least one particle".into());
            }
            if n > 100_000_000 {
                return Err(format!("resolution.particles = {n} is out of range [1, 100000000]"));
            }
        }
    }

    let n = &s.numerics;
    if let Some(dt) = n.time_step {
        if n.formulation != Formulation::Thesis {
            return Err("numerics.time_step: a fixed step is only for formulation = \"thesis\"; the powder formulation picks dt from its stability limits".into());
        }
        range("numerics.time_step", dt, 0.0, 1.0, true, "fixed step in s")?;
    }
    if n.formulation == Formulation::Thesis {
        if n.kernel != KernelKind::default() {
            return Err("numerics.kernel: the thesis formulation uses its own Mueller poly6/spiky/viscosity kernels; remove numerics.kernel".into());
        }
        if s.mixture.as_ref().is_some_and(|m| m.ambient_air) {
            return Err("mixture.ambient_air: the thesis formulation has no ambient air (its box holds only the release); remove ambient_air or use formulation = \"powder\"".into());
        }
        if !s.walls.plane.is_empty() {
            return Err("walls.plane: the thesis formulation only knows its box; remove [[walls.plane]] or use formulation = \"powder\"".into());
        }
        if s.terrain.is_some() {
            return Err("terrain: the thesis formulation only knows its box; remove [terrain] or use formulation = \"powder\"".into());
        }
        if let Some((key, _)) = bed_laws(s).next() {
            return Err(format!("{key}: the thesis formulation's walls stop particles and have no friction law; remove {key} or use formulation = \"powder\""));
        }
        if n.pressure_force != PressureForce::default() {
            return Err("numerics.pressure_force: the thesis formulation's walls stop particles and push with no pressure; remove numerics.pressure_force or use formulation = \"powder\"".into());
        }
    }
    if n.formulation == Formulation::Dfsph {
        validate_dfsph(s)?;
    } else if n.dfsph.is_some() {
        return Err("numerics.dfsph: these are the settings of formulation = \"dfsph\"; set numerics.formulation = \"dfsph\" or remove [numerics.dfsph]".into());
    }
    range("numerics.smoothing_ratio", n.smoothing_ratio, 0.8, 4.0, false, "h/dx; 1.2-2.0 is usual")?;
    range("numerics.cfl", n.cfl, 0.0, 1.0, true, "0.25 is safe for weakly compressible SPH")?;
    if let Some(c) = n.sound_speed {
        range("numerics.sound_speed", c, 0.0, 1.0e5, true, "artificial sound speed in m/s")?;
    }
    range("numerics.sound_speed_factor", n.sound_speed_factor, 1.0, 1.0e3, false, "10 keeps compression near 1 %")?;
    range("numerics.eos_exponent", n.eos_exponent, 1.0, 10.0, false, "Tait exponent; 7 for water")?;
    range("numerics.artificial_viscosity", n.artificial_viscosity, 0.0, 10.0, false, "Monaghan alpha; 0.01-0.1 is usual")?;
    match n.dissipation {
        Some(Dissipation::ArtificialViscosity) if n.artificial_viscosity <= 0.0 => {
            return Err("numerics.dissipation = \"artificial-viscosity\" needs numerics.artificial_viscosity > 0 (Monaghan alpha; 0.01-0.1 is usual)".into());
        }
        Some(d @ (Dissipation::None | Dissipation::Riemann)) if n.artificial_viscosity > 0.0 => {
            let name = if d == Dissipation::None { "none" } else { "riemann" };
            return Err(format!("numerics.dissipation = \"{name}\" with numerics.artificial_viscosity = {}: pick one; remove artificial_viscosity or set dissipation = \"artificial-viscosity\"", n.artificial_viscosity));
        }
        Some(Dissipation::Riemann) if n.formulation == Formulation::Thesis => {
            return Err("numerics.dissipation: the thesis formulation has no Riemann dissipation; remove it or use formulation = \"powder\"".into());
        }
        _ => {}
    }
    if n.shifting != Shifting::None && n.formulation == Formulation::Thesis {
        return Err("numerics.shifting: the thesis formulation has no particle shifting; remove it or use formulation = \"powder\"".into());
    }
    if n.shifting != Shifting::None && n.smoothing_ratio < 1.0 {
        return Err(format!("numerics.shifting with numerics.smoothing_ratio = {}: shifting finds free surfaces by the kernel's completeness, which needs h/dx >= 1; raise smoothing_ratio or remove shifting", n.smoothing_ratio));
    }
    range("numerics.density_diffusion", n.density_diffusion, 0.0, 1.0, false, "Molteni & Colagrossi's delta; 0.3 is the default")?;
    if n.density == Density::Continuity {
        let refuse = |with: &str, why: &str| Err(format!("numerics.density = \"continuity\" with {with}: {why}; remove one of them"));
        if n.formulation == Formulation::Thesis {
            return refuse("formulation = \"thesis\"", "the thesis formulation sums its density");
        }
        if s.mixture.is_some() {
            return refuse("a [mixture]", "a mixture particle's density follows its phi, which the continuity equation does not carry");
        }
        if n.pressure_force == PressureForce::Conservative {
            return refuse("pressure_force = \"conservative\"", "the conservative force is the gradient of the summed density's elastic energy");
        }
    } else if !super::format::is_default_density_diffusion(&n.density_diffusion) {
        return Err(format!("numerics.density_diffusion = {} without numerics.density = \"continuity\": the summed density has no diffusion; remove it or set density = \"continuity\"", n.density_diffusion));
    }
    if n.stiffness == Stiffness::PerPhase && n.formulation == Formulation::Thesis {
        return Err("numerics.stiffness: the thesis formulation keeps its own equation of state; remove numerics.stiffness or use formulation = \"powder\"".into());
    }
    if n.reference_pressure == ReferencePressure::Ambient {
        if n.formulation == Formulation::Thesis {
            return Err("numerics.reference_pressure: the thesis formulation has no ambient air; remove reference_pressure or use formulation = \"powder\"".into());
        }
        if !s.mixture.as_ref().is_some_and(|m| m.ambient_air) {
            return Err("numerics.reference_pressure = \"ambient\" needs a domain filled with ambient air (a free surface would feel the ambient's pressure); set mixture.ambient_air = true or remove reference_pressure".into());
        }
    }
    if let Some(v) = n.max_speed {
        range("numerics.max_speed", v, 0.0, 1.0e6, true, "divergence limit in m/s")?;
    }

    let o = &s.output;
    range("output.end_time", o.end_time, 0.0, 1.0e6, true, "simulated seconds")?;
    range("output.frame_every", o.frame_every, 0.0, 1.0e6, true, "seconds between particle frames")?;
    if let Some(de) = o.diagnostics_every {
        range("output.diagnostics_every", de, 0.0, o.frame_every, true, "at most output.frame_every")?;
    }
    if let Some(c) = o.core_phi {
        range("output.core_phi", c, 0.0, 1.0, true, "phi above which a particle counts as dense core")?;
    }
    if let Some(c) = o.cloud_phi {
        range("output.cloud_phi", c, 0.0, 1.0, true, "phi above which a particle counts as cloud")?;
        if let Some(core) = o.core_phi
            && c >= core
        {
            return Err(format!("output.cloud_phi = {c} must be below output.core_phi = {core}"));
        }
    }
    vec3("output.front_direction", o.front_direction)?;
    let f = o.front_direction;
    if (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt() < 1e-12 {
        return Err("output.front_direction must be a non-zero vector".into());
    }
    Ok(())
}

/// The mixture's phases. Densities and viscosities are physical ranges; the model's own
/// coefficients (nu_bar, mu0, kappa) are checked where they are derived (`model::mixture`).
fn mixture(m: &Mixture) -> Check {
    range("mixture.snow_density", m.snow_density, 0.0, 1.0e5, true, "heavy-phase density in kg/m^3 (snow: 50-500)")?;
    range("mixture.air_density", m.air_density, 0.0, 1.0e5, true, "light-phase density in kg/m^3 (air: 1.2)")?;
    if m.air_density > m.snow_density {
        return Err(format!(
            "mixture.air_density = {} exceeds mixture.snow_density = {}; the light phase (phi = 0) must be the lighter one",
            m.air_density, m.snow_density
        ));
    }
    range("mixture.snow_viscosity", m.snow_viscosity, 0.0, 1.0e3, false, "kinematic viscosity in m^2/s")?;
    range("mixture.air_viscosity", m.air_viscosity, 0.0, 1.0e3, false, "kinematic viscosity in m^2/s (air: 1.5e-5)")?;
    if let Some(k) = m.diffusivity {
        range("mixture.diffusivity", k, 0.0, 1.0e3, false, "Fick diffusivity kappa in m^2/s")?;
    }
    Ok(())
}

/// Checks that need the terrain's grid or profile (after it is read): gravity along -y (the grid's
/// elevation axis), no periodic y, and a domain that the grid covers in x and z and whose
/// height range the surface crosses.
pub(super) fn terrain(s: &Scene) -> Check {
    let Some(t) = &s.terrain else { return Ok(()) };
    if let Some(p) = &t.profile {
        return profile(s, p);
    }
    let Some(dem) = &t.grid else { return Ok(()) };
    let g = s.gravity.acceleration();
    if g[0] != 0.0 || g[2] != 0.0 || g[1] >= 0.0 {
        return Err(format!(
            "terrain: gravity must point down the grid's elevation axis, -y (now [{}, {}, {}]); set gravity.vector = [0, -9.81, 0]",
            g[0], g[1], g[2]
        ));
    }
    if s.domain.periodic[1] {
        return Err("terrain: domain.periodic[1] (y, the elevation axis) cannot be periodic over a terrain".into());
    }
    let (ex, ez) = dem.extent();
    let d = &s.domain;
    for (a, name, extent) in [(0, "x (east)", ex), (2, "z (south)", ez)] {
        if d.min[a] < 0.0 || d.max[a] > extent {
            return Err(format!(
                "domain: [{}, {}] on {name} reaches beyond the terrain grid, which covers [0, {extent}] m from its north-west corner; shrink the domain or extend the grid",
                d.min[a], d.max[a]
            ));
        }
    }
    let (lo, hi) = dem.heights.iter().fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    if hi < d.min[1] || lo > d.max[1] {
        return Err(format!(
            "domain: y in [{}, {}] m does not reach the terrain, whose elevations are {lo} to {hi} m; set domain.min[1]/max[1] around them",
            d.min[1], d.max[1]
        ));
    }
    Ok(())
}

/// The checks of [`terrain`] for a 2-D scene's profile: gravity along -y, no periodic y, a
/// domain whose x extent the profile covers and whose height range it crosses.
fn profile(s: &Scene, p: &super::terrain::Profile) -> Check {
    let g = s.gravity.acceleration();
    if g[0] != 0.0 || g[1] >= 0.0 {
        return Err(format!(
            "terrain: gravity must point down the profile's height axis, -y (now [{}, {}]); set gravity.vector = [0, -9.81]",
            g[0], g[1]
        ));
    }
    let d = &s.domain;
    if d.periodic[1] {
        return Err("terrain: domain.periodic[1] (y, the height axis) cannot be periodic over a terrain".into());
    }
    let (x0, x1) = p.extent();
    if d.min[0] < x0 || d.max[0] > x1 {
        return Err(format!(
            "domain: [{}, {}] on x reaches beyond the terrain profile, which covers [{x0}, {x1}] m; shrink the domain or extend the profile",
            d.min[0], d.max[0]
        ));
    }
    let (lo, hi) = p.height_range();
    if hi < d.min[1] || lo > d.max[1] {
        return Err(format!(
            "domain: y in [{}, {}] m does not reach the terrain, whose heights are {lo} to {hi} m; set domain.min[1]/max[1] around them",
            d.min[1], d.max[1]
        ));
    }
    Ok(())
}

/// A 2-D scene lives in the x-y plane: every point, velocity and direction has z = 0 (or
/// only two components), gravity included, and z is neither periodic nor a wall.
fn in_plane(s: &Scene) -> Check {
    let flat = |key: &str, v: [f64; 3]| -> Check {
        if v[2] != 0.0 {
            return Err(format!("{key}[2] = {}: a 2-D scene (domain.dimensions = 2) lives in the x-y plane; give [x, y] or z = 0", v[2]));
        }
        Ok(())
    };
    let d = &s.domain;
    flat("domain.min", d.min)?;
    flat("domain.max", d.max)?;
    if d.periodic[2] {
        return Err("domain.periodic[2]: a 2-D scene has no z axis to wrap; give periodic = [x, y]".into());
    }
    flat("gravity.vector", s.gravity.acceleration())?;
    for (i, b) in s.fluid.iter().enumerate() {
        flat(&format!("fluid[{i}].min"), b.min)?;
        flat(&format!("fluid[{i}].max"), b.max)?;
        if b.velocity.value(2) != Some(0.0) {
            return Err(format!("fluid[{i}].velocity[2]: a 2-D scene (domain.dimensions = 2) lives in the x-y plane; give [x, y] or z = 0"));
        }
    }
    for (i, r) in s.release.iter().enumerate() {
        flat(&format!("release[{i}].velocity"), r.velocity)?;
    }
    for (i, p) in s.walls.plane.iter().enumerate() {
        flat(&format!("walls.plane[{i}].point"), p.point)?;
        flat(&format!("walls.plane[{i}].normal"), p.normal)?;
    }
    flat("output.front_direction", s.output.front_direction)?;
    Ok(())
}

/// The divergence-free formulation's settings, and the choices it does not have: it is
/// incompressible (no sound speed for a dissipation to scale with, no density to carry)
/// and single-phase, and its walls push with the solved pressure.
/// The smallest h/dx the divergence-free solve is validated at ([`validate_dfsph`]).
const DFSPH_SMOOTHING_MIN: f64 = 1.2;

fn validate_dfsph(s: &Scene) -> Result<(), String> {
    let n = &s.numerics;
    let d = n.dfsph.unwrap_or_default();
    range("numerics.dfsph.cfl", d.cfl, 0.0, 1.0, true, "dt <= cfl dx / max |v|; 0.4 is usual")?;
    range("numerics.dfsph.density_error", d.density_error, 0.0, 0.1, true, "mean relative compression; 1e-4 (0.01 %) is usual")?;
    range("numerics.dfsph.divergence_error", d.divergence_error, 0.0, 1.0, true, "mean relative density change per step; 1e-3 (0.1 %) is usual")?;
    if d.max_iterations == 0 || d.max_iterations > 10_000 {
        return Err(format!("numerics.dfsph.max_iterations = {} is out of range [1, 10000]; 100 is usual", d.max_iterations));
    }
    // Measured at rest, floor pressure against rho g H (docs/performance.md, "What a solve's
    // time is made of"): 2-D H/40 -19.9 % at h/dx = 1.0, +6.6 % at 1.1, +0.5 % at 1.2, +1.4 %
    // at 1.3; 3-D H/20 -80 % at 1.0 (the particles fall out of their lattice into a looser
    // packing the solve, which only pushes, cannot close), +3.6 % at 1.1, +0.8 % at 1.2.
    if n.smoothing_ratio < DFSPH_SMOOTHING_MIN {
        return Err(format!(
            "numerics.smoothing_ratio = {} with formulation = \"dfsph\": below h/dx = {DFSPH_SMOOTHING_MIN} the resting tank's floor pressure is 4-80 % off (too few neighbours for the solve's pressure to hold the lattice); raise smoothing_ratio to at least {DFSPH_SMOOTHING_MIN} (1.3 is the default)",
            n.smoothing_ratio
        ));
    }
    let refuse = |key: &str, why: &str| Err(format!("{key} with formulation = \"dfsph\": {why}; remove {key} or use formulation = \"powder\""));
    if s.mixture.is_some() {
        return refuse("[mixture]", "the divergence-free solve holds one rest density, a mixture has a density per phase");
    }
    if n.artificial_viscosity > 0.0 || matches!(n.dissipation, Some(Dissipation::Riemann | Dissipation::ArtificialViscosity)) {
        return refuse("numerics.dissipation", "both dissipations scale with the sound speed, which an incompressible solve does not have");
    }
    if n.density == Density::Continuity {
        return refuse("numerics.density", "the divergence-free solve sums its density and drives it to rest");
    }
    if n.pressure_force != PressureForce::default() {
        return refuse("numerics.pressure_force", "the divergence-free solve has its own pressure force");
    }
    if n.shifting != Shifting::None {
        // Measured on the 2-D tank at H/40: a mean compression of 2 % against 0.02 % without.
        return refuse("numerics.shifting", "a shift moves the particles after the density solve, which then cannot correct the compression it makes");
    }
    if let Some((key, _)) = bed_laws(s).next() {
        return refuse(key, "the bed friction needs the walls' share of the step's pressure force, which the divergence-free solve does not split out yet");
    }
    Ok(())
}
