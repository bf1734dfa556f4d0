//! Studies: each writes `data.csv` and `plot.png` into its output directory.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;

use sim_core::continuum::{counterpressure, counterpressure_as_published};
use sim_core::fidelity::Fidelity;
use sim_core::scene::hollow_sphere::HollowSphereResult;
use sim_core::scene::HollowSphereSpec;

type Res = Result<(), Box<dyn std::error::Error>>;

/// Makes a TrueType font known to plotters as "sans-serif" (`JAMGRIP_FONT` or DejaVu Sans).
pub(crate) fn register_font() -> Result<(), Box<dyn std::error::Error>> {
    sim_core::charts::register_font().map_err(Into::into)
}

pub(crate) fn create_dir(out: &Path) -> Res {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    Ok(())
}

/// Diverging colour for `v` clipped to [-1, 1]: blue (negative), white (0), red (positive).
fn diverging(v: f64) -> RGBColor {
    let v = v.clamp(-1.0, 1.0);
    let fade = |c: f64| (255.0 * (1.0 - v.abs() * (1.0 - c))) as u8;
    if v >= 0.0 {
        RGBColor(fade(0.85), fade(0.15), fade(0.15))
    } else {
        RGBColor(fade(0.15), fade(0.3), fade(0.85))
    }
}

/// `jamgrip counterpressure-map`: p_c / p_vac of the solved and the printed Eq. 3 on a grid.
pub fn counterpressure_map(out: &Path, resolution: usize) -> Res {
    if resolution < 2 {
        return Err("--resolution must be at least 2".into());
    }
    create_dir(out)?;
    register_font()?;
    let (rho_lo, rho_hi) = (1.0, 3.0);
    let (nu_lo, nu_hi) = (-1.0, 0.5);
    let rho_at = |k: usize| rho_lo + (rho_hi - rho_lo) * k as f64 / (resolution - 1) as f64;
    // nu = -1 itself is outside the valid range: the grid starts just inside it.
    let nu_at =
        |k: usize| nu_lo + 1e-9 + (nu_hi - nu_lo - 1e-9) * k as f64 / (resolution - 1) as f64;
    let mut csv = String::from("radius_ratio,poisson_ratio,pc_over_pvac,pc_over_pvac_as_printed\n");
    let mut grid = Vec::with_capacity(resolution * resolution);
    for i in 0..resolution {
        for j in 0..resolution {
            let (rho, nu) = (rho_at(i), nu_at(j));
            let solved = counterpressure(rho, nu, 1.0);
            let printed = counterpressure_as_published(rho, nu, 1.0);
            writeln!(csv, "{rho:.6},{nu:.6},{solved:.9e},{printed:.9e}")?;
            grid.push((rho, nu, solved, printed));
        }
    }
    std::fs::write(out.join("data.csv"), csv)?;

    let png = out.join("plot.png");
    let root = BitMapBackend::new(&png, (1400, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let (panels, bar) = root.split_horizontally(1260);
    let halves = panels.split_evenly((1, 2));
    let clip = 2.0;
    let d_rho = (rho_hi - rho_lo) / (resolution - 1) as f64;
    let d_nu = (nu_hi - nu_lo) / (resolution - 1) as f64;
    for (panel, (title, pick)) in halves.iter().zip([
        ("p_c / p_vac solved with u(r_in) = 0", 0usize),
        ("p_c / p_vac of Eq. 3 as printed (paper Fig. 6)", 1),
    ]) {
        let mut chart = ChartBuilder::on(panel)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(rho_lo..rho_hi, nu_lo..nu_hi)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("r_out / r_in")
            .y_desc("Poisson ratio nu")
            .label_style(("sans-serif", 15))
            .draw()?;
        chart.draw_series(grid.iter().map(|&(rho, nu, s, p)| {
            let v = if pick == 0 { s } else { p };
            Rectangle::new(
                [
                    (rho - 0.5 * d_rho, nu - 0.5 * d_nu),
                    (rho + 0.5 * d_rho, nu + 0.5 * d_nu),
                ],
                diverging(v / clip).filled(),
            )
        }))?;
        // The two sign lines of the paper.
        let cube_root_two = 2f64.cbrt();
        chart
            .draw_series(LineSeries::new(
                [(cube_root_two, nu_lo), (cube_root_two, nu_hi)],
                BLACK.stroke_width(2),
            ))?
            .label("r_out / r_in = 2^(1/3)");
        chart.draw_series(LineSeries::new(
            [(rho_lo, 0.5 - 0.004), (rho_hi, 0.5 - 0.004)],
            BLACK.stroke_width(3),
        ))?;
        chart.draw_series(std::iter::once(Text::new(
            "2^(1/3)",
            (cube_root_two + 0.03, nu_lo + 0.08),
            ("sans-serif", 15),
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            "nu = 1/2",
            (2.4, 0.5 - 0.09),
            ("sans-serif", 15),
        )))?;
    }
    // Colour bar.
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(40)
        .margin_bottom(57)
        .margin_right(10)
        .y_label_area_size(45)
        .build_cartesian_2d(0.0..1.0, -clip..clip)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc("p_c / p_vac (clipped)")
        .label_style(("sans-serif", 14))
        .draw()?;
    let steps = 100;
    cb.draw_series((0..steps).map(|k| {
        let lo = -clip + 2.0 * clip * k as f64 / steps as f64;
        let hi = lo + 2.0 * clip / steps as f64;
        Rectangle::new(
            [(0.0, lo), (1.0, hi)],
            diverging(0.5 * (lo + hi) / clip).filled(),
        )
    }))?;
    root.present()?;
    println!("csv: {}", out.join("data.csv").display());
    println!("plot: {}", png.display());
    Ok(())
}

/// Draws the series legend in the studies' common style at `position`, labels at `size` px.
pub(crate) fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
    size: u32,
) -> Res
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: plotters::coord::CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", size))
        .draw()?;
    Ok(())
}

/// 200 points of the fitted hyperbola `a / E + b` for E log spaced over `[10^l0, 10^l1]`, clamped
/// to `[0, top]`.
pub(crate) fn hyperbola_curve(a: f64, b: f64, l0: f64, l1: f64, top: f64) -> Vec<(f64, f64)> {
    (0..200)
        .map(|k| {
            let e = 10f64.powf(l0 + (l1 - l0) * k as f64 / 199.0);
            (e, (a / e + b).clamp(0.0, top))
        })
        .collect()
}

/// Least-squares fit of `p = a / E + b`; returns `(a, b)`.
pub fn fit_hyperbola(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(sx, sy), &(e, p)| (sx + 1.0 / e, sy + p));
    let (mx, my) = (sx / n, sy / n);
    let (sxx, sxy) = points.iter().fold((0.0, 0.0), |(sxx, sxy), &(e, p)| {
        let dx = 1.0 / e - mx;
        (sxx + dx * dx, sxy + dx * (p - my))
    });
    if sxx == 0.0 {
        return None;
    }
    let a = sxy / sxx;
    Some((a, my - a * mx))
}

/// The two numbers the paper's Fig. 9 is read by: the log-log slope of p(E) between the runs
/// nearest 1e7 and 1e8 Pa (the paper: about -1), and the mean pressure of the runs at E >= 1e9 Pa
/// over the pressure of the run nearest 1e7 Pa (the paper: it vanishes).
pub(crate) struct SweepSummary {
    /// d ln p / d ln E between `e_lo` and `e_hi`.
    pub slope: f64,
    /// Modulus of the run nearest 1e7 Pa.
    pub e_lo: f64,
    /// Modulus of the run nearest 1e8 Pa.
    pub e_hi: f64,
    /// Mean p over E >= 1e9 Pa divided by p at `e_lo` (NaN without runs at E >= 1e9).
    pub stiff_ratio: f64,
}

impl SweepSummary {
    pub(crate) fn of(results: &[&HollowSphereResult]) -> Option<Self> {
        let (lo, hi) = (nearest(results, 1e7)?, nearest(results, 1e8)?);
        let slope = (hi.pressure / lo.pressure).ln() / (hi.youngs_modulus / lo.youngs_modulus).ln();
        let stiff: Vec<f64> = results
            .iter()
            .filter(|r| r.youngs_modulus >= 1e9 * (1.0 - 1e-9))
            .map(|r| r.pressure)
            .collect();
        let stiff_ratio = if stiff.is_empty() {
            f64::NAN
        } else {
            stiff.iter().sum::<f64>() / stiff.len() as f64 / lo.pressure
        };
        Some(Self {
            slope,
            e_lo: lo.youngs_modulus,
            e_hi: hi.youngs_modulus,
            stiff_ratio,
        })
    }
}

/// The run whose modulus is nearest `target` (Pa) on a log scale.
pub(crate) fn nearest<'a>(
    runs: &[&'a HollowSphereResult],
    target: f64,
) -> Option<&'a HollowSphereResult> {
    runs.iter().copied().min_by(|x, y| {
        let dx = (x.youngs_modulus / target).ln().abs();
        let dy = (y.youngs_modulus / target).ln().abs();
        dx.total_cmp(&dy)
    })
}

/// `points` log-spaced moduli from 1e6 to 1e10 Pa (the sweep of `jamgrip hollow-sphere`).
pub(crate) fn sweep_moduli(points: usize) -> Vec<f64> {
    (0..points)
        .map(|k| 10f64.powf(6.0 + 4.0 * k as f64 / (points - 1) as f64))
        .collect()
}

fn print_result(r: &HollowSphereResult, wall: f64) {
    println!("youngs_modulus_pa: {:e}", r.youngs_modulus);
    println!("pressure_pa: {:.6}", r.pressure);
    println!("pressure_spread: {:.4}", r.pressure_spread);
    println!("valid: {}", u8::from(r.valid()));
    println!("at_rest: {}", r.at_rest);
    println!("invalid_overlap: {}", r.invalid_overlap);
    println!("self_intersection: {}", r.self_intersection);
    println!("peak_overlap_ratio: {:.5}", r.peak_overlap_ratio);
    println!("particles: {}", r.particles);
    println!("volume_fraction: {:.4}", r.volume_fraction);
    println!("core_fraction: {:.4}", r.core_fraction);
    println!("time_step_s: {:e}", r.time_step);
    println!("steps: {}", r.steps);
    println!("simulated_time_s: {:.5}", r.time);
    println!("wall_time_s: {wall:.2}");
    if let Some(f) = &r.failure {
        println!("failure: {f}");
    }
}

/// `jamgrip hollow-sphere`: one run, or the sweep over E with CSV and chart.
pub fn hollow_sphere(
    scene: &Path,
    youngs: Option<f64>,
    sweep: bool,
    points: usize,
    threads: usize,
    out: &Path,
    inner_gap: Option<f64>,
    fidelity: Option<Fidelity>,
) -> Res {
    let mut spec = HollowSphereSpec::load(scene)?;
    if let Some(gap) = inner_gap {
        spec.inner_gap = gap;
        spec.validate()?;
    }
    let fidelity = match fidelity {
        Some(f) => f,
        // The analytic counterpressure does not depend on E, so a sweep over E runs the
        // cheapest DEM level (coarse: within 1 % of full in results/speed-accuracy).
        None if sweep && spec.default_fidelity == Fidelity::Analytic => Fidelity::Coarse,
        None => spec.default_fidelity,
    };
    println!("fidelity: {fidelity}");
    if fidelity == Fidelity::Analytic {
        if sweep {
            return Err(
                "--sweep needs a DEM fidelity (coarse, medium, full): the analytic \
                        counterpressure does not depend on E"
                    .into(),
            );
        }
        println!("pressure_pa: {:.6}", spec.analytic_pressure()?);
        println!("bulk_poisson_ratio: {}", spec.bulk_poisson_ratio);
        if let Some(e) = youngs {
            println!(
                "note: the analytic level does not depend on the granulate's E ({e:e} Pa); \
                 --fidelity coarse|medium|full runs the DEM"
            );
        }
        return Ok(());
    }
    let spec = spec.at_fidelity(fidelity);
    if sweep && points < 9 {
        return Err("--points must be at least 9 for the sweep".into());
    }
    let moduli: Vec<f64> = if sweep {
        sweep_moduli(points)
    } else {
        vec![youngs.unwrap_or(spec.grain.youngs_modulus)]
    };
    if sweep {
        create_dir(out)?;
        register_font()?;
    }
    let started = Instant::now();
    let packing = spec.pack()?;
    let pack_wall = started.elapsed().as_secs_f64();
    println!(
        "packing: {} spheres (of {} inserted), volume fraction {:.4}, core {:.4}, {} steps, {:.1} s",
        packing.positions.len(),
        packing.inserted,
        packing.volume_fraction,
        packing.core_fraction,
        packing.steps,
        pack_wall
    );
    let bar = ProgressBar::new((moduli.len() as f64 * spec.rest.max_time * 1e6) as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {percent}% {msg} [{elapsed_precise}]")
            .expect("valid template"),
    );
    let mut results = Vec::new();
    for (k, &e) in moduli.iter().enumerate() {
        bar.set_message(format!("E = {e:.2e} Pa"));
        let t0 = Instant::now();
        let base = k as f64 * spec.rest.max_time;
        let r = spec.run(e, &packing, threads, &mut |t| {
            bar.set_position(((base + t) * 1e6) as u64)
        })?;
        let wall = t0.elapsed().as_secs_f64();
        bar.set_position(((base + spec.rest.max_time) * 1e6) as u64);
        bar.suspend(|| {
            if !sweep {
                print_result(&r, wall);
            } else {
                println!(
                    "E {e:.3e} Pa: p = {:.2} Pa, valid {}, at rest {}, peak overlap {:.4}, {} steps, {wall:.1} s",
                    r.pressure,
                    r.valid(),
                    r.at_rest,
                    r.peak_overlap_ratio,
                    r.steps
                )
            }
        });
        results.push((r, wall));
    }
    bar.finish_and_clear();
    if !sweep {
        return Ok(());
    }
    let valid: Vec<(f64, f64)> = results
        .iter()
        .filter(|(r, _)| r.valid())
        .map(|(r, _)| (r.youngs_modulus, r.pressure))
        .collect();
    let fit = fit_hyperbola(&valid);
    let mut csv = String::from(
        "youngs_modulus_pa,pressure_pa,valid,at_rest,invalid_overlap,self_intersection,\
         peak_overlap_ratio,pressure_spread,particles,steps,time_step_s,simulated_time_s,\
         wall_time_s,fit_pressure_pa\n",
    );
    for (r, wall) in &results {
        let f = fit.map_or(f64::NAN, |(a, b)| a / r.youngs_modulus + b);
        writeln!(
            csv,
            "{:e},{:.6},{},{},{},{},{:.6},{:.6},{},{},{:e},{:.6},{:.3},{:.6}",
            r.youngs_modulus,
            r.pressure,
            u8::from(r.valid()),
            u8::from(r.at_rest),
            u8::from(r.invalid_overlap),
            u8::from(r.self_intersection),
            r.peak_overlap_ratio,
            r.pressure_spread,
            r.particles,
            r.steps,
            r.time_step,
            r.time,
            wall,
            f
        )?;
    }
    std::fs::write(out.join("data.csv"), csv)?;
    let total: f64 = results.iter().map(|(_, w)| w).sum::<f64>() + pack_wall;
    if let Some((a, b)) = fit {
        println!("fit: p = {a:.6e} / E + {b:.6}");
    }
    let only: Vec<&HollowSphereResult> = results.iter().map(|(r, _)| r).collect();
    if let Some(s) = SweepSummary::of(&only) {
        println!(
            "loglog_slope_1e7_1e8: {:.4} (E {:.3e} -> {:.3e} Pa)",
            s.slope, s.e_lo, s.e_hi
        );
        println!("pressure_ratio_e_ge_1e9_to_1e7: {:.5}", s.stiff_ratio);
    }
    println!("sweep_wall_time_s: {total:.1}");

    let png = out.join("plot.png");
    let root = BitMapBackend::new(&png, (900, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let p_max = results
        .iter()
        .map(|(r, _)| r.pressure)
        .filter(|p| p.is_finite())
        .fold(0.0, f64::max)
        * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Pressure on the rigid inner sphere (paper Fig. 9)",
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(75)
        .build_cartesian_2d((5e5f64..2e10f64).log_scale(), 0.0..p_max.max(1.0))?;
    chart
        .configure_mesh()
        .x_desc("particle Young's modulus E [Pa]")
        .y_desc("pressure p [Pa]")
        .label_style(("sans-serif", 15))
        .x_label_formatter(&|e| format!("{e:.0e}"))
        .draw()?;
    if let Some((a, b)) = fit {
        // Drawn over the valid runs' range, where it was fitted (and a little beyond).
        let e_lo = valid.iter().map(|v| v.0).fold(f64::INFINITY, f64::min) / 2.0;
        let (l0, l1) = (e_lo.log10(), 2e10f64.log10());
        chart
            .draw_series(LineSeries::new(
                hyperbola_curve(a, b, l0, l1, p_max),
                RGBColor(120, 120, 120).stroke_width(2),
            ))?
            .label(format!("fit p = {a:.3e} / E + {b:.1}"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RGBColor(120, 120, 120)));
    }
    chart
        .draw_series(
            results
                .iter()
                .filter(|(r, _)| r.valid())
                .map(|(r, _)| Circle::new((r.youngs_modulus, r.pressure), 6, BLUE.filled())),
        )?
        .label("valid runs")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, BLUE.filled()));
    chart
        .draw_series(
            results
                .iter()
                .filter(|(r, _)| !r.valid() && r.pressure.is_finite())
                .map(|(r, _)| Cross::new((r.youngs_modulus, r.pressure), 7, RED.stroke_width(2))),
        )?
        .label("flagged: overlap beyond the valid range, or not at rest")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, RED.stroke_width(2)));
    // Upper right: the points of a sweep fall with E there, or are far below the top.
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 15)?;
    root.present()?;
    println!("csv: {}", out.join("data.csv").display());
    println!("plot: {}", png.display());
    Ok(())
}
