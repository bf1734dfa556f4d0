//! The fidelity levels end to end (issue 5): `jamgrip speed-accuracy` on small versions of the
//! hollow-sphere and gripping scenes runs every level's recipe and reports its cost (wall time,
//! steps, step) and its error against `full` at the finest step; and each shipped scene's
//! `default_fidelity` is the cheapest level within 15 % in the committed study.

use std::path::{Path, PathBuf};
use std::process::Command;

use sim_core::dem::timestep::DEFAULT_STEP_FRACTION;
use sim_core::fidelity::Fidelity;
use sim_core::scene::{GripperSpec, HollowSphereSpec};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A shipped scene with text substitutions (each must apply exactly once), written to `dir`.
fn scene_variant(name: &str, edits: &[(&str, &str)], dir: &Path) -> PathBuf {
    let mut text = std::fs::read_to_string(repo().join("params").join(format!("{name}.yaml")))
        .expect("the shipped scene");
    for (from, to) in edits {
        assert_eq!(text.matches(from).count(), 1, "'{from}' in {name}.yaml");
        text = text.replace(from, to);
    }
    let path = dir.join(format!("{name}_small.yaml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("jamgrip-sa-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// One row of `data.csv`, by column name.
struct Row(Vec<(String, String)>);

impl Row {
    fn get(&self, k: &str) -> &str {
        &self
            .0
            .iter()
            .find(|(c, _)| c == k)
            .unwrap_or_else(|| panic!("column {k}"))
            .1
    }
    fn num(&self, k: &str) -> f64 {
        self.get(k).parse().unwrap_or(f64::NAN)
    }
}

fn read_csv(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).expect("data.csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .filter(|l| !l.is_empty())
        .map(|l| {
            Row(header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect())
        })
        .collect()
}

/// Runs the study on `scene` at `fractions`, checks every level's rows and returns them.
fn study(scene: &Path, fractions: &str, out: &Path) -> (Vec<Row>, String) {
    let run = Command::new(env!("CARGO_BIN_EXE_jamgrip"))
        .args([
            "speed-accuracy",
            "--threads",
            "2",
            "--dt-fractions",
            fractions,
            "--scene",
        ])
        .arg(scene)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run jamgrip");
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    println!("{stdout}{}", String::from_utf8_lossy(&run.stderr));
    assert!(run.status.success(), "jamgrip speed-accuracy failed");
    assert!(
        out.join("plot.png").metadata().unwrap().len() > 10_000,
        "the Pareto chart"
    );
    let rows = read_csv(&out.join("data.csv"));
    let reference = &rows[0];
    assert_eq!(reference.get("level"), "full");
    // The EPS grains leave the Hertz range under the vacuum at every level: flagged, not failed.
    assert!(
        matches!(reference.get("status"), "ok" | "invalid_overlap"),
        "{}",
        reference.get("status")
    );
    assert_eq!(reference.num("error_rel"), 0.0);
    let ref_value = reference.num("value");
    for level in ["analytic", "coarse", "medium", "full"] {
        let mine: Vec<&Row> = rows.iter().filter(|r| r.get("level") == level).collect();
        assert!(!mine.is_empty(), "no {level} rows");
        assert!(
            stdout.contains(&format!("level_{level}: ")),
            "no {level} summary"
        );
        for r in mine {
            let wall = r.num("wall_time_s");
            assert!(wall.is_finite() && wall >= 0.0, "{level}: wall time {wall}");
            if r.get("status") == "failed" {
                continue;
            }
            // The error column is what it says: |value - reference| / |reference| (from the
            // CSV's values, written to 7 digits, so to 1e-6 plus the error's own rounding).
            let expected = (r.num("value") - ref_value).abs() / ref_value.abs();
            let e = r.num("error_rel");
            assert!(
                (e - expected).abs() <= 1e-6 + 1e-5 * expected,
                "{level}: {e} vs {expected}"
            );
            if level != "analytic" {
                assert!(wall > 0.0 && r.num("steps") > 0.0 && r.num("time_step_s") > 0.0);
                assert!(r.num("real_time_factor") > 0.0);
            }
        }
    }
    assert!(stdout.contains("cheapest_within_0.15: "));
    (rows, stdout)
}

/// The step of a level's row at `fraction`, s.
fn step_of(rows: &[Row], level: &str, fraction: &str) -> f64 {
    rows.iter()
        .find(|r| r.get("level") == level && r.get("dt_fraction") == fraction)
        .unwrap_or_else(|| panic!("{level} at {fraction}"))
        .num("time_step_s")
}

#[test]
fn every_hollow_sphere_level_runs_and_reports_cost_and_error() {
    let dir = temp_dir("hollow");
    // Half the paper's inner radius, the paper's 14 mm of granulate, level-2 membranes.
    let scene = scene_variant(
        "hollow_sphere",
        &[
            ("inner_radius: 0.02 ", "inner_radius: 0.01 "),
            ("outer_radius: 0.034 ", "outer_radius: 0.024 "),
            ("level: 3 ", "level: 2 "),
            ("max_time: 0.2 ", "max_time: 0.05 "),
        ],
        &dir,
    );
    let (rows, _) = study(&scene, "0.2", &dir.join("out"));
    // Rows: full 0.2 (reference) and 0.1 (its recipe), medium 0.1 (its recipe) and 0.2,
    // coarse 0.2 (its recipe), analytic.
    assert_eq!(rows.len(), 6);
    // The recipe is what it says: 1.5 x the radius, level-2 membranes, the level's own step.
    let spec = HollowSphereSpec::load(&scene).unwrap();
    let medium = spec.at_fidelity(Fidelity::Medium);
    assert_eq!(medium.particle_radius, 1.5 * spec.particle_radius);
    assert_eq!(medium.membrane.level, 2);
    let coarse = spec.at_fidelity(Fidelity::Coarse);
    assert_eq!(coarse.time_step_fraction, Some(0.2));
    // The step does not grow with the radius here: the membranes' limit is the critical one.
    let ratio = step_of(&rows, "medium", "0.2") / step_of(&rows, "full", "0.2");
    println!("step medium / full at 0.2: {ratio:.4} (the same membranes set the critical step)");
    assert!(ratio >= 1.0 - 1e-9);
}

#[test]
fn every_gripper_level_runs_and_reports_cost_and_error() {
    let dir = temp_dir("gripper");
    // A bag of 26 mm with 2.5 mm spheres and a level-2 membrane, a 6 mm object.
    let scene = scene_variant(
        "gripper_eps_free",
        &[
            ("bag_radius: 0.04 ", "bag_radius: 0.026 "),
            ("particle_radius: 0.002 ", "particle_radius: 0.0025 "),
            ("object_radius: 0.01 ", "object_radius: 0.006 "),
            ("indentation_depth: 0.015 ", "indentation_depth: 0.008 "),
            ("level: 3 ", "level: 2 "),
        ],
        &dir,
    );
    let (rows, _) = study(&scene, "0.2", &dir.join("out"));
    // full 0.2 (reference) and 0.1 (its recipe), medium 0.1 and 0.2, coarse 0.2 and 0.3,
    // analytic.
    assert_eq!(rows.len(), 7);
    // The recipes are what they say: medium 2 x the radius and a level-2 bag; coarse 3 x the
    // radius capped at the scene's limit (a fifth of the bag radius: 5.2 mm here, 6 mm in the
    // paper's scene), a level-1 bag, 10 x the inertia in the process, 0.3 of the critical step.
    let spec = GripperSpec::load(&scene).unwrap();
    let medium = spec.at_fidelity(Fidelity::Medium);
    assert_eq!(medium.particle_radius, 2.0 * spec.particle_radius);
    assert_eq!(medium.membrane.level, 2);
    let coarse = spec.at_fidelity(Fidelity::Coarse);
    println!(
        "coarse radius {} m (3 x {} m capped at bag / 5 = {} m)",
        coarse.particle_radius,
        spec.particle_radius,
        spec.bag_radius / 5.0
    );
    assert!((coarse.particle_radius - 0.2 * spec.bag_radius).abs() < 1e-12);
    let paper = GripperSpec::load(&repo().join("params/gripper_eps_free.yaml")).unwrap();
    assert!((paper.at_fidelity(Fidelity::Coarse).particle_radius - 0.006).abs() < 1e-15);
    assert_eq!(coarse.membrane.level, 1);
    assert_eq!(coarse.process_mass_scale, 10.0);
    assert_eq!(coarse.time_step_fraction, Some(0.3));
    coarse.validate().unwrap();
    // Coarse against medium at the same fraction: 10 x the inertia lengthens the critical step
    // by 10^0.4 (Hertz contact time ~ m^(2/5)) to 10^0.5 (Rayleigh, springs), and the larger
    // spheres and the coarser bag (heavier vertices on springs of the same stiffness: at most
    // sqrt(162 / 42) with 42 vertices instead of 162) only lengthen it further.
    let ratio = step_of(&rows, "coarse", "0.2") / step_of(&rows, "medium", "0.2");
    let most = 10f64.sqrt() * (162.0f64 / 42.0).sqrt();
    println!("process step coarse / medium at 0.2: {ratio:.5} (in [10^0.4 = 2.51189, {most:.5}])");
    assert!(ratio > 10f64.powf(0.4) - 1e-6 && ratio < most + 1e-6);
    // The headline is the immersion force: the analytic level has none.
    let analytic = rows.iter().find(|r| r.get("level") == "analytic").unwrap();
    assert_eq!(analytic.num("value"), 0.0);
    assert_eq!(analytic.num("error_rel"), 1.0);
    assert!(
        rows[0].num("value") > 0.0,
        "the reference pushed the object in"
    );
}

#[test]
fn each_shipped_scene_defaults_to_the_cheapest_level_within_its_bound() {
    let rows = read_csv(&repo().join("results/speed-accuracy/data.csv"));
    for (scene, default) in [
        ("hollow_sphere", default_of("hollow_sphere")),
        ("gripper_eps_free", default_of("gripper_eps_free")),
        ("gripper_glass_free", default_of("gripper_glass_free")),
        ("gripper_sweep_free", default_of("gripper_sweep_free")),
    ] {
        let mine: Vec<&Row> = rows.iter().filter(|r| r.get("scene") == scene).collect();
        assert!(
            !mine.is_empty(),
            "results/speed-accuracy has no {scene} rows"
        );
        // Each level at its recipe's step, cheapest first by measured wall time.
        let mut candidates: Vec<(&str, f64, f64)> = Vec::new();
        for level in ["analytic", "coarse", "medium", "full"] {
            let at = recipe_fraction(scene, level);
            if let Some(r) = mine
                .iter()
                .find(|r| r.get("level") == level && r.get("dt_fraction") == at.as_str())
            {
                candidates.push((level, r.num("wall_time_s"), r.num("error_rel")));
            }
        }
        candidates.sort_by(|a, b| a.1.total_cmp(&b.1));
        println!("{scene}: levels at their recipe step (level, wall s, error): {candidates:?}");
        let cheapest = candidates
            .iter()
            .find(|c| c.2 <= 0.15)
            .map(|c| c.0)
            .expect("some level within 15 %");
        assert_eq!(cheapest, default, "{scene}: default_fidelity");
    }
}

/// The recipe step of a level as the CSV writes it (`""` for analytic).
fn recipe_fraction(scene: &str, level: &str) -> String {
    let level: Fidelity = level.parse().unwrap();
    let recipe = if scene.starts_with("hollow") {
        HollowSphereSpec::recipe(level)
    } else {
        GripperSpec::recipe(level)
    };
    recipe.map_or(String::new(), |r| {
        format!("{}", r.time_step_fraction.unwrap_or(DEFAULT_STEP_FRACTION))
    })
}

fn default_of(scene: &str) -> &'static str {
    let path = repo().join("params").join(format!("{scene}.yaml"));
    let f = if scene.starts_with("hollow") {
        HollowSphereSpec::load(&path).unwrap().default_fidelity
    } else {
        GripperSpec::load(&path).unwrap().default_fidelity
    };
    f.name()
}
