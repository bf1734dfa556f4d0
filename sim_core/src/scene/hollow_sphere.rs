//! The hollow-sphere scene of the paper (section "Simulation technique", Fig. 9): granulate
//! between two spherical membranes around a rigid sphere, evacuated; the result is the pressure
//! the granulate exerts on the rigid sphere.
//!
//! Set-up (all lengths from the spec):
//! - a rigid sphere of `inner_radius` at the origin (a [`KinematicSphere`] at rest, the paper's
//!   Table 2 material by default);
//! - the inner membrane with its vertices just far enough out that its flat triangles clear the
//!   rigid sphere, its evacuated side outside (the pressure difference pushes it outwards, away
//!   from the rigid sphere, as the ambient pressure in the cavity would);
//! - the outer membrane with its vertices at `outer_radius`, evacuated side inside;
//! - the gap filled with spheres by [`pack_shell`] (random close packing, seeded);
//! - the pressure difference ramped linearly from 0 to `pressure_difference` over
//!   `pressure_ramp_time`, then held.
//!
//! The pressure on the rigid sphere is the sum of the normal contact forces on it over its area,
//! `p = sum F_n / (4 pi r^2)`: the continuum model's counterpressure `p_c` (the ambient part of
//! the load is carried by the inner membrane's own pressure term).
//!
//! Rest: the system is at rest once, after the ramp, the kinetic energy of spheres and vertices
//! stays below `rest.kinetic_energy_ratio * N * dp * V_p` (a fraction of the pressure work that
//! compresses one sphere volume, per sphere) for `rest.window` seconds; the reported pressure is
//! the mean over that window.

use serde::{Deserialize, Serialize};

use super::packing::{pack_shell, PackingError, ShellPackingSpec};
use crate::dem::{
    ContactTable, ContactVariant, DemSettings, DemWorld, KinematicSphere, MaterialSpec, Particles,
    Vec3,
};
use crate::error::{check_positive, check_range, ConfigError};
use crate::fidelity::{Fidelity, Recipe};
use crate::membrane::triangle::closest_point;
use crate::membrane::{icosphere, EvacuatedSide, Membrane, MembraneSpec};

/// The membrane sheet shared by both membranes (see [`MembraneSpec`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SheetSpec {
    pub level: u32,
    pub thickness: f64,
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub density: f64,
    pub spring_damping_ratio: f64,
    pub bending_scale: f64,
}

/// The rest criterion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RestSpec {
    /// Kinetic energy bound as a fraction of `N dp V_p`.
    pub kinetic_energy_ratio: f64,
    /// How long the bound must hold, s.
    pub window: f64,
    /// Simulated time after which the run stops as not at rest, s.
    pub max_time: f64,
}

/// The hollow-sphere scene as plain data (the `hollow_sphere` block of a parameter file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HollowSphereSpec {
    /// Seed of the packing.
    pub seed: u64,
    /// Radius of the granulate spheres, m.
    pub particle_radius: f64,
    /// Radius of the rigid inner sphere, m.
    pub inner_radius: f64,
    /// Vertex radius of the outer membrane, m.
    pub outer_radius: f64,
    /// Initial gap between the inner membrane's triangles and the rigid sphere, m (0: they
    /// just clear it, by 1e-4 of its radius).
    #[serde(default)]
    pub inner_gap: f64,
    /// Whether the rigid sphere touches grains, not only the inner membrane's triangles. The
    /// membrane has no thickness, so a grain pressing on it overlaps the sphere behind it.
    /// Default `true`, the way the committed Fig. 9 results were made; the gripper scenes turn
    /// the same contacts off (`GripperSpec::object_touches_grains`; README, "Contacts through
    /// the membrane", which also measures what this choice does here).
    #[serde(default = "touches_by_default")]
    pub sphere_touches_grains: bool,
    /// Pressure difference across the membranes once evacuated, Pa.
    pub pressure_difference: f64,
    /// Duration of the linear pressure ramp, s.
    pub pressure_ramp_time: f64,
    /// Granulate material; the membranes' triangles use it too (the paper gives the membrane
    /// contact its own values only in the gripping scene).
    pub grain: MaterialSpec,
    /// Material of the rigid inner sphere.
    pub object: MaterialSpec,
    /// Both membranes.
    pub membrane: SheetSpec,
    /// Time step, s; `null`: `time_step_fraction` of the critical step.
    #[serde(default)]
    pub time_step: Option<f64>,
    /// Time step as a fraction of the critical step when `time_step` is null; `null`: the
    /// default 0.1. Valid: (0, 1].
    #[serde(default)]
    pub time_step_fraction: Option<f64>,
    /// Neighbour-list skin, m.
    pub neighbor_skin: f64,
    /// Largest valid overlap / radius.
    pub max_overlap_ratio: f64,
    /// Rest criterion.
    pub rest: RestSpec,
    /// Poisson's ratio of the jammed granulate as a bulk: the `analytic` level's counterpressure
    /// (Eq. 3) uses it. Valid: (-1, 0.5].
    #[serde(default = "default_bulk_poisson_ratio")]
    pub bulk_poisson_ratio: f64,
    /// The level runs use unless told otherwise: the cheapest one within this scene's error
    /// bound, as measured by `jamgrip speed-accuracy` (README, "Fidelity levels").
    #[serde(default = "full_level")]
    pub default_fidelity: Fidelity,
}

fn default_bulk_poisson_ratio() -> f64 {
    0.3
}

fn touches_by_default() -> bool {
    true
}

fn full_level() -> Fidelity {
    Fidelity::Full
}

/// Time step of the hollow sphere's `coarse` level, as a fraction of the critical step.
pub const HOLLOW_COARSE_STEP_FRACTION: f64 = 0.2;

/// What a hollow-sphere run measured.
#[derive(Debug, Clone, PartialEq)]
pub struct HollowSphereResult {
    /// Granulate Young's modulus of the run, Pa.
    pub youngs_modulus: f64,
    /// Mean pressure on the rigid sphere over the rest window, Pa.
    pub pressure: f64,
    /// (max - min) / mean of the pressure over the rest window.
    pub pressure_spread: f64,
    /// The rest criterion was met before `rest.max_time`.
    pub at_rest: bool,
    /// Simulated time at the end, s.
    pub time: f64,
    /// Steps taken (after packing).
    pub steps: u64,
    /// Time step, s.
    pub time_step: f64,
    /// Granulate spheres.
    pub particles: usize,
    /// Volume fraction of the packing (whole gap / its core).
    pub volume_fraction: f64,
    pub core_fraction: f64,
    /// Largest overlap / radius seen.
    pub peak_overlap_ratio: f64,
    /// The overlap detector flagged the run (an overlap beyond `max_overlap_ratio`).
    pub invalid_overlap: bool,
    /// A membrane crossed itself.
    pub self_intersection: bool,
    /// The failure that stopped the run, if one did (non-finite state).
    pub failure: Option<String>,
}

impl HollowSphereResult {
    /// Valid = at rest, no failure, no overlap beyond the valid range, no self-intersection.
    pub fn valid(&self) -> bool {
        self.at_rest && self.failure.is_none() && !self.invalid_overlap && !self.self_intersection
    }
}

/// Why a run could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HollowSphereError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Packing(#[from] PackingError),
}

impl HollowSphereSpec {
    /// Reads the `hollow_sphere` block of a parameter file and validates it.
    pub fn load(path: &std::path::Path) -> Result<Self, ConfigError> {
        let spec: HollowSphereSpec = super::load_scene_block(path, "hollow_sphere")?;
        spec.validate()?;
        Ok(spec)
    }

    /// Checks every field (materials and membranes are checked when built).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let r = check_positive("hollow_sphere.particle_radius", self.particle_radius)?;
        check_positive("hollow_sphere.inner_radius", self.inner_radius)?;
        check_range(
            "hollow_sphere.inner_gap",
            self.inner_gap,
            0.0,
            false,
            self.particle_radius,
            false,
            "[0, particle_radius]",
        )?;
        if !(self.outer_radius > self.inner_radius + 4.0 * r) {
            return Err(ConfigError::OutOfRange {
                field: "hollow_sphere.outer_radius".into(),
                value: self.outer_radius,
                valid: "greater than inner_radius + 4 particle_radius",
            });
        }
        check_range(
            "hollow_sphere.pressure_difference",
            self.pressure_difference,
            0.0,
            false,
            1e6,
            false,
            "[0, 1e6] Pa",
        )?;
        check_positive("hollow_sphere.pressure_ramp_time", self.pressure_ramp_time)?;
        self.grain.validate("hollow_sphere.grain")?;
        self.object.validate("hollow_sphere.object")?;
        if let Some(dt) = self.time_step {
            check_positive("hollow_sphere.time_step", dt)?;
        }
        super::check_step_fraction("hollow_sphere", self.time_step, self.time_step_fraction)?;
        check_range(
            "hollow_sphere.bulk_poisson_ratio",
            self.bulk_poisson_ratio,
            -1.0,
            true,
            0.5,
            false,
            "(-1, 0.5]",
        )?;
        check_positive("hollow_sphere.neighbor_skin", self.neighbor_skin)?;
        check_positive("hollow_sphere.max_overlap_ratio", self.max_overlap_ratio)?;
        check_positive(
            "hollow_sphere.rest.kinetic_energy_ratio",
            self.rest.kinetic_energy_ratio,
        )?;
        check_positive("hollow_sphere.rest.window", self.rest.window)?;
        check_positive("hollow_sphere.rest.max_time", self.rest.max_time)?;
        self.membrane_spec(self.outer_radius, EvacuatedSide::Inside)
            .and_then(|s| Membrane::new(&s, 0, "hollow_sphere.membrane"))?;
        Ok(())
    }

    fn membrane_spec(&self, radius: f64, side: EvacuatedSide) -> Result<MembraneSpec, ConfigError> {
        let m = &self.membrane;
        Ok(MembraneSpec {
            center: [0.0; 3],
            radius,
            level: m.level,
            thickness: m.thickness,
            youngs_modulus: m.youngs_modulus,
            poisson_ratio: m.poisson_ratio,
            density: m.density,
            spring_damping_ratio: m.spring_damping_ratio,
            bending_scale: m.bending_scale,
            evacuated_side: side,
            material: "grain".into(),
        })
    }

    /// The recipe of a DEM level for this scene (`None` at the analytic level); the
    /// measurements behind it are in the README ("Fidelity levels"):
    /// - `medium`: spheres of 1.5 x the radius (about 3.4 x fewer, still more than two
    ///   diameters across the gap) and level-2 membranes (320 triangles each: the membrane
    ///   coupling is most of a run's cost);
    /// - `coarse`: `medium` at [`HOLLOW_COARSE_STEP_FRACTION`] of the critical step. No mass
    ///   scaling: the state at rest does not depend on the density, and a heavier granulate
    ///   only slows the approach to it in step with the longer step;
    /// - `full`: the scene as written.
    pub fn recipe(fidelity: Fidelity) -> Option<Recipe> {
        let medium = Recipe {
            particle_radius_scale: 1.5,
            membrane_level: Some(2),
            ..Recipe::FULL
        };
        match fidelity {
            Fidelity::Analytic => None,
            Fidelity::Coarse => Some(Recipe {
                time_step_fraction: Some(HOLLOW_COARSE_STEP_FRACTION),
                ..medium
            }),
            Fidelity::Medium => Some(medium),
            Fidelity::Full => Some(Recipe::FULL),
        }
    }

    /// The spec at a fidelity level ([`HollowSphereSpec::recipe`] applied; the analytic level
    /// needs no change).
    pub fn at_fidelity(&self, fidelity: Fidelity) -> HollowSphereSpec {
        match Self::recipe(fidelity) {
            Some(r) => self.with_recipe(&r),
            None => self.clone(),
        }
    }

    /// The spec with `recipe`'s savings applied (its mass scale does not apply to this scene:
    /// see [`HollowSphereSpec::recipe`]).
    pub fn with_recipe(&self, recipe: &Recipe) -> HollowSphereSpec {
        let mut s = self.clone();
        s.particle_radius *= recipe.particle_radius_scale;
        s.neighbor_skin *= recipe.particle_radius_scale;
        if let Some(level) = recipe.membrane_level {
            s.membrane.level = s.membrane.level.min(level);
        }
        if let Some(f) = recipe.time_step_fraction {
            s.time_step = None;
            s.time_step_fraction = Some(f);
        }
        s
    }

    /// The `analytic` level: the continuum model's counterpressure (Eq. 3) on the rigid
    /// sphere, Pa, for the shell from `inner_radius` to `outer_radius` with
    /// `bulk_poisson_ratio` under `pressure_difference`.
    pub fn analytic_pressure(&self) -> Result<f64, ConfigError> {
        self.validate()?;
        Ok(crate::continuum::HollowSphere::new(
            self.inner_radius,
            self.outer_radius,
            1.0,
            self.bulk_poisson_ratio,
        )?
        .counterpressure(self.pressure_difference))
    }

    /// The packing this spec asks for (depends on the geometry and seed only, not on the
    /// materials, so a sweep over E packs once).
    pub fn pack(&self) -> Result<super::packing::Packing, HollowSphereError> {
        let (inner_vertices, outer_clear) = self.membrane_radii();
        Ok(pack_shell(&ShellPackingSpec {
            center: [0.0; 3],
            inner_radius: inner_vertices,
            outer_radius: outer_clear,
            particle_radius: self.particle_radius,
            seed: self.seed,
        })?)
    }

    /// Vertex radius of the inner membrane (its triangles clear the rigid sphere by 1e-4 of its
    /// radius plus `inner_gap`) and the radius inside which the granulate starts (the outer
    /// membrane's triangles less the same clearance).
    fn membrane_radii(&self) -> (f64, f64) {
        let flat = flatness(self.membrane.level);
        (
            (self.inner_radius * (1.0 + 1e-4) + self.inner_gap) / flat,
            self.outer_radius * flat * (1.0 - 1e-4),
        )
    }

    /// Runs the scene with granulate modulus `youngs_modulus` (Pa) from `packing` until rest
    /// (or `rest.max_time`). `progress(time_s)` is called every few hundred steps.
    pub fn run(
        &self,
        youngs_modulus: f64,
        packing: &super::packing::Packing,
        threads: usize,
        progress: &mut dyn FnMut(f64),
    ) -> Result<HollowSphereResult, HollowSphereError> {
        self.validate()?;
        let mut grain = self.grain.clone();
        grain.youngs_modulus = youngs_modulus;
        let grain = grain.validate("hollow_sphere.grain")?;
        let object = self.object.validate("hollow_sphere.object")?;
        let table = ContactTable::new(vec![grain, object], &[], ContactVariant::default());
        let mut particles = Particles::default();
        for x in &packing.positions {
            particles.push(*x, self.particle_radius, grain.density, 0);
        }
        let (inner_vertices, _) = self.membrane_radii();
        let inner = Membrane::new(
            &self.membrane_spec(inner_vertices, EvacuatedSide::Outside)?,
            0,
            "hollow_sphere.membrane",
        )?;
        let outer = Membrane::new(
            &self.membrane_spec(self.outer_radius, EvacuatedSide::Inside)?,
            0,
            "hollow_sphere.membrane",
        )?;
        let rigid = KinematicSphere {
            center: Vec3::zeros(),
            velocity: Vec3::zeros(),
            radius: self.inner_radius,
            material: 1,
            touches_spheres: self.sphere_touches_grains,
        };
        let settings = DemSettings {
            time_step: self.time_step,
            gravity: Vec3::zeros(),
            skin: self.neighbor_skin,
            max_overlap_ratio: self.max_overlap_ratio,
            threads,
            ..DemSettings::default()
        };
        let mut world = DemWorld::with_boundaries(
            particles,
            vec![],
            vec![inner, outer],
            vec![rigid],
            table,
            settings,
        )?;
        if let (None, Some(f)) = (self.time_step, self.time_step_fraction) {
            world.set_time_step(f * world.limits().critical(), false)?;
        }
        let dt = world.time_step();
        let n = world.particles().len();
        let v_p = 4.0 / 3.0 * std::f64::consts::PI * self.particle_radius.powi(3);
        let ke_bound = self.rest.kinetic_energy_ratio * n as f64 * self.pressure_difference * v_p;
        let area = 4.0 * std::f64::consts::PI * self.inner_radius.powi(2);
        let chunk = ((self.rest.window / dt / 20.0).ceil() as u64).clamp(1, 500);
        let mut quiet_since: Option<f64> = None;
        let mut window: Vec<(f64, f64)> = Vec::new();
        let mut failure = None;
        let mut at_rest = false;
        while world.time() < self.rest.max_time {
            let t = world.time();
            let dp = self.pressure_difference * (t / self.pressure_ramp_time).min(1.0);
            world.set_pressure_difference(0, dp)?;
            world.set_pressure_difference(1, dp)?;
            if let Err(e) = world.run(chunk) {
                failure = Some(e.to_string());
                break;
            }
            progress(world.time());
            let t = world.time();
            let pressure = world.object_loads()[0].normal_force_sum / area;
            window.push((t, pressure));
            let quiet = t > self.pressure_ramp_time && world.kinetic_energy() < ke_bound;
            match (quiet, quiet_since) {
                (true, None) => quiet_since = Some(t),
                (false, _) => quiet_since = None,
                _ => {}
            }
            let start = quiet_since.unwrap_or(t);
            window.retain(|&(s, _)| s >= start - 1e-15);
            if quiet_since.is_some_and(|s| t - s >= self.rest.window) {
                at_rest = true;
                break;
            }
        }
        let (lo, hi, sum) = window.iter().fold(
            (f64::INFINITY, f64::NEG_INFINITY, 0.0),
            |(lo, hi, sum), &(_, p)| (lo.min(p), hi.max(p), sum + p),
        );
        let mean = if window.is_empty() {
            f64::NAN
        } else {
            sum / window.len() as f64
        };
        let d = world.diagnostics();
        Ok(HollowSphereResult {
            youngs_modulus,
            pressure: mean,
            pressure_spread: if mean > 0.0 {
                (hi - lo) / mean
            } else {
                f64::NAN
            },
            at_rest,
            time: world.time(),
            steps: world.step_count(),
            time_step: dt,
            particles: n,
            volume_fraction: packing.volume_fraction,
            core_fraction: packing.core_fraction,
            peak_overlap_ratio: d.peak_overlap_ratio,
            invalid_overlap: d.invalid_overlap.is_some(),
            self_intersection: d.self_intersection.is_some(),
            failure,
        })
    }
}

/// Smallest distance from the centre to a triangle of the unit icosphere of `level`: the flat
/// triangles lie between this radius and the vertex radius.
pub fn flatness(level: u32) -> f64 {
    let mesh = icosphere(level, Vec3::zeros(), 1.0);
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| mesh.vertices[v as usize]);
            closest_point(&Vec3::zeros(), &a, &b, &c).point.norm()
        })
        .fold(f64::INFINITY, f64::min)
}
