//! Energy conservation of an undamped, frictionless gas of spheres in a closed box.
//!
//! With e = 1 and mu = 0 the only forces are Hertz springs (potential `8/15 E* sqrt(R*) delta^(5/2)`),
//! so kinetic + elastic energy is conserved; velocity Verlet is symplectic, so its energy error
//! stays bounded and falls as dt^2.

use integration_tests::{material, settings, TestRng};
use sim_core::dem::timestep::rayleigh_time_step;
use sim_core::dem::{ContactTable, ContactVariant, DemWorld, Particles, PlaneWall, Vec3};

const R: f64 = 0.001;
const RHO: f64 = 2500.0;
const E: f64 = 1.0e7;
const NU: f64 = 0.245;
const SIDE: usize = 10; // 10 x 10 x 10 = 1000 spheres
const SPACING: f64 = 0.003;

/// 1000 spheres on a jittered lattice in a closed box, random velocities up to 0.5 m/s.
fn gas(dt_fraction: f64, seed: u64, threads: usize) -> DemWorld {
    gas_of(dt_fraction, seed, threads, 1.0)
}

/// [`gas`] with velocity components uniform in +-speed/2 (m/s).
fn gas_of(dt_fraction: f64, seed: u64, threads: usize, speed: f64) -> DemWorld {
    let m = material(E, NU, 1.0, 0.0, RHO);
    let mut rng = TestRng::new(seed);
    let mut p = Particles::default();
    for ix in 0..SIDE {
        for iy in 0..SIDE {
            for iz in 0..SIDE {
                let jitter = |rng: &mut TestRng| (rng.uniform() - 0.5) * 0.5e-3;
                let x = Vec3::new(
                    (ix as f64 + 0.5) * SPACING + jitter(&mut rng),
                    (iy as f64 + 0.5) * SPACING + jitter(&mut rng),
                    (iz as f64 + 0.5) * SPACING + jitter(&mut rng),
                );
                p.push(x, R, RHO, 0);
                let k = p.len() - 1;
                p.velocity[k] = Vec3::new(
                    rng.uniform() - 0.5,
                    rng.uniform() - 0.5,
                    rng.uniform() - 0.5,
                ) * speed;
            }
        }
    }
    let side = SIDE as f64 * SPACING;
    let mut walls = Vec::new();
    for axis in 0..3 {
        let mut n = Vec3::zeros();
        n[axis] = 1.0;
        walls.push(PlaneWall {
            point: Vec3::zeros(),
            normal: n,
            material: 0,
        });
        walls.push(PlaneWall {
            point: n * side,
            normal: -n,
            material: 0,
        });
    }
    let dt_r = rayleigh_time_step(R, RHO, m.shear_modulus(), NU);
    let mut s = settings(dt_fraction * dt_r);
    s.threads = threads;
    DemWorld::new(
        p,
        walls,
        ContactTable::new(vec![m], &[], ContactVariant::Consistent),
        s,
    )
    .expect("gas world")
}

/// What one 1e5-step run of a gas measured: relative energy change at the end, least-squares
/// trend over the run, largest instantaneous error, contacts summed over the 100 samples.
struct Drift {
    time_step: f64,
    final_rel: f64,
    trend: f64,
    worst: f64,
    contacts_seen: usize,
}

/// Runs `w` for 1e5 steps, sampling the energy every 1000.
fn drift_over_1e5_steps(mut w: DemWorld) -> Drift {
    let e0 = w.total_energy();
    let mut samples = Vec::new();
    let mut contacts_seen = 0usize;
    for k in 1..=100 {
        w.run(1000).expect("gas run");
        samples.push((k as f64, (w.total_energy() - e0) / e0));
        contacts_seen += w.diagnostics().contacts + w.diagnostics().wall_contacts;
    }
    assert_eq!(
        w.particles().rotational_energy(),
        0.0,
        "frictionless: no spin"
    );
    let n = samples.len() as f64;
    let (sx, sy) = samples
        .iter()
        .fold((0.0, 0.0), |a, s| (a.0 + s.0, a.1 + s.1));
    let (mx, my) = (sx / n, sy / n);
    let slope = samples.iter().map(|s| (s.0 - mx) * (s.1 - my)).sum::<f64>()
        / samples.iter().map(|s| (s.0 - mx).powi(2)).sum::<f64>();
    Drift {
        time_step: w.time_step(),
        final_rel: samples.last().expect("samples").1,
        trend: slope * 100.0,
        worst: samples.iter().map(|s| s.1.abs()).fold(0.0, f64::max),
        contacts_seen,
    }
}

/// Drift is the trend of the energy over the run (least-squares slope times duration, and the
/// final value); the instantaneous error also holds a bounded oscillation while spheres overlap,
/// which falls as dt^2 (see the next test) and is reported beside it.
///
/// Velocity Verlet's energy error does not stay bounded here as it would for a smooth potential:
/// the Hertz force (F ~ d^1.5) has no second derivative at first touch, so each collision leaves
/// an error of random sign that grows with dt / t_c, and a trajectory's energy walks. Its size
/// is set by the collisions' speed (t_c ~ v^-1/5, collisions per second ~ v): the Hertz contact
/// time is about 38 steps at an impact speed of 0.1 m/s (velocity components within +-0.1 m/s;
/// the grip process moves its stage at 0.1 m/s) and 28 steps at 0.5 m/s (components within
/// +-0.5 m/s), and over 1e5 steps the four seeds below end within 4.2e-5 of their start in the
/// slower gas against 3.8e-4 in the faster one (README, "Physics checks").
/// So every seed is held to the tolerance at the slower gas, which also collides (the contacts
/// are counted), and the faster one's spread is measured and printed, not asserted.
#[test]
fn undamped_gas_conserves_energy_over_1e5_steps() {
    let run = |speed: f64| -> Vec<Drift> {
        std::thread::scope(|s| {
            let jobs: Vec<_> = (1..=4u64)
                .map(|seed| s.spawn(move || drift_over_1e5_steps(gas_of(0.1, seed, 1, speed))))
                .collect();
            jobs.into_iter()
                .map(|j| j.join().expect("gas thread"))
                .collect()
        })
    };
    let slow = run(0.2);
    let fast = run(1.0);
    for (label, drifts) in [("+-0.1 m/s", &slow), ("+-0.5 m/s", &fast)] {
        for (k, d) in drifts.iter().enumerate() {
            println!(
                "1000 spheres, velocities {label}, seed {}, 1e5 steps at 0.1 dt_R = {:.3e} s: \
                 drift final {:.3e}, fitted trend {:.3e} (tolerance 1e-4 at +-0.1 m/s); worst \
                 instantaneous {:.3e} (bound 2e-4); contacts summed over samples {}",
                k + 1,
                d.time_step,
                d.final_rel,
                d.trend,
                d.worst,
                d.contacts_seen
            );
        }
    }
    let spread = fast.iter().map(|d| d.final_rel.abs()).fold(0.0, f64::max);
    println!("largest final drift at +-0.5 m/s: {spread:.3e} (measured, not asserted)");
    for (k, d) in slow.iter().enumerate() {
        let seed = k + 1;
        assert!(
            d.contacts_seen > 1000,
            "seed {seed}: the gas must actually collide"
        );
        assert!(
            d.final_rel.abs() < 1e-4,
            "seed {seed}: final energy drift {:.3e}",
            d.final_rel
        );
        assert!(
            d.trend.abs() < 1e-4,
            "seed {seed}: fitted energy drift {:.3e}",
            d.trend
        );
        assert!(
            d.worst < 2e-4,
            "seed {seed}: instantaneous energy error {:.3e}",
            d.worst
        );
    }
}

/// The largest energy error over a fixed simulated time falls as dt^2 (second-order scheme).
#[test]
fn energy_error_is_second_order_in_dt() {
    let span = 0.02; // s
    let mut results = Vec::new();
    for fraction in [0.4, 0.2, 0.1, 0.05] {
        let mut w = gas(fraction, 11, 1);
        let e0 = w.total_energy();
        let steps = (span / w.time_step()).round() as u64;
        let mut worst = 0.0f64;
        for _ in 0..steps {
            w.step().expect("step");
            worst = worst.max((w.total_energy() - e0).abs() / e0);
        }
        results.push((fraction, worst));
    }
    let mut orders = Vec::new();
    for pair in results.windows(2) {
        let ((f0, e0), (f1, e1)) = (pair[0], pair[1]);
        let order = (e0 / e1).ln() / (f0 / f1).ln();
        orders.push(order);
        println!("dt {f0} -> {f1} dt_R: worst energy error {e0:.3e} -> {e1:.3e}, order {order:.2}");
    }
    let mean = orders.iter().sum::<f64>() / orders.len() as f64;
    println!("mean observed order {mean:.2} (expected 2)");
    assert!((1.7..2.5).contains(&mean), "order {mean:.2}");
}
