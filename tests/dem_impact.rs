//! Normal impacts against the analytic Hertz solution and the restitution law.
//!
//! Hertz (1882): `delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5)`, `t_c = 2.9433 delta_max / v`.
//! Restitution: the Tsuji / LIGGGHTS damping reproduces the input e for every impact speed; the
//! damping force sees the half-step velocity (as in LIGGGHTS), so the error is first order in dt
//! (about 1.3 % at e = 0.1 and t_c/200, 0.5 % at t_c/400): the tests use t_c/400.

use integration_tests::{effective_youngs, material, run_impact, settings, world};
use sim_core::dem::timestep::{hertz_contact_time, hertz_max_overlap};
use sim_core::dem::{DemSettings, Particles, PlaneWall, Vec3};

const R: f64 = 0.002;
const RHO: f64 = 2500.0;
const E: f64 = 1.0e7;
const NU: f64 = 0.245;

fn sphere_mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

/// Two spheres approaching along x at relative speed `v`.
fn pair(v: f64, e: f64, steps_per_contact: f64) -> (sim_core::dem::DemWorld, f64, f64) {
    let m = material(E, NU, e, 0.0, RHO);
    let (m_star, r_star) = (sphere_mass() / 2.0, R / 2.0);
    let t_c = hertz_contact_time(m_star, r_star, effective_youngs(&m), v);
    let d_max = hertz_max_overlap(m_star, r_star, effective_youngs(&m), v);
    let mut p = Particles::default();
    p.push(Vec3::new(-R - 1e-5, 0.0, 0.0), R, RHO, 0);
    p.push(Vec3::new(R + 1e-5, 0.0, 0.0), R, RHO, 0);
    p.velocity[0] = Vec3::new(0.5 * v, 0.0, 0.0);
    p.velocity[1] = Vec3::new(-0.5 * v, 0.0, 0.0);
    let w = world(p, vec![], m, settings(t_c / steps_per_contact));
    (w, t_c, d_max)
}

/// One sphere falling on the plane z = 0 at speed `v` (same material: E* as for a pair).
fn on_wall(v: f64, e: f64, steps_per_contact: f64) -> (sim_core::dem::DemWorld, f64, f64) {
    let m = material(E, NU, e, 0.0, RHO);
    let (m_star, r_star) = (sphere_mass(), R);
    let t_c = hertz_contact_time(m_star, r_star, effective_youngs(&m), v);
    let d_max = hertz_max_overlap(m_star, r_star, effective_youngs(&m), v);
    let mut p = Particles::default();
    p.push(Vec3::new(0.0, 0.0, R + 1e-5), R, RHO, 0);
    p.velocity[0] = Vec3::new(0.0, 0.0, -v);
    let wall = PlaneWall {
        point: Vec3::zeros(),
        normal: Vec3::new(0.0, 0.0, 1.0),
        material: 0,
    };
    let w = world(p, vec![wall], m, settings(t_c / steps_per_contact));
    (w, t_c, d_max)
}

/// The weight (z, N) of one sphere under the default gravity before and after `change`.
fn weight_before_and_after(change: impl FnOnce(&mut sim_core::dem::DemWorld)) -> (f64, f64) {
    let mut p = Particles::default();
    p.push(Vec3::new(0.0, 0.0, 0.01), R, RHO, 0);
    let mut w = world(
        p,
        vec![],
        material(E, NU, 0.5, 0.0, RHO),
        DemSettings {
            time_step: Some(1e-6),
            ..DemSettings::default()
        },
    );
    let weight = |w: &sim_core::dem::DemWorld| (w.particles().mass[0] * w.settings().gravity).z;
    let before = weight(&w);
    change(&mut w);
    (before, weight(&w))
}

fn check_elastic(name: &str, (mut w, t_c, d_max): (sim_core::dem::DemWorld, f64, f64)) {
    let imp = run_impact(&mut w, 100_000);
    let err_t = (imp.duration - t_c).abs() / t_c;
    let err_d = (imp.max_overlap - d_max).abs() / d_max;
    println!(
        "{name}: t_c sim {:.6e} s, Hertz {:.6e} s, rel err {:.2e}; delta_max sim {:.6e} m, Hertz {:.6e} m, rel err {:.2e} (tolerance 5e-3)",
        imp.duration, t_c, err_t, imp.max_overlap, d_max, err_d
    );
    assert!(err_t < 5e-3, "{name}: contact time error {err_t:.2e}");
    assert!(err_d < 5e-3, "{name}: max overlap error {err_d:.2e}");
}

#[test]
fn elastic_sphere_sphere_matches_hertz() {
    for v in [0.1, 1.0, 5.0] {
        check_elastic(&format!("sphere-sphere v={v}"), pair(v, 1.0, 100.0));
    }
}

#[test]
fn elastic_sphere_wall_matches_hertz() {
    for v in [0.1, 1.0, 5.0] {
        check_elastic(&format!("sphere-wall v={v}"), on_wall(v, 1.0, 100.0));
    }
}

#[test]
fn restitution_is_reproduced_sphere_sphere() {
    for e in [0.1, 0.3, 0.5, 0.7, 0.9] {
        for v in [0.2, 2.0] {
            let (mut w, _, _) = pair(v, e, 400.0);
            let imp = run_impact(&mut w, 100_000);
            let v_rel_after = imp.v_after_other.x - imp.v_after.x;
            let e_sim = v_rel_after / v;
            let err = (e_sim - e).abs() / e;
            println!("sphere-sphere e_in {e} v {v}: e_sim {e_sim:.5}, rel err {err:.2e} (tolerance 1e-2)");
            assert!(err < 0.01, "e = {e}: measured {e_sim}");
        }
    }
}

#[test]
fn restitution_is_reproduced_sphere_wall() {
    for e in [0.1, 0.3, 0.5, 0.7, 0.9] {
        let v = 1.0;
        let (mut w, _, _) = on_wall(v, e, 400.0);
        let imp = run_impact(&mut w, 100_000);
        let e_sim = imp.v_after.z / v;
        let err = (e_sim - e).abs() / e;
        println!("sphere-wall e_in {e}: e_sim {e_sim:.5}, rel err {err:.2e} (tolerance 1e-2)");
        assert!(err < 0.01, "e = {e}: measured {e_sim}");
    }
}

/// The contact law is symmetric: a head-on impact conserves momentum to rounding.
#[test]
fn impact_conserves_momentum() {
    let (mut w, _, _) = pair(1.0, 0.5, 100.0);
    let imp = run_impact(&mut w, 100_000);
    let total = imp.v_after + imp.v_after_other;
    println!("total momentum / m after impact: {total:?}");
    assert!(total.norm() < 1e-12);
}

/// The restitution error comes from the time discretisation of the damping force (it sees the
/// half-step velocity, as in LIGGGHTS) and falls with the step: this prints its order.
#[test]
fn restitution_error_converges_with_step() {
    let e = 0.1;
    let mut last: Option<(f64, f64)> = None;
    let mut orders = Vec::new();
    for steps in [50.0, 100.0, 200.0, 400.0, 800.0] {
        let (mut w, t_c, _) = pair(1.0, e, steps);
        let imp = run_impact(&mut w, 1_000_000);
        let err = ((imp.v_after_other.x - imp.v_after.x) - e).abs() / e;
        let dt = t_c / steps;
        if let Some((dt0, err0)) = last {
            let order = (err0 / err).ln() / (dt0 / dt).ln();
            orders.push(order);
            println!("dt = t_c/{steps}: rel err {err:.3e}, observed order {order:.2}");
        } else {
            println!("dt = t_c/{steps}: rel err {err:.3e}");
        }
        last = Some((dt, err));
    }
    let mean = orders.iter().sum::<f64>() / orders.len() as f64;
    assert!(
        mean > 0.8,
        "restitution error should fall at least linearly with dt, order {mean:.2}"
    );
}

/// Gravity set during a run (`DemWorld::set_gravity`, the gripper's `weightless_process`): a
/// free sphere falls z0 - g t^2 / 2 while it is on, exactly as velocity Verlet integrates a
/// constant force, and keeps its velocity once it is off. A non-finite value is refused by
/// name and changes nothing.
#[test]
fn a_free_sphere_falls_under_gravity_and_coasts_once_it_is_switched_off() {
    let mut p = Particles::default();
    p.push(Vec3::new(0.0, 0.0, 1.0), R, RHO, 0);
    let dt = 1e-5;
    let mut w = world(
        p,
        vec![],
        material(E, NU, 0.5, 0.0, RHO),
        DemSettings {
            time_step: Some(dt),
            ..DemSettings::default()
        },
    );
    let g = w.settings().gravity.z;
    let n = 10_000;
    w.run(n).unwrap();
    let t = n as f64 * dt;
    let (z, vz) = (w.particles().position[0].z, w.particles().velocity[0].z);
    let (z_want, vz_want) = (1.0 + 0.5 * g * t * t, g * t);
    for bad in [f64::NAN, f64::INFINITY] {
        let msg = w
            .set_gravity(Vec3::new(0.0, bad, 0.0))
            .unwrap_err()
            .to_string();
        println!("refused: {msg}");
        assert!(msg.contains("gravity"), "{msg}");
        assert_eq!(w.settings().gravity.z, g);
    }
    w.set_gravity(Vec3::zeros()).unwrap();
    w.run(n).unwrap();
    let (z2, vz2) = (w.particles().position[0].z, w.particles().velocity[0].z);
    println!(
        "after {t} s under g = {g}: z {z:.12} m (want {z_want:.12}), v {vz:.9} m/s (want \
         {vz_want:.9}); {t} s more without gravity: v {vz2:.9} m/s, z {z2:.12} m (want {:.12})",
        z + vz * t
    );
    assert!((z - z_want).abs() < 1e-9 && (vz - vz_want).abs() < 1e-9);
    assert_eq!(vz2, vz);
    assert!((z2 - (z + vz * t)).abs() < 1e-9);
}

/// Mass scaling (`DemWorld::scale_inertia`, the `coarse` level's saving in the quasi-static grip
/// process): with the inertia x s the impact is that of a sphere s times heavier. For the Hertz
/// law with the Tsuji damping the only time scale is `t_c ~ m*^(2/5)` (the damping scales with
/// sqrt(m*)), so the damped impact's duration and peak overlap grow by exactly s^(2/5) and the
/// restitution stays what the material says. Gravity is divided by s, so the weight does not
/// change; the critical step grows by sqrt(s).
#[test]
fn mass_scaling_is_a_heavier_sphere_of_the_same_weight() {
    let s = 100.0;
    let (v, e) = (1.0, 0.5);
    let (mut plain, _, _) = on_wall(v, e, 400.0);
    let before = run_impact(&mut plain, 100_000);
    let (mut w, _, _) = on_wall(v, e, 400.0);
    let limits = w.limits();
    w.scale_inertia(s).unwrap();
    // The same steps per (longer) contact as the unscaled impact.
    w.set_time_step(w.time_step() * s.powf(0.4), false).unwrap();
    let after = run_impact(&mut w, 100_000);
    let grow = s.powf(0.4);
    let err_t = (after.duration / before.duration - grow).abs() / grow;
    let err_d = (after.max_overlap / before.max_overlap - grow).abs() / grow;
    let (e_before, e_after) = (before.v_after.z / v, after.v_after.z / v);
    let rayleigh = w.limits().rayleigh / limits.rayleigh;
    // The weight, in a world with gravity.
    let (weight, weight_scaled) = weight_before_and_after(|w| w.scale_inertia(s).unwrap());
    println!(
        "mass x {s}: contact time {:.6e} -> {:.6e} s (x {:.5}, expected s^0.4 = {grow:.5}, rel err \
         {err_t:.2e}), peak overlap x {:.5} (rel err {err_d:.2e}), restitution {e_before:.5} -> \
         {e_after:.5}, weight {:.6e} -> {:.6e} N, Rayleigh step x {rayleigh:.6}; tolerance 1e-3",
        before.duration,
        after.duration,
        after.duration / before.duration,
        after.max_overlap / before.max_overlap,
        weight,
        weight_scaled,
    );
    assert!(err_t < 1e-3 && err_d < 1e-3);
    assert!((e_after - e_before).abs() < 1e-3 * e_before);
    assert!(weight < 0.0 && (weight_scaled - weight).abs() <= 1e-12 * weight.abs());
    assert!((rayleigh - s.sqrt()).abs() < 1e-9);
    // Bad factors are refused, naming the field and the range, and change nothing.
    let mass = w.particles().mass[0];
    for bad in [0.0, -1.0, f64::NAN, 1e7] {
        let msg = w.scale_inertia(bad).unwrap_err().to_string();
        assert!(
            msg.contains("mass_scale") && msg.contains("[1e-6, 1e6]"),
            "{msg}"
        );
    }
    assert_eq!(w.particles().mass[0], mass);
}

/// A density change (`DemWorld::scale_sphere_density`, the gripper's `process_grain_density`):
/// afterwards the sphere is one of the new density in every respect. Its elastic impact on a
/// wall lasts and dents as Hertz's solution for the new mass says (within 0.5 %, at t_c/400 of
/// the new contact), the restitution is the material's, its weight follows its mass (gravity is
/// left alone), and the Rayleigh step goes as sqrt(s). Bad factors are refused by name and
/// change nothing.
#[test]
fn a_density_change_makes_a_sphere_of_the_new_density() {
    let s = 30.0 / RHO; // EPS's density against glass's, as the gripper's light-fill test uses
    let v = 1.0;
    let m = material(E, NU, 1.0, 0.0, RHO);
    let (mut w, _, _) = on_wall(v, 1.0, 400.0);
    let limits = w.limits();
    let mass = w.particles().mass[0];
    w.scale_sphere_density(s).unwrap();
    let m_new = sphere_mass() * s;
    let t_c = hertz_contact_time(m_new, R, effective_youngs(&m), v);
    let d_max = hertz_max_overlap(m_new, R, effective_youngs(&m), v);
    w.set_time_step(t_c / 400.0, false).unwrap();
    let rayleigh = w.limits().rayleigh / limits.rayleigh;
    // The weight, in a world with gravity: it follows the mass (gravity is left alone).
    let (weight, weight_new) = weight_before_and_after(|w| w.scale_sphere_density(s).unwrap());
    println!(
        "density x {s:.6}: mass {mass:.6e} -> {:.6e} kg, weight {:.6e} -> {:.6e} N (want x s), \
         Rayleigh step x {rayleigh:.6} (want {:.6})",
        w.particles().mass[0],
        weight,
        weight_new,
        s.sqrt()
    );
    assert!((w.particles().mass[0] - m_new).abs() <= 1e-12 * m_new);
    assert!(weight < 0.0 && (weight_new - s * weight).abs() <= 1e-12 * weight.abs());
    assert!((rayleigh - s.sqrt()).abs() < 1e-9);
    check_elastic("sphere-wall after the density change", (w, t_c, d_max));
    // Damped: the restitution stays the material's.
    let (mut damped, _, _) = on_wall(v, 0.5, 400.0);
    damped.scale_sphere_density(s).unwrap();
    damped.set_time_step(t_c / 400.0, false).unwrap();
    let imp = run_impact(&mut damped, 100_000);
    let e = imp.v_after.z / v;
    println!("restitution after the density change: {e:.5} (input 0.5, tolerance 1 %)");
    assert!((e - 0.5).abs() < 0.005);
    let before = damped.particles().mass[0];
    for bad in [0.0, -1.0, f64::NAN, 1e7] {
        let msg = damped.scale_sphere_density(bad).unwrap_err().to_string();
        assert!(
            msg.contains("sphere_density_scale") && msg.contains("[1e-6, 1e6]"),
            "{msg}"
        );
    }
    assert_eq!(damped.particles().mass[0], before);
}
