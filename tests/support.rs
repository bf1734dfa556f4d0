//! Helpers shared by the integration tests: small worlds built directly from the core's types.

use sim_core::dem::{
    ContactTable, ContactVariant, DemSettings, DemWorld, Material, MaterialSpec, Particles,
    PlaneWall, Vec3,
};

/// A validated material (panics on invalid test input, which is a bug in the test).
pub fn material(
    youngs_modulus: f64,
    poisson_ratio: f64,
    restitution: f64,
    friction: f64,
    density: f64,
) -> Material {
    MaterialSpec {
        youngs_modulus,
        poisson_ratio,
        restitution,
        friction,
        density,
    }
    .validate("test")
    .expect("test material is valid")
}

/// A contact table of the given materials (ids in order), default contact variant.
pub fn table(materials: Vec<Material>) -> ContactTable {
    ContactTable::new(materials, &[], ContactVariant::default())
}

/// Settings without gravity at time step `dt` (s).
pub fn settings(dt: f64) -> DemSettings {
    DemSettings {
        time_step: Some(dt),
        gravity: Vec3::zeros(),
        ..DemSettings::default()
    }
}

/// A world of the given spheres (all of material 0) and walls (material 0).
pub fn world(
    particles: Particles,
    walls: Vec<PlaneWall>,
    m: Material,
    settings: DemSettings,
) -> DemWorld {
    DemWorld::new(
        particles,
        walls,
        ContactTable::new(vec![m], &[], ContactVariant::default()),
        settings,
    )
    .expect("valid test world")
}

/// Effective modulus E* of two bodies of the same material, Pa.
pub fn effective_youngs(m: &Material) -> f64 {
    m.youngs_modulus / (2.0 * (1.0 - m.poisson_ratio * m.poisson_ratio))
}

/// What one binary impact did, measured from the simulation.
#[derive(Debug, Clone, Copy)]
pub struct Impact {
    /// Contact duration from linearly interpolated start and end of overlap, s.
    pub duration: f64,
    /// Largest overlap seen, m.
    pub max_overlap: f64,
    /// Velocity of sphere 0 after the contact, m/s.
    pub v_after: Vec3,
    /// Angular velocity of sphere 0 after the contact, rad/s.
    pub w_after: Vec3,
    /// Velocity of sphere 1 after the contact (zero for a wall impact), m/s.
    pub v_after_other: Vec3,
    /// Angular velocity of sphere 1 after the contact, rad/s.
    pub w_after_other: Vec3,
}

/// Runs `world` until its one contact (sphere 0 with sphere 1, or sphere 0 with wall 0 when
/// there is one sphere) has started and ended, or `max_steps` pass.
pub fn run_impact(world: &mut DemWorld, max_steps: u64) -> Impact {
    let overlap = |w: &DemWorld| -> f64 {
        let p = w.particles();
        if p.len() >= 2 {
            p.radius[0] + p.radius[1] - (p.position[1] - p.position[0]).norm()
        } else {
            p.radius[0] - w.walls()[0].distance(&p.position[0])
        }
    };
    let dt = world.time_step();
    let mut prev = overlap(world);
    assert!(prev < 0.0, "the spheres must start apart");
    let mut start = None;
    let mut max_overlap = 0.0f64;
    for _ in 0..max_steps {
        world.step().expect("impact step");
        let now = overlap(world);
        let t = world.time();
        if start.is_none() && now > 0.0 {
            // Linear interpolation of the zero crossing between the two samples.
            start = Some(t - dt * now / (now - prev));
        }
        max_overlap = max_overlap.max(now);
        if let Some(t0) = start {
            if now <= 0.0 {
                let t1 = t - dt * (-now) / (prev - now);
                let p = world.particles();
                let other = p.len() >= 2;
                return Impact {
                    duration: t1 - t0,
                    max_overlap,
                    v_after: p.velocity[0],
                    w_after: p.angular_velocity[0],
                    v_after_other: if other { p.velocity[1] } else { Vec3::zeros() },
                    w_after_other: if other {
                        p.angular_velocity[1]
                    } else {
                        Vec3::zeros()
                    },
                };
            }
        }
        prev = now;
    }
    panic!("the contact did not end within {max_steps} steps");
}

/// Deterministic uniform numbers in [0, 1) for test set-ups (SplitMix64).
pub struct TestRng(u64);

impl TestRng {
    pub fn new(seed: u64) -> Self {
        TestRng(seed)
    }
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}
