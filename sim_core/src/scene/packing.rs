//! Random dense packings of equal spheres in a spherical shell (or ball), seeded.
//!
//! The procedure is the DEM analogue of pouring and shaking down, towards the centre:
//!
//! 1. random sequential insertion (no overlaps) of `N` spheres, `N` about 1.25 x the count of a
//!    random close packing (volume fraction 0.64) of the target shell, into a larger shell at a
//!    loose volume fraction of 0.25;
//! 2. frictionless DEM with a central acceleration `g_c` towards the centre (the spheres settle
//!    onto the rigid inner sphere, or into a ball) and a viscous drag `gamma` until the
//!    root-mean-square speed falls below [`rest_speed`] (frictionless spheres settled under load
//!    reach random close packing, 0.64 in the bulk);
//! 3. the load is eased off to 1 % over as long again, under drag, so the overlaps left by the
//!    settling load all but vanish (the packing is then nearly stress free, whatever stiffness
//!    it is later given; released at once, an unconfined frictionless packing would dilate);
//! 4. spheres that do not lie wholly inside `outer_radius` are removed.

use rand_core::{Rng, SeedableRng};

use crate::dem::{
    ContactTable, ContactVariant, DemSettings, DemWorld, KinematicSphere, MaterialSpec, Particles,
    Vec3,
};
use crate::error::{check_positive, ConfigError, SimError};

/// Speed below which settling spheres of radius 2 mm count as at rest (root mean square), m/s.
pub const REST_SPEED: f64 = 2e-3;

/// Rest speed for spheres of radius `r` (m): [`REST_SPEED`] scaled with the settling speed
/// scale `sqrt(g_c r)`, so larger spheres (whose rattlers move faster under the same central
/// load) are held to the same relative bound.
pub fn rest_speed(r: f64) -> f64 {
    REST_SPEED * (r / 0.002).sqrt()
}

/// What to pack.
#[derive(Debug, Clone, PartialEq)]
pub struct ShellPackingSpec {
    /// Centre of the shell, m.
    pub center: [f64; 3],
    /// Radius of the rigid inner sphere the spheres settle on (0: a ball), m.
    pub inner_radius: f64,
    /// Every kept sphere lies wholly inside this radius, m.
    pub outer_radius: f64,
    /// Sphere radius, m.
    pub particle_radius: f64,
    /// Seed of the random insertion.
    pub seed: u64,
}

/// A packing and how it was made.
#[derive(Debug, Clone, PartialEq)]
pub struct Packing {
    /// Volume fraction of the core, the shell at least one diameter from both boundaries (centres
    /// counted): the bulk density, free of the boundary layers.
    pub core_fraction: f64,
    /// Sphere centres, m.
    pub positions: Vec<Vec3>,
    /// Spheres inserted before trimming.
    pub inserted: usize,
    /// Volume of the kept spheres over the volume between `inner_radius` and `outer_radius`.
    pub volume_fraction: f64,
    /// DEM steps of settling and relaxation.
    pub steps: u64,
}

const LOOSE_FRACTION: f64 = 0.25;
const RCP_FRACTION: f64 = 0.64;
const SURPLUS: f64 = 1.25;
/// Central acceleration during settling, m/s^2.
const CENTRAL_ACCELERATION: f64 = 200.0;
/// Viscous drag rate, 1/s.
const DRAG: f64 = 40.0;
/// Most settling steps before giving up.
const MAX_STEPS: u64 = 400_000;

/// Packs spheres as described in the module documentation.
pub fn pack_shell(spec: &ShellPackingSpec) -> Result<Packing, PackingError> {
    crate::error::check_finite3("packing.center", spec.center)?;
    let r = check_positive("packing.particle_radius", spec.particle_radius)?;
    crate::error::check_non_negative("packing.inner_radius", spec.inner_radius)?;
    if !(spec.outer_radius >= spec.inner_radius + 2.0 * r) {
        return Err(ConfigError::OutOfRange {
            field: "packing.outer_radius".into(),
            value: spec.outer_radius,
            valid: "at least inner_radius + 2 particle_radius",
        }
        .into());
    }
    let center = Vec3::from(spec.center);
    let (r_in, r_out) = (spec.inner_radius, spec.outer_radius);
    let v_p = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let v_shell = 4.0 / 3.0 * std::f64::consts::PI * (r_out.powi(3) - r_in.powi(3));
    let n = ((SURPLUS * RCP_FRACTION * v_shell / v_p).ceil() as usize).max(1);
    // Insertion shell holding n spheres at the loose fraction.
    let r_ins = (r_in.powi(3)
        + 3.0 * n as f64 * v_p / (4.0 * std::f64::consts::PI * LOOSE_FRACTION))
        .cbrt()
        + r;
    let positions = insert_randomly(center, r_in + r, r_ins - r, r, n, spec.seed);

    // Soft enough for a long time step; under the settling load the overlaps stay below 1 % of
    // r, and easing the load off leaves about 0.1 % (E = 1e6 Pa did not settle: measured).
    let material = MaterialSpec {
        youngs_modulus: 1e7,
        poisson_ratio: 0.3,
        restitution: 0.3,
        friction: 0.0,
        density: 1000.0,
    }
    .validate("packing.material")?;
    let table = ContactTable::new(vec![material], &[], ContactVariant::default());
    let mut particles = Particles::default();
    for x in &positions {
        particles.push(*x, r, 1000.0, 0);
    }
    let objects = if r_in > 0.0 {
        vec![KinematicSphere {
            center,
            velocity: Vec3::zeros(),
            radius: r_in,
            material: 0,
            touches_spheres: true,
        }]
    } else {
        Vec::new()
    };
    let settings = DemSettings {
        gravity: Vec3::zeros(),
        skin: 0.4 * r,
        ..DemSettings::default()
    };
    let mut world = DemWorld::with_boundaries(particles, vec![], vec![], objects, table, settings)?;
    let dt = world.time_step();
    let mut steps = 0u64;
    // Settle under the central load, then ease it off to 1 % over as long again (an unconfined
    // frictionless packing released at once would dilate).
    let mut settle_steps = 0;
    for phase in [CENTRAL_ACCELERATION, 0.0] {
        let phase_start = steps;
        loop {
            let g = if phase > 0.0 {
                phase
            } else {
                let s = (steps - phase_start) as f64 / settle_steps as f64;
                CENTRAL_ACCELERATION * (1.0 - 0.99 * s.min(1.0))
            };
            let velocities = central_kick(&world, center, g, dt);
            for (i, v) in velocities.into_iter().enumerate() {
                let w = world.particles().angular_velocity[i];
                world.set_velocity(i, v, w)?;
            }
            world.step()?;
            steps += 1;
            let p = world.particles();
            let rms =
                (p.velocity.iter().map(|v| v.norm_squared()).sum::<f64>() / p.len() as f64).sqrt();
            let settled = rms < rest_speed(r) && steps - phase_start > 1000;
            if phase > 0.0 && settled {
                settle_steps = steps - phase_start;
                break;
            }
            if phase == 0.0 && steps - phase_start >= settle_steps {
                break;
            }
            if steps > MAX_STEPS {
                return Err(PackingError::NotSettled {
                    steps,
                    rms_speed: rms,
                });
            }
        }
    }
    let kept: Vec<Vec3> = world
        .particles()
        .position
        .iter()
        .filter(|x| (*x - center).norm() + r <= r_out)
        .copied()
        .collect();
    let (core_lo, core_hi) = (
        if r_in > 0.0 { r_in + 2.0 * r } else { 0.0 },
        r_out - 2.0 * r,
    );
    let core_fraction = if core_hi > core_lo {
        let in_core = kept
            .iter()
            .filter(|x| {
                let d = (*x - center).norm();
                d >= core_lo && d <= core_hi
            })
            .count();
        in_core as f64 * v_p
            / (4.0 / 3.0 * std::f64::consts::PI * (core_hi.powi(3) - core_lo.powi(3)))
    } else {
        f64::NAN
    };
    Ok(Packing {
        core_fraction,
        volume_fraction: kept.len() as f64 * v_p / v_shell,
        positions: kept,
        inserted: n,
        steps,
    })
}

/// The velocities after one step of central acceleration `g` (m/s^2) towards `center` and
/// drag at rate [`DRAG`].
fn central_kick(world: &DemWorld, center: Vec3, g: f64, dt: f64) -> Vec<Vec3> {
    let p = world.particles();
    p.position
        .iter()
        .zip(&p.velocity)
        .map(|(x, v)| {
            let d = x - center;
            let dist = d.norm();
            let towards = if dist > 0.0 { -d / dist } else { Vec3::zeros() };
            (v + towards * (g * dt)) * (1.0 - DRAG * dt)
        })
        .collect()
}

/// Random sequential insertion of `n` spheres of radius `r` with centres between `lo` and `hi`
/// from `center` (uniform in volume), rejecting overlaps. Stops early if the shell is full.
fn insert_randomly(center: Vec3, lo: f64, hi: f64, r: f64, n: usize, seed: u64) -> Vec<Vec3> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut uniform = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let cell = 2.0 * r;
    let key = |x: &Vec3| -> [i64; 3] {
        [
            (x.x / cell).floor() as i64,
            (x.y / cell).floor() as i64,
            (x.z / cell).floor() as i64,
        ]
    };
    let mut grid: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
    let mut out: Vec<Vec3> = Vec::with_capacity(n);
    let mut attempts = 0usize;
    while out.len() < n && attempts < 1000 * n {
        attempts += 1;
        // Uniform in the shell: radius from the cube-root law, direction uniform on the sphere.
        let u = uniform();
        let rad = (lo.powi(3) + u * (hi.powi(3) - lo.powi(3))).cbrt();
        let z = 2.0 * uniform() - 1.0;
        let phi = 2.0 * std::f64::consts::PI * uniform();
        let s = (1.0 - z * z).sqrt();
        let x = center + Vec3::new(s * phi.cos(), s * phi.sin(), z) * rad;
        let k = key(&x);
        let mut free = true;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        if list
                            .iter()
                            .any(|&j| (out[j] - x).norm_squared() < 4.0 * r * r)
                        {
                            free = false;
                            break 'search;
                        }
                    }
                }
            }
        }
        if free {
            grid.entry(k).or_default().push(out.len());
            out.push(x);
        }
    }
    out
}

/// Why a packing could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PackingError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("packing simulation failed: {0}")]
    Sim(#[from] SimError),
    #[error("the packing did not settle within {steps} steps (rms speed {rms_speed:.3e} m/s)")]
    NotSettled { steps: u64, rms_speed: f64 },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ball_packs_densely_without_overlaps_and_reproducibly() {
        let spec = ShellPackingSpec {
            center: [0.0; 3],
            inner_radius: 0.0,
            outer_radius: 0.016,
            particle_radius: 0.002,
            seed: 3,
        };
        let a = pack_shell(&spec).unwrap();
        let b = pack_shell(&spec).unwrap();
        assert_eq!(a, b, "same seed, same packing");
        let mut worst = 0.0f64;
        for i in 0..a.positions.len() {
            for j in i + 1..a.positions.len() {
                worst = worst.max(0.004 - (a.positions[i] - a.positions[j]).norm());
            }
        }
        println!(
            "{} of {} spheres kept, fraction {:.3} (core {:.3}), {} steps, worst overlap {worst:.2e} m",
            a.positions.len(),
            a.inserted,
            a.volume_fraction,
            a.core_fraction,
            a.steps
        );
        // The core is a random close packing (0.64 in the bulk of a large packing; counting centres
        // in a small core scatters by a few per cent); the trimmed outer layer is looser.
        assert!(
            a.core_fraction > 0.58 && a.core_fraction < 0.70,
            "core {}",
            a.core_fraction
        );
        assert!(a.volume_fraction < a.core_fraction);
        assert!(
            worst < 2e-3 * 0.002,
            "relaxed packing: overlaps below 0.2 % of r"
        );
    }
}
