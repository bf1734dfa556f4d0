//! `jamgrip speed-accuracy --scene S`: every fidelity level of a scene at time steps of 0.05 to
//! 0.8 of the critical step, its wall time and the error of the scene's headline number against
//! the `full` level at the finest step; CSV and a Pareto chart (log wall time vs error).
//!
//! Headline numbers: the hollow sphere's pressure on the rigid sphere at rest (Fig. 9); for the
//! gripping scenes the largest immersion force (Fig. 2's peak). The holding force would be the
//! natural headline of a gripper, but it is 0 N at every DEM level (README, the gripping scene),
//! so its error says nothing; the CSV keeps it beside the headline.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;

use sim_core::fidelity::{relative_error, Fidelity};
use sim_core::grip::Phase;
use sim_core::scene::{GripperSpec, HollowSphereSpec, Packing};

use crate::studies::{create_dir, register_font};

type Res<T = ()> = Result<T, Box<dyn std::error::Error>>;

/// The study's time steps, fractions of the critical step (issue 5: 0.05 to 0.8).
pub const DT_FRACTIONS: [f64; 5] = [0.05, 0.1, 0.2, 0.4, 0.8];

/// The columns of `data.csv`, in order.
const HEADER: &str = "scene,level,dt_fraction,wall_time_s,error_rel,headline,value,reference,\
status,packing_time_s,steps,time_step_s,simulated_time_s,real_time_factor,peak_overlap_ratio,\
holding_force_n";

/// A scene the study knows.
enum Scene {
    Hollow(Box<HollowSphereSpec>),
    Gripper(Box<GripperSpec>),
}

impl Scene {
    fn headline(&self) -> &'static str {
        match self {
            Scene::Hollow(_) => "pressure_pa",
            Scene::Gripper(_) => "peak_immersion_force_n",
        }
    }

    fn default_fidelity(&self) -> Fidelity {
        match self {
            Scene::Hollow(s) => s.default_fidelity,
            Scene::Gripper(s) => s.default_fidelity,
        }
    }

    /// The time-step fraction a level's recipe runs at.
    fn recipe_fraction(&self, level: Fidelity) -> Option<f64> {
        let recipe = match self {
            Scene::Hollow(_) => HollowSphereSpec::recipe(level),
            Scene::Gripper(_) => GripperSpec::recipe(level),
        }?;
        Some(
            recipe
                .time_step_fraction
                .unwrap_or(sim_core::dem::timestep::DEFAULT_STEP_FRACTION),
        )
    }
}

/// A scene name in `params/` (`hollow_sphere`, `gripper_eps_free`, ...) or a YAML path.
pub fn scene_path(scene: &str) -> PathBuf {
    let p = PathBuf::from(scene);
    if p.exists() || scene.contains('/') || scene.ends_with(".yaml") {
        p
    } else {
        PathBuf::from(format!("params/{scene}.yaml"))
    }
}

fn load(path: &Path) -> Res<Scene> {
    match HollowSphereSpec::load(path) {
        Ok(s) => return Ok(Scene::Hollow(Box::new(s))),
        Err(sim_core::ConfigError::Empty { .. }) => {}
        Err(e) => return Err(e.into()),
    }
    match GripperSpec::load(path) {
        Ok(s) => Ok(Scene::Gripper(Box::new(s))),
        Err(sim_core::ConfigError::Empty { .. }) => Err(format!(
            "--scene {}: neither a hollow_sphere nor a gripper block",
            path.display()
        )
        .into()),
        Err(e) => Err(e.into()),
    }
}

/// One run of the study.
#[derive(Debug, Clone)]
struct Point {
    level: Fidelity,
    dt_fraction: Option<f64>,
    wall_time_s: f64,
    value: f64,
    /// ok, invalid_overlap (the detector flagged it; the value is still reported), not_at_rest,
    /// failed (no value).
    status: String,
    packing_time_s: f64,
    steps: u64,
    time_step_s: f64,
    simulated_time_s: f64,
    real_time_factor: f64,
    peak_overlap_ratio: f64,
    holding_force_n: f64,
}

impl Point {
    fn analytic(value: f64, wall: f64, holding_force_n: f64) -> Point {
        Point {
            level: Fidelity::Analytic,
            dt_fraction: None,
            wall_time_s: wall,
            value,
            status: "ok".into(),
            packing_time_s: 0.0,
            steps: 0,
            time_step_s: f64::NAN,
            simulated_time_s: f64::NAN,
            real_time_factor: f64::NAN,
            peak_overlap_ratio: f64::NAN,
            holding_force_n,
        }
    }
}

/// Packings by geometry, so the time steps of one level (and levels of one geometry) pack once.
#[derive(Default)]
struct Packings {
    made: BTreeMap<String, (Packing, f64)>,
}

impl Packings {
    fn get(&mut self, key: String, pack: impl FnOnce() -> Res<Packing>) -> Res<(&Packing, f64)> {
        if !self.made.contains_key(&key) {
            let t0 = Instant::now();
            let p = pack()?;
            self.made
                .insert(key.clone(), (p, t0.elapsed().as_secs_f64()));
        }
        let (p, t) = &self.made[&key];
        Ok((p, *t))
    }
}

/// A run's status, worst first: failed (no value), self_intersection, not_at_rest,
/// invalid_overlap (the value stands, flagged), ok.
fn status(
    failed: bool,
    self_intersection: bool,
    at_rest: bool,
    invalid_overlap: bool,
) -> &'static str {
    if failed {
        "failed"
    } else if self_intersection {
        "self_intersection"
    } else if !at_rest {
        "not_at_rest"
    } else if invalid_overlap {
        "invalid_overlap"
    } else {
        "ok"
    }
}

fn run_point(
    scene: &Scene,
    level: Fidelity,
    fraction: f64,
    threads: usize,
    packings: &mut Packings,
) -> Res<Point> {
    match scene {
        Scene::Hollow(spec) => {
            let mut s = spec.at_fidelity(level);
            s.time_step = None;
            s.time_step_fraction = Some(fraction);
            s.validate()?;
            let key = format!("{:?}", (s.seed, s.particle_radius, s.membrane.level));
            let (packing, pack_s) = packings.get(key, || Ok(s.pack()?))?;
            let t0 = Instant::now();
            let r = s.run(s.grain.youngs_modulus, packing, threads, &mut |_| {})?;
            let wall = t0.elapsed().as_secs_f64();
            let status = status(
                r.failure.is_some() || !r.pressure.is_finite(),
                r.self_intersection,
                r.at_rest,
                r.invalid_overlap,
            );
            Ok(Point {
                level,
                dt_fraction: Some(fraction),
                wall_time_s: wall,
                value: if status == "failed" {
                    f64::NAN
                } else {
                    r.pressure
                },
                status: status.into(),
                packing_time_s: pack_s,
                steps: r.steps,
                time_step_s: r.time_step,
                simulated_time_s: r.time,
                real_time_factor: r.time / wall,
                peak_overlap_ratio: r.peak_overlap_ratio,
                holding_force_n: f64::NAN,
            })
        }
        Scene::Gripper(spec) => {
            let mut s = spec.at_fidelity(level);
            s.time_step = None;
            s.time_step_fraction = Some(fraction);
            s.validate()?;
            let key = format!(
                "{:?}",
                (
                    s.seed,
                    s.particle_radius,
                    s.bag_radius,
                    s.membrane.level,
                    s.fill_fraction
                )
            );
            let (packing, pack_s) = packings.get(key, || Ok(s.pack()?))?;
            let t0 = Instant::now();
            let rig = s.rig(packing, threads, &mut |_, _| {})?;
            let t1 = Instant::now();
            let r = s.run_process(rig, &mut |_, _| {});
            let process = t1.elapsed().as_secs_f64();
            let wall = t0.elapsed().as_secs_f64();
            let process_time = r.phases.first().map_or(0.0, |b| r.end_time - b.time);
            let status = status(
                r.failure.is_some() || r.phases.last().map(|b| b.phase) != Some(Phase::Done),
                r.self_intersection,
                true,
                r.invalid_overlap,
            );
            Ok(Point {
                level,
                dt_fraction: Some(fraction),
                wall_time_s: wall,
                value: if status == "failed" {
                    f64::NAN
                } else {
                    r.peak_immersion_force()
                },
                status: status.into(),
                packing_time_s: pack_s,
                steps: r.steps,
                time_step_s: r.time_step,
                simulated_time_s: r.end_time,
                real_time_factor: process_time / process,
                peak_overlap_ratio: r.peak_overlap_ratio,
                holding_force_n: r.holding_force,
            })
        }
    }
}

/// Runs the study for `scene`, merges its rows into `out/data.csv` (rows of other scenes are
/// kept) and draws `out/plot.png` with one panel per scene in the CSV.
pub fn speed_accuracy(
    scene: &str,
    fractions: &[f64],
    error_bound: f64,
    threads: usize,
    out: &Path,
) -> Res {
    if fractions.is_empty() || fractions.iter().any(|f| !(*f > 0.0 && *f <= 1.0)) {
        return Err("--dt-fractions: each in (0, 1] of the critical step".into());
    }
    if !(error_bound > 0.0 && error_bound.is_finite()) {
        return Err(format!("--error-bound {error_bound}: valid (0, inf)").into());
    }
    let path = scene_path(scene);
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scene")
        .to_string();
    let scene = load(&path)?;
    create_dir(out)?;
    register_font()?;
    // The reference first: full at the finest step.
    let finest = fractions.iter().copied().fold(f64::INFINITY, f64::min);
    let mut order: Vec<(Fidelity, f64)> = vec![(Fidelity::Full, finest)];
    for level in Fidelity::ALL.into_iter().rev() {
        if level == Fidelity::Analytic {
            continue;
        }
        let mut fs: Vec<f64> = fractions.to_vec();
        if let Some(f) = scene.recipe_fraction(level) {
            if !fs.iter().any(|x| (x - f).abs() < 1e-12) {
                fs.push(f);
            }
        }
        fs.sort_by(f64::total_cmp);
        for f in fs {
            if !(level == Fidelity::Full && f == finest) {
                order.push((level, f));
            }
        }
    }
    let bar = ProgressBar::new(order.len() as u64 + 1).with_style(ProgressStyle::with_template(
        "speed-accuracy {bar:40} {pos}/{len} {msg} [{elapsed} < {eta}]",
    )?);
    let mut points = Vec::new();
    let mut packings = Packings::default();
    for (level, f) in order {
        bar.set_message(format!("{level} at {f} x critical"));
        let p = run_point(&scene, level, f, threads, &mut packings)?;
        bar.suspend(|| {
            println!(
                "{level} dt {f}: {} = {:.6}, {} steps, {:.2} s wall, real-time factor {:.3}, peak overlap {:.3}, {}",
                scene.headline(),
                p.value,
                p.steps,
                p.wall_time_s,
                p.real_time_factor,
                p.peak_overlap_ratio,
                p.status
            )
        });
        points.push(p);
        bar.inc(1);
    }
    let t0 = Instant::now();
    points.push(match &scene {
        Scene::Hollow(s) => {
            let p = s.analytic_pressure()?;
            Point::analytic(p, t0.elapsed().as_secs_f64(), f64::NAN)
        }
        Scene::Gripper(s) => {
            let r = s.grip(Fidelity::Analytic, 1, &mut |_, _| {})?;
            Point::analytic(
                r.peak_immersion_force(),
                t0.elapsed().as_secs_f64(),
                r.holding_force,
            )
        }
    });
    bar.finish_and_clear();
    let reference = points[0].value;

    let mut rows: Vec<String> = Vec::new();
    for p in &points {
        let error = relative_error(p.value, reference);
        let f = p.dt_fraction.map_or(String::new(), |f| format!("{f}"));
        rows.push(format!(
            "{name},{},{f},{:.6},{:.6e},{},{:.6e},{:.6e},{},{:.3},{},{:e},{:.6},{:.5},{:.5},{:.6}",
            p.level,
            p.wall_time_s,
            error,
            scene.headline(),
            p.value,
            reference,
            p.status,
            p.packing_time_s,
            p.steps,
            p.time_step_s,
            p.simulated_time_s,
            p.real_time_factor,
            p.peak_overlap_ratio,
            p.holding_force_n
        ));
    }
    // Each level at its recipe's step: the table of levels, and the cheapest within the bound.
    println!("scene: {name}");
    println!("headline: {}", scene.headline());
    println!("reference_full_dt_{finest}: {reference:.6}");
    let mut cheapest: Option<(Fidelity, f64)> = None;
    for level in Fidelity::ALL {
        let at = scene.recipe_fraction(level);
        let Some(p) = points.iter().find(|p| {
            p.level == level
                && match (p.dt_fraction, at) {
                    (Some(a), Some(b)) => (a - b).abs() < 1e-12,
                    (None, None) => true,
                    _ => false,
                }
        }) else {
            continue;
        };
        let error = relative_error(p.value, reference);
        println!(
            "level_{level}: dt_fraction {}, wall_time_s {:.3}, real_time_factor {:.3}, error_rel {:.4}, {}",
            at.map_or("-".into(), |f| format!("{f}")),
            p.wall_time_s,
            p.real_time_factor,
            error,
            p.status
        );
        let meets = error <= error_bound && p.status != "failed";
        if meets && cheapest.is_none_or(|(_, w)| p.wall_time_s < w) {
            cheapest = Some((level, p.wall_time_s));
        }
    }
    match cheapest {
        Some((level, _)) => {
            println!("cheapest_within_{error_bound}: {level}");
            println!("scene_default_fidelity: {}", scene.default_fidelity());
            if level != scene.default_fidelity() {
                println!(
                    "note: the scene's default_fidelity ({}) is not the cheapest level within the bound ({level})",
                    scene.default_fidelity()
                );
            }
        }
        None => println!("cheapest_within_{error_bound}: none"),
    }

    // Merge into data.csv: this scene's rows replace its old ones.
    let csv_path = out.join("data.csv");
    let mut kept: Vec<String> = std::fs::read_to_string(&csv_path)
        .ok()
        .map(|t| {
            t.lines()
                .skip(1)
                .filter(|l| l.split(',').next() != Some(name.as_str()) && !l.is_empty())
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default();
    kept.extend(rows);
    let mut text = String::from(HEADER);
    text.push('\n');
    for r in &kept {
        writeln!(text, "{r}")?;
    }
    std::fs::write(&csv_path, &text)?;
    plot(&kept, &out.join("plot.png"))?;
    println!("csv: {}", csv_path.display());
    println!("plot: {}", out.join("plot.png").display());
    Ok(())
}

/// Redraws `out/plot.png` from `out/data.csv`.
pub fn redraw(out: &Path) -> Res {
    register_font()?;
    let csv_path = out.join("data.csv");
    let text = std::fs::read_to_string(&csv_path)
        .map_err(|e| format!("cannot read {}: {e}", csv_path.display()))?;
    let rows: Vec<String> = text
        .lines()
        .skip(1)
        .filter(|l| !l.is_empty())
        .map(str::to_string)
        .collect();
    plot(&rows, &out.join("plot.png"))?;
    println!("plot: {}", out.join("plot.png").display());
    Ok(())
}

fn level_colour(level: &str) -> RGBColor {
    match level {
        "analytic" => RGBColor(120, 120, 120),
        "coarse" => RGBColor(40, 120, 200),
        "medium" => RGBColor(230, 140, 30),
        _ => RGBColor(200, 40, 40),
    }
}

/// The Pareto front of `(wall, error)`: the points no other point beats in both, by wall time.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut sorted: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(w, e)| w.is_finite() && e.is_finite())
        .collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut front: Vec<(f64, f64)> = Vec::new();
    for p in sorted {
        if front.last().is_none_or(|last| p.1 < last.1) {
            front.push(p);
        }
    }
    front
}

/// One panel per scene: log wall time against log error, each point labelled with its level
/// and step; the reference (error 0) and runs without an error sit on the bottom and top edges.
fn plot(rows: &[String], png: &Path) -> Res {
    struct Row {
        scene: String,
        level: String,
        f: String,
        wall: f64,
        error: f64,
        status: String,
    }
    let parsed: Vec<Row> = rows
        .iter()
        .filter_map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c.len() >= 9).then(|| Row {
                scene: c[0].into(),
                level: c[1].into(),
                f: c[2].into(),
                wall: c[3].parse().unwrap_or(f64::NAN),
                error: c[4].parse().unwrap_or(f64::NAN),
                status: c[8].into(),
            })
        })
        .collect();
    let mut scenes: Vec<String> = parsed.iter().map(|r| r.scene.clone()).collect();
    scenes.dedup();
    scenes.sort();
    scenes.dedup();
    let root =
        BitMapBackend::new(png, (1200, 560 * scenes.len().max(1) as u32)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((scenes.len().max(1), 1));
    const FLOOR: f64 = 1e-4;
    const CEIL: f64 = 20.0;
    for (panel, scene) in panels.iter().zip(&scenes) {
        let mine: Vec<&Row> = parsed.iter().filter(|r| &r.scene == scene).collect();
        let walls: Vec<f64> = mine
            .iter()
            .map(|r| r.wall.max(1e-6))
            .filter(|w| w.is_finite())
            .collect();
        let lo = walls.iter().copied().fold(f64::INFINITY, f64::min) / 2.0;
        let hi = walls.iter().copied().fold(0.0, f64::max) * 6.0;
        let headline = if scene.starts_with("hollow") {
            "pressure on the inner sphere"
        } else {
            "largest immersion force"
        };
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("{scene}: error of the {headline} vs wall time (reference: full at the finest step)"),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d((lo..hi).log_scale(), (FLOOR..CEIL).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("wall time of one run, s (packing excluded)")
            .y_desc("relative error against full (reference at the floor)")
            .x_label_formatter(&|x| format!("{x:.0e}"))
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .label_style(("sans-serif", 15))
            .draw()?;
        let plotted = |r: &Row| -> (f64, f64) {
            let e = if r.error.is_finite() {
                r.error.clamp(FLOOR, CEIL)
            } else {
                CEIL * 0.8
            };
            (r.wall.max(lo * 1.01), e)
        };
        // Runs without a value, or whose membrane crossed itself or never came to rest, are not
        // candidates (an overlap beyond the Hertz range is, flagged in the CSV: every EPS run has it).
        let usable = |r: &Row| {
            !matches!(
                r.status.as_str(),
                "failed" | "self_intersection" | "not_at_rest"
            )
        };
        let front = pareto_front(
            &mine
                .iter()
                .filter(|r| usable(r))
                .map(|r| (r.wall.max(lo * 1.01), r.error.max(FLOOR)))
                .collect::<Vec<_>>(),
        );
        chart.draw_series(LineSeries::new(front.clone(), BLACK.stroke_width(2)))?;
        for level in ["analytic", "coarse", "medium", "full"] {
            let c = level_colour(level);
            let pts: Vec<&&Row> = mine.iter().filter(|r| r.level == level).collect();
            if pts.is_empty() {
                continue;
            }
            chart
                .draw_series(pts.iter().map(|r| {
                    let (x, y) = plotted(r);
                    if r.status == "failed" {
                        Cross::new((x, y), 7, c.stroke_width(3)).into_dyn()
                    } else if !usable(r) {
                        Circle::new((x, y), 6, c.stroke_width(2)).into_dyn()
                    } else {
                        Circle::new((x, y), 6, c.filled()).into_dyn()
                    }
                }))?
                .label(level)
                .legend(move |(x, y)| Circle::new((x, y), 6, c.filled()));
            // Labels: each level on its own side of its points, so clusters stay readable.
            let (dx, dy) = match level {
                "coarse" => (0.75, 1.9),
                "medium" => (1.05, 0.55),
                _ => (1.1, 1.05),
            };
            for (k, r) in pts.iter().enumerate() {
                let (x, y) = plotted(r);
                let text = if r.f.is_empty() {
                    level.to_string()
                } else if r.status == "failed" {
                    format!("{level} {} failed", r.f)
                } else if r.error == 0.0 {
                    format!("{level} {} (reference)", r.f)
                } else if !usable(r) {
                    format!("{level} {} ({})", r.f, r.status.replace('_', " "))
                } else {
                    format!("{level} {}", r.f)
                };
                // Failed runs share the top edge: stagger them.
                let lift = if r.status == "failed" {
                    0.75f64.powi(k as i32 % 3)
                } else {
                    1.0
                };
                chart.draw_series(std::iter::once(Text::new(
                    text,
                    (x * dx, y * dy * lift),
                    ("sans-serif", 13).into_font().color(&c),
                )))?;
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .label_font(("sans-serif", 15))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pareto_front_keeps_what_nothing_beats_in_both() {
        let pts = [
            (1.0, 0.5),
            (2.0, 0.6),
            (3.0, 0.1),
            (0.5, 0.9),
            (4.0, 0.1),
            (5.0, 0.01),
        ];
        assert_eq!(
            pareto_front(&pts),
            vec![(0.5, 0.9), (1.0, 0.5), (3.0, 0.1), (5.0, 0.01)]
        );
    }
}
