//! The mass-spring membrane against thin-shell theory, its coupling to the spheres (force
//! balance through the barycentric spreading) and containment under the full vacuum.

use integration_tests::{material, table};
use sim_core::dem::{
    DemSettings, DemWorld, Isa, KinematicSphere, Particles, Vec3, VectorInstructions,
};
use sim_core::membrane::{
    icosphere, lattice_spring_constant, EvacuatedSide, Membrane, MembraneSpec,
};
use sim_core::scene::hollow_sphere::flatness;
use sim_core::scene::{pack_shell, ShellPackingSpec};

fn spec(radius: f64, level: u32, side: EvacuatedSide) -> MembraneSpec {
    MembraneSpec {
        center: [0.0; 3],
        radius,
        level,
        thickness: 3e-4,
        youngs_modulus: 1.25e6,
        poisson_ratio: 0.33,
        density: 1000.0,
        spring_damping_ratio: 1.0,
        bending_scale: 1.0,
        evacuated_side: side,
        material: "latex".into(),
    }
}

/// A dense seeded packing of spheres of radius `r` filling a level-3 bag of radius `bag_r`, m.
fn bag_fill(bag_r: f64, r: f64) -> sim_core::scene::Packing {
    pack_shell(&ShellPackingSpec {
        center: [0.0; 3],
        inner_radius: 0.0,
        outer_radius: bag_r * flatness(3) * (1.0 - 1e-4),
        particle_radius: r,
        seed: 11,
    })
    .unwrap()
}

fn no_gravity() -> DemSettings {
    DemSettings {
        gravity: Vec3::zeros(),
        ..DemSettings::default()
    }
}

/// Thin-shell membrane theory: a sphere of radius R, in-plane stiffness E t and Poisson's ratio
/// nu under internal pressure p expands by w = p R^2 (1 - nu) / (2 E t). The triangular spring
/// lattice has E t = 2 k / sqrt 3 and nu = 1/3, so w = p R^2 / (2 sqrt(3) k).
#[test]
fn pressurised_membrane_reaches_the_thin_shell_deflection_and_converges_with_level() {
    let (radius, p) = (0.034, 100.0);
    let k = lattice_spring_constant(3e-4, 1.25e6);
    let theory = p * radius * radius / (2.0 * 3f64.sqrt() * k);
    let mut errors = Vec::new();
    let mut deflections = Vec::new();
    for level in [2, 3, 4] {
        // Overpressure inside = the outside "evacuated": the load points outwards.
        let m = Membrane::new(&spec(radius, level, EvacuatedSide::Outside), 0, "m").unwrap();
        let contacts = table(vec![material(1e7, 0.3, 0.5, 0.5, 1000.0)]);
        let mut w = DemWorld::with_boundaries(
            Particles::default(),
            vec![],
            vec![m],
            vec![],
            contacts,
            no_gravity(),
        )
        .unwrap();
        w.set_pressure_difference(0, p).unwrap();
        let dt = w.time_step();
        // About 120 ms: many periods of the breathing mode (about 3.5 ms).
        let steps = (0.12 / dt) as u64;
        w.run(steps).unwrap();
        let r0 = w.membranes()[0].mean_radius(&Vec3::zeros());
        w.run(steps / 10).unwrap();
        let r1 = w.membranes()[0].mean_radius(&Vec3::zeros());
        let deflection = r1 - radius;
        let err = deflection / theory - 1.0;
        println!(
            "level {level}: dt {dt:.3e} s, {steps} steps, deflection {deflection:.6e} m vs \
             theory {theory:.6e} m: error {err:+.4}; drift over the last 10 %: {:.2e} m; KE {:.2e} J",
            r1 - r0,
            w.kinetic_energy()
        );
        assert!((r1 - r0).abs() < 1e-3 * theory, "not at rest");
        errors.push(err.abs());
        deflections.push(deflection);
    }
    // The irregular icosphere lattice is slightly softer than the equilateral one the spring
    // rule assumes; the deflection converges (successive changes shrink) to within 5 %.
    let changes = [
        (deflections[1] - deflections[0]).abs(),
        (deflections[2] - deflections[1]).abs(),
    ];
    println!("changes between levels: {changes:?} m");
    assert!(
        errors[1] < 0.05,
        "level 3 error {} (tolerance 5 %)",
        errors[1]
    );
    assert!(
        errors[2] < 0.05,
        "level 4 error {} (tolerance 5 %)",
        errors[2]
    );
    assert!(
        changes[1] < 0.5 * changes[0],
        "no convergence with level: {changes:?}"
    );
}

/// A sphere pressed obliquely and spinning against a triangle: the forces on the vertices and
/// on the sphere cancel (Newton's third law through the barycentric spreading), and the torque
/// the vertex forces exert is that of the triangle's contact force at the contact point.
#[test]
fn barycentric_spreading_balances_force_and_torque() {
    let m = Membrane::from_mesh(
        icosphere(1, Vec3::zeros(), 0.05),
        300.0,
        0.0,
        0.3,
        0.0,
        EvacuatedSide::Inside,
        1,
    );
    // Inside the membrane, near triangle 7, off its centroid, overlapping it.
    let [a, b, c] = m.corners(7);
    let normal = (b - a).cross(&(c - a)).normalize();
    let point = a * 0.5 + b * 0.3 + c * 0.2;
    let r = 0.004;
    let centre = point - normal * (r - 2e-5);
    let mut particles = Particles::default();
    particles.push(centre, r, 1000.0, 0);
    // Approaching the triangle and sliding along it.
    particles.velocity[0] = normal * 0.05 + (b - a).normalize() * 0.3;
    particles.angular_velocity[0] = Vec3::new(5.0, 1.0, -3.0);
    let contacts = table(vec![
        material(1e7, 0.3, 0.5, 0.5, 1000.0),
        material(1e7, 0.3, 0.9, 1.16, 1000.0),
    ]);
    let mut w =
        DemWorld::with_boundaries(particles, vec![], vec![m], vec![], contacts, no_gravity())
            .unwrap();
    // One step so that the tangential history is non-zero.
    w.step().unwrap();
    assert_eq!(w.diagnostics().membrane_contacts, 1);
    let mem = &w.membranes()[0];
    let f_vertices: Vec3 = mem.forces().iter().sum();
    let f_sphere = w.particles().force[0];
    // The springs pull too once the vertices moved: subtract them by evaluating the contact
    // alone is not possible from outside, so compare with the spring-free share instead: the
    // springs and hinges exert no net force, so the sums must still cancel.
    let scale = f_sphere.norm();
    println!("sphere force {f_sphere:?} N, vertex sum {f_vertices:?} N");
    assert!(scale > 0.0);
    assert!((f_vertices + f_sphere).norm() < 1e-12 * scale);
    // Torque about the origin: the vertex forces act like -F at the contact point x_c; with the
    // sphere's own torque the total is (r - d) n x F_t, the lever-arm defect every DEM contact
    // has (the sphere's arm is r, the contact point sits at d = r - overlap).
    let x = mem.positions();
    let torque_vertices: Vec3 = x.iter().zip(mem.forces()).map(|(p, f)| p.cross(f)).sum();
    let p = w.particles();
    let torque_sphere = p.position[0].cross(&p.force[0]) + p.torque[0];
    let total = torque_vertices + torque_sphere;
    let tri = w.membranes()[0].corners(7);
    let n = (tri[1] - tri[0]).cross(&(tri[2] - tri[0])).normalize();
    let overlap = r - (p.position[0] - tri[0]).dot(&n).abs();
    let f_t = p.force[0] - n * p.force[0].dot(&n);
    let defect = (overlap * f_t.norm()).max(1e-300);
    println!(
        "net torque {:.3e} N m, lever-arm defect bound {defect:.3e} N m",
        total.norm()
    );
    assert!(total.norm() <= defect * 1.01 + 1e-15 * scale);
}

/// A bag (r = 0.02 m, 1280 triangles) filled by the seeded packing procedure, evacuated to
/// 90 kPa (ramped over the first fifth), 1e5 steps: no sphere leaves the bag and the membrane
/// does not cross itself.
#[test]
fn membrane_bag_contains_its_spheres_under_full_vacuum_for_1e5_steps() {
    let bag_r = 0.02;
    let m = Membrane::new(&spec(bag_r, 3, EvacuatedSide::Inside), 1, "bag").unwrap();
    let r = 0.002;
    let packing = bag_fill(bag_r, r);
    let mut particles = Particles::default();
    for x in &packing.positions {
        particles.push(*x, r, 2500.0, 0);
    }
    let count = particles.len();
    let contacts = table(vec![
        material(1e8, 0.245, 0.5, 0.16, 2500.0),
        material(1e8, 0.245, 0.926, 1.16, 2500.0),
    ]);
    let mut w =
        DemWorld::with_boundaries(particles, vec![], vec![m], vec![], contacts, no_gravity())
            .unwrap();
    let steps = 100_000u64;
    let ramp = steps / 5;
    let chunk = 500;
    let mut worst_winding = f64::INFINITY;
    for s in (0..steps).step_by(chunk as usize) {
        let dp = 9e4 * ((s as f64) / ramp as f64).min(1.0);
        w.set_pressure_difference(0, dp).unwrap();
        w.run(chunk).unwrap();
        let mem = &w.membranes()[0];
        for x in &w.particles().position {
            worst_winding = worst_winding.min(mem.winding_number(x));
        }
        assert!(
            worst_winding > 0.5,
            "a sphere left the bag by step {}",
            s + chunk
        );
    }
    let d = w.diagnostics();
    let mem = &w.membranes()[0];
    println!(
        "{count} spheres (fraction {:.3}), dt {:.3e} s, {steps} steps: smallest winding number \
         {worst_winding:.6}, volume {:.4e} m^3 (start {:.4e}), peak overlap/r {:.4}, membrane \
         contacts {}, self-intersection {:?}, list builds {}",
        packing.volume_fraction,
        w.time_step(),
        mem.volume(),
        4.0 / 3.0 * std::f64::consts::PI * bag_r.powi(3),
        d.peak_overlap_ratio,
        d.membrane_contacts,
        d.self_intersection,
        d.membrane_list_builds
    );
    assert!(d.self_intersection.is_none());
    assert!(d.invalid_overlap.is_none(), "{:?}", d.invalid_overlap);
    assert!(
        d.membrane_contacts > count / 4,
        "the membrane presses on the spheres"
    );
}

/// A vertex driven through the opposite side of its own membrane is reported as a
/// self-intersection (and stops the run with the stop policy).
#[test]
fn a_vertex_crossing_its_membrane_is_reported() {
    // Nearly slack springs, so the vertex flies through the centre to the far side.
    let m = Membrane::from_mesh(
        icosphere(2, Vec3::zeros(), 0.02),
        1e-3,
        0.0,
        0.3,
        0.0,
        EvacuatedSide::Inside,
        0,
    );
    let contacts = table(vec![material(1e7, 0.3, 0.5, 0.5, 1000.0)]);
    let settings = DemSettings {
        time_step: Some(1e-5),
        overlap_policy: sim_core::dem::OverlapPolicy::Stop,
        skin: 0.002,
        ..no_gravity()
    };
    let mut w = DemWorld::with_boundaries(
        Particles::default(),
        vec![],
        vec![m],
        vec![],
        contacts,
        settings,
    )
    .unwrap();
    // Aim at the centroid of the triangle most nearly opposite (the antipode is a vertex, where
    // the crossing would be on triangle edges).
    let mem = &w.membranes()[0];
    let x0 = mem.positions()[0];
    let target = (0..mem.triangles().len())
        .map(|t| mem.corners(t).iter().sum::<Vec3>() / 3.0)
        .min_by(|a, b| a.dot(&x0).total_cmp(&b.dot(&x0)))
        .unwrap();
    w.set_vertex_velocity(0, 0, (target - x0).normalize() * 10.0)
        .unwrap();
    // 0.04 m at 10 m/s: the far side is reached after about 400 steps.
    let err = w.run(1000).unwrap_err();
    println!("{err} (after {} steps)", w.step_count());
    assert!(
        matches!(
            err,
            sim_core::SimError::SelfIntersection {
                membrane: 0,
                vertex: 0,
                ..
            }
        ),
        "{err:?}"
    );
    let event = w.diagnostics().self_intersection.expect("recorded");
    assert!(
        (380..=420).contains(&event.step),
        "crossing at step {}",
        event.step
    );
}

/// A kinematic sphere pressed into a membrane from inside measures a load equal and opposite to
/// the force the membrane vertices receive.
#[test]
fn kinematic_sphere_load_balances_the_membrane() {
    let m = Membrane::new(&spec(0.02, 2, EvacuatedSide::Outside), 1, "inner").unwrap();
    let object = KinematicSphere {
        center: Vec3::new(0.0, 0.0, 0.0005),
        velocity: Vec3::zeros(),
        radius: 0.0199,
        material: 0,
        touches_spheres: true,
    };
    let contacts = table(vec![
        material(2.8e9, 0.38, 0.67, 1.2, 1000.0),
        material(1e8, 0.245, 0.926, 1.16, 1000.0),
    ]);
    let w = DemWorld::with_boundaries(
        Particles::default(),
        vec![],
        vec![m],
        vec![object],
        contacts,
        no_gravity(),
    )
    .unwrap();
    let load = w.object_loads()[0];
    let vertices: Vec3 = w.membranes()[0].forces().iter().sum();
    println!(
        "load {:?} N over {} contacts, vertex sum {vertices:?} N",
        load.force, load.contacts
    );
    assert!(load.contacts > 0);
    assert!(
        load.force.z < 0.0,
        "pushed up into the top: the membrane pushes it down"
    );
    assert!((load.force + vertices).norm() < 1e-12 * load.normal_force_sum);
}

/// A bag hanging from its pinned top cap under gravity: the pinned vertices stay where they are,
/// and at rest the mount carries the weight of the free membrane, `F_mount = m_free g`.
#[test]
fn a_bag_hanging_from_its_mount_passes_its_weight_to_the_mount() {
    let mut m = Membrane::new(&spec(0.04, 2, EvacuatedSide::Inside), 0, "bag").unwrap();
    let cap: Vec<usize> = (0..m.positions().len())
        .filter(|&v| m.positions()[v].z >= 0.04 * 60f64.to_radians().cos() - 1e-12)
        .collect();
    m.pin(&cap).unwrap();
    assert!(cap.iter().all(|&v| m.is_pinned(v)));
    assert!((0..m.positions().len()).all(|v| m.is_pinned(v) == cap.contains(&v)));
    let start: Vec<Vec3> = m.positions().to_vec();
    let free_mass: f64 = (0..m.positions().len())
        .filter(|v| !cap.contains(v))
        .map(|v| m.masses()[v])
        .sum();
    let mut w = DemWorld::with_boundaries(
        Particles::default(),
        vec![],
        vec![m],
        vec![],
        table(vec![material(1e7, 0.3, 0.5, 0.5, 1000.0)]),
        DemSettings::default(),
    )
    .unwrap();
    w.run(40_000).unwrap();
    let m = &w.membranes()[0];
    let mount = m.mount_force();
    let weight = free_mass * 9.81;
    let sag = start
        .iter()
        .zip(m.positions())
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    println!(
        "{} pinned vertices; mount force {mount:?} N vs free weight {weight:.4e} N; largest sag \
         {sag:.3e} m; kinetic energy {:.2e} J",
        cap.len(),
        w.kinetic_energy()
    );
    for &v in &cap {
        assert_eq!(m.positions()[v], start[v], "pinned vertex {v} moved");
    }
    assert!(sag > 1e-6, "the free membrane sags");
    let rel = -mount.z / weight - 1.0;
    println!("relative difference {rel:.2e} (tolerance 1e-4)");
    assert!(rel.abs() < 1e-4, "mount carries the weight");
    assert!(mount.x.abs() + mount.y.abs() < 1e-3 * weight);
}

/// The membrane coupling on several threads: a bag of spheres under vacuum with an object
/// pressed into its bottom, built with 1, 2 and 3 threads. The first force evaluation (at
/// construction) agrees to rounding (the threads sum the vertex forces in another order), and
/// a run repeated on the same thread count is bit-identical, whichever instruction set the hot
/// loops run with (the CPU's best or the baseline).
#[test]
fn membrane_coupling_on_threads_agrees_with_one_thread_and_is_deterministic() {
    let bag_r = 0.02;
    let r = 0.002;
    let packing = bag_fill(bag_r, r);
    let build_with = |threads: usize, vector_instructions: VectorInstructions| {
        let m = Membrane::new(&spec(bag_r, 3, EvacuatedSide::Inside), 1, "bag").unwrap();
        let mut particles = Particles::default();
        // Spread out by 4 %, so the outer spheres press into the membrane from the start.
        for x in &packing.positions {
            particles.push(*x * 1.04, r, 2500.0, 0);
        }
        // Its top 1 mm into the membrane's lowest vertex.
        let object = KinematicSphere {
            center: Vec3::new(0.0, 0.0, -bag_r - 0.008 + 1e-3),
            velocity: Vec3::new(0.0, 0.0, 0.01),
            radius: 0.008,
            material: 2,
            touches_spheres: true,
        };
        let contacts = table(vec![
            material(1e8, 0.245, 0.5, 0.16, 2500.0),
            material(1e8, 0.245, 0.926, 1.16, 2500.0),
            material(2.8e9, 0.38, 0.67, 1.2, 7800.0),
        ]);
        let mut w = DemWorld::with_boundaries(
            particles,
            vec![],
            vec![m],
            vec![object],
            contacts,
            DemSettings {
                threads,
                vector_instructions,
                ..no_gravity()
            },
        )
        .unwrap();
        // One step under a vacuum, so the pressure loads are in the compared forces.
        w.set_pressure_difference(0, 5e4).unwrap();
        w.step().unwrap();
        w
    };
    let build = |threads| build_with(threads, VectorInstructions::Auto);
    let one = build(1);
    let d = one.diagnostics();
    println!(
        "{} spheres, {} membrane contacts, {} object contacts",
        one.particles().len(),
        d.membrane_contacts,
        d.object_contacts
    );
    assert!(d.membrane_contacts > 50 && d.object_contacts > 0);
    let scale = one.membranes()[0]
        .forces()
        .iter()
        .chain(&one.particles().force)
        .map(|f| f.norm())
        .fold(0.0, f64::max);
    for threads in [2, 3] {
        let w = build(threads);
        assert_eq!(w.diagnostics().membrane_contacts, d.membrane_contacts);
        assert_eq!(w.diagnostics().object_contacts, d.object_contacts);
        let worst = |a: &[Vec3], b: &[Vec3]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).norm())
                .fold(0.0, f64::max)
        };
        let vertex = worst(one.membranes()[0].forces(), w.membranes()[0].forces());
        let sphere = worst(&one.particles().force, &w.particles().force);
        let load = (one.object_loads()[0].force - w.object_loads()[0].force).norm();
        println!(
            "{threads} threads: largest difference from 1 thread, vertex forces {vertex:.2e} N, \
             sphere forces {sphere:.2e} N, object load {load:.2e} N (largest force {scale:.3e} N)"
        );
        for diff in [vertex, sphere, load] {
            assert!(diff <= 1e-12 * scale, "{diff:.3e} against {scale:.3e}");
        }
        // The threads sum the vertex forces in another order: the split did run (the bag's
        // 865 pairs + 960 of spring work are above `PARALLEL_MIN_WORK`).
        assert!(vertex > 0.0, "the contacts ran on one thread");
    }
    let state = |threads: usize, choice| {
        let mut w = build_with(threads, choice);
        w.run(300).unwrap();
        let bits = |v: &[Vec3]| -> Vec<u64> {
            v.iter()
                .flat_map(|x| x.iter().map(|c| c.to_bits()))
                .collect()
        };
        let mut s = bits(&w.particles().position);
        s.extend(bits(w.membranes()[0].positions()));
        s.extend(bits(&[w.object_loads()[0].force]));
        s
    };
    let a = state(2, VectorInstructions::Auto);
    for (threads, choice) in [
        (2, VectorInstructions::Auto),
        (2, VectorInstructions::Baseline),
    ] {
        let b = state(threads, choice);
        let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        println!(
            "2 threads, 300 steps, {} against {:?}: {differing} of {} state words differ",
            Isa::detect(),
            choice,
            a.len()
        );
        assert_eq!(differing, 0);
    }
    let (a, b) = (
        state(1, VectorInstructions::Auto),
        state(1, VectorInstructions::Baseline),
    );
    let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    println!("1 thread, 300 steps, best against baseline: {differing} state words differ");
    assert_eq!(differing, 0);
}

/// The membrane has no thickness: a grain pressed onto its inside and an object pressed onto
/// its outside at the same spot overlap through it. With `touches_spheres` they then touch,
/// with the grain's friction; without it, the object's only contacts are the membrane's
/// triangles (README, "Contacts through the membrane").
#[test]
fn an_object_reaches_grains_through_the_membrane_only_if_it_touches_spheres() {
    let bag_r = 0.02;
    let (r, big_r) = (0.002, 0.008);
    let build = |touches_spheres: bool| {
        let m = Membrane::new(&spec(bag_r, 2, EvacuatedSide::Inside), 1, "bag").unwrap();
        let lowest =
            m.positions()
                .iter()
                .copied()
                .fold(Vec3::new(0.0, 0.0, f64::INFINITY), |a, x| {
                    if x.z < a.z {
                        x
                    } else {
                        a
                    }
                });
        // The grain 0.2 mm into the lowest vertex from inside, the object 0.2 mm from outside.
        let mut particles = Particles::default();
        particles.push(lowest + Vec3::new(0.0, 0.0, r - 2e-4), r, 2500.0, 0);
        let object = KinematicSphere {
            center: lowest - Vec3::new(0.0, 0.0, big_r - 2e-4),
            velocity: Vec3::zeros(),
            radius: big_r,
            material: 2,
            touches_spheres,
        };
        let contacts = table(vec![
            material(1e8, 0.245, 0.5, 0.16, 2500.0),
            material(1.25e6, 0.33, 0.926, 1.16, 1000.0),
            material(2.8e9, 0.38, 0.67, 1.2, 7800.0),
        ]);
        DemWorld::with_boundaries(
            particles,
            vec![],
            vec![m],
            vec![object],
            contacts,
            no_gravity(),
        )
        .unwrap()
    };
    let (through, apart) = (build(true), build(false));
    let (lt, la) = (through.object_loads()[0], apart.object_loads()[0]);
    println!(
        "object contacts: {} touching spheres (normal forces {:.4} N), {} not ({:.4} N); the \
         grain's force {:.4} N against {:.4} N",
        lt.contacts,
        lt.normal_force_sum,
        la.contacts,
        la.normal_force_sum,
        through.particles().force[0].norm(),
        apart.particles().force[0].norm()
    );
    // The same triangles touch the object either way; with spheres, the grain is one more.
    assert!(la.contacts > 0, "the object touches the membrane");
    assert_eq!(lt.contacts, la.contacts + 1);
    // The overlap through the membrane is 0.4 mm, and the grain contact is the stiffer one.
    assert!(lt.normal_force_sum > 2.0 * la.normal_force_sum);
    // Without it the grain feels only the membrane, which pushes it up, into the bag.
    let f = apart.particles().force[0];
    assert!(
        f.z > 0.0 && f.z > 10.0 * f.x.abs().max(f.y.abs()),
        "grain force {f:?}"
    );
}
