//! Grip studies (paper Figs. 2, 3 and 10): one cycle, the force signal, repeatability and the
//! holding force against the particle modulus. Each study writes `data.csv` and `plot.png`.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;

use crate::packing_file;
use sim_core::grip::{Fidelity, GripResult, Phase};
use sim_core::scene::{GripperSpec, Packing};

type Res = Result<(), Box<dyn std::error::Error>>;

/// A bar over simulated time (microseconds), the message naming the run and phase.
fn time_bar(total_s: f64) -> ProgressBar {
    let bar = ProgressBar::new((total_s * 1e6) as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {percent}% {msg} [{elapsed_precise}]")
            .expect("valid template"),
    );
    bar
}

/// Wall times of one cycle, s: the packing (0 at the analytic fidelity) and the cycle itself
/// (settling and the process), of which the process.
#[derive(Debug, Clone, Copy)]
pub struct Wall {
    pub packing: f64,
    pub cycle: f64,
    pub process: f64,
}

impl Wall {
    /// Simulated seconds of the grip process per wall second (the settling, done once when a
    /// node resets, is not counted); NaN at the analytic fidelity.
    pub fn real_time_factor(&self, r: &GripResult) -> f64 {
        match r.phases.first() {
            Some(start) if r.steps > 0 && self.process > 0.0 => {
                (r.end_time - start.time) / self.process
            }
            _ => f64::NAN,
        }
    }
}

/// Runs one cycle with a progress bar, packing first.
pub fn run_cycle(
    spec: &GripperSpec,
    fidelity: Fidelity,
    threads: usize,
    label: &str,
) -> Result<(GripResult, Wall), Box<dyn std::error::Error>> {
    run_cycle_from(spec, fidelity, threads, label, None)
}

/// [`run_cycle`] from a packing made by `spec.at_fidelity(fidelity).pack()` if given.
pub fn run_cycle_from(
    spec: &GripperSpec,
    fidelity: Fidelity,
    threads: usize,
    label: &str,
    packing: Option<&Packing>,
) -> Result<(GripResult, Wall), Box<dyn std::error::Error>> {
    if fidelity == Fidelity::Analytic {
        let t0 = Instant::now();
        let r = spec.grip(fidelity, threads, &mut |_, _| {})?;
        let cycle = t0.elapsed().as_secs_f64();
        return Ok((
            r,
            Wall {
                packing: 0.0,
                cycle,
                process: cycle,
            },
        ));
    }
    // Expected simulated time: both settlings at their bound plus the process at its pace.
    let p = &spec.process;
    let nominal = 2.0 * spec.settle.max_time
        + p.fluidize_time
        + (p.approach_gap + p.indentation_depth) / p.immersion_speed
        + p.relaxation.max_time
        + 5.0 * p.vacuum_time_constant
        + p.evacuation.max_time
        + p.pull_distance / p.pull_speed;
    let spec = spec.at_fidelity(fidelity);
    let t0 = Instant::now();
    let made;
    let packing = match packing {
        Some(p) => p,
        None => {
            made = spec.pack()?;
            &made
        }
    };
    let packed = t0.elapsed().as_secs_f64();
    let bar = time_bar(nominal);
    let mut offset = 0.0;
    let mut last = 0.0;
    let t1 = Instant::now();
    let mut show = |t: f64, phase: Phase| {
        // The consolidation and the settling each start their clock at 0.
        if t < last {
            offset += last;
        }
        last = t;
        bar.set_position(((offset + t) * 1e6) as u64);
        bar.set_message(format!("{label} {}", phase.name()));
    };
    let rig = spec.rig(packing, threads, &mut show)?;
    let t2 = Instant::now();
    let mut r = spec.run_process(rig, &mut show);
    bar.finish_and_clear();
    r.fidelity = fidelity;
    Ok((
        r,
        Wall {
            packing: packed,
            cycle: t1.elapsed().as_secs_f64(),
            process: t2.elapsed().as_secs_f64(),
        },
    ))
}

/// The last packing made, reused while the geometry and seed agree (a packing depends on
/// nothing else), so soft and rigid runs of one seed pack once.
#[derive(Default)]
pub struct PackingCache {
    last: Option<(String, Packing)>,
}

impl PackingCache {
    /// [`run_cycle`] through the cache; the wall time's packing part is 0 when reused.
    pub fn cycle(
        &mut self,
        spec: &GripperSpec,
        fidelity: Fidelity,
        threads: usize,
        label: &str,
    ) -> Result<(GripResult, Wall), Box<dyn std::error::Error>> {
        if fidelity == Fidelity::Analytic {
            return run_cycle(spec, fidelity, threads, label);
        }
        let at = spec.at_fidelity(fidelity);
        let key = format!(
            "{:?}",
            (
                at.seed,
                at.particle_radius,
                at.bag_radius,
                at.membrane.level,
                at.fill_fraction
            )
        );
        let t0 = Instant::now();
        if self.last.as_ref().is_none_or(|(k, _)| *k != key) {
            self.last = Some((key, at.pack()?));
        }
        let packed = t0.elapsed().as_secs_f64();
        let packing = self.last.as_ref().map(|(_, p)| p);
        let (r, mut wall) = run_cycle_from(spec, fidelity, threads, label, packing)?;
        wall.packing = packed;
        Ok((r, wall))
    }
}

/// Prints a result, one `key: value` per line.
pub fn print_result(r: &GripResult, wall: Wall) {
    println!("fidelity: {}", r.fidelity.name());
    println!("holding_force_n: {:.6}", r.holding_force);
    println!(
        "continuum_holding_force_n: {:.6}",
        r.continuum_holding_force
    );
    println!(
        "lifting_force_before_pull_n: {:.6}",
        r.lifting_force_before_pull
    );
    println!("valid: {}", u8::from(r.valid()));
    println!("released: {}", r.released);
    for b in &r.phases {
        println!("phase_{}_s: {:.6}", b.phase.name(), b.time);
    }
    if let Some(t) = r.contact_established {
        println!("contact_established_s: {t:.6}");
    }
    if let Some(t) = r.contact_lost {
        println!("contact_lost_s: {t:.6}");
    }
    let volume = |phase: Phase| {
        r.signal
            .iter()
            .find(|s| s.phase == phase)
            .map(|s| s.bag_volume)
    };
    if let (Some(v0), Some(v1)) = (volume(Phase::Evacuation), volume(Phase::Pull)) {
        println!("bag_volume_before_evacuation_m3: {v0:.6e}");
        println!("bag_volume_after_evacuation_m3: {v1:.6e}");
    }
    println!("peak_immersion_force_n: {:.6}", r.peak_immersion_force());
    if let Some(strain) = r.settled_membrane_strain {
        println!("settled_membrane_mean_strain: {strain:.6}");
    }
    println!("relaxation_settled: {}", r.relaxation_settled);
    println!("evacuation_settled: {}", r.evacuation_settled);
    println!("particles: {}", r.particles);
    println!("time_step_s: {:e}", r.time_step);
    println!("steps: {}", r.steps);
    println!("consolidation_steps: {}", r.consolidation_steps);
    println!("simulated_time_s: {:.5}", r.end_time);
    println!("peak_overlap_ratio: {:.5}", r.peak_overlap_ratio);
    println!("invalid_overlap: {}", r.invalid_overlap);
    println!("self_intersection: {}", r.self_intersection);
    println!("packing_wall_time_s: {:.2}", wall.packing);
    println!("cycle_wall_time_s: {:.2}", wall.cycle);
    println!("process_wall_time_s: {:.2}", wall.process);
    let rtf = wall.real_time_factor(r);
    if rtf.is_finite() {
        println!("real_time_factor: {rtf:.4}");
    }
    if let Some(f) = &r.failure {
        println!("failure: {f}");
    }
}

/// `jamgrip grip`: one cycle; optionally the signal as CSV.
pub fn grip(
    scene: &Path,
    fidelity: Fidelity,
    youngs: Option<f64>,
    threads: usize,
    signal: Option<&Path>,
    packing_file: Option<&Path>,
) -> Res {
    let mut spec = GripperSpec::load(scene)?;
    if let Some(e) = youngs {
        spec.grain.youngs_modulus = e;
        spec.validate()?;
    }
    let packing = match packing_file {
        Some(path) if fidelity != Fidelity::Analytic => Some(packing_file::load_or_pack(
            &spec.at_fidelity(fidelity),
            path,
        )?),
        _ => None,
    };
    let (r, wall) = run_cycle_from(&spec, fidelity, threads, fidelity.name(), packing.as_ref())?;
    print_result(&r, wall);
    if let Some(path) = signal {
        let mut csv = String::from(
            "time_s,force_z_n,stage_position_m,pressure_difference_pa,phase,bag_volume_m3,wrap_angle_deg\n",
        );
        for s in &r.signal {
            writeln!(
                csv,
                "{:.6},{:.6},{:.7},{:.2},{},{:.6e},{:.2}",
                s.time,
                s.force_z,
                s.stage_position,
                s.pressure_difference,
                s.phase.name(),
                s.bag_volume,
                s.wrap_angle_deg
            )?;
        }
        std::fs::write(path, csv)?;
        println!("signal: {}", path.display());
    }
    Ok(())
}

/// Shading of each phase in the force charts.
fn phase_colour(phase: Phase) -> RGBColor {
    match phase {
        Phase::Fluidize => RGBColor(235, 235, 235),
        Phase::Immersion => RGBColor(210, 225, 245),
        Phase::Relaxation => RGBColor(235, 235, 235),
        Phase::Evacuation => RGBColor(210, 225, 245),
        Phase::Pull => RGBColor(235, 235, 235),
        Phase::Done => WHITE,
    }
}

/// Draws one load-cell signal with its phases shaded and the holding force marked.
fn draw_signal(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    title: &str,
    r: &GripResult,
    colour: RGBColor,
) -> Res {
    let t0 = r.phases.first().map_or(0.0, |b| b.time);
    let t1 = r.signal.last().map_or(t0 + 1e-3, |s| s.time).max(t0 + 1e-3);
    let (lo, hi) = r.signal.iter().fold((0.0f64, 0.0f64), |(lo, hi), s| {
        (lo.min(s.force_z), hi.max(s.force_z))
    });
    let pad = 0.08 * (hi - lo).max(0.1);
    let (lo, hi) = (lo - pad, hi + pad);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d(0.0..(t1 - t0), lo..hi)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("time since fluidize start [s]")
        .y_desc("force z [N]")
        .label_style(("sans-serif", 14))
        .draw()?;
    for (k, b) in r.phases.iter().enumerate() {
        let end = r.phases.get(k + 1).map_or(t1, |n| n.time);
        chart.draw_series(std::iter::once(Rectangle::new(
            [(b.time - t0, lo), (end - t0, hi)],
            phase_colour(b.phase).filled(),
        )))?;
        if b.phase != Phase::Done {
            chart.draw_series(std::iter::once(Text::new(
                b.phase.name().to_string(),
                (b.time - t0 + 0.002 * (t1 - t0), lo + 0.04 * (hi - lo)),
                ("sans-serif", 13).into_font().color(&RGBColor(40, 70, 140)),
            )))?;
        }
    }
    chart.draw_series(LineSeries::new(
        [(0.0, 0.0), (t1 - t0, 0.0)],
        RGBColor(120, 120, 120),
    ))?;
    chart
        .draw_series(LineSeries::new(
            r.signal.iter().map(|s| (s.time - t0, s.force_z)),
            colour.stroke_width(2),
        ))?
        .label(format!("holding force {:.3} N", r.holding_force))
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
    if let Some(s) = r
        .signal
        .iter()
        .filter(|s| s.phase == Phase::Pull || s.phase == Phase::Done)
        .min_by(|a, b| a.force_z.total_cmp(&b.force_z))
    {
        chart.draw_series(std::iter::once(Circle::new(
            (s.time - t0, s.force_z),
            6,
            colour.filled(),
        )))?;
    }
    super::studies::draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 14)?;
    Ok(())
}

/// `jamgrip force-signal`: the load-cell signal of one soft and one rigid cycle (Fig. 2).
pub fn force_signal(
    soft: &Path,
    rigid: &Path,
    fidelity: Fidelity,
    threads: usize,
    out: &Path,
) -> Res {
    super::studies::create_dir(out)?;
    super::studies::register_font()?;
    let mut runs = Vec::new();
    let mut cache = PackingCache::default();
    for (material, scene) in [("soft", soft), ("rigid", rigid)] {
        let spec = GripperSpec::load(scene)?;
        let (r, wall) = cache.cycle(&spec, fidelity, threads, material)?;
        println!(
            "{material}: holding {:.4} N, lifting before pull {:.4} N, continuum {:.4} N, valid {}, {} steps, packing {:.1} s, cycle {:.1} s",
            r.holding_force,
            r.lifting_force_before_pull,
            r.continuum_holding_force,
            r.valid(),
            r.steps,
            wall.packing,
            wall.cycle
        );
        println!("{material}_packing_wall_time_s: {:.2}", wall.packing);
        println!("{material}_cycle_wall_time_s: {:.2}", wall.cycle);
        runs.push((material, r, wall));
    }
    let mut csv = String::from(
        "material,time_s,force_z_n,phase,stage_position_m,pressure_difference_pa,bag_volume_m3\n",
    );
    for (material, r, _) in &runs {
        for s in &r.signal {
            writeln!(
                csv,
                "{material},{:.6},{:.6},{},{:.7},{:.2},{:.6e}",
                s.time,
                s.force_z,
                s.phase.name(),
                s.stage_position,
                s.pressure_difference,
                s.bag_volume
            )?;
        }
    }
    std::fs::write(out.join("data.csv"), csv)?;
    let png = out.join("plot.png");
    let root = BitMapBackend::new(&png, (1000, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    for ((material, r, _), (area, colour)) in runs.iter().zip(
        panels
            .iter()
            .zip([RGBColor(31, 119, 180), RGBColor(255, 127, 14)]),
    ) {
        let title = format!(
            "{} particles ({}, E = {:.1e} Pa): load-cell force through the grip (paper Fig. 2)",
            material,
            fidelity.name(),
            GripperSpec::load(if *material == "soft" { soft } else { rigid })?
                .grain
                .youngs_modulus
        );
        draw_signal(area, &title, r, colour)?;
    }
    root.present()?;
    println!("csv: {}", out.join("data.csv").display());
    println!("plot: {}", png.display());
    Ok(())
}

/// `jamgrip repeatability`: `seeds` packings each for soft and rigid (Fig. 3).
pub fn repeatability(
    soft: &Path,
    rigid: &Path,
    fidelity: Fidelity,
    seeds: u64,
    threads: usize,
    out: &Path,
) -> Res {
    if seeds < 2 {
        return Err("--seeds must be at least 2".into());
    }
    super::studies::create_dir(out)?;
    super::studies::register_font()?;
    let started = Instant::now();
    let mut rows: Vec<(&str, u64, GripResult, f64)> = Vec::new();
    let mut cache = PackingCache::default();
    for seed in 1..=seeds {
        for (material, scene) in [("soft", soft), ("rigid", rigid)] {
            let mut spec = GripperSpec::load(scene)?;
            spec.seed = seed;
            let label = format!("{material} seed {seed}");
            let (r, wall) = cache.cycle(&spec, fidelity, threads, &label)?;
            println!(
                "{material} seed {seed}: holding {:.4} N, valid {}, packing {:.1} s, cycle {:.1} s",
                r.holding_force,
                r.valid(),
                wall.packing,
                wall.cycle
            );
            rows.push((material, seed, r, wall.cycle));
        }
    }
    let mut csv = String::from(
        "material,seed,holding_force_n,valid,continuum_holding_force_n,lifting_force_before_pull_n,\
         particles,steps,wall_time_s\n",
    );
    for (material, seed, r, wall) in &rows {
        writeln!(
            csv,
            "{material},{seed},{:.6},{},{:.6},{:.6},{},{},{wall:.2}",
            r.holding_force,
            u8::from(r.valid()),
            r.continuum_holding_force,
            r.lifting_force_before_pull,
            r.particles,
            r.steps
        )?;
    }
    std::fs::write(out.join("data.csv"), csv)?;
    let stats = |m: &str| {
        let f: Vec<f64> = rows
            .iter()
            .filter(|r| r.0 == m)
            .map(|r| r.2.holding_force)
            .collect();
        let mean = f.iter().sum::<f64>() / f.len() as f64;
        let sd = (f.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (f.len() - 1) as f64).sqrt();
        (mean, sd)
    };
    let (ms, ss) = stats("soft");
    let (mr, sr) = stats("rigid");
    println!("soft_mean_n: {ms:.5}");
    println!("soft_sd_n: {ss:.5}");
    println!("rigid_mean_n: {mr:.5}");
    println!("rigid_sd_n: {sr:.5}");
    let continuum = rows.first().map_or(0.0, |r| r.2.continuum_holding_force);
    let ratio = if mr > 0.0 {
        format!("{:.4}", ms / mr)
    } else {
        "undefined (rigid mean 0)".to_string()
    };
    println!("ratio_of_means: {ratio}");
    println!("continuum_holding_force_n: {continuum:.5}");
    println!("soft_vs_experiment_14n_rel: {:+.4}", ms / 14.0 - 1.0);
    println!("study_wall_time_s: {:.1}", started.elapsed().as_secs_f64());

    let png = out.join("plot.png");
    let root = BitMapBackend::new(&png, (900, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let top = rows
        .iter()
        .map(|r| r.2.holding_force)
        .fold(continuum, f64::max)
        .max(0.1)
        * 1.2;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Holding force, {seeds} packings each ({}; paper Fig. 3): ratio of means {ratio}",
                fidelity.name()
            ),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.5..(seeds as f64 + 0.5), 0.0..top)?;
    chart
        .configure_mesh()
        .x_desc("packing seed")
        .y_desc("holding force [N]")
        .label_style(("sans-serif", 14))
        .x_labels(seeds as usize)
        .x_label_formatter(&|x| format!("{x:.0}"))
        .draw()?;
    chart
        .draw_series(LineSeries::new(
            [(0.5, continuum), (seeds as f64 + 0.5, continuum)],
            RGBColor(44, 160, 44).stroke_width(2),
        ))?
        .label(format!("continuum Eq. 8: {continuum:.2} N"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RGBColor(44, 160, 44)));
    for (m, colour, dx) in [
        ("soft", RGBColor(31, 119, 180), -0.15),
        ("rigid", RGBColor(255, 127, 14), 0.15),
    ] {
        let mean = if m == "soft" { ms } else { mr };
        chart
            .draw_series(rows.iter().filter(|r| r.0 == m).map(|r| {
                Rectangle::new(
                    [
                        (r.1 as f64 + dx - 0.13, 0.0),
                        (r.1 as f64 + dx + 0.13, r.2.holding_force),
                    ],
                    colour.filled(),
                )
            }))?
            .label(format!("{m}: mean {mean:.3} N"))
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], colour.filled()));
        chart.draw_series(LineSeries::new(
            [(0.5, mean), (seeds as f64 + 0.5, mean)],
            colour.stroke_width(2),
        ))?;
    }
    super::studies::draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 15)?;
    root.present()?;
    println!("csv: {}", out.join("data.csv").display());
    println!("plot: {}", png.display());
    Ok(())
}

/// `jamgrip holding-force-sweep`: holding force against the granulate modulus (Fig. 10).
pub fn holding_force_sweep(
    scene: &Path,
    fidelity: Fidelity,
    points: usize,
    threads: usize,
    out: &Path,
) -> Res {
    if points < 9 {
        return Err("--points must be at least 9".into());
    }
    super::studies::create_dir(out)?;
    super::studies::register_font()?;
    let base = GripperSpec::load(scene)?.at_fidelity(fidelity);
    let started = Instant::now();
    let packing = base.pack()?;
    println!(
        "packing: {} spheres, {:.1} s",
        packing.positions.len(),
        started.elapsed().as_secs_f64()
    );
    let mut rows = Vec::new();
    for k in 0..points {
        let e = 10f64.powf(6.0 + 4.0 * k as f64 / (points - 1) as f64);
        let mut spec = base.clone();
        spec.grain.youngs_modulus = e;
        spec.validate()?;
        let bar = time_bar(1.0);
        let t0 = Instant::now();
        let mut r = spec.run(&packing, threads, &mut |t, phase| {
            bar.set_position((t * 1e6) as u64);
            bar.set_message(format!("E {e:.2e} {}", phase.name()));
        })?;
        bar.finish_and_clear();
        r.fidelity = fidelity;
        let wall = t0.elapsed().as_secs_f64();
        println!(
            "E {e:.3e} Pa: holding {:.4} N, valid {}, peak overlap {:.4}, {} steps, {wall:.1} s",
            r.holding_force,
            r.valid(),
            r.peak_overlap_ratio,
            r.steps
        );
        rows.push((e, r, wall));
    }
    let valid: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.1.valid())
        .map(|r| (r.0, r.1.holding_force))
        .collect();
    let fit = super::studies::fit_hyperbola(&valid);
    let mut csv = String::from(
        "youngs_modulus_pa,holding_force_n,valid,continuum_holding_force_n,fit_holding_force_n,\
         invalid_overlap,self_intersection,released,peak_overlap_ratio,steps,time_step_s,wall_time_s\n",
    );
    for (e, r, wall) in &rows {
        writeln!(
            csv,
            "{e:e},{:.6},{},{:.6},{:.6},{},{},{},{:.5},{},{:e},{wall:.2}",
            r.holding_force,
            u8::from(r.valid()),
            r.continuum_holding_force,
            fit.map_or(f64::NAN, |(a, b)| a / e + b),
            u8::from(r.invalid_overlap),
            u8::from(r.self_intersection),
            u8::from(r.released),
            r.peak_overlap_ratio,
            r.steps,
            r.time_step
        )?;
    }
    std::fs::write(out.join("data.csv"), csv)?;
    if let Some((a, b)) = fit {
        println!("fit: F = {a:.6e} / E + {b:.6}");
    }
    let near = |target: f64| {
        rows.iter()
            .min_by(|x, y| {
                (x.0 / target)
                    .ln()
                    .abs()
                    .total_cmp(&(y.0 / target).ln().abs())
            })
            .map(|r| (r.0, r.1.holding_force))
    };
    if let (Some((e_lo, f_lo)), Some((e_hi, f_hi))) = (near(1e7), near(1e8)) {
        let slope = (f_hi / f_lo).ln() / (e_hi / e_lo).ln();
        println!("loglog_slope_1e7_1e8: {slope:.4}");
    }
    let plateau: Vec<f64> = rows
        .iter()
        .filter(|r| r.0 > 1.01e8)
        .map(|r| r.1.holding_force)
        .collect();
    if !plateau.is_empty() {
        println!(
            "plateau_mean_above_1e8_n: {:.5}",
            plateau.iter().sum::<f64>() / plateau.len() as f64
        );
    }
    println!("sweep_wall_time_s: {:.1}", started.elapsed().as_secs_f64());

    let png = out.join("plot.png");
    let root = BitMapBackend::new(&png, (900, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let top = rows
        .iter()
        .map(|r| r.1.holding_force.max(r.1.continuum_holding_force))
        .fold(0.0, f64::max)
        .max(0.1)
        * 1.15;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Holding force vs particle stiffness (paper Fig. 10), {}",
                fidelity.name()
            ),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d((5e5f64..2e10f64).log_scale(), 0.0..top)?;
    chart
        .configure_mesh()
        .x_desc("particle Young's modulus E [Pa]")
        .y_desc("holding force [N]")
        .label_style(("sans-serif", 14))
        .x_label_formatter(&|e| format!("{e:.0e}"))
        .draw()?;
    let cont = rows.first().map_or(0.0, |r| r.1.continuum_holding_force);
    chart
        .draw_series(LineSeries::new(
            [(5e5, cont), (2e10, cont)],
            RGBColor(44, 160, 44).stroke_width(2),
        ))?
        .label(format!("continuum Eq. 8: {cont:.2} N (independent of E)"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RGBColor(44, 160, 44)));
    if let Some((a, b)) = fit {
        let (l0, l1) = (6.0f64, 10.3f64);
        chart
            .draw_series(LineSeries::new(
                super::studies::hyperbola_curve(a, b, l0, l1, top),
                RGBColor(120, 120, 120).stroke_width(2),
            ))?
            .label(format!("fit F = {a:.3e} / E + {b:.3}"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RGBColor(120, 120, 120)));
    }
    chart
        .draw_series(
            rows.iter()
                .filter(|r| r.1.valid())
                .map(|r| Circle::new((r.0, r.1.holding_force), 6, BLUE.filled())),
        )?
        .label("valid runs")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, BLUE.filled()));
    chart
        .draw_series(
            rows.iter()
                .filter(|r| !r.1.valid())
                .map(|r| Cross::new((r.0, r.1.holding_force), 7, RED.stroke_width(2))),
        )?
        .label("flagged: overlap beyond the valid range, failure or not released")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, RED.stroke_width(2)));
    super::studies::draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 14)?;
    root.present()?;
    println!("csv: {}", out.join("data.csv").display());
    println!("plot: {}", png.display());
    Ok(())
}
