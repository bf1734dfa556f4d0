//! Rigid spheres whose motion is prescribed (the gripped object moved by the stage, the fixed
//! inner sphere of the hollow-sphere scene). They take part in contacts like any sphere, but the
//! contact forces on them are measured (a load cell), not integrated.

use super::material::MaterialId;
use super::Vec3;
use serde::{Deserialize, Serialize};

/// A rigid sphere moved kinematically: `center += velocity dt` each step; no rotation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KinematicSphere {
    /// Centre, m.
    pub center: Vec3,
    /// Prescribed velocity, m/s.
    pub velocity: Vec3,
    /// Radius, m.
    pub radius: f64,
    /// Contact material.
    pub material: MaterialId,
    /// Whether it touches the spheres. `false` where a membrane lies between it and them (the
    /// gripped object outside the bag, the grains inside): a membrane of zero thickness would
    /// otherwise let a sphere pressed onto its inside overlap the object pressed onto its
    /// outside, through it. It then touches only the membranes' triangles.
    pub touches_spheres: bool,
}

/// Bands of polar angle over which a [`SphereLoad`] resolves its contacts: 10 degrees each, from
/// the sphere's top (+z, the pole that faces the gripper's mount) to its bottom.
pub const LOAD_BANDS: usize = 18;

/// The contact load measured on a kinematic sphere in the last force evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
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
    /// Normal-force magnitudes by where the contact is: band `k` holds the contacts whose point
    /// lies at a polar angle in [10 k, 10 (k + 1)) degrees from the top, N.
    /// [`SphereLoad::band_pressure`] turns them into the contact-pressure profile, which the
    /// continuum model (Eq. 8) takes as the counterpressure p_c on every band of the wrapped cap.
    pub band_normal_force: [f64; LOAD_BANDS],
    /// The z component of the contact force by the same bands, N: which part of the surface
    /// pushes the sphere down and which lifts (holds) it (the bands sum to `force.z`).
    pub band_force_z: [f64; LOAD_BANDS],
    /// Of `band_force_z`, the part of the tangential (friction) forces, N.
    pub band_friction_z: [f64; LOAD_BANDS],
}

impl SphereLoad {
    /// Books one contact: `force` on the sphere (N), of which `friction` is the tangential
    /// part, `normal_force` the normal part's magnitude (N, negative values count as 0),
    /// `outward` the unit vector from the centre towards the contact point. (The torque is the
    /// caller's: its lever depends on the contact.)
    pub fn add_contact(&mut self, outward: &Vec3, force: Vec3, friction: Vec3, normal_force: f64) {
        let band = Self::band_of(outward);
        self.force += force;
        self.normal_force_sum += normal_force.max(0.0);
        self.band_normal_force[band] += normal_force.max(0.0);
        self.band_force_z[band] += force.z;
        self.band_friction_z[band] += friction.z;
        self.contacts += 1;
    }

    /// Adds another part's load (the parallel tasks' partial sums).
    pub fn merge(&mut self, part: &SphereLoad) {
        self.force += part.force;
        self.torque += part.torque;
        self.normal_force_sum += part.normal_force_sum;
        self.contacts += part.contacts;
        for k in 0..LOAD_BANDS {
            self.band_normal_force[k] += part.band_normal_force[k];
            self.band_force_z[k] += part.band_force_z[k];
            self.band_friction_z[k] += part.band_friction_z[k];
        }
    }

    /// The band of a contact at the unit direction `outward` from the centre (non-finite: the
    /// last band, so a bad direction cannot index out of range).
    pub fn band_of(outward: &Vec3) -> usize {
        let polar = outward.z.clamp(-1.0, 1.0).acos().to_degrees();
        if polar.is_finite() {
            ((polar / 10.0) as usize).min(LOAD_BANDS - 1)
        } else {
            LOAD_BANDS - 1
        }
    }

    /// Polar angles bounding band `k`, degrees.
    pub fn band_degrees(k: usize) -> (f64, f64) {
        (10.0 * k as f64, 10.0 * (k + 1) as f64)
    }

    /// Surface area of band `k` on a sphere of `radius` (m), m^2: 2 pi r^2 (cos a - cos b)
    /// between its polar angles a and b.
    pub fn band_area(radius: f64, k: usize) -> f64 {
        let (a, b) = Self::band_degrees(k);
        let (a, b) = (a.to_radians(), b.to_radians());
        2.0 * std::f64::consts::PI * radius * radius * (a.cos() - b.cos())
    }

    /// Mean contact pressure on band `k` of a sphere of `radius` (m): its normal force over its
    /// area, Pa.
    pub fn band_pressure(&self, radius: f64, k: usize) -> f64 {
        self.band_normal_force[k] / Self::band_area(radius, k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_run_from_the_top_down_and_tile_the_sphere() {
        let at = |deg: f64| {
            let a = deg.to_radians();
            SphereLoad::band_of(&Vec3::new(a.sin(), 0.0, a.cos()))
        };
        assert_eq!(at(0.0), 0);
        assert_eq!(at(9.99), 0);
        assert_eq!(at(10.01), 1);
        assert_eq!(at(89.9), 8);
        assert_eq!(at(90.1), 9);
        assert_eq!(at(180.0), LOAD_BANDS - 1);
        assert_eq!(
            SphereLoad::band_of(&Vec3::new(f64::NAN, 0.0, f64::NAN)),
            LOAD_BANDS - 1
        );
        let r = 0.01;
        let total: f64 = (0..LOAD_BANDS).map(|k| SphereLoad::band_area(r, k)).sum();
        let sphere = 4.0 * std::f64::consts::PI * r * r;
        println!("band areas sum to {total:.12e} m^2, the sphere {sphere:.12e} m^2");
        assert!((total - sphere).abs() < 1e-12 * sphere);
        // Symmetric about the equator.
        for k in 0..LOAD_BANDS / 2 {
            let (a, b) = (
                SphereLoad::band_area(r, k),
                SphereLoad::band_area(r, LOAD_BANDS - 1 - k),
            );
            assert!((a - b).abs() < 1e-12 * a, "band {k}: {a} against {b}");
        }
    }

    #[test]
    fn contacts_sum_into_their_bands_and_parts_merge() {
        let mut load = SphereLoad::default();
        let up = Vec3::new(0.0, 0.0, 1.0);
        let side = Vec3::new(1.0, 0.0, 0.0);
        // A push on the top (force on the sphere downwards) and a friction pull on its side.
        let zero = Vec3::zeros();
        load.add_contact(&up, Vec3::new(0.0, 0.0, -2.0), zero, 2.0);
        load.add_contact(
            &side,
            Vec3::new(-1.0, 0.0, 0.5),
            Vec3::new(0.0, 0.0, 0.5),
            1.0,
        );
        // tensile: no normal force
        load.add_contact(
            &side,
            Vec3::new(0.0, 0.0, 0.25),
            Vec3::new(0.0, 0.0, 0.25),
            -3.0,
        );
        assert_eq!(load.contacts, 3);
        assert_eq!(load.band_normal_force[0], 2.0);
        assert_eq!(load.band_normal_force[9], 1.0);
        assert_eq!(load.band_force_z[0], -2.0);
        assert_eq!(load.band_force_z[9], 0.75);
        assert_eq!(load.band_friction_z[9], 0.75);
        assert_eq!(load.band_friction_z[0], 0.0);
        assert_eq!(load.band_force_z.iter().sum::<f64>(), load.force.z);
        assert_eq!(load.normal_force_sum, 3.0);
        let mut both = load;
        both.merge(&load);
        assert_eq!(both.contacts, 6);
        assert_eq!(both.band_force_z[9], 1.5);
        assert_eq!(both.force, load.force * 2.0);
        let p = load.band_pressure(0.01, 0);
        assert!((p - 2.0 / SphereLoad::band_area(0.01, 0)).abs() < 1e-9 * p);
    }
}
