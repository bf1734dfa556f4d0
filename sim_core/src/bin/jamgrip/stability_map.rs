//! `jamgrip stability-map`: the drop scene of `sim_core::stability` on a grid of time step /
//! critical step and particle modulus, classified by the truth and by the world's detector.

use std::fmt::Write as _;
use std::path::Path;

use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;
use rayon::prelude::*;

use sim_core::stability::{DropScene, Outcome, StabilityRun};

use crate::studies::{create_dir, register_font};

type Res = Result<(), Box<dyn std::error::Error>>;

/// The map's time steps, fractions of the critical step (issue 5: 0.05 to 2).
pub const DT_FRACTIONS: [f64; 11] = [0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.6, 2.0];

/// The map's moduli, Pa: 1e5 to 1e10 at half decades (issue 5).
pub fn moduli() -> Vec<f64> {
    (0..=10).map(|k| 10f64.powf(5.0 + 0.5 * k as f64)).collect()
}

fn colour(o: Outcome) -> RGBColor {
    match o {
        Outcome::Stable => RGBColor(90, 170, 90),
        Outcome::InvalidOverlap => RGBColor(240, 170, 40),
        Outcome::Diverged => RGBColor(200, 50, 50),
    }
}

/// Runs the grid on `threads` threads (one run per thread; each run is single-threaded) and
/// writes `data.csv` and `plot.png` into `out`.
pub fn stability_map(out: &Path, threads: usize) -> Res {
    create_dir(out)?;
    register_font()?;
    let scene = DropScene::default();
    let cases: Vec<(f64, f64)> = DT_FRACTIONS
        .iter()
        .flat_map(|&f| moduli().into_iter().map(move |e| (f, e)))
        .collect();
    let bar = ProgressBar::new(cases.len() as u64).with_style(ProgressStyle::with_template(
        "stability-map {bar:40} {pos}/{len} [{elapsed} < {eta}]",
    )?);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()?;
    let runs: Vec<StabilityRun> = pool.install(|| {
        cases
            .par_iter()
            .map(|&(f, e)| {
                let r = scene.run(e, f);
                bar.inc(1);
                r
            })
            .collect::<Result<Vec<_>, _>>()
    })?;
    bar.finish_and_clear();

    let mut csv = String::from(
        "dt_fraction,youngs_modulus_pa,truth,detected,critical_step_s,steps,peak_overlap_ratio,energy_gain,wall_time_s\n",
    );
    for r in &runs {
        writeln!(
            csv,
            "{},{:.6e},{},{},{:.6e},{},{:.6},{:.6e},{:.3}",
            r.dt_fraction,
            r.youngs_modulus,
            r.truth.as_str(),
            r.detected.as_str(),
            r.critical_step,
            r.steps,
            r.peak_overlap_ratio,
            r.energy_gain,
            r.wall_time_s
        )?;
    }
    std::fs::write(out.join("data.csv"), csv)?;

    let agree = runs.iter().filter(|r| r.truth == r.detected).count();
    let missed = runs
        .iter()
        .filter(|r| r.truth.is_failure() && !r.detected.is_failure())
        .count();
    let false_alarms = runs
        .iter()
        .filter(|r| !r.truth.is_failure() && r.detected.is_failure())
        .count();
    let wall: f64 = runs.iter().map(|r| r.wall_time_s).sum();
    println!("runs: {}", runs.len());
    println!("labels_agree: {agree}");
    println!("failures_missed_by_detector: {missed}");
    println!("false_alarms: {false_alarms}");
    println!("run_wall_time_s: {wall:.1}");
    for r in runs.iter().filter(|r| r.truth != r.detected) {
        println!(
            "disagreement: dt_fraction {} E {:.1e} Pa: truth {}, detected {} (peak overlap {:.3e} r, energy gain {:.3e} of the drop energy)",
            r.dt_fraction,
            r.youngs_modulus,
            r.truth.as_str(),
            r.detected.as_str(),
            r.peak_overlap_ratio,
            r.energy_gain
        );
    }

    let png = out.join("plot.png");
    let root = BitMapBackend::new(&png, (1100, 760)).into_drawing_area();
    root.fill(&WHITE)?;
    let rows = DT_FRACTIONS.len();
    let cols = moduli().len();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Square: truth, disc: the simulator's detector; green stable, orange invalid overlap, red diverged",
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(75)
        .build_cartesian_2d(-0.5..cols as f64 - 0.5, -0.5..rows as f64 - 0.5)?;
    let moduli = moduli();
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(cols)
        .y_labels(rows)
        .x_label_formatter(&|x| {
            let k = x.round() as usize;
            moduli
                .get(k)
                .map(|e| format!("{e:.0e}"))
                .unwrap_or_default()
        })
        .y_label_formatter(&|y| {
            let k = y.round() as usize;
            DT_FRACTIONS
                .get(k)
                .map(|f| format!("{f}"))
                .unwrap_or_default()
        })
        .x_desc("particle Young's modulus E, Pa")
        .y_desc("time step / critical step")
        .label_style(("sans-serif", 15))
        .draw()?;
    let col_of = |e: f64| {
        moduli
            .iter()
            .position(|m| (m / e - 1.0).abs() < 1e-9)
            .unwrap_or(0)
    };
    let row_of = |f: f64| DT_FRACTIONS.iter().position(|d| *d == f).unwrap_or(0);
    for r in &runs {
        let (x, y) = (
            col_of(r.youngs_modulus) as f64,
            row_of(r.dt_fraction) as f64,
        );
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x - 0.45, y - 0.45), (x + 0.45, y + 0.45)],
            colour(r.truth).filled(),
        )))?;
        chart.draw_series(std::iter::once(Circle::new(
            (x, y),
            9,
            colour(r.detected).filled(),
        )))?;
        chart.draw_series(std::iter::once(Circle::new(
            (x, y),
            9,
            BLACK.stroke_width(1),
        )))?;
        if r.truth.is_failure() != r.detected.is_failure() {
            chart.draw_series(std::iter::once(Cross::new(
                (x, y),
                14,
                BLACK.stroke_width(3),
            )))?;
        }
    }
    // The critical step (between rows 0.9 and 1.1); a cross marks a run where one side says
    // stable and the other does not.
    let y_crit = (row_of(0.9) as f64 + row_of(1.1) as f64) / 2.0;
    chart.draw_series(LineSeries::new(
        [(-0.5, y_crit), (cols as f64 - 0.5, y_crit)],
        BLACK.stroke_width(2),
    ))?;
    root.present()?;
    println!("csv: {}", out.join("data.csv").display());
    println!("plot: {}", png.display());
    Ok(())
}
