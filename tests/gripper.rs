//! The gripping scene and the grip process (paper sections 2 and 3.2): a coarse DEM cycle end to
//! end, the analytic fidelity against Eq. 8, and the refusal of bad process parameters.

use std::path::Path;
use std::time::Instant;

use sim_core::continuum::{counterpressure, holding_force, CRITICAL_FRICTION};
use sim_core::grip::{Fidelity, Phase};
use sim_core::scene::settled_file::{self, SettledOrigin};
use sim_core::scene::GripperSpec;

fn scene(name: &str) -> GripperSpec {
    GripperSpec::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../params")
            .join(name),
    )
    .expect("gripper scene loads")
}

#[test]
fn bad_process_parameters_are_refused_before_anything_runs() {
    type Break = fn(&mut GripperSpec);
    let cases: [(&str, Break); 4] = [
        // Deeper than the bag (r = 0.04 m).
        ("gripper.process.indentation_depth", |s| {
            s.process.indentation_depth = 0.05
        }),
        ("gripper.process.immersion_speed", |s| {
            s.process.immersion_speed = -0.01
        }),
        ("gripper.process.pull_speed", |s| {
            s.process.pull_speed = f64::INFINITY
        }),
        // Shorter than approach gap + indentation: the object could not be released.
        ("gripper.process.pull_distance", |s| {
            s.process.pull_distance = 0.01
        }),
    ];
    for (field, break_it) in cases {
        let mut spec = scene("gripper_eps_free.yaml");
        break_it(&mut spec);
        let started = Instant::now();
        let err = spec
            .grip(Fidelity::Coarse, 1, &mut |_, _| {
                panic!("the run must not start")
            })
            .expect_err("refused");
        let msg = err.to_string();
        println!("{field}: {msg} ({:.3} s)", started.elapsed().as_secs_f64());
        assert!(msg.contains(field), "{msg}");
        assert!(msg.contains("valid range"), "{msg}");
        // Refused at validation: no packing, no stepping.
        assert!(started.elapsed().as_secs_f64() < 1.0);
        let err = spec
            .grip(Fidelity::Analytic, 1, &mut |_, _| {})
            .expect_err("refused");
        assert!(err.to_string().contains(field));
    }
}

#[test]
fn bad_fidelity_fields_are_refused_with_the_field_and_range() {
    type Break = fn(&mut GripperSpec);
    let cases: [(&str, &str, Break); 9] = [
        ("gripper.membrane_surface.grain_friction", "[0, inf)", |s| {
            s.membrane_surface.grain_friction = Some(-0.1)
        }),
        ("gripper.membrane_surface.grain_friction", "[0, inf)", |s| {
            s.membrane_surface.grain_friction = Some(f64::NAN)
        }),
        // Fluidizing can only lower the grains' friction (0.16).
        ("gripper.fluidized_friction", "[0, 0.16]", |s| {
            s.fluidized_friction = Some(0.5)
        }),
        ("gripper.membrane_slack", "[0.8, 1.5]", |s| {
            s.membrane_slack = Some(2.0)
        }),
        ("gripper.membrane_slack", "[0.8, 1.5]", |s| {
            s.membrane_slack = Some(f64::NAN)
        }),
        ("gripper.time_step_fraction", "(0, 1]", |s| {
            s.time_step_fraction = Some(0.0)
        }),
        ("gripper.time_step_fraction", "null when", |s| {
            s.time_step = Some(1e-6);
            s.time_step_fraction = Some(0.2);
        }),
        ("gripper.process_mass_scale", "[1, 1e6]", |s| {
            s.process_mass_scale = 0.5
        }),
        ("gripper.process_mass_scale", "[1, 1e6]", |s| {
            s.process_mass_scale = f64::NAN
        }),
    ];
    for (field, range, break_it) in cases {
        let mut spec = scene("gripper_eps_free.yaml");
        break_it(&mut spec);
        let msg = spec
            .grip(Fidelity::Medium, 1, &mut |_, _| {
                panic!("the run must not start")
            })
            .expect_err("refused")
            .to_string();
        println!("{field}: {msg}");
        assert!(msg.contains(field) && msg.contains(range), "{msg}");
    }
}

#[test]
fn analytic_fidelity_gives_eq_8_above_the_critical_friction_and_nothing_below() {
    let base = scene("gripper_eps_free.yaml");
    for mu in [
        0.3,
        CRITICAL_FRICTION * 0.999,
        CRITICAL_FRICTION * 1.001,
        1.16,
    ] {
        let mut spec = base.clone();
        spec.membrane_surface.friction = mu;
        let r = spec.grip(Fidelity::Analytic, 1, &mut |_, _| {}).unwrap();
        let phases: Vec<Phase> = r.phases.iter().map(|b| b.phase).collect();
        assert_eq!(phases, Phase::ALL.to_vec());
        assert!(r.valid());
        let p_c = counterpressure(
            spec.bag_radius / spec.object_radius,
            spec.bulk_poisson_ratio,
            spec.process.vacuum_pressure,
        );
        let eq8 = holding_force(spec.object_radius, p_c, mu);
        println!(
            "mu {mu:.4}: holding {:.6} N, Eq. 8 {eq8:.6} N (p_c {p_c:.1} Pa)",
            r.holding_force
        );
        if mu < CRITICAL_FRICTION {
            assert!(eq8 < 0.0);
            assert_eq!(r.holding_force, 0.0);
        } else {
            assert!(eq8 > 0.0);
            assert!((r.holding_force - eq8).abs() <= 1e-3 * eq8);
        }
    }
}

#[test]
fn a_coarse_soft_grip_runs_every_phase_in_order() {
    let spec = scene("gripper_eps_free.yaml");
    let started = Instant::now();
    let r = spec.grip(Fidelity::Coarse, 2, &mut |_, _| {}).unwrap();
    let wall = started.elapsed().as_secs_f64();
    let volume_at = |phase: Phase| {
        r.signal
            .iter()
            .find(|s| s.phase == phase)
            .map_or(f64::NAN, |s| s.bag_volume)
    };
    println!(
        "coarse soft grip: {} spheres, {} steps, {wall:.1} s; phases {:?}",
        r.particles, r.steps, r.phases
    );
    println!(
        "holding {:.4} N (continuum {:.3} N), lifting before pull {:.4} N, contact {:?} -> {:?}, \
         bag volume {:.4e} -> {:.4e} m^3 over the evacuation, peak overlap {:.3}, failure {:?}",
        r.holding_force,
        r.continuum_holding_force,
        r.lifting_force_before_pull,
        r.contact_established,
        r.contact_lost,
        volume_at(Phase::Evacuation),
        volume_at(Phase::Pull),
        r.peak_overlap_ratio,
        r.failure
    );
    assert!(r.failure.is_none());
    assert!(!r.self_intersection);
    let phases: Vec<Phase> = r.phases.iter().map(|b| b.phase).collect();
    assert_eq!(phases, Phase::ALL.to_vec());
    assert!(r.phases.windows(2).all(|w| w[0].time < w[1].time));
    // Contact is established while pushing in, and lost again by the end.
    let established = r.contact_established.expect("contact established");
    let immersion = r.phase_start(Phase::Immersion).unwrap();
    let relaxation = r.phase_start(Phase::Relaxation).unwrap();
    assert!(established >= immersion && established < relaxation);
    let lost = r.contact_lost.expect("contact lost");
    assert!(lost > established && r.released);
    // The object was pushed in: the load cell read a compressive force in the immersion.
    let pushed = r
        .periods()
        .filter(|(phase, _)| *phase == Phase::Immersion)
        .map(|(_, s)| s.force_z)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(pushed > 0.1, "largest immersion force {pushed} N");
    // The vacuum shrinks the soft fill.
    assert!(volume_at(Phase::Pull) < 0.95 * volume_at(Phase::Evacuation));
    assert!(r.holding_force.is_finite() && r.holding_force >= 0.0);
    // The wrap angle is a DEM measurement: 0 before the object arrives, finite throughout.
    let first = &r.signal[0];
    assert_eq!(
        first.wrap_angle_deg, 0.0,
        "no vertex is near the object at the start"
    );
    assert!(r
        .signal
        .iter()
        .all(|s| (0.0..=180.0).contains(&s.wrap_angle_deg)));
    // The contact profile before the pull is the load of the last evacuation period, which the
    // first sample of the pull reads: its bands sum to that reading.
    let before = r.profile_before_pull().expect("a profile before the pull");
    let first_pull = r.signal.iter().find(|s| s.phase == Phase::Pull).unwrap();
    let banded: f64 = before.force_z.iter().sum();
    println!(
        "profile before the pull (t = {:.4} s): bands sum to {banded:.6} N against the reading \
         {:.6} N; normal force by band {:?} N",
        before.time, first_pull.force_z, before.normal_force
    );
    assert!((banded + first_pull.force_z).abs() <= 1e-9 * (1.0 + first_pull.force_z.abs()));
    assert!(before
        .normal_force
        .iter()
        .all(|f| f.is_finite() && *f >= 0.0));
    assert_eq!(before.time, first_pull.time);
    match r.profile_at_holding_force() {
        Some(p) => {
            let held = p.force_z.iter().sum::<f64>();
            println!(
                "profile at the holding force: {held:.6} N against {:.6} N",
                r.holding_force
            );
            assert!((held - r.holding_force).abs() <= 1e-9 * (1.0 + r.holding_force));
        }
        None => assert_eq!(r.holding_force, 0.0, "a holding force has its profile"),
    }
}

/// The coarse glass fill of seed 3 folds its bag through itself under the vacuum (README,
/// "Fidelity levels"): the process must stop when the enclosed volume changes sign. Without
/// the check it ran on for four more control periods, and its lifting force read 43 kN.
#[test]
fn a_bag_turned_inside_out_stops_the_process_before_the_blow_up() {
    let mut spec = scene("gripper_glass_free.yaml");
    spec.seed = 3;
    let r = spec.grip(Fidelity::Coarse, 1, &mut |_, _| {}).unwrap();
    let largest = r.signal.iter().map(|s| s.force_z.abs()).fold(0.0, f64::max);
    let smallest_volume = r
        .signal
        .iter()
        .map(|s| s.bag_volume)
        .fold(f64::INFINITY, f64::min);
    println!(
        "coarse glass seed 3: failure {:?}; {} samples, largest |load| {largest:.3} N, smallest \
         bag volume {smallest_volume:.3e} m^3, lifting before pull {:.3} N",
        r.failure,
        r.signal.len(),
        r.lifting_force_before_pull
    );
    let failure = r.failure.as_deref().expect("the run fails");
    assert!(failure.contains("turned inside out"), "{failure}");
    assert!(!r.valid());
    assert!(smallest_volume > 0.0, "no sample of an inverted bag");
    // The load had grown to 1.4 kN in the period before the bag burst and turned: the flags,
    // not the signal, tell the blow-up. But no lift is read from it any more.
    assert!(
        r.lifting_force_before_pull < 100.0,
        "lifting force {} N",
        r.lifting_force_before_pull
    );
    assert_eq!(r.holding_force, 0.0);
}

#[test]
fn the_grain_membrane_friction_mixes_by_the_rule_unless_the_scene_sets_it() {
    let mut spec = scene("gripper_eps_free.yaml").at_fidelity(Fidelity::Coarse);
    let packing = spec.pack().expect("packing");
    let pairs = |spec: &GripperSpec| {
        let rig = spec.rig(&packing, 1, &mut |_, _| {}).expect("rig");
        assert!(rig.failure.is_none(), "{:?}", rig.failure);
        let t = rig.world.contact_table();
        // Materials: 0 grain, 1 membrane, 2 object.
        let (gm, mg, om) = (t.get(0, 1), t.get(1, 0), t.get(2, 1));
        println!(
            "grain-membrane mu {} (reverse {}), e {}; object-membrane mu {}",
            gm.friction, mg.friction, gm.restitution, om.friction
        );
        assert_eq!(gm, mg, "the table is symmetric");
        (gm.friction, gm.restitution, om.friction)
    };
    // The rule: the smaller friction and restitution of grain (0.16, 0.5) and membrane (1.16, 0.926).
    assert_eq!(pairs(&spec), (0.16, 0.5, 1.16));
    spec.membrane_surface.grain_friction = Some(1.16);
    assert_eq!(pairs(&spec), (1.16, 0.5, 1.16));
}

/// The wrap angle of a sphere by vertices: a cap of half-angle a gives a, a ring on the
/// equator 90, and vertices more than 5 % of the radius off the surface do not count.
#[test]
fn the_wrap_angle_is_the_polar_angle_of_the_lowest_touching_vertex() {
    use sim_core::dem::Vec3;
    use sim_core::scene::gripper::wrap_angle_deg;
    let (c, r) = (Vec3::new(0.01, -0.02, 0.03), 0.01);
    let at = |polar_deg: f64, azimuth_deg: f64, distance: f64| {
        let (p, a) = (polar_deg.to_radians(), azimuth_deg.to_radians());
        c + Vec3::new(p.sin() * a.cos(), p.sin() * a.sin(), p.cos()) * distance
    };
    let cap: Vec<Vec3> = (0..12)
        .flat_map(|k| {
            [
                at(10.0, 30.0 * k as f64, r),
                at(33.0, 30.0 * k as f64, 1.01 * r),
            ]
        })
        .collect();
    let a = wrap_angle_deg(&cap, c, r);
    println!("cap to 33 deg: {a:.6} deg");
    assert!((a - 33.0).abs() < 1e-9);
    // A ring at the equator, and one far below the object that is not touching it.
    let mut wrapped = cap.clone();
    wrapped.extend((0..12).map(|k| at(90.0, 30.0 * k as f64, 1.04 * r)));
    wrapped.extend((0..12).map(|k| at(150.0, 30.0 * k as f64, 1.2 * r)));
    let a = wrap_angle_deg(&wrapped, c, r);
    println!("with an equator ring (and an untouching ring at 150 deg): {a:.6} deg");
    assert!((a - 90.0).abs() < 1e-9);
    assert_eq!(wrap_angle_deg(&[at(0.0, 0.0, 2.0 * r)], c, r), 0.0);
}

#[test]
fn a_nodes_control_period_is_whole_steps_and_the_scenes_own_period_is_unchanged() {
    // gripper_sim exchanges state with its controllers once per its own `control_period`
    // (1 ms), not the scene's 0.2 ms: the rig steps the nearest whole number of steps.
    let spec = scene("gripper_eps_free.yaml").at_fidelity(Fidelity::Coarse);
    let packing = spec.pack().unwrap();
    let mut own = spec.rig(&packing, 1, &mut |_, _| {}).unwrap();
    let mut over = spec.rig(&packing, 1, &mut |_, _| {}).unwrap();
    let (dt, period) = (own.world.time_step(), own.period());
    // At a constant pressure difference the hold of advance_over changes nothing.
    let dp = own.world.membranes()[0].pressure_difference();
    for _ in 0..20 {
        let target = own.stage_position() + 0.1 * period; // 0.1 m/s up
        let a = own.advance(target, dp).unwrap();
        let b = over.advance_over(target, dp, period).unwrap();
        assert_eq!(a, b, "the scene's own period through advance_over");
    }
    assert_eq!(own.world.step_count(), over.world.step_count());
    assert_eq!(own.stage_position(), over.stage_position());
    let p = over.period_near(1e-3);
    let n = (p / dt).round();
    println!("dt {dt:.6e} s: the scene's period {period:.6e} s, 1 ms -> {n} steps = {p:.6e} s");
    assert!((p - n * dt).abs() < 1e-18 && (p - 1e-3).abs() <= 0.5 * dt);
    let (before, z) = (over.world.step_count(), over.stage_position());
    // A new pressure difference is reached at the end of the period (a linear hold), not at
    // its start as in advance.
    over.advance_over(z + 0.1 * p, dp + 1000.0, 1e-3).unwrap();
    assert_eq!(over.world.step_count() - before, n as u64);
    assert_eq!(over.world.membranes()[0].pressure_difference(), dp + 1000.0);
    assert!((over.stage_position() - (z + 0.1 * p)).abs() < 1e-12);
    assert_eq!(over.period_near(1e-9), dt, "at least one step");
}

#[test]
fn fluidized_grains_lose_their_friction_until_the_vacuum_and_regain_it() {
    let mut spec = scene("gripper_eps_free.yaml").at_fidelity(Fidelity::Coarse);
    spec.fluidized_friction = Some(0.0);
    let packing = spec.pack().unwrap();
    let mut rig = spec.rig(&packing, 1, &mut |_, _| {}).unwrap();
    let grain_friction =
        |rig: &sim_core::scene::GripperRig| rig.world.contact_table().get(0, 0).friction;
    let membrane_object =
        |rig: &sim_core::scene::GripperRig| rig.world.contact_table().get(1, 2).friction;
    println!(
        "at the start: fluidized {}, grain-grain friction {}, membrane-object {}",
        rig.is_fluidized(),
        grain_friction(&rig),
        membrane_object(&rig)
    );
    assert!(rig.is_fluidized());
    assert_eq!(grain_friction(&rig), 0.0);
    assert_eq!(rig.world.contact_table().get(0, 1).friction, 0.0);
    // The object's contact keeps the paper's 1.16.
    assert_eq!(membrane_object(&rig), 1.16);
    let z = rig.stage_position();
    rig.advance(z, -1000.0).unwrap();
    assert!(rig.is_fluidized(), "overpressure keeps the fill fluidized");
    rig.advance(z, 500.0).unwrap();
    println!(
        "under vacuum: fluidized {}, grain-grain friction {}",
        rig.is_fluidized(),
        grain_friction(&rig)
    );
    assert!(!rig.is_fluidized());
    assert_eq!(grain_friction(&rig), 0.16);
    assert_eq!(membrane_object(&rig), 1.16);
    rig.advance(z, 0.0).unwrap();
    assert!(rig.is_fluidized(), "venting fluidizes again");
    // Without the option nothing switches.
    let plain = scene("gripper_eps_free.yaml").at_fidelity(Fidelity::Coarse);
    let mut rig = plain.rig(&packing, 1, &mut |_, _| {}).unwrap();
    assert!(!rig.is_fluidized());
    let z = rig.stage_position();
    rig.advance(z, -1000.0).unwrap();
    assert_eq!(grain_friction(&rig), 0.16);
    // A table of other materials is refused, and the world keeps its own.
    let one = *rig.world.contact_table().material(0);
    let wrong = sim_core::dem::ContactTable::new(vec![one], &[], Default::default());
    let e = rig.world.set_contact_table(wrong).unwrap_err().to_string();
    println!("refused: {e}");
    assert!(
        e.contains("contact_table") && e.contains("3 materials"),
        "{e}"
    );
    assert_eq!(rig.world.contact_table().len(), 3);
}

/// `weightless_process`: the fill settles under its weight as before (the same settled key,
/// so the same file on disk, and the same settled fill), and the process world has no gravity.
#[test]
fn a_weightless_process_settles_as_before_and_runs_without_gravity() {
    let plain = scene("gripper_eps_free.yaml").at_fidelity(Fidelity::Coarse);
    let mut weightless = plain.clone();
    weightless.weightless_process = true;
    assert_eq!(
        settled_file::key(&plain, 1),
        settled_file::key(&weightless, 1)
    );
    let packing = plain.pack().unwrap();
    let a = plain.rig(&packing, 1, &mut |_, _| {}).unwrap();
    let b = weightless.rig(&packing, 1, &mut |_, _| {}).unwrap();
    println!(
        "process gravity: {:?} m/s^2 as built, {:?} weightless",
        a.world.settings().gravity,
        b.world.settings().gravity
    );
    assert!(a.world.settings().gravity.z < 0.0);
    assert_eq!(b.world.settings().gravity.norm(), 0.0);
    assert_eq!(a.world.particles().position, b.world.particles().position);
    assert_eq!(a.world.particles().velocity, b.world.particles().velocity);
}

/// `process_grain_density`: the fill settles with the scene's grains (the same settled key, so
/// the same file on disk, and the same settled fill), then every grain has the new density's
/// mass and inertia; the membrane and gravity are unchanged, and the step is the new critical
/// step's fraction. A density out of range is refused by name and range.
#[test]
fn a_process_grain_density_settles_as_before_and_runs_with_the_new_grains() {
    let plain = scene("gripper_eps_free.yaml").at_fidelity(Fidelity::Coarse);
    let mut heavy = plain.clone();
    let factor = 80.0;
    heavy.process_grain_density = Some(factor * plain.grain.density);
    heavy.validate().expect("valid");
    assert_eq!(settled_file::key(&plain, 1), settled_file::key(&heavy, 1));
    let packing = plain.pack().unwrap();
    let a = plain.rig(&packing, 1, &mut |_, _| {}).unwrap();
    let b = heavy.rig(&packing, 1, &mut |_, _| {}).unwrap();
    let (pa, pb) = (a.world.particles(), b.world.particles());
    let ratio = pb.mass[0] / pa.mass[0];
    let limits = (a.world.limits(), b.world.limits());
    println!(
        "grain mass x {ratio:.9} (want {factor}); steps {:.6e} -> {:.6e} s, limits {:?} -> {:?}; \
         gravity {:?} -> {:?}",
        a.world.time_step(),
        b.world.time_step(),
        limits.0,
        limits.1,
        a.world.settings().gravity,
        b.world.settings().gravity
    );
    assert_eq!(pa.position, pb.position);
    assert_eq!(pa.velocity, pb.velocity);
    assert!(pa
        .mass
        .iter()
        .zip(&pb.mass)
        .all(|(ma, mb)| (mb / ma - factor).abs() < 1e-12 * factor));
    assert_eq!(
        a.world.membranes()[0].min_vertex_mass(),
        b.world.membranes()[0].min_vertex_mass()
    );
    assert_eq!(a.world.settings().gravity, b.world.settings().gravity);
    assert!((limits.1.rayleigh / limits.0.rayleigh - factor.sqrt()).abs() < 1e-9);
    let fraction = |w: &sim_core::dem::DemWorld| w.time_step() / w.limits().critical();
    assert!((fraction(&a.world) - fraction(&b.world)).abs() < 1e-12);
    assert!(b.world.time_step() > a.world.time_step());
    for bad in [0.0, -1.0, f64::NAN, 2e6 * plain.grain.density] {
        let mut s = plain.clone();
        s.process_grain_density = Some(bad);
        let msg = s.validate().unwrap_err().to_string();
        println!("refused: {msg}");
        assert!(
            msg.contains("gripper.process_grain_density")
                && msg.contains("x gripper.grain.density"),
            "{msg}"
        );
    }
}

/// The shipped gripping scenes (the cup scenes) are the free bag that first shipped under their
/// names with the cup edits and nothing else: so every comparison between the two in the README
/// is of the mount, the stretch and the protocol alone.
#[test]
fn the_shipped_cup_scenes_are_the_free_bag_with_the_cup_edits() {
    for (plain, cup) in [
        ("gripper_eps_free.yaml", "gripper_eps.yaml"),
        ("gripper_glass_free.yaml", "gripper_glass.yaml"),
        ("gripper_sweep_free.yaml", "gripper_sweep.yaml"),
    ] {
        let mut base = scene(plain);
        let cup = scene(cup);
        cup.validate().expect("valid");
        base.mount_angle = 85.0;
        base.membrane_slack = Some(0.9);
        base.process.fluidize_overpressure = 0.0;
        base.process.indentation_depth = 0.04;
        base.process.pull_distance = 0.05;
        base.default_fidelity = Fidelity::Full;
        if plain == "gripper_eps_free.yaml" {
            // The EPS cup scene's grains have EPS's own friction (README, "Grain friction").
            assert_eq!(base.grain.friction, 0.16);
            base.grain.friction = 0.5;
        }
        assert_eq!(base, cup, "{plain} with the cup edits");
    }
    // The friction sweep is the cup sweep with EPS's grain friction, and nothing else.
    let mut sweep = scene("gripper_sweep.yaml");
    let with_friction = scene("gripper_sweep_cup_friction.yaml");
    with_friction.validate().expect("valid");
    assert_eq!(sweep.grain.friction, 0.16);
    sweep.grain.friction = scene("gripper_eps.yaml").grain.friction;
    assert_eq!(
        sweep, with_friction,
        "gripper_sweep.yaml with the EPS friction"
    );
}

/// The fast cup scenes differ from the cup scenes in the protocol alone: the object starts 1 mm
/// below the bag instead of 5 mm and goes in at twice the speed, so the grip process takes fewer
/// steps (README, "A faster protocol", measures what that costs over six packings). The test
/// also checks that the protocol cuts the stage travel time before the relaxation by more than a
/// third, which is what the saving rests on.
#[test]
fn the_fast_cup_scenes_are_the_cup_scenes_with_a_faster_approach() {
    for (cup, fast) in [
        ("gripper_eps.yaml", "gripper_eps_cup_fast.yaml"),
        ("gripper_glass.yaml", "gripper_glass_cup_fast.yaml"),
    ] {
        let mut base = scene(cup);
        let fast = scene(fast);
        fast.validate().expect("valid");
        let travel = |s: &GripperSpec| {
            (s.process.approach_gap + s.process.indentation_depth) / s.process.immersion_speed
        };
        let (slow_s, fast_s) = (travel(&base), travel(&fast));
        println!("{cup}: stage travel into the bag {slow_s:.3} s, fast {fast_s:.3} s");
        assert!(
            fast_s < slow_s * (2.0 / 3.0),
            "{fast_s} s against {slow_s} s"
        );
        base.process.approach_gap = 0.001;
        base.process.immersion_speed = 0.2;
        assert_eq!(base, fast, "{cup} with the faster approach");
    }
}

/// The light sweep scenes are their heavy cup sweeps with EPS's density (30 kg/m^3), nothing
/// else: at EPS's friction 0.5 and at Table 1's 0.16; the weightless sweep scene is the heavy
/// one at 0.16 with `weightless_process`, nothing else; the crossed scenes are the weightless
/// heavy and light sweeps gripping with the other fill's grains (`process_grain_density`).
#[test]
fn the_light_and_weightless_sweep_scenes_are_the_cup_sweeps_with_one_change() {
    for (heavy, light, friction) in [
        (
            "gripper_sweep_cup_friction.yaml",
            "gripper_sweep_cup_friction_light.yaml",
            0.5,
        ),
        ("gripper_sweep.yaml", "gripper_sweep_cup_light.yaml", 0.16),
    ] {
        let mut base = scene(heavy);
        let light_spec = scene(light);
        light_spec.validate().expect("valid");
        println!(
            "{light}: grain density {} kg/m^3 ({heavy}: {}), friction {}",
            light_spec.grain.density, base.grain.density, light_spec.grain.friction
        );
        assert_eq!(
            (base.grain.density, base.grain.friction),
            (2500.0, friction)
        );
        base.grain.density = 30.0;
        assert_eq!(base, light_spec, "{heavy} with 30 kg/m^3");
    }
    // The weightless diagnostic is the heavy cup sweep with its weight off after the settling.
    let mut base = scene("gripper_sweep.yaml");
    let weightless = scene("gripper_sweep_cup_weightless.yaml");
    weightless.validate().expect("valid");
    assert!(!base.weightless_process && weightless.weightless_process);
    base.weightless_process = true;
    assert_eq!(base, weightless, "gripper_sweep.yaml without weight");
    // The crossed test: each weightless fill grips with the other fill's grains, and the two
    // settle as the heavy and the light sweep do (their settled keys are those sweeps').
    for (settled_as, crossed, process_density) in [
        (
            "gripper_sweep_cup_weightless.yaml",
            "gripper_sweep_cup_weightless_light_grains.yaml",
            30.0,
        ),
        (
            "gripper_sweep_cup_light.yaml",
            "gripper_sweep_cup_light_weightless_heavy_grains.yaml",
            2500.0,
        ),
    ] {
        let mut base = scene(settled_as);
        let crossed_spec = scene(crossed);
        crossed_spec.validate().expect("valid");
        assert_eq!(
            settled_file::key(&base, 1),
            settled_file::key(&crossed_spec, 1),
            "{crossed} settles as {settled_as}"
        );
        base.weightless_process = true;
        base.process_grain_density = Some(process_density);
        assert_eq!(
            base, crossed_spec,
            "{settled_as} gripping at {process_density} kg/m^3"
        );
    }
}

/// The coarse cup scene holds the object, so its cycle has a profile at the holding force:
/// the bands of that period sum to the holding force, and the lift is carried by friction
/// beyond what the grains' own friction (0.5, EPS) could give, i.e. by the membrane's (1.16). (The
/// object touches only the membrane by default; the test that it cannot reach the grains
/// through it is in `tests/membrane.rs`. With the old contacts this coarse cycle holds by the
/// membrane's friction too, 1.0 of the normal force at its holding force on 2 threads.)
#[test]
fn the_coarse_cup_grips_holding_profile_sums_to_the_holding_force() {
    let spec = scene("gripper_eps.yaml");
    assert!(!spec.object_touches_grains);
    let grains = spec.grain.friction;
    let r = spec.grip(Fidelity::Coarse, 2, &mut |_, _| {}).unwrap();
    let p = r
        .profile_at_holding_force()
        .expect("the coarse cup scene holds");
    let normal: f64 = p.normal_force.iter().sum();
    let friction: f64 = p.friction_z.iter().sum();
    let lift: f64 = p.force_z.iter().sum();
    println!(
        "coarse cup: holding {:.4} N; at it (t = {:.4} s) normal force {normal:.4} N, friction's \
         z force {friction:.4} N ({:.3} of it; grains alone: at most {grains}), bands sum {lift:.6} N",
        r.holding_force,
        p.time,
        friction / normal
    );
    assert!(r.holding_force > 0.0 && r.failure.is_none());
    assert!((lift - r.holding_force).abs() <= 1e-9 * (1.0 + r.holding_force));
    // The signal says the same: the holding force is the largest pull of the pull's periods,
    // exactly, while the sample that starts the pull reads the last evacuation period.
    let pulled = r
        .periods()
        .filter(|(phase, _)| *phase == Phase::Pull)
        .map(|(_, s)| -s.force_z)
        .fold(f64::NEG_INFINITY, f64::max);
    let at_pull_start = r.signal.iter().find(|s| s.phase == Phase::Pull).unwrap();
    println!(
        "largest pull of the pull's periods {pulled:.6} N; the sample starting the pull reads \
         {:.6} N, the lift before the pull {:.6} N",
        at_pull_start.force_z, r.lifting_force_before_pull
    );
    assert_eq!(pulled, r.holding_force);
    assert!(-at_pull_start.force_z <= r.lifting_force_before_pull);
    assert!(
        friction > grains * normal,
        "friction {friction} N against {grains} x {normal} N"
    );
}

/// Mass scaling lengthens the process step at the default fraction too: with
/// `time_step_fraction` null the process runs at 0.1 of the scaled world's critical step, longer
/// than the unscaled one by s^(2/5) to s^(1/2). (Before, the step stayed the settling world's
/// when the fraction was null: the full-fidelity cup cycle ran at the same 1.81e-6 s with s = 3
/// and s = 10.)
#[test]
fn mass_scaling_lengthens_the_step_at_the_default_fraction() {
    let mut spec = scene("gripper_eps_free.yaml").at_fidelity(Fidelity::Coarse);
    spec.time_step_fraction = None;
    let packing = spec.pack().unwrap();
    let step_at = |scale: f64| {
        let mut s = spec.clone();
        s.process_mass_scale = scale;
        let rig = s.rig(&packing, 1, &mut |_, _| {}).unwrap();
        let critical = rig.world.limits().critical();
        (rig.world.time_step(), critical)
    };
    let (plain, plain_critical) = step_at(1.0);
    let (scaled, scaled_critical) = step_at(10.0);
    let ratio = scaled / plain;
    println!(
        "process step: s = 1 {plain:.4e} s (critical {plain_critical:.4e}), s = 10 {scaled:.4e} s \
         (critical {scaled_critical:.4e}); ratio {ratio:.4} (in [10^0.4 = 2.5119, 10^0.5 = 3.1623])"
    );
    assert_eq!(plain, 0.1 * plain_critical);
    assert_eq!(scaled, 0.1 * scaled_critical);
    assert!(ratio >= 10f64.powf(0.4) - 1e-9 && ratio <= 10f64.sqrt() + 1e-9);
}

/// The settled fill kept on disk (`jamgrip grip --settled`, `gripper_sim`'s `packing_dir`) grips
/// as the fill settled in place, to the last bit, on 1 and 2 threads: the whole result (forces,
/// signal, phases, steps, diagnostics) is equal. The faster protocol, which differs in the
/// process only, shares the file and grips from it as it does after its own settling; another
/// grain modulus or thread count is refused naming the field; a damaged file is refused.
#[test]
fn a_settled_fill_read_from_its_file_grips_bit_for_bit_as_one_settled_in_place() {
    let spec = scene("gripper_eps.yaml").at_fidelity(Fidelity::Coarse);
    let fast = scene("gripper_eps_cup_fast.yaml").at_fidelity(Fidelity::Coarse);
    let packing = spec.pack().unwrap();
    let dir = std::env::temp_dir().join(format!("jamgrip-settled-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let quiet = &mut |_: f64, _: Phase| {};
    for threads in [1, 2] {
        let in_place = spec.run(&packing, threads, quiet).unwrap();
        let path = dir.join(settled_file::file_name(&spec, threads));
        let (fill, origin) =
            settled_file::load_or_settle(&spec, threads, &path, &mut || Ok(packing.clone()), quiet)
                .unwrap();
        assert_eq!(origin, SettledOrigin::Written);
        let written = spec.run_process(spec.rig_from_settled(fill).unwrap(), quiet);
        let (fill, origin) = settled_file::load_or_settle(
            &spec,
            threads,
            &path,
            &mut || panic!("a settled fill on disk needs no packing"),
            quiet,
        )
        .unwrap();
        assert_eq!(origin, SettledOrigin::Read);
        let read = spec.run_process(spec.rig_from_settled(fill).unwrap(), quiet);
        println!(
            "{threads} thread(s): peak immersion {:.6} N; holding {:.9} N in place, {:.9} N from \
             the file ({} bytes); {} steps, {} signal samples",
            in_place.peak_immersion_force(),
            in_place.holding_force,
            read.holding_force,
            std::fs::metadata(&path).unwrap().len(),
            read.steps,
            read.signal.len()
        );
        assert!(in_place.peak_immersion_force() > 1.0 && in_place.failure.is_none());
        assert_eq!(format!("{written:?}"), format!("{in_place:?}"));
        assert_eq!(format!("{read:?}"), format!("{in_place:?}"));
    }
    // The faster protocol shares the key, and from the cup scene's file grips as after its own
    // settling.
    assert_eq!(settled_file::key(&spec, 1), settled_file::key(&fast, 1));
    let path = dir.join(settled_file::file_name(&spec, 1));
    assert_eq!(dir.join(settled_file::file_name(&fast, 1)), path);
    let fast_in_place = fast.run(&packing, 1, quiet).unwrap();
    let fill = settled_file::read(&path, &settled_file::key(&fast, 1)).unwrap();
    let fast_read = fast.run_process(fast.rig_from_settled(fill).unwrap(), quiet);
    println!(
        "fast protocol: {:.9} N in place, {:.9} N from the cup scene's file",
        fast_in_place.holding_force, fast_read.holding_force
    );
    assert_eq!(format!("{fast_read:?}"), format!("{fast_in_place:?}"));
    // Another scene up to the settling, or another thread count: refused, naming the field.
    let mut stiffer = spec.clone();
    stiffer.grain.youngs_modulus *= 2.0;
    assert_ne!(
        settled_file::file_name(&stiffer, 1),
        settled_file::file_name(&spec, 1)
    );
    let e = settled_file::read(&path, &settled_file::key(&stiffer, 1))
        .err()
        .expect("refused")
        .to_string();
    println!("{e}");
    assert!(
        e.contains("`grain.youngs_modulus: 10000000.0`")
            && e.contains("`grain.youngs_modulus: 20000000.0`"),
        "{e}"
    );
    let e = settled_file::read(&path, &settled_file::key(&spec, 2))
        .err()
        .expect("refused")
        .to_string();
    println!("{e}");
    assert!(
        e.contains("`threads: 1`") && e.contains("`threads: 2`"),
        "{e}"
    );
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let e = settled_file::read(&path, &settled_file::key(&spec, 1))
        .err()
        .expect("refused")
        .to_string();
    println!("{e}");
    assert!(e.contains("not a `jamgrip settled gripper v1` file"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The repository ships the files the main job starts from (`packs/`: the seed-1 packing of
/// the paper's bag, and the fast EPS and glass cup scenes' fills settled on 2 threads, which
/// `params/suite_eps_cup_fast.yaml` and `params/suite_glass_cup_fast.yaml` name). They must
/// still read with the scenes as written: a changed scene or snapshot format would otherwise
/// send the main job into minutes of packing and settling (and a new file beside the old one)
/// without anyone noticing.
#[test]
fn the_shipped_packing_and_settled_fills_are_the_suites_and_read_whole() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let packs = root.join("packs");
    for (scene_name, suite_name) in [
        ("gripper_eps_cup_fast", "suite_eps_cup_fast.yaml"),
        ("gripper_glass_cup_fast", "suite_glass_cup_fast.yaml"),
    ] {
        let suite = std::fs::read_to_string(root.join("params").join(suite_name))
            .expect("the suite's parameter file");
        assert!(
            suite.contains(&format!("scene: {scene_name} "))
                && suite.contains("packing_dir: packs "),
            "params/{suite_name} no longer runs {scene_name} from packs/"
        );
        let spec = scene(&format!("{scene_name}.yaml")).at_fidelity(Fidelity::Full);
        let threads = 2;
        let name = settled_file::file_name(&spec, threads);
        let packing_name = sim_core::scene::packing_file::file_name(&spec);
        let started = Instant::now();
        let fill = settled_file::read(&packs.join(&name), &settled_file::key(&spec, threads))
            .unwrap_or_else(|e| {
                panic!(
                    "{e}; delete it and settle it anew with `jamgrip grip --fidelity full --threads 2 \
                     --scene params/{scene_name}.yaml --packing packs/{packing_name} --settled packs`"
                )
            });
        let read_s = started.elapsed().as_secs_f64();
        let packing_path = packs.join(&packing_name);
        let (packing, origin) = sim_core::scene::packing_file::load_or_pack(&spec, &packing_path)
            .expect("the shipped packing reads");
        assert_eq!(
            origin,
            sim_core::scene::packing_file::PackingOrigin::Read,
            "{} was packed anew",
            packing_path.display()
        );
        println!(
            "{scene_name}: {name}: {} spheres settled after {} consolidation steps, read in {read_s:.2} s; \
             the packing {packing_name} has {} spheres",
            fill.world.particles().len(),
            fill.consolidation_steps,
            packing.positions.len()
        );
        assert_eq!(fill.world.particles().len(), packing.positions.len());
        assert!(fill.failure.is_none());
        // The rig the node builds from it: the object below the bag, ready for the process.
        let rig = spec.rig_from_settled(fill).expect("the settled fill rigs");
        assert!(rig.failure.is_none());
    }
}

/// Fig. 2's soft signature in a test-sized run: the soft fast cup scene at `medium` (569
/// grains of 4 mm radius, a level-2 bag; the cheapest level whose grip lifts) pulls the object
/// up into the bag under the vacuum (negative z on the load cell in the evacuation) and holds
/// it in the pull. One thread, so the path is the one measured (the path is chaotic: at
/// `coarse` the same scene lifts nothing, at `full` it lifts 6-10 N).
#[test]
fn a_medium_soft_cup_grip_lifts_the_object_under_the_vacuum_and_holds_it() {
    let spec = scene("gripper_eps_cup_fast.yaml");
    let started = Instant::now();
    let r = spec.grip(Fidelity::Medium, 1, &mut |_, _| {}).unwrap();
    let lift_in_evacuation = r
        .periods()
        .filter(|(phase, _)| *phase == Phase::Evacuation)
        .map(|(_, s)| -s.force_z)
        .fold(f64::NEG_INFINITY, f64::max);
    println!(
        "medium soft cup grip: {} grains, {:.1} s wall; largest lift in the evacuation {:.4} N, \
         lift before the pull {:.4} N, holding {:.4} N (bounds: > 0.5 N each), released {}",
        r.particles,
        started.elapsed().as_secs_f64(),
        lift_in_evacuation,
        r.lifting_force_before_pull,
        r.holding_force,
        r.released
    );
    assert!(r.failure.is_none() && r.released);
    assert!(lift_in_evacuation > 0.5, "lift {lift_in_evacuation} N");
    assert!(r.lifting_force_before_pull > 0.5);
    assert!(r.holding_force > 0.5);
}

/// The shipped settled cup fill (`packs/`, the one the committed 2-thread runs of seed 1 read)
/// steps to the state recorded with the pair-by-pair kernels of commit 613e405: 40 control
/// periods (4440 steps) with the object pushed into the bag at 1 m/s, so the grains, the
/// membrane's springs, hinges and triangle contacts and the object all act. FNV-1a digest over
/// every sphere's and vertex's position and velocity bits. The committed studies reproduce to
/// the last digit only while this holds.
#[test]
fn the_shipped_settled_fill_steps_to_the_recorded_state() {
    let spec = scene("gripper_eps.yaml").at_fidelity(Fidelity::Full);
    let threads = 2;
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../packs")
        .join(settled_file::file_name(&spec, threads));
    let fill = settled_file::read(&file, &settled_file::key(&spec, threads)).expect("shipped file");
    let mut rig = spec.rig_from_settled(fill).expect("rig");
    let start = rig.stage_position();
    let first_step = rig.world.step_count();
    let mut contact = false;
    for k in 1..=40 {
        let target = start + 1.0 * rig.period() * k as f64;
        contact |= rig.advance(target, 0.0).expect("period").in_contact;
    }
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |v: &sim_core::dem::Vec3| {
        for x in v.iter() {
            for b in x.to_bits().to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    };
    let p = rig.world.particles();
    p.position
        .iter()
        .chain(&p.velocity)
        .chain(&p.angular_velocity)
        .for_each(&mut eat);
    let m = &rig.world.membranes()[0];
    m.positions()
        .iter()
        .chain(m.velocities())
        .for_each(&mut eat);
    let recorded = 0x5a58_9458_18b4_39b8u64;
    let d = rig.world.diagnostics();
    println!(
        "{} steps: {} sphere contacts, {} membrane contacts, object touched {contact}; digest \
         {h:#018x} (recorded {recorded:#018x})",
        rig.world.step_count() - first_step,
        d.contacts,
        d.membrane_contacts
    );
    assert!(contact && d.contacts > 5000 && d.membrane_contacts > 300);
    assert_eq!(h, recorded);
}
