//! Rigid spheres whose motion is prescribed (the gripped object moved by the stage, the fixed
//! inner sphere of the hollow-sphere scene). They take part in contacts like any sphere, but the
//! contact forces on them are measured (a load cell), not integrated.

use super::material::MaterialId;
use super::Vec3;

/// A rigid sphere moved kinematically: `center += velocity dt` each step; no rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicSphere {
    /// Centre, m.
    pub center: Vec3,
    /// Prescribed velocity, m/s.
    pub velocity: Vec3,
    /// Radius, m.
    pub radius: f64,
    /// Contact material.
    pub material: MaterialId,
}

/// The contact load measured on a kinematic sphere in the last force evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SphereLoad {
    /// Total contact force on the sphere, N.
    pub force: Vec3,
    /// Total contact torque about its centre, N m.
    pub torque: Vec3,
    /// Sum of the normal-force magnitudes of its contacts, N (over the surface area: the mean
    /// contact pressure).
    pub normal_force_sum: f64,
    /// Number of contacts.
    pub contacts: usize,
}
