//! Spheres stored as a structure of arrays: one `Vec` per quantity, indexed by particle.

use super::material::MaterialId;
use super::Vec3;
use serde::{Deserialize, Serialize};

/// The sphere population. All arrays have the same length.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Particles {
    /// Centre positions, m.
    pub position: Vec<Vec3>,
    /// Translational velocities, m/s.
    pub velocity: Vec<Vec3>,
    /// Angular velocities, rad/s.
    pub angular_velocity: Vec<Vec3>,
    /// Radii, m.
    pub radius: Vec<f64>,
    /// Masses, kg.
    pub mass: Vec<f64>,
    /// 1 / mass, 1/kg.
    pub inv_mass: Vec<f64>,
    /// 1 / moment of inertia (solid sphere, 2/5 m r^2), 1/(kg m^2).
    pub inv_inertia: Vec<f64>,
    /// Material of each sphere.
    pub material: Vec<MaterialId>,
    /// Force accumulated in the current step, N.
    pub force: Vec<Vec3>,
    /// Torque accumulated in the current step, N m.
    pub torque: Vec<Vec3>,
    /// Index of each sphere in the order it was added. Equal to its position in the arrays
    /// unless the world renumbers spheres spatially (`DemSettings::spatial_sort_every`).
    pub id: Vec<u32>,
}

impl Particles {
    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when there are no spheres.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Adds a solid sphere of radius `r` (m) and density `rho` (kg/m^3) at rest.
    pub fn push(&mut self, position: Vec3, radius: f64, density: f64, material: MaterialId) {
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        let inertia = 0.4 * mass * radius * radius;
        self.position.push(position);
        self.velocity.push(Vec3::zeros());
        self.angular_velocity.push(Vec3::zeros());
        self.radius.push(radius);
        self.mass.push(mass);
        self.inv_mass.push(1.0 / mass);
        self.inv_inertia.push(1.0 / inertia);
        self.material.push(material);
        self.force.push(Vec3::zeros());
        self.torque.push(Vec3::zeros());
        self.id.push(self.id.len() as u32);
    }

    /// Multiplies every sphere's mass and moment of inertia by `factor` (the caller checks it).
    pub(crate) fn scale_mass(&mut self, factor: f64) {
        for i in 0..self.len() {
            self.mass[i] *= factor;
            self.inv_mass[i] /= factor;
            self.inv_inertia[i] /= factor;
        }
    }

    /// Renumbers the spheres: afterwards sphere `k` is the one that was `order[k]`.
    pub(crate) fn permute(&mut self, order: &[u32]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            let permuted: Vec<T> = order.iter().map(|&o| v[o as usize]).collect();
            *v = permuted;
        }
        apply(&mut self.position, order);
        apply(&mut self.velocity, order);
        apply(&mut self.angular_velocity, order);
        apply(&mut self.radius, order);
        apply(&mut self.mass, order);
        apply(&mut self.inv_mass, order);
        apply(&mut self.inv_inertia, order);
        apply(&mut self.material, order);
        apply(&mut self.force, order);
        apply(&mut self.torque, order);
        apply(&mut self.id, order);
    }

    /// Translational kinetic energy sum 1/2 m v^2, J (what LIGGGHTS's thermo `ke` prints).
    pub fn translational_energy(&self) -> f64 {
        self.velocity
            .iter()
            .zip(&self.mass)
            .map(|(v, m)| 0.5 * m * v.norm_squared())
            .sum()
    }

    /// Rotational kinetic energy sum 1/2 I w^2, J.
    pub fn rotational_energy(&self) -> f64 {
        self.angular_velocity
            .iter()
            .zip(&self.inv_inertia)
            .map(|(w, inv_i)| 0.5 * w.norm_squared() / inv_i)
            .sum()
    }

    /// Mean centre height (z), m.
    pub fn mean_height(&self) -> f64 {
        if self.is_empty() {
            return 0.0;
        }
        self.position.iter().map(|p| p.z).sum::<f64>() / self.len() as f64
    }

    /// Heap bytes held by the arrays (capacity, not length).
    pub fn heap_bytes(&self) -> usize {
        let v3 = std::mem::size_of::<Vec3>();
        let f = std::mem::size_of::<f64>();
        v3 * (self.position.capacity()
            + self.velocity.capacity()
            + self.angular_velocity.capacity()
            + self.force.capacity()
            + self.torque.capacity())
            + f * (self.radius.capacity()
                + self.mass.capacity()
                + self.inv_mass.capacity()
                + self.inv_inertia.capacity())
            + std::mem::size_of::<MaterialId>() * self.material.capacity()
            + std::mem::size_of::<u32>() * self.id.capacity()
    }
}
