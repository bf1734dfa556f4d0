//! Critical time steps: the Rayleigh wave time and the Hertz contact time.
//!
//! The default step is [`DEFAULT_STEP_FRACTION`] of the smaller of the two, so it is derived
//! from the materials and sizes of a scene, never guessed.

use super::material::{ContactTable, MaterialId};
use serde::{Deserialize, Serialize};

/// Default time step as a fraction of the critical step (the usual 10-20 % Rayleigh rule, at its
/// cautious end; at this fraction a Hertz impact at the characteristic speed spans >= 20 steps).
pub const DEFAULT_STEP_FRACTION: f64 = 0.1;

/// Contact-time constant: `t_c = HERTZ_CONTACT_TIME_FACTOR * delta_max / v`,
/// `2 * (2/5) B(2/5, 1/2) = 2 * (2/5) Gamma(2/5) Gamma(1/2) / Gamma(9/10)`.
pub const HERTZ_CONTACT_TIME_FACTOR: f64 = 2.943_275_184_324_705;

/// Rayleigh time step `dt_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766)`, s
/// (Li, Xu, Thornton 2005), for a sphere of radius `r` (m), density `rho` (kg/m^3),
/// shear modulus `G` (Pa) and Poisson's ratio `nu`.
pub fn rayleigh_time_step(
    radius: f64,
    density: f64,
    shear_modulus: f64,
    poisson_ratio: f64,
) -> f64 {
    std::f64::consts::PI * radius * (density / shear_modulus).sqrt()
        / (0.1631 * poisson_ratio + 0.8766)
}

/// Maximum overlap of an elastic Hertz impact at normal speed `v` (m/s):
/// `delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5)`, m.
pub fn hertz_max_overlap(
    reduced_mass: f64,
    reduced_radius: f64,
    effective_youngs: f64,
    v: f64,
) -> f64 {
    (15.0 * reduced_mass * v * v / (16.0 * effective_youngs * reduced_radius.sqrt())).powf(0.4)
}

/// Duration of an elastic Hertz impact at normal speed `v` (m/s):
/// `t_c = 2.9433 delta_max / v`, s.
pub fn hertz_contact_time(
    reduced_mass: f64,
    reduced_radius: f64,
    effective_youngs: f64,
    v: f64,
) -> f64 {
    HERTZ_CONTACT_TIME_FACTOR * hertz_max_overlap(reduced_mass, reduced_radius, effective_youngs, v)
        / v
}

/// The two limits of a scene and the critical step, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimeStepLimits {
    /// Smallest Rayleigh time over the spheres present, s.
    pub rayleigh: f64,
    /// Shortest Hertz contact time over the sphere-sphere and sphere-wall pairs present at the
    /// characteristic impact speed, s (with membranes: also sphere-triangle contacts).
    pub hertz_contact: f64,
    /// Stability limit of the membranes' spring networks, s (infinite without membranes).
    pub membrane: f64,
}

impl TimeStepLimits {
    /// The critical step: the smallest of the limits, s.
    pub fn critical(&self) -> f64 {
        self.rayleigh.min(self.hertz_contact).min(self.membrane)
    }

    /// The default step, [`DEFAULT_STEP_FRACTION`] of the critical one, s.
    pub fn default_step(&self) -> f64 {
        DEFAULT_STEP_FRACTION * self.critical()
    }
}

/// One class of spheres for the limits: material, radius (m), mass (kg).
#[derive(Debug, Clone, Copy)]
pub struct SphereClass {
    pub material: MaterialId,
    pub radius: f64,
    pub mass: f64,
}

/// Limits over the sphere classes present (each class: the smallest sphere of a material),
/// the wall materials present, and a characteristic impact speed `v` (m/s).
pub fn time_step_limits(
    table: &ContactTable,
    classes: &[SphereClass],
    wall_materials: &[MaterialId],
    v: f64,
) -> TimeStepLimits {
    let mut rayleigh = f64::INFINITY;
    let mut hertz = f64::INFINITY;
    for (k, a) in classes.iter().enumerate() {
        let mat = table.material(a.material);
        // The density of the sphere as built (its mass over its volume), so a mass-scaled
        // world's limit grows with the scale.
        let density = a.mass / (4.0 / 3.0 * std::f64::consts::PI * a.radius.powi(3));
        rayleigh = rayleigh.min(rayleigh_time_step(
            a.radius,
            density,
            mat.shear_modulus(),
            mat.poisson_ratio,
        ));
        for b in &classes[k..] {
            let c = table.get(a.material, b.material);
            let r_star = a.radius * b.radius / (a.radius + b.radius);
            let m_star = a.mass * b.mass / (a.mass + b.mass);
            hertz = hertz.min(hertz_contact_time(m_star, r_star, c.effective_youngs, v));
        }
        for &w in wall_materials {
            let c = table.get(a.material, w);
            hertz = hertz.min(hertz_contact_time(a.mass, a.radius, c.effective_youngs, v));
        }
    }
    TimeStepLimits {
        rayleigh,
        hertz_contact: hertz,
        membrane: f64::INFINITY,
    }
}
