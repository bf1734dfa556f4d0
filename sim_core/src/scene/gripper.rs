//! The gripping scene of the paper (section 3.2, Figs. 2, 3 and 10): a spherical membrane bag
//! filled with granulate, mounted at its top, gripping a rigid sphere the stage pushes in from
//! below and pulls out again.
//!
//! Set-up:
//! - the bag: a membrane of `bag_radius` centred at the origin, evacuated side inside; its
//!   vertices within `mount_angle` (degrees) of the top pole are pinned to the rigid mount;
//! - the granulate ([`GripperSpec::pack`]): 0.6 x the bag volume worth of spheres from a dense
//!   random packing, seeded, the lowest `fill_fraction` kept; the membrane is pre-stretched so its
//!   triangles clear every sphere;
//! - consolidation: frictionless spheres under gravity and `settle.consolidation_pressure` (the
//!   DEM analogue of tapping the filled bag: a loose fill would shrink by a quarter of its volume
//!   when evacuated), then friction on and a second settling at ambient pressure; both with a
//!   viscous drag of 40 1/s on spheres and vertices (settling only), each until the
//!   root-mean-square speed stays below `settle.rest_speed` for `settle.window`, after
//!   `settle.min_time` and before `settle.max_time`;
//! - the object: a [`KinematicSphere`] of `object_radius` below the bag's lowest vertex by
//!   `process.approach_gap`, moved along z by the stage; the contact force on it is the load
//!   cell's reading ([`GripSample::force_z`]: the force the stage exerts on the object);
//! - contacts: grain-grain with the grain material; grain-membrane and object-membrane with the
//!   grain's stiffness and the membrane's restitution and friction (the paper: 0.926 and 1.16);
//!   pairs take the smaller restitution and the smaller friction of the two materials, so the
//!   object-membrane friction is min(1.2, 1.16) = 1.16, the mu of Eq. 8, and the grain-membrane
//!   friction is the grain's (0.16 for Table 1) unless `membrane_surface.grain_friction` sets
//!   that pair's friction (latex on beads: the membrane's own 1.16);
//! - the grip process ([`GripCycle`]) updates the stage and the pressure every
//!   `control_period`; the signal is the mean load over each period.

use serde::{Deserialize, Serialize};

use super::hollow_sphere::{flatness, SheetSpec};
use super::packing::{pack_shell, Packing, PackingError, ShellPackingSpec};
use crate::dem::{
    timestep::DEFAULT_STEP_FRACTION, ContactTable, ContactVariant, DemSettings, DemWorld,
    KinematicSphere, MaterialId, MaterialSpec, PairOverride, Particles, Vec3,
};
use crate::error::{check_positive, check_range, ConfigError};
use crate::fidelity::Recipe;
use crate::grip::{
    run_analytic, AnalyticGripper, ContactProfile, Fidelity, GripCycle, GripProcessSpec,
    GripResult, GripSample, Measurement, Phase,
};
use crate::membrane::{EvacuatedSide, Membrane, MembraneSpec};

/// Restitution and friction of the membrane's triangles (its stiffness is the grain's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceSpec {
    pub restitution: f64,
    pub friction: f64,
    /// Friction of the grain-membrane pair. None (the default): the mixing rule, the smaller
    /// of the grain's and the membrane's. The paper sets "the membrane's friction coefficient"
    /// to 1.16 without saying how pairs mix; rubber on beads grips, so a latex bag is better
    /// described by the membrane's own value here. Not used in the frictionless consolidation,
    /// nor while the grains are fluidized (`fluidized_friction`), when the mixing rule holds.
    /// Valid: [0, inf).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grain_friction: Option<f64>,
}

/// The settling of the granulate into the bag under gravity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettleRestSpec {
    /// Root-mean-square sphere speed below which the fill counts as settled, m/s.
    pub rest_speed: f64,
    /// How long it must stay below, s.
    pub window: f64,
    /// Shortest settling, s (the fill starts at rest: it must first move).
    pub min_time: f64,
    /// Pressure difference compacting the frictionless fill in the consolidation, Pa.
    pub consolidation_pressure: f64,
    /// Longest settling, s.
    pub max_time: f64,
}

/// The gripping scene as plain data (the `gripper` block of a parameter file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripperSpec {
    /// Seed of the packing.
    pub seed: u64,
    /// Granulate sphere radius, m.
    pub particle_radius: f64,
    /// Bag (membrane vertex) radius, m.
    pub bag_radius: f64,
    /// Polar angle of the pinned cap around the top pole, degrees. Valid: [0, 90).
    pub mount_angle: f64,
    /// Fraction of the bag's dense packing kept, lowest spheres first. Valid: (0, 1].
    pub fill_fraction: f64,
    /// Granulate material.
    pub grain: MaterialSpec,
    /// Restitution and friction of the membrane surface.
    pub membrane_surface: SurfaceSpec,
    /// The membrane sheet.
    pub membrane: SheetSpec,
    /// Object material (the paper's Table 2).
    pub object: MaterialSpec,
    /// Object radius, m.
    pub object_radius: f64,
    /// Air-tight object contact: no pressure load where the object touches the membrane. The
    /// paper roughens its object to exclude this: default `false`. A diagnostic, not a suction
    /// model: the object's load does not include Δp over the sealed patch.
    #[serde(default)]
    pub suction: bool,
    /// Whether the object touches the grains directly. The bag's membrane has no thickness, so
    /// a grain pressed onto its inside and the object pressed onto its outside overlap through
    /// it wherever both press on the same spot; that contact then takes the grains' friction
    /// (Table 1's 0.16, below the critical 2/pi) and carries most of the load, being stiffer
    /// than the membrane's. In the bag the membrane lies between them, and the paper's model
    /// has the object touch the membrane's wall elements only. Default `false`; `true` gives
    /// the scenes as they were before (README, "Contacts through the membrane").
    #[serde(default)]
    pub object_touches_grains: bool,
    /// The membrane's rest state once the fill has settled. `null` keeps the rest lengths of
    /// the bag as built, which the settled fill stretches a little (mean spring strain 0.6 %
    /// in the EPS scene, 2.3 % in the glass one). A value s makes the settled shape the rest
    /// state with every spring's rest length × s ([`Membrane::relax_springs`]): 1 a
    /// stress-free bag; below 1 a bag stretched around its fill (a balloon filled beyond its
    /// own size), whose tension confines the fill; above 1 a slack one. Valid: [0.8, 1.5].
    #[serde(default)]
    pub membrane_slack: Option<f64>,
    /// Friction coefficient of the grains (grain-grain and grain-membrane pairs) while the fill
    /// is fluidized, that is while no vacuum is applied (pressure difference ≤ 0: the
    /// fluidize, immersion and relaxation phases); the grains' own friction returns as soon as
    /// the evacuation starts. A DEM stand-in for the air flow that fluidizes a real bed: it
    /// lets the fill flow around the object without dilating against the membrane. `null`:
    /// the grains keep their friction throughout. The object-membrane friction is never
    /// changed. Valid: [0, the grain's friction].
    #[serde(default)]
    pub fluidized_friction: Option<f64>,
    /// Gravity off from the end of the settling on: the fill settles under its weight, then
    /// the grip process runs with every grain and membrane vertex keeping its mass but not its
    /// weight. A diagnostic, not a physical setting: it separates the weight of the grains
    /// resting on the object (which pushes it the way the pull goes) from their stiffness and
    /// inertia. Default false.
    #[serde(default)]
    pub weightless_process: bool,
    /// Grain density in the grip process, kg/m³: the fill settles with `grain.density`, then
    /// from the end of the settling on every grain's mass and moment of inertia are those of
    /// this density (its weight too; gravity and the membrane are unchanged), and the step
    /// follows the new critical step. A diagnostic, not a physical setting: with the same
    /// settled fill it separates the grains' inertia from the state they settled into. `null`:
    /// `grain.density` throughout. Valid: [1e-6, 1e6] × `grain.density`.
    #[serde(default)]
    pub process_grain_density: Option<f64>,
    /// Poisson's ratio of the jammed granulate as a bulk, for the continuum comparison.
    pub bulk_poisson_ratio: f64,
    /// Time step, s; `null`: `time_step_fraction` of the critical step.
    #[serde(default)]
    pub time_step: Option<f64>,
    /// Time step as a fraction of the critical step (of the settling world, and of the process
    /// world after mass scaling), when `time_step` is null; `null`: the default 0.1.
    /// Valid: (0, 1].
    #[serde(default)]
    pub time_step_fraction: Option<f64>,
    /// Mass scaling of the grip process: after settling, the inertia of spheres and membrane
    /// is multiplied by this and gravity divided by it ([`DemWorld::scale_inertia`]), so the
    /// quasi-static process runs at a step between s^(2/5) and s^(1/2) times longer (s this
    /// scale). Valid: [1, 1e6]; 1 = none.
    #[serde(default = "one")]
    pub process_mass_scale: f64,
    /// The level runs use unless told otherwise: the cheapest one within this scene's error
    /// bound, as measured by `jamgrip speed-accuracy` (README, "Fidelity levels").
    #[serde(default = "full_level")]
    pub default_fidelity: Fidelity,
    /// Neighbour-list skin, m.
    pub neighbor_skin: f64,
    /// Largest valid overlap / radius.
    pub max_overlap_ratio: f64,
    /// Settling of the fill.
    pub settle: SettleRestSpec,
    /// Period of the process updates and of the signal samples, s.
    pub control_period: f64,
    /// The grip process.
    pub process: GripProcessSpec,
}

fn one() -> f64 {
    1.0
}

fn full_level() -> Fidelity {
    Fidelity::Full
}

/// Why a run could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GripperError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Packing(#[from] PackingError),
}

/// Sphere radius x this at the `coarse` level (README, "Fidelity levels").
pub const COARSE_RADIUS_SCALE: f64 = 3.0;

/// Mass scaling of the `coarse` level's grip process (README, "Fidelity levels").
pub const COARSE_PROCESS_MASS_SCALE: f64 = 10.0;

/// Time step of the `coarse` level, as a fraction of the critical step.
pub const COARSE_STEP_FRACTION: f64 = 0.3;

/// Solid fraction of a full bag's fill (a dense random packing against a wall: the bulk's 0.64
/// less the looser layer at the membrane).
pub const FULL_BAG_SOLID_FRACTION: f64 = 0.6;

/// Viscous drag rate on spheres and vertices while the fill settles, 1/s.
const SETTLE_DRAG: f64 = 40.0;

/// The membrane material's id, and the object's, in the scene's contact table.
const GRAIN: u16 = 0;
const MEMBRANE: u16 = 1;
const OBJECT: u16 = 2;

impl GripperSpec {
    /// Reads the `gripper` block of a parameter file and validates it.
    pub fn load(path: &std::path::Path) -> Result<Self, ConfigError> {
        let spec: GripperSpec = super::load_scene_block(path, "gripper")?;
        spec.validate()?;
        Ok(spec)
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let r = check_positive("gripper.particle_radius", self.particle_radius)?;
        let big_r = check_positive("gripper.bag_radius", self.bag_radius)?;
        crate::error::check_derived(big_r >= 5.0 * r, "gripper.bag_radius", big_r, || {
            format!("[{}, inf) m (at least 5 particle radii)", 5.0 * r)
        })?;
        check_range(
            "gripper.mount_angle",
            self.mount_angle,
            0.0,
            false,
            90.0,
            true,
            "[0, 90) degrees",
        )?;
        check_range(
            "gripper.fill_fraction",
            self.fill_fraction,
            0.0,
            true,
            1.0,
            false,
            "(0, 1]",
        )?;
        self.grain.validate("gripper.grain")?;
        self.object.validate("gripper.object")?;
        self.membrane_material()?;
        if let Some(mu) = self.membrane_surface.grain_friction {
            check_range(
                "gripper.membrane_surface.grain_friction",
                mu,
                0.0,
                false,
                f64::INFINITY,
                true,
                "[0, inf)",
            )?;
        }
        let ro = check_positive("gripper.object_radius", self.object_radius)?;
        crate::error::check_derived(ro < big_r, "gripper.object_radius", ro, || {
            format!("(0, {big_r}) m (smaller than the bag)")
        })?;
        self.analytic().validate("gripper")?;
        if let Some(mu) = self.fluidized_friction {
            let top = self.grain.friction;
            crate::error::check_derived(
                (0.0..=top).contains(&mu),
                "gripper.fluidized_friction",
                mu,
                || format!("[0, {top}] (at most gripper.grain.friction)"),
            )?;
        }
        if let Some(slack) = self.membrane_slack {
            check_range(
                "gripper.membrane_slack",
                slack,
                0.8,
                false,
                1.5,
                false,
                "[0.8, 1.5]",
            )?;
        }
        if let Some(dt) = self.time_step {
            check_positive("gripper.time_step", dt)?;
        }
        super::check_step_fraction("gripper", self.time_step, self.time_step_fraction)?;
        if let Some(rho) = self.process_grain_density {
            let (lo, hi) = (self.grain.density / 1e6, 1e6 * self.grain.density);
            crate::error::check_derived(
                rho >= lo && rho <= hi,
                "gripper.process_grain_density",
                rho,
                || format!("[1e-6, 1e6] x gripper.grain.density = [{lo:e}, {hi:e}] kg/m^3"),
            )?;
        }
        check_range(
            "gripper.process_mass_scale",
            self.process_mass_scale,
            1.0,
            false,
            1e6,
            false,
            "[1, 1e6]",
        )?;
        check_positive("gripper.neighbor_skin", self.neighbor_skin)?;
        check_positive("gripper.max_overlap_ratio", self.max_overlap_ratio)?;
        check_positive("gripper.settle.rest_speed", self.settle.rest_speed)?;
        check_positive("gripper.settle.window", self.settle.window)?;
        check_positive("gripper.settle.max_time", self.settle.max_time)?;
        crate::error::check_derived(
            self.settle.min_time >= 0.0 && self.settle.min_time <= self.settle.max_time,
            "gripper.settle.min_time",
            self.settle.min_time,
            || format!("[0, {}] s (at most settle.max_time)", self.settle.max_time),
        )?;
        check_range(
            "gripper.settle.consolidation_pressure",
            self.settle.consolidation_pressure,
            0.0,
            false,
            1e5,
            true,
            "[0, 1e5) Pa",
        )?;
        check_range(
            "gripper.control_period",
            self.control_period,
            0.0,
            true,
            0.01,
            false,
            "(0, 0.01] s",
        )?;
        self.process.validate("gripper.process", big_r)?;
        Membrane::new(&self.membrane_spec(), MEMBRANE, "gripper.membrane")?;
        Ok(())
    }

    /// The recipe of a DEM level for this scene (`None` at the analytic level). The savings
    /// and the measurements that justify them are in the README ("Fidelity levels"):
    /// - `medium`: spheres of twice the radius (8 x fewer; the critical step doubles) and a
    ///   level-2 membrane (320 triangles; the spring constant does not depend on the level);
    ///   9.3 % (EPS) and 9.7 % (glass) off `full` on the immersion force;
    /// - `coarse`: spheres of [`COARSE_RADIUS_SCALE`] times the radius (27 x fewer) and a
    ///   level-1 membrane (80 triangles), mass scaling x [`COARSE_PROCESS_MASS_SCALE`] in the
    ///   grip process (immersion at 0.1 m/s and a pump lag of 20 ms are slow against the light
    ///   EPS fill's dynamics; for the heavy glass fill they are not) and
    ///   [`COARSE_STEP_FRACTION`] of the critical step (the largest before the overlaps jump;
    ///   every level diverges at 0.8). The interactive level: the paper's EPS scene runs its
    ///   grip process faster than real time on 2 cores;
    /// - `full`: the scene as written.
    ///
    /// [`GripperSpec::with_recipe`] caps the scaled radius at the scene's own limit (a fifth of
    /// the bag radius), so every recipe applies to every valid scene.
    pub fn recipe(fidelity: Fidelity) -> Option<Recipe> {
        match fidelity {
            Fidelity::Analytic => None,
            Fidelity::Coarse => Some(Recipe {
                particle_radius_scale: COARSE_RADIUS_SCALE,
                membrane_level: Some(1),
                process_mass_scale: COARSE_PROCESS_MASS_SCALE,
                time_step_fraction: Some(COARSE_STEP_FRACTION),
            }),
            Fidelity::Medium => Some(Recipe {
                particle_radius_scale: 2.0,
                membrane_level: Some(2),
                ..Recipe::FULL
            }),
            Fidelity::Full => Some(Recipe::FULL),
        }
    }

    /// The spec at a fidelity level ([`GripperSpec::recipe`] applied; the analytic level needs
    /// no change).
    pub fn at_fidelity(&self, fidelity: Fidelity) -> GripperSpec {
        match Self::recipe(fidelity) {
            Some(r) => self.with_recipe(&r),
            None => self.clone(),
        }
    }

    /// The spec with `recipe`'s savings applied (a time-step fraction of the recipe replaces
    /// the spec's step; the skin grows with the spheres). The scaled radius is capped at a
    /// fifth of the bag radius, the largest [`GripperSpec::validate`] accepts.
    pub fn with_recipe(&self, recipe: &Recipe) -> GripperSpec {
        let mut s = self.clone();
        let largest = 0.2 * self.bag_radius * (1.0 - 1e-12);
        let r = (self.particle_radius * recipe.particle_radius_scale)
            .min(largest)
            .max(self.particle_radius);
        s.neighbor_skin *= r / self.particle_radius;
        s.particle_radius = r;
        if let Some(level) = recipe.membrane_level {
            s.membrane.level = s.membrane.level.min(level);
        }
        s.process_mass_scale *= recipe.process_mass_scale;
        if let Some(f) = recipe.time_step_fraction {
            s.time_step = None;
            s.time_step_fraction = Some(f);
        }
        s
    }

    /// The continuum model of this scene: object in a hemispherical shell out to the bag radius,
    /// the object-membrane friction.
    pub fn analytic(&self) -> AnalyticGripper {
        AnalyticGripper {
            object_radius: self.object_radius,
            gripper_radius: self.bag_radius,
            bulk_poisson_ratio: self.bulk_poisson_ratio,
            friction: self.object.friction.min(self.membrane_surface.friction),
        }
    }

    /// The pairs that do not mix by the rule: grain-membrane if `grain_friction` is set (with
    /// the rule's restitution, the smaller one).
    fn pair_overrides(&self) -> Vec<(MaterialId, MaterialId, PairOverride)> {
        self.membrane_surface
            .grain_friction
            .map(|friction| {
                let restitution = self
                    .grain
                    .restitution
                    .min(self.membrane_surface.restitution);
                (
                    GRAIN,
                    MEMBRANE,
                    PairOverride {
                        restitution,
                        friction,
                    },
                )
            })
            .into_iter()
            .collect()
    }

    fn membrane_material(&self) -> Result<crate::dem::Material, ConfigError> {
        MaterialSpec {
            restitution: self.membrane_surface.restitution,
            friction: self.membrane_surface.friction,
            ..self.grain
        }
        .validate("gripper.membrane_surface")
    }

    fn membrane_spec(&self) -> MembraneSpec {
        let m = &self.membrane;
        MembraneSpec {
            center: [0.0; 3],
            radius: self.bag_radius,
            level: m.level,
            thickness: m.thickness,
            youngs_modulus: m.youngs_modulus,
            poisson_ratio: m.poisson_ratio,
            density: m.density,
            spring_damping_ratio: m.spring_damping_ratio,
            bending_scale: m.bending_scale,
            evacuated_side: EvacuatedSide::Inside,
            material: "membrane".into(),
        }
    }

    /// The fill: the [`FULL_BAG_SOLID_FRACTION`] x bag volume worth of spheres closest to the
    /// centre of a larger dense ball packing ([`pack_shell`], seeded), of which the lowest
    /// `fill_fraction` is kept. The outermost spheres reach a little beyond the bag; the run
    /// pre-stretches the membrane to clear them and lets the fill consolidate (see
    /// [`GripperSpec::run`]). Depends on the geometry and seed only, so a sweep over materials
    /// packs once.
    pub fn pack(&self) -> Result<Packing, GripperError> {
        self.validate()?;
        let inside = self.bag_radius * flatness(self.membrane.level);
        let v_p = 4.0 / 3.0 * std::f64::consts::PI * self.particle_radius.powi(3);
        let v_bag = 4.0 / 3.0 * std::f64::consts::PI * inside.powi(3);
        let n_full = (FULL_BAG_SOLID_FRACTION * v_bag / v_p).round() as usize;
        let mut packing = pack_shell(&ShellPackingSpec {
            center: [0.0; 3],
            inner_radius: 0.0,
            outer_radius: inside * 1.15,
            particle_radius: self.particle_radius,
            seed: self.seed,
        })?;
        packing
            .positions
            .sort_by(|a, b| a.norm().total_cmp(&b.norm()));
        packing.positions.truncate(n_full);
        packing.positions.sort_by(|a, b| a.z.total_cmp(&b.z));
        let keep = ((self.fill_fraction * packing.positions.len() as f64).round() as usize).max(1);
        packing.positions.truncate(keep);
        packing.volume_fraction = keep as f64 * v_p / v_bag;
        Ok(packing)
    }

    /// Runs one grip cycle at `fidelity` (packing first at the DEM levels).
    pub fn grip(
        &self,
        fidelity: Fidelity,
        threads: usize,
        progress: &mut dyn FnMut(f64, Phase),
    ) -> Result<GripResult, GripperError> {
        if fidelity == Fidelity::Analytic {
            self.validate()?;
            return Ok(run_analytic(&self.analytic(), &self.process)?);
        }
        let spec = self.at_fidelity(fidelity);
        let packing = spec.pack()?;
        let mut r = spec.run(&packing, threads, progress)?;
        r.fidelity = fidelity;
        Ok(r)
    }

    /// Builds the DEM gripper from `packing` (made by [`GripperSpec::pack`] of this spec):
    /// consolidation and settling, then the object placed `approach_gap` below the settled bag.
    /// `progress(time_s, phase)` is called while settling. A failure while settling is kept in
    /// [`GripperRig::failure`].
    pub fn rig(
        &self,
        packing: &Packing,
        threads: usize,
        progress: &mut dyn FnMut(f64, Phase),
    ) -> Result<GripperRig, GripperError> {
        let settled = self.settle_fill(packing, threads, progress)?;
        self.rig_from_settled(settled)
    }

    /// The first part of [`GripperSpec::rig`]: the fill consolidated and settled in its bag,
    /// the object parked far below. It depends on the scene up to the settling only (see
    /// [`crate::scene::settled_file::key`]), so it can be kept and reused. A failure while
    /// settling is kept in [`SettledFill::failure`].
    pub fn settle_fill(
        &self,
        packing: &Packing,
        threads: usize,
        progress: &mut dyn FnMut(f64, Phase),
    ) -> Result<SettledFill, GripperError> {
        self.validate()?;
        let (table, [grain, _, _]) = self.jammed_table()?;
        let mut particles = Particles::default();
        for x in &packing.positions {
            particles.push(*x, self.particle_radius, grain.density, GRAIN);
        }
        let mut bag = Membrane::new(&self.membrane_spec(), MEMBRANE, "gripper.membrane")?;
        // Pre-stretch so the triangles clear every sphere of the fill.
        let reach = packing
            .positions
            .iter()
            .map(|x| x.norm() + self.particle_radius)
            .fold(0.0, f64::max);
        let inside = self.bag_radius * flatness(self.membrane.level) * (1.0 - 1e-4);
        let stretch = (reach / inside).max(1.0);
        bag.stretch(&Vec3::zeros(), stretch)?;
        bag.set_sealed_object_contacts(self.suction);
        let cos_mount = self.mount_angle.to_radians().cos();
        let pinned: Vec<usize> = (0..bag.positions().len())
            .filter(|&v| {
                bag.positions()[v].z >= self.bag_radius * stretch * cos_mount * (1.0 - 1e-9)
            })
            .collect();
        bag.pin(&pinned)?;
        // The object waits far below during the settling; it is placed after.
        let parked = Vec3::new(0.0, 0.0, -3.0 * self.bag_radius - self.object_radius);
        let object = KinematicSphere {
            center: parked,
            velocity: Vec3::zeros(),
            radius: self.object_radius,
            material: OBJECT,
            touches_spheres: self.object_touches_grains,
        };
        let settings = DemSettings {
            time_step: self.time_step,
            skin: self.neighbor_skin,
            max_overlap_ratio: self.max_overlap_ratio,
            threads,
            ..DemSettings::default()
        };
        // Consolidation: frictionless spheres and membrane under gravity and the pre-stretched
        // membrane's tension, so the fill packs densely against the membrane; then the real
        // contact table and a second settling with friction.
        let frictionless = |m: crate::dem::Material| crate::dem::Material { friction: 0.0, ..m };
        let loose = ContactTable::new(
            vec![
                frictionless(grain),
                frictionless(self.membrane_material()?),
                self.object.validate("gripper.object")?,
            ],
            &[],
            ContactVariant::default(),
        );
        let mut world = DemWorld::with_boundaries(
            particles,
            vec![],
            vec![bag],
            vec![object],
            loose,
            settings.clone(),
        )?;
        self.apply_step_fraction(&mut world)?;
        let mut failure = self
            .settle(&mut world, self.settle.consolidation_pressure, progress)
            .err();
        let consolidation_steps = world.step_count();
        let mut particles = Particles::default();
        for x in &world.particles().position {
            particles.push(*x, self.particle_radius, grain.density, GRAIN);
        }
        let mut bag = world.membranes()[0].clone();
        bag.velocity.fill(Vec3::zeros());
        let mut world =
            DemWorld::with_boundaries(particles, vec![], vec![bag], vec![object], table, settings)?;
        self.apply_step_fraction(&mut world)?;
        if failure.is_none() {
            failure = self.settle(&mut world, 0.0, progress).err();
        }
        Ok(SettledFill {
            world,
            consolidation_steps,
            failure,
        })
    }

    /// The scene's contact table (the grains with their friction), and its three materials:
    /// grain, membrane, object.
    fn jammed_table(&self) -> Result<(ContactTable, [crate::dem::Material; 3]), GripperError> {
        let materials = [
            self.grain.validate("gripper.grain")?,
            self.membrane_material()?,
            self.object.validate("gripper.object")?,
        ];
        let table = ContactTable::new(
            materials.to_vec(),
            &self.pair_overrides(),
            ContactVariant::default(),
        );
        Ok((table, materials))
    }

    /// The second part of [`GripperSpec::rig`]: from the settled fill (of this spec, or of one
    /// with the same [`crate::scene::settled_file::key`]), the membrane's rest state
    /// (`membrane_slack`), the mass scaling of the process, and the object placed
    /// `approach_gap` below the bag.
    pub fn rig_from_settled(&self, settled: SettledFill) -> Result<GripperRig, GripperError> {
        let SettledFill {
            mut world,
            consolidation_steps,
            failure,
        } = settled;
        let (jammed, [grain, membrane_material, object_material]) = self.jammed_table()?;
        let fluidized = self.fluidized_friction.map(|mu| {
            ContactTable::new(
                vec![
                    crate::dem::Material {
                        friction: mu,
                        ..grain
                    },
                    membrane_material,
                    object_material,
                ],
                &[],
                ContactVariant::default(),
            )
        });
        let settled_membrane_strain = world.membranes()[0].mean_strain();
        if let Some(slack) = self.membrane_slack {
            world.relax_membrane_springs(0, slack)?;
        }
        if self.weightless_process {
            world.set_gravity(Vec3::zeros())?;
        }
        if let Some(rho) = self.process_grain_density {
            world.scale_sphere_density(rho / grain.density)?;
        }
        // The process is quasi-static: mass scaling from here on, with the step it allows.
        if self.process_mass_scale != 1.0 {
            world.scale_inertia(self.process_mass_scale)?;
        }
        if self.process_mass_scale != 1.0 || self.process_grain_density.is_some() {
            match self.time_step {
                Some(dt) => world.set_time_step(dt, false)?,
                None => self.apply_step_fraction(&mut world)?,
            }
        }
        let dt = world.time_step();

        // Place the object below the settled bag and start the process.
        let lowest = world.membranes()[0]
            .positions()
            .iter()
            .map(|x| x.z)
            .fold(f64::INFINITY, f64::min);
        let start = Vec3::new(
            0.0,
            0.0,
            lowest - self.process.approach_gap - self.object_radius,
        );
        world.set_object_center(0, start)?;
        let steps_per_period = ((self.control_period / dt).round() as u64).max(1);
        let mut rig = GripperRig {
            world,
            steps_per_period,
            lowest,
            object_radius: self.object_radius,
            settled_membrane_strain,
            consolidation_steps,
            jammed,
            fluidized,
            is_fluidized: false,
            failure,
        };
        // The process starts without vacuum.
        rig.set_fluidized(true)?;
        Ok(rig)
    }

    /// Runs the DEM grip cycle from `packing` (made by [`GripperSpec::pack`] of this spec):
    /// settling ([`GripperSpec::rig`]), then the process. `progress(time_s, phase)` is called
    /// every control period.
    pub fn run(
        &self,
        packing: &Packing,
        threads: usize,
        progress: &mut dyn FnMut(f64, Phase),
    ) -> Result<GripResult, GripperError> {
        let rig = self.rig(packing, threads, progress)?;
        Ok(self.run_process(rig, progress))
    }

    /// Runs the grip process on a rig made by [`GripperSpec::rig`] of this spec (a failure of
    /// the settling or of a step ends the process early and is kept in the result).
    pub fn run_process(
        &self,
        mut rig: GripperRig,
        progress: &mut dyn FnMut(f64, Phase),
    ) -> GripResult {
        let period = rig.period();
        let mut failure = rig.failure.take();
        let mut cycle = GripCycle::new(self.process, rig.world.time());
        let mut signal = Vec::new();
        let mut force_z = 0.0;
        let mut in_contact = false;
        let mut dp = -self.process.fluidize_overpressure;
        let mut profiles = Vec::new();
        while failure.is_none() && cycle.phase() != Phase::Done {
            let m = Measurement {
                time: rig.world.time(),
                stage_position: rig.stage_position(),
                force_z,
                in_contact,
            };
            let c = cycle.update(&m, period);
            signal.push(GripSample {
                time: m.time,
                force_z,
                stage_position: m.stage_position,
                pressure_difference: dp,
                phase: cycle.phase(),
                bag_volume: rig.world.membranes()[0].volume(),
                wrap_angle_deg: rig.wrap_angle_deg(),
            });
            if cycle.phase() == Phase::Done {
                break;
            }
            dp = c.pressure_difference;
            match rig.advance(m.stage_position + c.stage_velocity * period, dp) {
                Ok(load) => {
                    force_z = load.force_z;
                    in_contact = load.in_contact;
                    if cycle.phase() >= Phase::Evacuation {
                        profiles.push(ContactProfile {
                            phase: Some(cycle.phase()),
                            ..load.profile
                        });
                    }
                }
                Err(e) => failure = Some(e),
            }
            progress(rig.world.time(), cycle.phase());
        }
        let world = &rig.world;
        let dt = world.time_step();
        let d = world.diagnostics();
        let mut result = GripResult::from_cycle(
            Fidelity::Full,
            &cycle,
            self.analytic().holding_force(self.process.vacuum_pressure),
            signal,
            world.time(),
        );
        result.continuum_cap_holding_force = result.wrap_at(Phase::Pull).map_or(f64::NAN, |w| {
            self.analytic()
                .cap_holding_force(self.process.vacuum_pressure, w.to_radians())
        });
        GripResult {
            steps: world.step_count() + rig.consolidation_steps,
            time_step: dt,
            particles: world.particles().len(),
            peak_overlap_ratio: d.peak_overlap_ratio,
            invalid_overlap: d.invalid_overlap.is_some(),
            self_intersection: d.self_intersection.is_some(),
            settled_membrane_strain: Some(rig.settled_membrane_strain),
            consolidation_steps: rig.consolidation_steps,
            failure,
            profiles,
            ..result
        }
    }

    /// Sets `time_step_fraction` (null: [`DEFAULT_STEP_FRACTION`]) of the world's critical step,
    /// unless the spec fixes `time_step`. After [`DemWorld::scale_inertia`] this is what
    /// lengthens the step; a world keeps the step it was built with until told otherwise.
    fn apply_step_fraction(&self, world: &mut DemWorld) -> Result<(), ConfigError> {
        match self.time_step {
            Some(_) => Ok(()),
            None => {
                let fraction = self.time_step_fraction.unwrap_or(DEFAULT_STEP_FRACTION);
                world.set_time_step(fraction * world.limits().critical(), false)
            }
        }
    }

    /// Settles the fill under gravity at ambient pressure (see the module documentation).
    fn settle(
        &self,
        world: &mut DemWorld,
        pressure_difference: f64,
        progress: &mut dyn FnMut(f64, Phase),
    ) -> Result<(), String> {
        world
            .set_pressure_difference(0, pressure_difference)
            .map_err(|e| e.to_string())?;
        let dt = world.time_step();
        let chunk = ((self.settle.window / dt / 20.0).ceil() as u64).max(1);
        let m = world.particles().mass.iter().sum::<f64>();
        let mut quiet_since = None;
        while world.time() < self.settle.max_time {
            world.run(chunk).map_err(|e| e.to_string())?;
            // Drag on spheres and vertices while settling only (a numerical device, as in the
            // packing: the bag's slow breathing mode would otherwise ring for seconds).
            let keep = (-SETTLE_DRAG * chunk as f64 * dt).exp();
            for i in 0..world.particles().len() {
                let p = world.particles();
                let (v, w) = (p.velocity[i] * keep, p.angular_velocity[i] * keep);
                world.set_velocity(i, v, w).map_err(|e| e.to_string())?;
            }
            for v in 0..world.membranes()[0].positions().len() {
                let u = world.membranes()[0].velocities()[v] * keep;
                world
                    .set_vertex_velocity(0, v, u)
                    .map_err(|e| e.to_string())?;
            }
            progress(world.time(), Phase::Fluidize);
            let rms = (2.0 * world.particles().translational_energy() / m).sqrt();
            let t = world.time();
            match (rms < self.settle.rest_speed, quiet_since) {
                (true, None) => quiet_since = Some(t),
                (false, _) => quiet_since = None,
                _ => {}
            }
            if t >= self.settle.min_time && quiet_since.is_some_and(|s| t - s >= self.settle.window)
            {
                break;
            }
        }
        Ok(())
    }
}

/// How far a membrane wraps a sphere of `radius` (m) at `center`: the largest polar angle, from
/// the sphere's top (+z), of a vertex within 5 % of the radius of its surface, degrees (90 is
/// the equator, 180 the bottom); 0 when no vertex is that close. A membrane that only touches
/// a cap of half-angle `a` gives about `a`.
pub fn wrap_angle_deg(vertices: &[Vec3], center: Vec3, radius: f64) -> f64 {
    let reach = WRAP_REACH * radius;
    vertices
        .iter()
        .map(|x| x - center)
        .filter(|d| d.norm() < reach)
        .map(|d| (d.z / d.norm()).clamp(-1.0, 1.0).acos().to_degrees())
        .fold(0.0, f64::max)
}

/// Vertices closer than this times the object radius to its centre count as wrapping it.
const WRAP_REACH: f64 = 1.05;

/// The fill consolidated and settled in its bag ([`GripperSpec::settle_fill`]): what
/// [`GripperSpec::rig_from_settled`] makes a rig of, and what
/// [`crate::scene::settled_file`] keeps on disk.
pub struct SettledFill {
    /// The settled world (its clock and step count start at the second settling).
    pub world: DemWorld,
    /// Steps of the consolidation, which ran in a world of its own before `world`.
    pub consolidation_steps: u64,
    /// A failure of the settling (the fill must not be gripped then).
    pub failure: Option<String>,
}

/// The DEM gripper ready to grip ([`GripperSpec::rig`]), driven from outside one control period
/// at a time: by [`GripperSpec::run`]'s grip process, or by the `gripper_sim` node following the
/// stage and the pump.
pub struct GripperRig {
    pub world: DemWorld,
    steps_per_period: u64,
    /// z of the settled bag's lowest point, m.
    lowest: f64,
    object_radius: f64,
    /// Mean spring strain of the settled membrane before `membrane_slack` is applied.
    pub settled_membrane_strain: f64,
    /// Steps of the consolidation, which runs in a world of its own before `world` (whose
    /// clock and step count start at the second settling).
    pub consolidation_steps: u64,
    /// The contact table with the grains' friction, and the one while fluidized (if the
    /// scene sets `fluidized_friction`).
    jammed: ContactTable,
    fluidized: Option<ContactTable>,
    is_fluidized: bool,
    /// A failure of the settling (the rig must not be stepped then).
    pub failure: Option<String>,
}

/// A failure if the bag of `world` has turned inside out: its signed enclosed volume (m^3) is
/// no longer positive (checked at the end of every control period of [`GripperRig::advance`]
/// and [`GripperRig::advance_over`], so the process and the `gripper_sim` node both stop). A bag around its fill cannot get there; a mass-spring membrane can,
/// because nothing stops it from folding through itself (it has no membrane-membrane contact).
/// The coarse glass fill of seed 3 gets there at 67 kPa; without this check the run went on
/// for four more control periods, until a vertex velocity was no longer finite, and read a
/// "lift" of 43 kN on the way.
fn inverted_bag(world: &DemWorld, pressure_difference: f64) -> Option<String> {
    let volume = world.membranes()[0].volume();
    (!(volume > 0.0)).then(|| {
        format!(
            "the bag turned inside out at t = {:.6} s, step {} (pressure difference {:.0} Pa): its \
             enclosed volume is {volume:.3e} m^3; the membrane has folded through itself",
            world.time(),
            world.step_count(),
            pressure_difference
        )
    })
}

/// The load cell over one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigLoad {
    /// Mean force of the stage on the object along +z over the period, N.
    pub force_z: f64,
    /// The object touched the membrane during the period.
    pub in_contact: bool,
    /// Where the contacts were over the period (mean by band of polar angle).
    pub profile: ContactProfile,
}

impl GripperRig {
    /// The control period, s (a whole number of DEM steps).
    pub fn period(&self) -> f64 {
        self.steps_per_period as f64 * self.world.time_step()
    }

    /// The control period nearest `requested` (s) that is a whole number of DEM steps (at
    /// least one), s: what [`GripperRig::advance_over`] runs.
    pub fn period_near(&self, requested: f64) -> f64 {
        self.steps_near(requested) as f64 * self.world.time_step()
    }

    fn steps_near(&self, requested: f64) -> u64 {
        let n = (requested / self.world.time_step()).round();
        if n.is_finite() && n >= 1.0 {
            n as u64
        } else {
            1
        }
    }

    /// The stage position: the object's top above the settled bag's lowest point, m.
    pub fn stage_position(&self) -> f64 {
        self.world.objects()[0].center.z + self.object_radius - self.lowest
    }

    /// z of the settled bag's lowest point (the origin of the stage position), m.
    pub fn lowest_point(&self) -> f64 {
        self.lowest
    }

    /// The object centre for stage position `stage_position`, m.
    pub fn object_center_z(&self, stage_position: f64) -> f64 {
        self.lowest + stage_position - self.object_radius
    }

    /// How far the membrane wraps the object now ([`crate::grip::GripSample::wrap_angle_deg`],
    /// [`wrap_angle_deg`]); 0 without an object.
    pub fn wrap_angle_deg(&self) -> f64 {
        match self.world.objects().first() {
            Some(o) => wrap_angle_deg(self.world.membranes()[0].positions(), o.center, o.radius),
            None => 0.0,
        }
    }

    /// One control period: the object moves at constant speed to `stage_target` (m) under the
    /// pressure difference `dp` (Pa); returns the mean load. A failure of the DEM step, or a bag
    /// turned inside out by the end of the period, is returned as its message (and every later
    /// call fails the same way).
    pub fn advance(&mut self, stage_target: f64, dp: f64) -> Result<RigLoad, String> {
        self.advance_steps(stage_target, dp, self.steps_per_period, false)
    }

    /// [`GripperRig::advance`] over a period of the caller's ([`GripperRig::period_near`]
    /// `period`) instead of the scene's `control_period`: a node exchanging state with its
    /// controllers at its own rate. The pressure difference goes linearly from the last
    /// period's value to `dp` over the period (a linear hold, one period late; the scene's own
    /// 0.2 ms period steps it), so a longer period does not hit the membrane with pressure
    /// steps: at the `coarse` level's 2 ms and a 20 ms pump lag the steps were up to 8.6 kPa,
    /// and 2 first cycles in 15 through the nodes ended in a detected membrane
    /// self-intersection (0 in 14 with the hold).
    pub fn advance_over(
        &mut self,
        stage_target: f64,
        dp: f64,
        period: f64,
    ) -> Result<RigLoad, String> {
        self.advance_steps(stage_target, dp, self.steps_near(period), true)
    }

    /// True while the grains have the scene's `fluidized_friction` (no vacuum applied).
    pub fn is_fluidized(&self) -> bool {
        self.is_fluidized
    }

    /// Switches the grains' friction to the fluidized value (`true`, if the scene sets one) or
    /// back to their own.
    fn set_fluidized(&mut self, on: bool) -> Result<(), ConfigError> {
        let on = on && self.fluidized.is_some();
        if on != self.is_fluidized {
            let table = match (&self.fluidized, on) {
                (Some(fluidized), true) => fluidized.clone(),
                _ => self.jammed.clone(),
            };
            self.world.set_contact_table(table)?;
            self.is_fluidized = on;
        }
        Ok(())
    }

    fn advance_steps(
        &mut self,
        stage_target: f64,
        dp: f64,
        steps: u64,
        ramp: bool,
    ) -> Result<RigLoad, String> {
        if !stage_target.is_finite() || !dp.is_finite() {
            return Err(format!(
                "non-finite input: stage target {stage_target} m, pressure difference {dp} Pa"
            ));
        }
        // Fluidized while no vacuum is applied; the grains jam with their own friction.
        self.set_fluidized(dp <= 0.0).map_err(|e| e.to_string())?;
        let period = steps as f64 * self.world.time_step();
        let v = (stage_target - self.stage_position()) / period;
        let from = if ramp {
            self.world.membranes()[0].pressure_difference()
        } else {
            dp
        };
        self.world
            .set_object_velocity(0, Vec3::new(0.0, 0.0, v))
            .map_err(|e| e.to_string())?;
        let mut sum = 0.0;
        let mut in_contact = false;
        let mut profile = ContactProfile::empty(0.0, self.object_radius);
        for k in 1..=steps {
            let dp_k = if k == steps {
                dp
            } else {
                from + (dp - from) * (k as f64 / steps as f64)
            };
            self.world
                .set_pressure_difference(0, dp_k)
                .map_err(|e| e.to_string())?;
            self.world.step().map_err(|e| e.to_string())?;
            let load = self.world.object_loads()[0];
            sum -= load.force.z;
            in_contact |= load.contacts > 0;
            profile.add(&load, 1.0 / steps as f64);
        }
        profile.time = self.world.time();
        if let Some(failure) = inverted_bag(&self.world, dp) {
            return Err(failure);
        }
        Ok(RigLoad {
            force_z: sum / steps as f64,
            in_contact,
            profile,
        })
    }
}
