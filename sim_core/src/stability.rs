//! Where the explicit DEM fails (issue 5's stability map): one small scene run at a given time
//! step and particle stiffness, classified twice, by the truth and by the simulator's own
//! detector, so that the two can be compared run by run.
//!
//! The scene ([`DropScene`]) is a lattice of spheres with a seeded jitter, dropped under gravity
//! into a box of five plane walls (Table 1's particles of the paper), for a fixed sim time in
//! which the spheres fall, collide, pile up and come nearly to rest.
//!
//! **Truth**, measured from the state alone, independent of the world's diagnostics:
//! - [`Outcome::Diverged`]: a position or velocity became non-finite, or the mechanical energy
//!   (kinetic + Hertz elastic + gravitational, [`DemWorld::total_energy`]) rose above its initial
//!   value by more than `energy_tolerance` times the drop energy `M g h`. The contacts only
//!   dissipate (restitution < 1) and the walls are fixed, so an exact solution never gains
//!   energy; a gain is the integrator's (the tangential springs' energy is not counted, which
//!   the tolerance covers).
//! - [`Outcome::InvalidOverlap`]: otherwise, if the largest overlap / radius over every sphere
//!   pair and wall (by brute force, every step) exceeded `max_overlap_ratio`, the validity
//!   limit of the Hertz law.
//! - [`Outcome::Stable`]: neither.
//!
//! **Detected**: what [`DemWorld`] itself reports during the same run: a
//! [`SimError::NonFinite`] is `Diverged`; otherwise an invalid-overlap event in
//! [`crate::dem::Diagnostics::invalid_overlap`] is `InvalidOverlap`; otherwise `Stable`. Above the
//! critical step the world refuses to start unless forced; the map forces it, so that the
//! runtime detector is what is measured.

use std::time::Instant;

use rand_core::{Rng, SeedableRng};

use crate::dem::{
    ContactTable, ContactVariant, DemSettings, DemWorld, MaterialSpec, OverlapPolicy, Particles,
    PlaneWall, Vec3,
};
use crate::error::{check_finite, check_positive, check_range};
use crate::{ConfigError, SimError};

/// Steps between two checks of the world's divergence detector in the map (its production
/// setting, [`DemSettings::energy_check_every`]'s default).
pub const DETECTOR_ENERGY_EVERY: u64 = 100;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Finite, no energy gain beyond the tolerance, overlaps inside the valid range.
    Stable,
    /// Non-finite state or energy gained (truth); non-finite state (detector).
    Diverged,
    /// An overlap beyond the contact law's valid range, otherwise stable.
    InvalidOverlap,
}

impl Outcome {
    /// The name used in `results/stability-map/data.csv`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::Stable => "stable",
            Outcome::Diverged => "diverged",
            Outcome::InvalidOverlap => "invalid_overlap",
        }
    }

    /// True unless the run is [`Outcome::Stable`].
    pub fn is_failure(&self) -> bool {
        *self != Outcome::Stable
    }
}

/// The scene of the stability map (plain data). [`Default`] is the map's scene.
#[derive(Debug, Clone, PartialEq)]
pub struct DropScene {
    /// Spheres per side of the initial lattice (`per_side^3` spheres). Valid: 1..=12.
    pub per_side: usize,
    /// Sphere radius, m (Table 1: 2 mm).
    pub radius: f64,
    /// Lattice spacing / diameter. Valid: [1, 3].
    pub spacing: f64,
    /// Random offset of each sphere, fraction of the gap between lattice neighbours. Valid: [0, 0.5].
    pub jitter: f64,
    /// Height of the lowest layer's gap above the floor, diameters. Valid: [0, 10].
    pub drop_height: f64,
    /// Density, kg/m^3.
    pub density: f64,
    /// Poisson's ratio (Table 1: 0.245).
    pub poisson_ratio: f64,
    /// Restitution (Table 1: 0.5).
    pub restitution: f64,
    /// Friction (Table 1: 0.16).
    pub friction: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// Seed of the jitter.
    pub seed: u64,
    /// Validity limit of the Hertz law, overlap / radius (the world's default, 0.1).
    pub max_overlap_ratio: f64,
    /// Allowed energy gain, fraction of the drop energy `M g h`. Valid: (0, 1].
    pub energy_tolerance: f64,
    /// Steps between two energy evaluations of the truth (the overlap is checked every step).
    /// The world's own detector checks every [`DETECTOR_ENERGY_EVERY`] steps. Valid: >= 1.
    pub energy_every: u64,
}

impl Default for DropScene {
    fn default() -> Self {
        DropScene {
            per_side: 4,
            radius: 0.002,
            spacing: 1.1,
            jitter: 0.3,
            drop_height: 1.0,
            density: 2500.0,
            poisson_ratio: 0.245,
            restitution: 0.5,
            friction: 0.16,
            duration: 0.1,
            seed: 1,
            max_overlap_ratio: 0.1,
            energy_tolerance: 0.05,
            energy_every: 1,
        }
    }
}

/// One run of the map.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityRun {
    /// Time step / critical step.
    pub dt_fraction: f64,
    /// Particle (and wall) Young's modulus, Pa.
    pub youngs_modulus: f64,
    /// The world's critical step, s.
    pub critical_step: f64,
    /// Steps run (fewer than planned when the world stopped on a non-finite state).
    pub steps: u64,
    /// Classification from the state (module docs).
    pub truth: Outcome,
    /// Classification by the world's own detector (module docs).
    pub detected: Outcome,
    /// Largest overlap / radius seen by the brute-force check.
    pub peak_overlap_ratio: f64,
    /// Largest energy gain over the initial energy, in units of the drop energy.
    pub energy_gain: f64,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
}

impl DropScene {
    fn validate(&self) -> Result<(), ConfigError> {
        check_range(
            "per_side",
            self.per_side as f64,
            1.0,
            false,
            12.0,
            false,
            "1..=12",
        )?;
        check_positive("radius", self.radius)?;
        check_range("spacing", self.spacing, 1.0, false, 3.0, false, "[1, 3]")?;
        check_range("jitter", self.jitter, 0.0, false, 0.5, false, "[0, 0.5]")?;
        check_range(
            "drop_height",
            self.drop_height,
            0.0,
            false,
            10.0,
            false,
            "[0, 10]",
        )?;
        check_positive("duration", self.duration)?;
        check_positive("max_overlap_ratio", self.max_overlap_ratio)?;
        check_range(
            "energy_tolerance",
            self.energy_tolerance,
            0.0,
            true,
            1.0,
            false,
            "(0, 1]",
        )?;
        crate::error::check_at_least_one("energy_every", self.energy_every)?;
        Ok(())
    }

    /// The world of this scene with particle modulus `youngs_modulus` (Pa) at `dt_fraction` of
    /// its critical step (forced above 1), the overlap policy set to flag.
    pub fn build(&self, youngs_modulus: f64, dt_fraction: f64) -> Result<DemWorld, ConfigError> {
        self.validate()?;
        check_finite("youngs_modulus", youngs_modulus)?;
        check_positive("dt_fraction", dt_fraction)?;
        let material = MaterialSpec {
            youngs_modulus,
            poisson_ratio: self.poisson_ratio,
            restitution: self.restitution,
            friction: self.friction,
            density: self.density,
        }
        .validate("material")?;
        let table = ContactTable::new(vec![material], &[], ContactVariant::Consistent);
        let d = 2.0 * self.radius;
        let pitch = self.spacing * d;
        let gap = pitch - d;
        let side = self.per_side as f64 * pitch;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(self.seed);
        let mut uniform = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let mut particles = Particles::default();
        let z0 = self.radius + self.drop_height * d;
        for i in 0..self.per_side {
            for j in 0..self.per_side {
                for k in 0..self.per_side {
                    let mut jit = || (uniform() - 0.5) * self.jitter * gap;
                    let x = Vec3::new(
                        (i as f64 + 0.5) * pitch + jit(),
                        (j as f64 + 0.5) * pitch + jit(),
                        z0 + k as f64 * pitch + jit().abs(),
                    );
                    particles.push(x, self.radius, self.density, 0);
                }
            }
        }
        let wall = |point: [f64; 3], normal: [f64; 3]| PlaneWall {
            point: Vec3::from(point),
            normal: Vec3::from(normal),
            material: 0,
        };
        let walls = vec![
            wall([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            wall([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            wall([side, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            wall([0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            wall([0.0, side, 0.0], [0.0, -1.0, 0.0]),
        ];
        let defaults = DemSettings::default();
        let drop = drop_energy(&particles, defaults.gravity.norm(), self.radius);
        let settings = DemSettings {
            max_overlap_ratio: self.max_overlap_ratio,
            overlap_policy: OverlapPolicy::Flag,
            skin: 0.2 * self.radius,
            energy_growth_limit: Some(self.energy_tolerance * drop),
            energy_check_every: DETECTOR_ENERGY_EVERY,
            ..defaults
        };
        let mut world = DemWorld::new(particles, walls, table, settings)?;
        let critical = world.limits().critical();
        world.set_time_step(dt_fraction * critical, true)?;
        Ok(world)
    }

    /// Runs the scene at `youngs_modulus` and `dt_fraction` and classifies it both ways.
    pub fn run(&self, youngs_modulus: f64, dt_fraction: f64) -> Result<StabilityRun, ConfigError> {
        let start = Instant::now();
        let mut world = self.build(youngs_modulus, dt_fraction)?;
        let critical_step = world.limits().critical();
        let planned = (self.duration / world.time_step()).ceil() as u64;
        let drop_energy = drop_energy(
            world.particles(),
            world.settings().gravity.norm(),
            self.radius,
        );
        let e0 = world.total_energy();
        let mut peak_overlap_ratio: f64 = 0.0;
        let mut energy_gain: f64 = 0.0;
        let mut non_finite = false;
        let mut detector_diverged = false;
        let mut steps = 0;
        while steps < planned {
            match world.step() {
                Ok(()) => {}
                Err(SimError::NonFinite { .. }) => {
                    detector_diverged = true;
                    non_finite = true;
                    break;
                }
                Err(SimError::EnergyGrowth { .. }) => {
                    // The world stopped; the truth goes on measuring on the state it left.
                    detector_diverged = true;
                    let e = world.total_energy();
                    energy_gain = energy_gain.max((e - e0) / drop_energy);
                    non_finite |= !e.is_finite();
                    break;
                }
                Err(_) => {
                    // Any other stop (none with the flag policy) counts as a detected failure.
                    detector_diverged = true;
                    break;
                }
            }
            steps += 1;
            let p = world.particles();
            if p.position
                .iter()
                .chain(&p.velocity)
                .any(|v| !v.iter().all(|c| c.is_finite()))
            {
                non_finite = true;
                break;
            }
            peak_overlap_ratio = peak_overlap_ratio.max(brute_force_overlap(p, world.walls()));
            if steps % self.energy_every == 0 || steps == planned {
                let e = world.total_energy();
                if !e.is_finite() {
                    non_finite = true;
                    break;
                }
                energy_gain = energy_gain.max((e - e0) / drop_energy);
            }
        }
        let truth = if non_finite || energy_gain > self.energy_tolerance {
            Outcome::Diverged
        } else if peak_overlap_ratio > self.max_overlap_ratio {
            Outcome::InvalidOverlap
        } else {
            Outcome::Stable
        };
        let detected = if detector_diverged {
            Outcome::Diverged
        } else if world.diagnostics().invalid_overlap.is_some() {
            Outcome::InvalidOverlap
        } else {
            Outcome::Stable
        };
        Ok(StabilityRun {
            dt_fraction,
            youngs_modulus,
            critical_step,
            steps,
            truth,
            detected,
            peak_overlap_ratio,
            energy_gain,
            wall_time_s: start.elapsed().as_secs_f64(),
        })
    }
}

/// The energy the spheres lose falling to the floor, `M g (z_mean - r)`, J (at least `M g r`):
/// the scale of the energy tolerances.
fn drop_energy(p: &Particles, g: f64, radius: f64) -> f64 {
    let total_mass: f64 = p.mass.iter().sum();
    total_mass * g * (p.mean_height() - radius).max(radius)
}

/// Largest overlap / smaller radius over all sphere pairs and sphere-wall contacts, by brute
/// force (O(N^2); the map's scenes are small), independent of the neighbour list.
fn brute_force_overlap(p: &Particles, walls: &[PlaneWall]) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let overlap = p.radius[i] + p.radius[j] - (p.position[j] - p.position[i]).norm();
            if overlap > 0.0 {
                worst = worst.max(overlap / p.radius[i].min(p.radius[j]));
            }
        }
        for w in walls {
            let overlap = p.radius[i] - w.distance(&p.position[i]);
            if overlap > 0.0 {
                worst = worst.max(overlap / p.radius[i]);
            }
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_scene_values_name_the_field() {
        let s = DropScene {
            per_side: 0,
            ..DropScene::default()
        };
        let e = s.run(1e8, 0.1).unwrap_err().to_string();
        assert!(e.contains("per_side"), "{e}");
        let e = DropScene::default()
            .run(f64::NAN, 0.1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("youngs_modulus"), "{e}");
        let e = DropScene::default().run(1e8, -1.0).unwrap_err().to_string();
        assert!(e.contains("dt_fraction"), "{e}");
        // The world's divergence detector validates its own settings.
        let w = DropScene::default().build(1e8, 0.1).unwrap();
        let (p, walls, table) = (
            w.particles().clone(),
            w.walls().to_vec(),
            w.contact_table().clone(),
        );
        let settings = DemSettings {
            energy_growth_limit: Some(-1.0),
            ..DemSettings::default()
        };
        let e = DemWorld::new(p, walls, table, settings)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("energy_growth_limit") && e.contains("(0, inf)"),
            "{e}"
        );
    }
}
