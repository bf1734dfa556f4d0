//! Oblique impacts with friction, in the style of Chung & Ooi (2011), Granular Matter 13:643,
//! tests 5 (sphere on a rigid plane, constant normal speed, varying tangential speed) and 6 (two
//! identical spheres, the same). Aluminium oxide sphere: E = 380 GPa, nu = 0.23,
//! rho = 4000 kg/m^3, R = 2.5 mm, mu = 0.092, v_n = 3.9 m/s.
//!
//! Coulomb impulse theory in gross sliding: the tangential impulse is `mu J_n`, so
//! `dv_t = mu J_n / m` and `d omega = R mu J_n / I = (5/2) mu J_n / (m R)` for each sphere.
//! Sliding lasts the whole contact when `v_t / (mu (1 + e) v_n) > 7/2` (rigid-body theory);
//! below that the contact sticks (rolls) before it ends and the impulse is smaller.
//!
//! The tangential impulse is read from the spin, `J_t = I d omega / R`: only the tangential force
//! has a torque. For two spheres the contact normal turns while they slide past each other
//! (by about delta/R), so the velocity change along the fixed initial tangent also holds a part
//! of the normal impulse; it is printed beside the spin-based value.

use integration_tests::{material, run_impact, settings};
use sim_core::dem::timestep::hertz_contact_time;
use sim_core::dem::{ContactTable, ContactVariant, DemWorld, Particles, PlaneWall, Vec3};

const E: f64 = 3.8e11;
const NU: f64 = 0.23;
const RHO: f64 = 4000.0;
const R: f64 = 0.0025;
const MU: f64 = 0.092;
const VN: f64 = 3.9;

fn mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

/// One regime point: tangential impulse over the sliding value `mu J_n`.
#[derive(Debug)]
struct Oblique {
    ratio: f64,
    /// From the spin: `I d omega / (R mu J_n)`.
    impulse_over_sliding: f64,
    /// From the velocity change along the initial tangent.
    fixed_frame_over_sliding: f64,
}

/// Sphere on a rigid plane (z = 0) with tangential speed `ratio * mu (1+e) v_n` along x.
fn wall_impact(e: f64, ratio: f64, model: ContactVariant) -> Oblique {
    let sphere = material(E, NU, e, MU, RHO);
    let rigid = material(E * 1e4, NU, e, MU, RHO);
    let vt = ratio * MU * (1.0 + e) * VN;
    let mut p = Particles::default();
    p.push(Vec3::new(0.0, 0.0, R + 1e-7), R, RHO, 0);
    p.velocity[0] = Vec3::new(vt, 0.0, -VN);
    let wall = PlaneWall {
        point: Vec3::zeros(),
        normal: Vec3::new(0.0, 0.0, 1.0),
        material: 1,
    };
    let e_star = 1.0 / ((1.0 - NU * NU) / E + (1.0 - NU * NU) / (E * 1e4));
    let t_c = hertz_contact_time(mass(), R, e_star, VN);
    let table = ContactTable::new(vec![sphere, rigid], &[], model);
    let mut w = DemWorld::new(p, vec![wall], table, settings(t_c / 400.0)).expect("world");
    let imp = run_impact(&mut w, 1_000_000);
    let j_n = mass() * (imp.v_after.z + VN); // measured normal impulse
    let j_t = mass() * (vt - imp.v_after.x); // measured tangential impulse (opposes +x)
    let inertia = 0.4 * mass() * R * R;
    // Friction in -x at the contact point -R z spins the sphere about +y.
    let spin_sliding = R * MU * j_n / inertia;
    Oblique {
        ratio,
        impulse_over_sliding: imp.w_after.y / spin_sliding,
        fixed_frame_over_sliding: j_t / (MU * j_n),
    }
}

/// Two identical spheres meeting along x, relative tangential speed `ratio * mu (1+e) v_n` along y.
fn pair_impact(e: f64, ratio: f64, model: ContactVariant) -> Oblique {
    let m = material(E, NU, e, MU, RHO);
    let vt = ratio * MU * (1.0 + e) * VN;
    let mut p = Particles::default();
    p.push(Vec3::new(-R - 1e-7, 0.0, 0.0), R, RHO, 0);
    p.push(Vec3::new(R + 1e-7, 0.0, 0.0), R, RHO, 0);
    p.velocity[0] = Vec3::new(0.5 * VN, 0.5 * vt, 0.0);
    p.velocity[1] = Vec3::new(-0.5 * VN, -0.5 * vt, 0.0);
    let e_star = E / (2.0 * (1.0 - NU * NU));
    let t_c = hertz_contact_time(mass() / 2.0, R / 2.0, e_star, VN);
    let table = ContactTable::new(vec![m], &[], model);
    let mut w = DemWorld::new(p, vec![], table, settings(t_c / 400.0)).expect("world");
    let imp = run_impact(&mut w, 1_000_000);
    let j_n = mass() * (0.5 * VN - imp.v_after.x);
    let j_t = mass() * (0.5 * vt - imp.v_after.y);
    let inertia = 0.4 * mass() * R * R;
    // Friction on sphere 0 points -y at its contact point +R x: spin about -z (both spheres).
    let spin_sliding = -R * MU * j_n / inertia;
    let spins_equal =
        (imp.w_after.z - imp.w_after_other.z).abs() <= 1e-9 * imp.w_after.z.abs().max(1.0);
    assert!(
        spins_equal,
        "symmetric impact must spin both spheres alike: {:?} {:?}",
        imp.w_after, imp.w_after_other
    );
    Oblique {
        ratio,
        impulse_over_sliding: imp.w_after.z / spin_sliding,
        fixed_frame_over_sliding: j_t / (MU * j_n),
    }
}

const RATIOS: [f64; 12] = [0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 8.0];

fn check_regimes(name: &str, run: impl Fn(f64) -> Oblique) {
    println!("{name}: ratio = v_t / (mu (1+e) v_n); rigid-body sliding threshold 3.5");
    let points: Vec<Oblique> = RATIOS.iter().map(|&r| run(r)).collect();
    for p in &points {
        println!(
            "  ratio {:5.2}: J_t/(mu J_n) from spin = {:.4}, along the initial tangent = {:.4}",
            p.ratio, p.impulse_over_sliding, p.fixed_frame_over_sliding
        );
    }
    // Gross sliding: Coulomb impulse theory within 2 %.
    for p in points.iter().filter(|p| p.ratio >= 4.5) {
        assert!(
            (p.impulse_over_sliding - 1.0).abs() < 0.02,
            "{name}: sliding impulse {p:?}"
        );
    }
    // Sticking regime: clearly less than the sliding impulse.
    for p in points.iter().filter(|p| p.ratio <= 2.0) {
        assert!(
            p.impulse_over_sliding < 0.95,
            "{name}: expected sticking at {p:?}"
        );
    }
    // The transition (first ratio reaching 98 % of the sliding impulse) is near 3.5.
    let onset = points
        .iter()
        .find(|p| p.impulse_over_sliding > 0.98)
        .map(|p| p.ratio)
        .expect("sliding reached");
    println!("  sliding onset (J_t > 0.98 mu J_n) at ratio {onset}");
    assert!(
        (3.0..=4.5).contains(&onset),
        "{name}: transition at {onset}"
    );
}

const CONSISTENT: ContactVariant = ContactVariant::Consistent;

#[test]
fn sphere_on_rigid_plane_elastic() {
    check_regimes("wall e=1", |r| wall_impact(1.0, r, CONSISTENT));
}

#[test]
fn sphere_on_rigid_plane_inelastic() {
    check_regimes("wall e=0.5", |r| wall_impact(0.5, r, CONSISTENT));
}

#[test]
fn two_spheres_elastic() {
    check_regimes("pair e=1", |r| pair_impact(1.0, r, CONSISTENT));
}

#[test]
fn two_spheres_inelastic() {
    check_regimes("pair e=0.5", |r| pair_impact(0.5, r, CONSISTENT));
}

/// The LIGGGHTS law lets the damped normal force pull before separation and caps friction with
/// `mu |F_n|`, so in gross sliding it gives more tangential impulse than Coulomb's `mu J_n`; the
/// calibrated (clamped) law does not. Elastic impacts are the same in both.
#[test]
fn liggghts_law_adds_tensile_phase_friction() {
    let liggghts = wall_impact(0.5, 6.0, ContactVariant::Liggghts);
    let calibrated = wall_impact(0.5, 6.0, CONSISTENT);
    let elastic = wall_impact(1.0, 6.0, ContactVariant::Liggghts);
    println!(
        "sliding J_t/(mu J_n) at e=0.5: liggghts {:.4}, consistent {:.4}; at e=1 liggghts {:.4}",
        liggghts.impulse_over_sliding,
        calibrated.impulse_over_sliding,
        elastic.impulse_over_sliding
    );
    assert!(liggghts.impulse_over_sliding > 1.05);
    assert!((calibrated.impulse_over_sliding - 1.0).abs() < 0.02);
    assert!((elastic.impulse_over_sliding - 1.0).abs() < 0.02);
}
