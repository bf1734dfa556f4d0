//! `jamgrip hollow-sphere-gaps`: the hollow-sphere sweep over E (paper Fig. 9) repeated for
//! several initial gaps between the inner membrane and the rigid sphere, on log-log axes.
//!
//! With no gap the DEM pressure hardly depends on E (as the continuum model's p_c, which does
//! not depend on E at all); the paper's 1/E and its vanishing pressure for stiff grains appear
//! once the granulate has to deform to reach the object. This study measures how the curve
//! depends on that gap.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;

use sim_core::fidelity::Fidelity;
use sim_core::scene::hollow_sphere::HollowSphereResult;
use sim_core::scene::HollowSphereSpec;

use super::studies::{create_dir, draw_legend, nearest, register_font, sweep_moduli, SweepSummary};

type Res = Result<(), Box<dyn std::error::Error>>;

/// Pressures below this are drawn on it (the log axis has no 0), Pa.
const PRESSURE_FLOOR: f64 = 100.0;

/// One gap's sweep.
struct GapSweep {
    gap: f64,
    particles: usize,
    pack_wall: f64,
    runs: Vec<(HollowSphereResult, f64)>,
}

/// Runs the E sweep of `points` moduli for every gap in `gaps` (m) and writes `data.csv`,
/// `summary.csv` and `plot.png` into `out`.
pub fn hollow_sphere_gaps(
    scene: &Path,
    gaps: &[f64],
    points: usize,
    threads: usize,
    out: &Path,
    fidelity: Option<Fidelity>,
) -> Res {
    if gaps.is_empty() {
        return Err("--gaps needs at least one gap".into());
    }
    if points < 9 {
        return Err("--points must be at least 9 for the sweep".into());
    }
    let base = HollowSphereSpec::load(scene)?;
    let fidelity = fidelity.unwrap_or(match base.default_fidelity {
        // The analytic counterpressure has no gap and no E: the family needs the DEM.
        Fidelity::Analytic => Fidelity::Coarse,
        f => f,
    });
    if fidelity == Fidelity::Analytic {
        return Err("hollow-sphere-gaps needs a DEM fidelity (coarse, medium, full)".into());
    }
    // Every gap is validated before anything is packed.
    let specs = gaps
        .iter()
        .map(|&gap| {
            let mut spec = base.clone();
            spec.inner_gap = gap;
            spec.validate().map(|()| spec.at_fidelity(fidelity))
        })
        .collect::<Result<Vec<_>, _>>()?;
    create_dir(out)?;
    register_font()?;
    println!("fidelity: {fidelity}");
    let moduli = sweep_moduli(points);
    let per_gap = moduli.len() as f64 * specs[0].rest.max_time;
    let bar = ProgressBar::new((gaps.len() as f64 * per_gap * 1e6) as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {percent}% {msg} [{elapsed_precise}]")
            .expect("valid template"),
    );
    let started = Instant::now();
    let mut sweeps = Vec::with_capacity(specs.len());
    for (g, spec) in specs.iter().enumerate() {
        bar.set_message(format!("gap {:.2} mm: packing", spec.inner_gap * 1e3));
        let t0 = Instant::now();
        let packing = spec.pack()?;
        let pack_wall = t0.elapsed().as_secs_f64();
        let mut runs = Vec::with_capacity(moduli.len());
        for (k, &e) in moduli.iter().enumerate() {
            bar.set_message(format!(
                "gap {:.2} mm, E = {e:.2e} Pa",
                spec.inner_gap * 1e3
            ));
            let offset = g as f64 * per_gap + k as f64 * spec.rest.max_time;
            let t0 = Instant::now();
            let r = spec.run(e, &packing, threads, &mut |t| {
                bar.set_position(((offset + t) * 1e6) as u64)
            })?;
            let wall = t0.elapsed().as_secs_f64();
            bar.suspend(|| {
                println!(
                    "gap {:.2} mm, E {e:.3e} Pa: p = {:.2} Pa, valid {}, at rest {}, peak overlap {:.4}, {} steps, {wall:.1} s",
                    spec.inner_gap * 1e3,
                    r.pressure,
                    r.valid(),
                    r.at_rest,
                    r.peak_overlap_ratio,
                    r.steps
                )
            });
            runs.push((r, wall));
        }
        sweeps.push(GapSweep {
            gap: spec.inner_gap,
            particles: packing.positions.len(),
            pack_wall,
            runs,
        });
    }
    bar.finish_and_clear();

    let mut data = String::from(
        "inner_gap_m,youngs_modulus_pa,pressure_pa,valid,at_rest,peak_overlap_ratio,particles,\
         steps,wall_time_s\n",
    );
    let mut summary = String::from(
        "inner_gap_m,particles,loglog_slope_1e7_1e8,loglog_slope_1e8_1e9,\
         pressure_ratio_e_ge_1e9_to_1e7,pressure_1e10_pa,packing_wall_time_s,sweep_wall_time_s\n",
    );
    for s in &sweeps {
        for (r, wall) in &s.runs {
            writeln!(
                data,
                "{:e},{:e},{:.6},{},{},{:.6},{},{},{:.3}",
                s.gap,
                r.youngs_modulus,
                r.pressure,
                u8::from(r.valid()),
                u8::from(r.at_rest),
                r.peak_overlap_ratio,
                r.particles,
                r.steps,
                wall
            )?;
        }
        let all: Vec<&HollowSphereResult> = s.runs.iter().map(|(r, _)| r).collect();
        let low = SweepSummary::of(&all);
        // The same slope one decade up, where every run is valid (E >= 1e8 Pa).
        let high: Vec<&HollowSphereResult> = all
            .iter()
            .copied()
            .filter(|r| r.youngs_modulus >= 1e8 * (1.0 - 1e-9))
            .collect();
        let slope_high = slope_between(&high, 1e8, 1e9);
        let p_stiff = all
            .iter()
            .max_by(|a, b| a.youngs_modulus.total_cmp(&b.youngs_modulus))
            .map_or(f64::NAN, |r| r.pressure);
        let wall: f64 = s.runs.iter().map(|(_, w)| w).sum::<f64>() + s.pack_wall;
        let (slope, ratio) = low.map_or((f64::NAN, f64::NAN), |l| (l.slope, l.stiff_ratio));
        println!(
            "gap_{:.2}_mm: slope_1e7_1e8 {slope:.3}, slope_1e8_1e9 {slope_high:.3}, ratio_e_ge_1e9_to_1e7 {ratio:.4}, p_1e10 {p_stiff:.1} Pa, {} spheres, {wall:.1} s",
            s.gap * 1e3,
            s.particles
        );
        writeln!(
            summary,
            "{:e},{},{slope:.6},{slope_high:.6},{ratio:.6},{p_stiff:.3},{:.3},{wall:.3}",
            s.gap, s.particles, s.pack_wall
        )?;
    }
    std::fs::write(out.join("data.csv"), data)?;
    std::fs::write(out.join("summary.csv"), summary)?;
    println!("study_wall_time_s: {:.1}", started.elapsed().as_secs_f64());
    plot(&sweeps, &out.join("plot.png"))?;
    println!("csv: {}", out.join("data.csv").display());
    println!("summary: {}", out.join("summary.csv").display());
    println!("plot: {}", out.join("plot.png").display());
    Ok(())
}

/// d ln p / d ln E between the runs nearest `e0` and `e1` (NaN if either pressure is not positive).
fn slope_between(runs: &[&HollowSphereResult], e0: f64, e1: f64) -> f64 {
    match (nearest(runs, e0), nearest(runs, e1)) {
        (Some(a), Some(b))
            if a.pressure > 0.0 && b.pressure > 0.0 && a.youngs_modulus != b.youngs_modulus =>
        {
            (b.pressure / a.pressure).ln() / (b.youngs_modulus / a.youngs_modulus).ln()
        }
        _ => f64::NAN,
    }
}

/// Log-log chart: one line per gap, valid runs filled, flagged runs hollow, a slope -1 guide.
fn plot(sweeps: &[GapSweep], png: &Path) -> Res {
    let root = BitMapBackend::new(png, (900, 640)).into_drawing_area();
    root.fill(&WHITE)?;
    let p_max = sweeps
        .iter()
        .flat_map(|s| s.runs.iter().map(|(r, _)| r.pressure))
        .filter(|p| p.is_finite())
        .fold(PRESSURE_FLOOR, f64::max)
        * 1.5;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Pressure on the rigid sphere against E, by initial gap (paper Fig. 9)",
            ("sans-serif", 21),
        )
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(75)
        .build_cartesian_2d(
            (5e5f64..2e10f64).log_scale(),
            (PRESSURE_FLOOR * 0.8..p_max).log_scale(),
        )?;
    chart
        .configure_mesh()
        .x_desc("particle Young's modulus E [Pa]")
        .y_desc(format!(
            "pressure p [Pa] (below {PRESSURE_FLOOR} Pa drawn on the axis)"
        ))
        .label_style(("sans-serif", 15))
        .x_label_formatter(&|e| format!("{e:.0e}"))
        .y_label_formatter(&|p| format!("{p:.0e}"))
        .draw()?;
    let colours = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
    ];
    let shown = |p: f64| p.max(PRESSURE_FLOOR);
    for (k, s) in sweeps.iter().enumerate() {
        let c = colours[k % colours.len()];
        let line: Vec<(f64, f64)> = s
            .runs
            .iter()
            .map(|(r, _)| (r.youngs_modulus, shown(r.pressure)))
            .collect();
        chart
            .draw_series(LineSeries::new(line, c.stroke_width(2)))?
            .label(format!("gap {:.2} mm", s.gap * 1e3))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
        chart.draw_series(s.runs.iter().map(|(r, _)| {
            let style = if r.valid() {
                c.filled()
            } else {
                c.stroke_width(2)
            };
            Circle::new((r.youngs_modulus, shown(r.pressure)), 5, style)
        }))?;
    }
    // Guide of slope -1 (the paper's p ~ 1/E) through the largest pressure at 1e7 Pa.
    let anchor = sweeps
        .iter()
        .flat_map(|s| s.runs.iter().map(|(r, _)| r))
        .filter(|r| (r.youngs_modulus / 1e7).ln().abs() < 0.1)
        .map(|r| r.pressure)
        .fold(0.0, f64::max);
    if anchor > PRESSURE_FLOOR {
        let guide: Vec<(f64, f64)> = [1e7, 1e9]
            .iter()
            .map(|&e| (e, (anchor * 1e7 / e).max(PRESSURE_FLOOR)))
            .collect();
        chart
            .draw_series(LineSeries::new(guide, BLACK.stroke_width(1)))?
            .label("slope -1 (the paper's p ~ 1/E)")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    }
    chart.draw_series(std::iter::once(Text::new(
        "filled: valid; hollow: overlap beyond 0.1 r or not at rest",
        (6e5, PRESSURE_FLOOR * 1.1),
        ("sans-serif", 14),
    )))?;
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 14)?;
    root.present()?;
    Ok(())
}
