//! Every rejection path of the DEM core: invalid scene values are refused at load time with the
//! field name and the valid range; an unstable step is refused unless forced; bad physics while
//! running is detected and named, never a panic.

use std::path::{Path, PathBuf};

use integration_tests::{material, settings, world};
use sim_core::dem::{
    ContactTable, ContactVariant, DemSettings, DemWorld, OverlapPolicy, Particles, PlaneWall, Vec3,
};
use sim_core::scene::BoxScene;
use sim_core::{ConfigError, SimError};

fn params_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../params")
}

/// The bench scene with one text substitution, written next to a copy of its positions file.
fn load_modified(name: &str, from: &str, to: &str) -> Result<BoxScene, ConfigError> {
    let text = std::fs::read_to_string(params_dir().join("bench_box.yaml")).expect("bench scene");
    assert!(
        text.contains(from),
        "test substitution '{from}' not found in bench_box.yaml"
    );
    let dir = std::env::temp_dir().join(format!("jamgrip-reject-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    std::fs::copy(
        params_dir().join("box_positions.csv"),
        dir.join("box_positions.csv"),
    )
    .expect("csv");
    let path = dir.join("scene.yaml");
    std::fs::write(&path, text.replacen(from, to, 1)).expect("write scene");
    let result = BoxScene::load(&path);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

/// Asserts the error message names `field` and the valid range `range`, and prints it.
fn expect_field_error(result: Result<BoxScene, ConfigError>, field: &str, range: &str) {
    let err = result
        .err()
        .unwrap_or_else(|| panic!("expected an error naming {field}"));
    let msg = err.to_string();
    println!("{field}: {msg}");
    assert!(msg.contains(field), "message does not name {field}: {msg}");
    assert!(
        msg.contains(range),
        "message does not give the range {range}: {msg}"
    );
}

const MAT: &str = "box_scene.materials.bench";

#[test]
fn the_unmodified_bench_scene_loads() {
    let scene = BoxScene::load(&params_dir().join("bench_box.yaml")).expect("bench scene loads");
    assert_eq!(scene.particles.len(), 5200);
    assert_eq!(scene.walls.len(), 5);
    assert_eq!(scene.steps, 40000);
    assert_eq!(scene.warmup_steps, 5000);
    assert_eq!(scene.settings.time_step, Some(2e-6));
}

#[test]
fn negative_radius_is_rejected() {
    expect_field_error(
        load_modified("radius", "radius: 0.002", "radius: -0.002"),
        "box_scene.particles.radius",
        "(0, inf)",
    );
}

#[test]
fn nan_radius_is_rejected() {
    expect_field_error(
        load_modified("radius-nan", "radius: 0.002", "radius: .nan"),
        "box_scene.particles.radius",
        "(0, inf)",
    );
}

#[test]
fn poisson_ratio_outside_range_is_rejected() {
    for bad in ["0.5", "0.7", "-1.0", "-3.0", ".nan"] {
        expect_field_error(
            load_modified(
                "nu",
                "poisson_ratio: 0.245",
                &format!("poisson_ratio: {bad}"),
            ),
            &format!("{MAT}.poisson_ratio"),
            "(-1, 0.5)",
        );
    }
}

#[test]
fn restitution_outside_range_is_rejected() {
    for bad in ["0.0", "-0.2", "1.01", ".inf"] {
        expect_field_error(
            load_modified("e", "restitution: 0.5", &format!("restitution: {bad}")),
            &format!("{MAT}.restitution"),
            "(0, 1]",
        );
    }
}

#[test]
fn density_not_positive_is_rejected() {
    for bad in ["0.0", "-2500.0", ".nan"] {
        expect_field_error(
            load_modified("rho", "density: 2500.0", &format!("density: {bad}")),
            &format!("{MAT}.density"),
            "(0, inf)",
        );
    }
}

#[test]
fn youngs_modulus_and_friction_are_checked() {
    expect_field_error(
        load_modified("E", "youngs_modulus: 1.0e7", "youngs_modulus: -1.0e7"),
        &format!("{MAT}.youngs_modulus"),
        "(0, inf)",
    );
    expect_field_error(
        load_modified("mu", "friction: 0.16", "friction: -0.1"),
        &format!("{MAT}.friction"),
        "[0, inf)",
    );
}

#[test]
fn unknown_material_and_bad_wall_are_rejected() {
    let err = load_modified(
        "mat",
        "material: bench\n      walls",
        "material: steel\n      walls",
    )
    .err()
    .expect("unknown material");
    println!("{err}");
    assert!(
        err.to_string().contains("box_scene.particles.material")
            && err.to_string().contains("steel")
    );
    expect_field_error(
        load_modified("wall", "normal: [0.0, 0.0, 1.0]", "normal: [0.0, 0.0, 0.0]"),
        "box_scene.walls.z_floor.normal",
        "a non-zero vector",
    );
    expect_field_error(
        load_modified(
            "wall-nan",
            "point: [0.0, 0.0, 0.0]",
            "point: [0.0, .nan, 0.0]",
        ),
        "box_scene.walls.z_floor.point[1]",
        "finite",
    );
}

#[test]
fn the_contact_skin_of_a_box_scene_is_validated() {
    for (tag, value, says) in [
        ("cs-big", "0.0009", "(0, 0.0008] (neighbor_skin)"),
        ("cs-neg", "-0.0001", "(0, inf)"),
    ] {
        expect_field_error(
            load_modified(
                tag,
                "neighbor_skin: 0.0008",
                &format!("neighbor_skin: 0.0008\n      neighbor_contact_skin: {value}"),
            ),
            "box_scene.neighbor_contact_skin",
            says,
        );
    }
    let scene = load_modified(
        "cs-ok",
        "neighbor_skin: 0.0008",
        "neighbor_skin: 0.0008\n      neighbor_contact_skin: 0.0002",
    )
    .expect("a contact skin within the skin");
    assert_eq!(scene.settings.contact_skin(), 0.0002);
}

#[test]
fn syntax_errors_and_missing_files_are_reported() {
    let err = load_modified("yaml", "steps: 40000", "steps: [40000")
        .err()
        .expect("yaml error");
    println!("{err}");
    assert!(err.to_string().starts_with("cannot parse"));
    let err = load_modified(
        "csv",
        "positions_csv: box_positions.csv",
        "positions_csv: nowhere.csv",
    )
    .err()
    .expect("io error");
    println!("{err}");
    assert!(err.to_string().contains("nowhere.csv"));
    let err = load_modified("field", "neighbor_skin: 0.0008", "neighbour_skin: 0.0008")
        .err()
        .expect("unknown field");
    println!("{err}");
    assert!(err.to_string().contains("neighbour_skin"));
}

fn two_spheres(gap: f64, v: f64, e_modulus: f64) -> (Particles, sim_core::dem::Material) {
    let m = material(e_modulus, 0.3, 0.5, 0.3, 2500.0);
    let mut p = Particles::default();
    p.push(Vec3::new(-0.002 - gap, 0.0, 0.0), 0.002, 2500.0, 0);
    p.push(Vec3::new(0.002 + gap, 0.0, 0.0), 0.002, 2500.0, 0);
    p.velocity[0] = Vec3::new(v, 0.0, 0.0);
    p.velocity[1] = Vec3::new(-v, 0.0, 0.0);
    (p, m)
}

#[test]
fn time_step_above_critical_is_refused_unless_forced() {
    let (p, m) = two_spheres(1e-4, 0.5, 1e7);
    let table = ContactTable::new(vec![m], &[], ContactVariant::Consistent);
    let probe =
        DemWorld::new(p.clone(), vec![], table.clone(), settings(1e-7)).expect("small step");
    let limit = probe.limits().critical();
    let dt = 1.5 * limit;
    let err = DemWorld::new(p.clone(), vec![], table.clone(), settings(dt))
        .err()
        .expect("refused");
    let msg = err.to_string();
    println!("{msg}");
    assert!(
        msg.contains("time_step")
            && msg.contains(&format!("{dt:e}"))
            && msg.contains(&format!("{limit:e}"))
    );
    let mut forced = settings(dt);
    forced.force_time_step = true;
    assert!(
        DemWorld::new(p, vec![], table, forced).is_ok(),
        "force_time_step runs anyway"
    );
}

#[test]
fn set_time_step_refuses_and_changes_nothing() {
    let (p, m) = two_spheres(1e-4, 0.5, 1e7);
    let mut w = world(p, vec![], m, settings(1e-6));
    let limit = w.limits().critical();
    let err = w.set_time_step(2.0 * limit, false).err().expect("refused");
    println!("{err}");
    assert_eq!(w.time_step(), 1e-6, "the step is unchanged");
    for bad in [f64::NAN, -1e-6, 0.0] {
        let err = w.set_time_step(bad, false).err().expect("refused");
        println!("{err}");
        assert!(err.to_string().contains("time_step"));
        assert_eq!(w.time_step(), 1e-6);
    }
    w.set_time_step(0.5 * limit, false).expect("valid step");
    assert_eq!(w.time_step(), 0.5 * limit);
}

#[test]
fn settings_are_validated() {
    let (p, m) = two_spheres(1e-4, 0.5, 1e7);
    let table = ContactTable::new(vec![m], &[], ContactVariant::Consistent);
    let cases: Vec<(&str, DemSettings)> = vec![
        (
            "skin",
            DemSettings {
                skin: -1.0,
                ..settings(1e-6)
            },
        ),
        (
            "max_overlap_ratio",
            DemSettings {
                max_overlap_ratio: 0.0,
                ..settings(1e-6)
            },
        ),
        (
            "threads",
            DemSettings {
                threads: 0,
                ..settings(1e-6)
            },
        ),
        (
            "gravity[2]",
            DemSettings {
                gravity: Vec3::new(0.0, 0.0, f64::NAN),
                ..settings(1e-6)
            },
        ),
        (
            "impact_velocity",
            DemSettings {
                impact_velocity: f64::INFINITY,
                ..settings(1e-6)
            },
        ),
        (
            "contact_skin = 0.001 is out of range: valid range is (0, 0.0008]",
            DemSettings {
                contact_skin: Some(0.001),
                ..settings(1e-6)
            },
        ),
        (
            "contact_skin = 0 is out of range",
            DemSettings {
                contact_skin: Some(0.0),
                ..settings(1e-6)
            },
        ),
        (
            "contact_skin = NaN is not finite",
            DemSettings {
                contact_skin: Some(f64::NAN),
                ..settings(1e-6)
            },
        ),
    ];
    for (field, s) in cases {
        let err = DemWorld::new(p.clone(), vec![], table.clone(), s)
            .err()
            .expect("refused");
        println!("{field}: {err}");
        assert!(err.to_string().contains(field));
    }
    let walls = vec![
        PlaneWall {
            point: Vec3::zeros(),
            normal: Vec3::z(),
            material: 0
        };
        33
    ];
    let err = DemWorld::new(p, walls, table, settings(1e-6))
        .err()
        .expect("too many walls");
    println!("{err}");
    assert!(err.to_string().contains("walls"));
}

#[test]
fn non_finite_velocity_input_is_refused() {
    let (p, m) = two_spheres(1e-4, 0.5, 1e7);
    let mut w = world(p, vec![], m, settings(1e-6));
    let before = w.particles().velocity[0];
    let err = w
        .set_velocity(0, Vec3::new(f64::NAN, 0.0, 0.0), Vec3::zeros())
        .err()
        .expect("refused");
    println!("{err}");
    assert!(err.to_string().contains("velocity[0]"));
    assert_eq!(w.particles().velocity[0], before);
    assert!(w.set_velocity(7, Vec3::zeros(), Vec3::zeros()).is_err());
}

/// Two coincident spheres have no contact normal: the state goes non-finite and the world names
/// the particle and the step, then refuses to go on.
#[test]
fn non_finite_state_names_particle_and_step() {
    let (mut p, m) = two_spheres(0.0, 0.0, 1e7);
    p.position[1] = p.position[0];
    let mut w = world(p, vec![], m, settings(1e-6));
    let err = w.run(10).err().expect("non-finite state detected");
    println!("{err}");
    match err {
        SimError::NonFinite { particle, step, .. } => {
            assert!(particle < 2);
            assert_eq!(step, 1);
        }
        other => panic!("unexpected error {other}"),
    }
    let again = w.step().err().expect("refuses to continue");
    println!("{again}");
    assert!(matches!(again, SimError::AlreadyFailed(_)));
}

/// Soft spheres colliding fast overlap far beyond the Hertz law's range: flagged by default,
/// an error with the stop policy.
#[test]
fn overlap_beyond_valid_range_is_flagged_or_stops() {
    let (p, m) = two_spheres(1e-4, 2.0, 1e5);
    let mut w = world(p.clone(), vec![], m, settings(2e-6));
    w.run(3000).expect("flag policy keeps running");
    let d = *w.diagnostics();
    println!(
        "flag policy: peak overlap ratio {:.3}, event {:?}",
        d.peak_overlap_ratio, d.invalid_overlap
    );
    let ev = d.invalid_overlap.expect("flagged");
    assert!(ev.ratio > 0.1 && ev.particle < 2 && ev.step > 0);

    let stop = DemSettings {
        overlap_policy: OverlapPolicy::Stop,
        ..settings(2e-6)
    };
    let mut w = world(p.clone(), vec![], m, stop);
    let err = w.run(3000).err().expect("stop policy stops");
    println!("stop policy: {err}");
    assert!(matches!(err, SimError::InvalidOverlap { .. }));
    assert!(err.to_string().contains("valid range 0.1"));

    // A stiff pair at the same speed stays in range and is not flagged.
    let (p, m) = two_spheres(1e-4, 2.0, 1e9);
    let mut w = world(p, vec![], m, settings(2e-7));
    w.run(20000).expect("stiff run");
    println!(
        "stiff pair: peak overlap ratio {:.4}",
        w.diagnostics().peak_overlap_ratio
    );
    assert!(w.diagnostics().invalid_overlap.is_none());
    assert!(
        w.diagnostics().peak_overlap_ratio > 0.0,
        "the stiff pair did collide"
    );
}

/// With the stop policy, a start state already beyond the valid overlap is refused at build time.
#[test]
fn invalid_initial_overlap_is_refused_with_stop_policy() {
    let (mut p, m) = two_spheres(0.0, 0.0, 1e7);
    p.position[1] = Vec3::new(0.001, 0.0, 0.0); // centres 3 mm apart: overlap 1 mm = 0.5 r
    let table = ContactTable::new(vec![m], &[], ContactVariant::Consistent);
    let stop = DemSettings {
        overlap_policy: OverlapPolicy::Stop,
        ..settings(1e-6)
    };
    let err = DemWorld::new(p.clone(), vec![], table.clone(), stop)
        .err()
        .expect("refused");
    println!("{err}");
    assert!(matches!(err, ConfigError::InvalidInitialState(_)));
    assert!(err.to_string().contains("overlap/radius = 0.5000"));
    // The flag policy builds it and records the event.
    let w = DemWorld::new(p, vec![], table, settings(1e-6)).expect("flag policy builds");
    assert!(w.diagnostics().invalid_overlap.is_some());
}
