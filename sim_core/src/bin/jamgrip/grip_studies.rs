//! Grip studies (paper Figs. 2, 3 and 10): one cycle, the force signal, repeatability and the
//! holding force against the particle modulus. Each study writes `data.csv` and `plot.png`.
//!
//! A study's cycles are independent, so a [`Runner`] runs `jobs` of them at once, each on
//! `threads` worker threads, and keeps the packings (minutes each at full fidelity) in a
//! directory if given, so a study re-run or a `jamgrip grip --packing` run shares them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{LazyLock, Mutex};
use std::time::Instant;

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use plotters::prelude::*;

use sim_core::dem::{SphereLoad, LOAD_BANDS};
use sim_core::grip::{Fidelity, GripResult, Phase};
use sim_core::scene::{packing_file, settled_file};
use sim_core::scene::{GripperSpec, Packing};

type Res = Result<(), Box<dyn std::error::Error>>;

/// Every progress bar of the process, so the bars of concurrent cycles stack.
static BARS: LazyLock<MultiProgress> = LazyLock::new(MultiProgress::new);

/// A bar over simulated time (microseconds), the message naming the run and phase.
pub(super) fn time_bar(total_s: f64) -> ProgressBar {
    let bar = BARS.add(ProgressBar::new((total_s * 1e6) as u64));
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {percent}% {msg} [{elapsed_precise}]")
            .expect("valid template"),
    );
    bar
}

/// Prints a line to stdout without tearing the progress bars of concurrent cycles.
pub(super) fn say(line: &str) {
    BARS.suspend(|| println!("{line}"));
}

/// How a study runs its cycles.
#[derive(Debug, Clone)]
pub struct Runner {
    /// Worker threads of each cycle.
    pub threads: usize,
    /// Cycles at once (each with `threads` workers); 2 jobs of 1 thread use two cores better
    /// than one job of 2 threads, which pays a fork-join per step.
    pub jobs: usize,
    /// Read each packing from this directory if it is there, else pack and write it there
    /// (named by [`packing_file::file_name`]).
    pub packing_dir: Option<PathBuf>,
}

impl Runner {
    /// Refuses `jobs` or `threads` of 0 and a packing directory that cannot be created.
    pub fn new(threads: usize, jobs: usize, packing_dir: Option<PathBuf>) -> Result<Self, String> {
        if threads == 0 {
            return Err("--threads must be at least 1 (got 0)".into());
        }
        if jobs == 0 {
            return Err("--jobs must be at least 1 (got 0)".into());
        }
        if let Some(dir) = &packing_dir {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("--packing-dir {}: cannot create it: {e}", dir.display()))?;
        }
        Ok(Self {
            threads,
            jobs,
            packing_dir,
        })
    }

    /// The packing of `spec` (a spec at its fidelity): from the packing directory, else made.
    pub(super) fn pack(&self, spec: &GripperSpec) -> Result<Packing, String> {
        match &self.packing_dir {
            Some(dir) => load_or_pack_reporting(spec, &dir.join(packing_file::file_name(spec))),
            None => spec.pack().map_err(|e| e.to_string()),
        }
    }

    /// The packings of `specs` at `fidelity`, one per distinct key (soft and rigid runs of one
    /// seed pack once), with the wall time each took (0 s when shared); none at the analytic
    /// fidelity.
    fn packings(
        &self,
        specs: &[&GripperSpec],
        fidelity: Fidelity,
    ) -> Result<Vec<(Option<Packing>, f64)>, String> {
        let mut made: Vec<(String, Packing)> = Vec::new();
        let mut out = Vec::new();
        for spec in specs {
            if fidelity == Fidelity::Analytic {
                out.push((None, 0.0));
                continue;
            }
            let at = spec.at_fidelity(fidelity);
            let key = packing_file::key(&at);
            if let Some((_, p)) = made.iter().find(|(k, _)| *k == key) {
                out.push((Some(p.clone()), 0.0));
                continue;
            }
            let t0 = Instant::now();
            let p = self.pack(&at)?;
            out.push((Some(p.clone()), t0.elapsed().as_secs_f64()));
            made.push((key, p));
        }
        Ok(out)
    }

    /// Runs `task(k)` for k in 0..n, `jobs` at a time, and returns the results in k order.
    /// After each task `done` sees the results so far (None where not finished), so a study
    /// can write its CSV as it goes. The first error stops the tasks not yet started and is
    /// returned once the running ones end.
    pub(super) fn run_all<T: Send>(
        &self,
        n: usize,
        task: impl Fn(usize) -> Result<T, String> + Sync,
        done: impl FnMut(&[Option<T>]) + Send,
    ) -> Result<Vec<T>, String> {
        let next = AtomicUsize::new(0);
        let failed = AtomicBool::new(false);
        let state = Mutex::new((
            (0..n).map(|_| None).collect::<Vec<Option<T>>>(),
            None::<String>,
            done,
        ));
        std::thread::scope(|s| {
            for _ in 0..self.jobs.min(n.max(1)) {
                s.spawn(|| loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    if k >= n || failed.load(Ordering::SeqCst) {
                        break;
                    }
                    let result = task(k);
                    let mut guard = state.lock().unwrap_or_else(|p| p.into_inner());
                    let (results, error, done) = &mut *guard;
                    match result {
                        Ok(t) => {
                            results[k] = Some(t);
                            done(results);
                        }
                        Err(e) => {
                            failed.store(true, Ordering::SeqCst);
                            error.get_or_insert(e);
                        }
                    }
                });
            }
        });
        let (results, error, _) = state.into_inner().unwrap_or_else(|p| p.into_inner());
        match error {
            Some(e) => Err(e),
            None => Ok(results.into_iter().flatten().collect()),
        }
    }
}

/// [`packing_file::load_or_pack`], printing `packing: read from <path>` or `packing: written
/// to <path>`.
fn load_or_pack_reporting(spec: &GripperSpec, path: &Path) -> Result<Packing, String> {
    let (packing, origin) = packing_file::load_or_pack(spec, path).map_err(|e| e.to_string())?;
    println!("packing: {} {}", origin.preposition(), path.display());
    Ok(packing)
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

/// Runs one cycle with a progress bar, from `packing` (made by
/// `spec.at_fidelity(fidelity).pack()`) if given, else packing first.
pub fn run_cycle_from(
    spec: &GripperSpec,
    fidelity: Fidelity,
    threads: usize,
    label: &str,
    packing: Option<&Packing>,
) -> Result<(GripResult, Wall), Box<dyn std::error::Error>> {
    run_cycle_with(spec, fidelity, threads, label, packing, None, None)
}

/// [`run_cycle_from`], with the packing read from or written to `packing_file` when it is not
/// given, and the settled fill read from or written to `settled_file`
/// ([`settled_file::load_or_settle`]; the packing is then needed only to settle anew).
pub fn run_cycle_with(
    spec: &GripperSpec,
    fidelity: Fidelity,
    threads: usize,
    label: &str,
    packing: Option<&Packing>,
    packing_file: Option<&Path>,
    settled: Option<&Path>,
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
    let mut packed = 0.0;
    let mut pack = || -> Result<Packing, packing_file::PackingFileError> {
        let t0 = Instant::now();
        let p = match (packing, packing_file) {
            (Some(p), _) => p.clone(),
            (None, Some(path)) => {
                let (p, origin) = packing_file::load_or_pack(&spec, path)?;
                println!("packing: {} {}", origin.preposition(), path.display());
                p
            }
            (None, None) => spec.pack()?,
        };
        packed = t0.elapsed().as_secs_f64();
        Ok(p)
    };
    // Packed before the bar when the settling needs it, so the bar measures the cycle alone.
    enum Start<'a> {
        Packing(Packing),
        Settled(&'a Path),
    }
    let start = match settled {
        Some(path) => Start::Settled(path),
        None => Start::Packing(pack()?),
    };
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
    let rig = match start {
        Start::Packing(packing) => spec.rig(&packing, threads, &mut show)?,
        Start::Settled(path) => {
            let (fill, origin) =
                settled_file::load_or_settle(&spec, threads, path, &mut pack, &mut show)?;
            println!("settled: {}", origin.describe(path));
            spec.rig_from_settled(fill)?
        }
    };
    let t2 = Instant::now();
    let mut r = spec.run_process(rig, &mut show);
    bar.finish_and_clear();
    r.fidelity = fidelity;
    Ok((
        r,
        Wall {
            packing: packed,
            // A packing made inside the settling (`settled` given, no file yet) is not cycle.
            cycle: t1.elapsed().as_secs_f64() - if settled.is_some() { packed } else { 0.0 },
            process: t2.elapsed().as_secs_f64(),
        },
    ))
}

/// Prints a result, one `key: value` per line.
pub fn print_result(r: &GripResult, wall: Wall) {
    println!("fidelity: {}", r.fidelity.name());
    println!("holding_force_n: {:.6}", r.holding_force);
    println!(
        "continuum_holding_force_n: {:.6}",
        r.continuum_holding_force
    );
    for (name, phase) in [("evacuation", Phase::Evacuation), ("pull", Phase::Pull)] {
        if let Some(w) = r.wrap_at(phase) {
            println!("wrap_angle_at_{name}_start_deg: {w:.2}");
        }
    }
    if r.continuum_cap_holding_force.is_finite() {
        println!(
            "continuum_cap_holding_force_n: {:.6}",
            r.continuum_cap_holding_force
        );
    }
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
    for (name, profile) in [
        ("before_pull", r.profile_before_pull()),
        ("at_holding_force", r.profile_at_holding_force()),
    ] {
        if let Some(p) = profile {
            let list = |f: &dyn Fn(usize) -> f64| {
                (0..LOAD_BANDS)
                    .map(|k| format!("{:.3}", f(k)))
                    .collect::<Vec<_>>()
                    .join(",")
            };
            println!("contact_profile_{name}_s: {:.6}", p.time);
            println!(
                "contact_pressure_{name}_kpa_by_10deg: {}",
                list(&|k| p.pressure(k) / 1e3)
            );
            println!(
                "contact_force_z_{name}_n_by_10deg: {}",
                list(&|k| p.force_z[k])
            );
            println!(
                "contact_friction_z_{name}_n_by_10deg: {}",
                list(&|k| p.friction_z[k])
            );
        }
    }
    if let Some(f) = &r.failure {
        println!("failure: {f}");
    }
}

/// The contact profiles of a result as CSV, one row per control period (from the start of the
/// evacuation on) and band of polar angle from the object's top: the band's area, normal
/// force, mean pressure, z force and its friction part. `marks` names the period before the
/// pull (`before_pull`) and that of the holding force (`holding_force`).
pub fn profile_csv(r: &GripResult) -> Result<String, std::fmt::Error> {
    let mut csv = String::from(
        "time_s,phase,mark,band,polar_from_deg,polar_to_deg,area_m2,normal_force_n,pressure_pa,\
         force_z_n,friction_z_n\n",
    );
    let (before, holding) = (r.profile_before_pull(), r.profile_at_holding_force());
    for p in &r.profiles {
        let mut marks = Vec::new();
        if before.is_some_and(|b| std::ptr::eq(b, p)) {
            marks.push("before_pull");
        }
        if holding.is_some_and(|h| std::ptr::eq(h, p)) {
            marks.push("holding_force");
        }
        let mark = marks.join("+");
        for k in 0..LOAD_BANDS {
            let (from, to) = SphereLoad::band_degrees(k);
            writeln!(
                csv,
                "{:.6},{},{mark},{k},{from},{to},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}",
                p.time,
                p.phase.map_or("", Phase::name),
                SphereLoad::band_area(p.object_radius, k),
                p.normal_force[k],
                p.pressure(k),
                p.force_z[k],
                p.friction_z[k]
            )?;
        }
    }
    Ok(csv)
}

/// `jamgrip grip`: one cycle; optionally the signal as CSV.
pub fn grip(
    scene: &Path,
    fidelity: Fidelity,
    youngs: Option<f64>,
    threads: usize,
    signal: Option<&Path>,
    packing_file: Option<&Path>,
    settled: Option<&Path>,
    profile: Option<&Path>,
) -> Res {
    let mut spec = GripperSpec::load(scene)?;
    if let Some(e) = youngs {
        spec.grain.youngs_modulus = e;
        spec.validate()?;
    }
    // A directory holds the settled fills under their names, as gripper_sim's packing_dir.
    let settled = settled.map(|path| {
        if path.is_dir() {
            path.join(settled_file::file_name(
                &spec.at_fidelity(fidelity),
                threads,
            ))
        } else {
            path.to_path_buf()
        }
    });
    let (r, wall) = run_cycle_with(
        &spec,
        fidelity,
        threads,
        fidelity.name(),
        None,
        packing_file,
        settled.as_deref(),
    )?;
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
    if let Some(path) = profile {
        std::fs::write(path, profile_csv(&r)?)?;
        println!("contact_profile: {}", path.display());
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

/// What the Fig. 2 chart draws of one cycle: the same from a run's result and from its rows of
/// the study's `data.csv` (`--plot-only`).
#[derive(Debug, Clone, PartialEq)]
struct SignalChart {
    /// Each phase and its start time, s, in order.
    phases: Vec<(Phase, f64)>,
    /// (time s, force z N) of each sample.
    samples: Vec<(f64, f64)>,
    /// The largest pulling force of the pull, N.
    holding_force: f64,
    /// (time s, force z N) of the sample that closes the pull period whose force is the
    /// holding force, if the pull has a period.
    dot: Option<(f64, f64)>,
}

impl SignalChart {
    fn of(r: &GripResult) -> Self {
        SignalChart {
            phases: r.phases.iter().map(|b| (b.phase, b.time)).collect(),
            samples: r.signal.iter().map(|s| (s.time, s.force_z)).collect(),
            holding_force: r.holding_force,
            dot: r
                .periods()
                .filter(|(phase, _)| *phase == Phase::Pull)
                .min_by(|a, b| a.1.force_z.total_cmp(&b.1.force_z))
                .map(|(_, s)| (s.time, s.force_z)),
        }
    }

    /// From the `(phase, time s, force z N)` rows of one cycle, in time order. A row's phase is
    /// the phase from its time on (so a phase starts at its first row), and its force is the
    /// mean over the period before it, which ran in the previous row's phase: the holding force
    /// is the largest pull of the rows whose previous row is in the pull, as the process takes it.
    fn from_rows(rows: &[(Phase, f64, f64)]) -> Self {
        let mut phases: Vec<(Phase, f64)> = Vec::new();
        for &(phase, time, _) in rows {
            if phases.last().is_none_or(|&(p, _)| p != phase) {
                phases.push((phase, time));
            }
        }
        let dot = rows
            .windows(2)
            .filter(|w| w[0].0 == Phase::Pull)
            .map(|w| (w[1].1, w[1].2))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        SignalChart {
            phases,
            samples: rows.iter().map(|&(_, t, f)| (t, f)).collect(),
            holding_force: dot.map_or(0.0, |(_, f)| (-f).max(0.0)),
            dot,
        }
    }
}

/// Draws one load-cell signal with its phases shaded and the holding force marked.
fn draw_signal(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    title: &str,
    r: &SignalChart,
    colour: RGBColor,
) -> Res {
    let t0 = r.phases.first().map_or(0.0, |b| b.1);
    let t1 = r.samples.last().map_or(t0 + 1e-3, |s| s.0).max(t0 + 1e-3);
    let (lo, hi) = r
        .samples
        .iter()
        .fold((0.0f64, 0.0f64), |(lo, hi), s| (lo.min(s.1), hi.max(s.1)));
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
    for (k, &(phase, start)) in r.phases.iter().enumerate() {
        let end = r.phases.get(k + 1).map_or(t1, |n| n.1);
        chart.draw_series(std::iter::once(Rectangle::new(
            [(start - t0, lo), (end - t0, hi)],
            phase_colour(phase).filled(),
        )))?;
    }
    // The names go on top of all shading. A name is kept 7 % of the span inside the right
    // edge, and one that starts within 8 % of the span after the previous one goes a row
    // higher, so the names of short phases (fluidize, relaxation, pull) stay legible.
    let span = t1 - t0;
    let (mut last_x, mut row) = (f64::NEG_INFINITY, 0u32);
    for &(phase, start) in r.phases.iter().filter(|b| b.0 != Phase::Done) {
        let x = (start - t0 + 0.002 * span).min(0.93 * span);
        row = if x - last_x < 0.08 * span { row + 1 } else { 0 };
        last_x = x;
        chart.draw_series(std::iter::once(Text::new(
            phase.name().to_string(),
            (x, lo + (0.04 + 0.06 * f64::from(row)) * (hi - lo)),
            ("sans-serif", 13).into_font().color(&RGBColor(40, 70, 140)),
        )))?;
    }
    chart.draw_series(LineSeries::new(
        [(0.0, 0.0), (t1 - t0, 0.0)],
        RGBColor(120, 120, 120),
    ))?;
    chart
        .draw_series(LineSeries::new(
            r.samples.iter().map(|&(t, f)| (t - t0, f)),
            colour.stroke_width(2),
        ))?
        .label(format!("holding force {:.3} N", r.holding_force))
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
    // The dot: the pull period whose force is the holding force.
    if let Some((t, f)) = r.dot {
        chart.draw_series(std::iter::once(Circle::new(
            (t - t0, f),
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
    runner: &Runner,
    out: &Path,
) -> Res {
    super::studies::create_dir(out)?;
    super::studies::register_font()?;
    let materials = [
        ("soft", GripperSpec::load(soft)?),
        ("rigid", GripperSpec::load(rigid)?),
    ];
    let packings = runner.packings(&[&materials[0].1, &materials[1].1], fidelity)?;
    let runs = runner.run_all(
        2,
        |k| {
            let (material, spec) = &materials[k];
            let (r, mut wall) =
                run_cycle_from(spec, fidelity, runner.threads, material, packings[k].0.as_ref())
                    .map_err(|e| format!("{material}: {e}"))?;
            wall.packing = packings[k].1;
            say(&format!(
                "{material}: holding {:.4} N, lifting before pull {:.4} N, continuum {:.4} N, valid {}, {} steps, packing {:.1} s, cycle {:.1} s\n\
                 {material}_packing_wall_time_s: {:.2}\n{material}_cycle_wall_time_s: {:.2}",
                r.holding_force,
                r.lifting_force_before_pull,
                r.continuum_holding_force,
                r.valid(),
                r.steps,
                wall.packing,
                wall.cycle,
                wall.packing,
                wall.cycle
            ));
            Ok((*material, r, wall))
        },
        |_| {},
    )?;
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
    std::fs::write(out.join("inputs.txt"), study_inputs(fidelity, soft, rigid)?)?;
    let charts: Vec<(&str, SignalChart)> = runs
        .iter()
        .map(|(m, r, _)| (*m, SignalChart::of(r)))
        .collect();
    draw_force_signal(out, &charts, fidelity, &materials)
}

/// Draws `out/plot.png`: one panel per material's signal, titled with the scene's grain E.
fn draw_force_signal(
    out: &Path,
    charts: &[(&str, SignalChart)],
    fidelity: Fidelity,
    materials: &[(&str, GripperSpec); 2],
) -> Res {
    let png = out.join("plot.png");
    let root = BitMapBackend::new(&png, (1000, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    for ((material, chart), (area, colour)) in charts.iter().zip(
        panels
            .iter()
            .zip([RGBColor(31, 119, 180), RGBColor(255, 127, 14)]),
    ) {
        let title = format!(
            "{} particles ({}, E = {:.1e} Pa): load-cell force through the grip (paper Fig. 2)",
            material,
            fidelity.name(),
            materials[usize::from(*material == "rigid")]
                .1
                .grain
                .youngs_modulus
        );
        draw_signal(area, &title, chart, colour)?;
    }
    root.present()?;
    println!("csv: {}", out.join("data.csv").display());
    println!("plot: {}", png.display());
    Ok(())
}

/// One material's `(phase, time s, force z N)` rows of a force-signal `data.csv`, in file order.
type SignalRows = Vec<(Phase, f64, f64)>;

/// The soft and the rigid signal of a force-signal `data.csv`, in that order (columns found by
/// name).
fn read_signal_rows(csv: &Path) -> Result<[(&'static str, SignalRows); 2], String> {
    let t = CsvTable::read(csv)?;
    let (m, time, force, phase) = (
        t.col("material")?,
        t.col("time_s")?,
        t.col("force_z_n")?,
        t.col("phase")?,
    );
    let mut out = [("soft", Vec::new()), ("rigid", Vec::new())];
    for row in &t.rows {
        let material = t.field(row, m)?;
        let k = match material {
            "soft" => 0,
            "rigid" => 1,
            other => {
                return Err(format!(
                    "{} line {}: material `{other}` is neither soft nor rigid",
                    csv.display(),
                    row.0
                ))
            }
        };
        let name = t.field(row, phase)?;
        let phase = Phase::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| {
                format!(
                    "{} line {}: phase `{name}` is not one of fluidize, immersion, relaxation, \
                     evacuation, pull, done",
                    csv.display(),
                    row.0
                )
            })?;
        let (time, force): (f64, f64) = (t.parse(row, time)?, t.parse(row, force)?);
        if out[k].1.last().is_some_and(|&(_, before, _)| time < before) {
            return Err(format!(
                "{} line {}: time {time} s is before the previous {material} row's",
                csv.display(),
                row.0
            ));
        }
        out[k].1.push((phase, time, force));
    }
    for (material, rows) in &out {
        if rows.is_empty() {
            return Err(format!("{}: no {material} rows", csv.display()));
        }
    }
    Ok(out)
}

/// `jamgrip force-signal --plot-only`: redraws `out/plot.png` from `out/data.csv`. The scenes
/// give only the panels' titles (grain E); if `out/inputs.txt` exists, they and the fidelity
/// must be the ones it names.
pub fn redraw_force_signal(soft: &Path, rigid: &Path, fidelity: Fidelity, out: &Path) -> Res {
    super::studies::register_font()?;
    let inputs = study_inputs(fidelity, soft, rigid)?;
    if let Ok(before) = std::fs::read_to_string(out.join("inputs.txt")) {
        if !same_inputs(&before, &inputs) {
            return Err(format!(
                "--plot-only: {} was made from other inputs:\n{before}these are:\n{inputs}",
                out.join("data.csv").display()
            )
            .into());
        }
    }
    let rows = read_signal_rows(&out.join("data.csv"))?;
    let charts: Vec<(&str, SignalChart)> = rows
        .iter()
        .map(|(m, r)| (*m, SignalChart::from_rows(r)))
        .collect();
    for (material, c) in &charts {
        say(&format!(
            "{material}: {} rows, {} phases, holding force {:.6} N",
            c.samples.len(),
            c.phases.len(),
            c.holding_force
        ));
    }
    let materials = [
        ("soft", GripperSpec::load(soft)?),
        ("rigid", GripperSpec::load(rigid)?),
    ];
    draw_force_signal(out, &charts, fidelity, &materials)
}

/// The columns of the repeatability `data.csv`, in order.
const REPEATABILITY_HEADER: &str =
    "material,seed,holding_force_n,valid,continuum_holding_force_n,lifting_force_before_pull_n,\
     peak_immersion_force_n,released,failed,wrap_at_evacuation_deg,wrap_at_pull_deg,\
     continuum_cap_holding_force_n,peak_overlap_ratio,invalid_overlap,self_intersection,\
     particles,steps,wall_time_s";

/// One row of the repeatability study: its `data.csv` line and what the chart needs of it.
/// Rows of this run are formatted from their result; rows kept by `--resume` are the lines
/// read back, verbatim.
#[derive(Debug, Clone, PartialEq)]
struct SeedRow {
    line: String,
    chart: ChartRow,
}

impl SeedRow {
    /// The row of one finished cycle; `wall` is its wall time, s.
    fn of(material: &str, seed: u64, r: &GripResult, wall: f64) -> Result<Self, std::fmt::Error> {
        let mut line = String::new();
        write!(
            line,
            "{material},{seed},{:.6},{},{:.6},{:.6},{:.6},{},{},{:.2},{:.2},{:.6},{:.5},{},{},{},{},{wall:.2}",
            r.holding_force,
            u8::from(r.valid()),
            r.continuum_holding_force,
            r.lifting_force_before_pull,
            r.peak_immersion_force(),
            u8::from(r.released),
            u8::from(r.failure.is_some()),
            r.wrap_at(Phase::Evacuation).unwrap_or(f64::NAN),
            r.wrap_at(Phase::Pull).unwrap_or(f64::NAN),
            r.continuum_cap_holding_force,
            r.peak_overlap_ratio,
            u8::from(r.invalid_overlap),
            u8::from(r.self_intersection),
            r.particles,
            r.steps
        )?;
        Ok(SeedRow {
            line,
            chart: ChartRow {
                material: material.to_string(),
                seed,
                holding_force: r.holding_force,
                continuum: r.continuum_holding_force,
                continuum_cap: r.continuum_cap_holding_force,
            },
        })
    }
}

/// The repeatability CSV of `rows`, in seed order, soft before rigid.
fn repeatability_csv(rows: &[SeedRow]) -> String {
    let mut sorted: Vec<&SeedRow> = rows.iter().collect();
    sorted.sort_by_key(|r| (r.chart.seed, r.chart.material != "soft"));
    let mut csv = format!("{REPEATABILITY_HEADER}\n");
    for r in sorted {
        csv.push_str(&r.line);
        csv.push('\n');
    }
    csv
}

/// The seeds of a repeatability `data.csv` that `--resume` keeps: those in `1..=seeds` with
/// both a soft and a rigid row (a seed with one of them runs again). The file must have this
/// version's columns exactly, so that the kept lines and the new ones form one table. A row of a
/// seed beyond `seeds` is refused rather than dropped: the study is `seeds` packings, and a
/// resume must not shrink a table it was pointed at.
fn finished_seeds(csv: &Path, seeds: u64) -> Result<Vec<SeedRow>, String> {
    let table = CsvTable::read(csv)?;
    if table.header.join(",") != REPEATABILITY_HEADER {
        return Err(format!(
            "--resume: {} has other columns than this version writes ({REPEATABILITY_HEADER}); \
             move it away or run without --resume",
            csv.display()
        ));
    }
    let chart = chart_rows(&table)?;
    if let Some(((line, _), beyond)) = table
        .rows
        .iter()
        .zip(&chart)
        .find(|(_, c)| !(1..=seeds).contains(&c.seed))
    {
        let remedy = if beyond.seed == 0 {
            "no --seeds keeps it (seeds are numbered from 1); move the row or the file away"
                .to_string()
        } else {
            format!(
                "resume with --seeds {} or more to keep it, or move the file away",
                beyond.seed
            )
        };
        return Err(format!(
            "--resume: {} line {line} is seed {} of {}, outside --seeds {seeds} (seeds 1-{seeds}); \
             {remedy}",
            csv.display(),
            beyond.seed,
            beyond.material,
        ));
    }
    let rows: Vec<SeedRow> = table
        .rows
        .iter()
        .zip(chart)
        .map(|((_, fields), chart)| SeedRow {
            line: fields.join(","),
            chart,
        })
        .collect();
    let complete = |seed: u64| {
        ["soft", "rigid"].iter().all(|m| {
            rows.iter()
                .any(|r| r.chart.seed == seed && r.chart.material == *m)
        })
    };
    let mut kept: Vec<SeedRow> = Vec::new();
    for r in rows
        .iter()
        .filter(|r| (1..=seeds).contains(&r.chart.seed) && complete(r.chart.seed))
    {
        if kept
            .iter()
            .any(|k| k.chart.seed == r.chart.seed && k.chart.material == r.chart.material)
        {
            return Err(format!(
                "--resume: {} has two {} rows for seed {}",
                csv.display(),
                r.chart.material,
                r.chart.seed
            ));
        }
        kept.push(r.clone());
    }
    Ok(kept)
}

/// What a soft-and-rigid study's rows depend on besides the code ([`inputs_of`]): the
/// fidelity and the two scene files.
fn study_inputs(fidelity: Fidelity, soft: &Path, rigid: &Path) -> Result<String, String> {
    inputs_of(fidelity, &[], &[("soft", soft), ("rigid", rigid)])
}

/// What a study's rows depend on besides the code: the fidelity, the study's own `params`
/// (`key: value`) and the bytes of its scene `files` (FNV-1a 64), one `key: value` per line,
/// with the files' paths on lines of their own. Written to `inputs.txt` beside `data.csv`;
/// `--resume` refuses to add rows to a table made from other inputs.
pub(super) fn inputs_of(
    fidelity: Fidelity,
    params: &[(&str, String)],
    files: &[(&str, &Path)],
) -> Result<String, String> {
    let fnv1a64 = |bytes: &[u8]| {
        let hash = bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
        });
        format!("{hash:016x}")
    };
    let mut text = format!("fidelity: {}\n", fidelity.name());
    for (key, value) in params {
        writeln!(text, "{key}: {value}").map_err(|e| e.to_string())?;
    }
    for (name, path) in files {
        let bytes =
            std::fs::read(path).map_err(|e| format!("{}: cannot read it: {e}", path.display()))?;
        let value: serde_yaml_ng::Value = serde_yaml_ng::from_slice(&bytes)
            .map_err(|e| format!("{}: not YAML: {e}", path.display()))?;
        let content = serde_yaml_ng::to_string(&value).map_err(|e| e.to_string())?;
        writeln!(text, "{name}_fnv1a64: {}", fnv1a64(&bytes)).map_err(|e| e.to_string())?;
        writeln!(text, "{name}_yaml_fnv1a64: {}", fnv1a64(content.as_bytes()))
            .map_err(|e| e.to_string())?;
    }
    for (name, path) in files {
        writeln!(text, "{name}_file: {}", path.display()).map_err(|e| e.to_string())?;
    }
    Ok(text)
}

/// Whether two [`inputs_of`] texts name the same inputs, for `--resume` and `--plot-only`: the
/// fidelity, the parameters and each file's content digest (`<name>_yaml_fnv1a64`, of the YAML
/// as parsed: comments and layout do not count) agree. The paths may differ (the same scene may
/// be named from another directory). A text written before the content digest existed has
/// only the digest of the bytes (`<name>_fnv1a64`), and then the bytes must agree.
fn same_inputs(before: &str, now: &str) -> bool {
    let by_content = before
        .lines()
        .any(|l| l.split(':').next().unwrap_or("").ends_with("_yaml_fnv1a64"));
    // The digest that does not decide is left out, and so are the paths.
    let skipped = |name: &str| {
        let content_digest = name.ends_with("_yaml_fnv1a64");
        let bytes_digest = name.ends_with("_fnv1a64") && !content_digest;
        name.ends_with("_file")
            || if by_content {
                bytes_digest
            } else {
                content_digest
            }
    };
    let key = |text: &str| -> Vec<String> {
        text.lines()
            .filter(|l| !skipped(l.split(':').next().unwrap_or("")))
            .map(str::to_string)
            .collect()
    };
    key(before) == key(now)
}

/// Before `--resume` keeps rows of `csv_path`: refuses if `inputs_path` (the `inputs.txt` of
/// the earlier run) differs from this run's `inputs`, and warns if it is missing.
pub(super) fn check_resume_inputs(
    csv_path: &Path,
    inputs_path: &Path,
    inputs: &str,
) -> Result<(), String> {
    match std::fs::read_to_string(inputs_path) {
        Ok(before) if !same_inputs(&before, inputs) => Err(format!(
            "--resume: {} was made from other inputs:\n{before}this run has:\n{inputs}\
             (a scene edited since counts, and for an inputs.txt without *_yaml_fnv1a64 lines \
             even a comment does; run without --resume)",
            csv_path.display()
        )),
        Ok(_) => Ok(()),
        Err(_) => {
            say(&format!(
                "warning: {} is missing, so it cannot be checked that the kept rows come from \
                 these scenes and this fidelity",
                inputs_path.display()
            ));
            Ok(())
        }
    }
}

/// `jamgrip repeatability`: `seeds` packings each for soft and rigid (Fig. 3). Seeds run
/// `runner.jobs` at a time; `data.csv` is rewritten as each seed finishes, so a stopped study
/// keeps its finished seeds, and `resume` runs only the seeds `data.csv` does not have yet
/// (the cycles are deterministic, so a resumed study equals an unbroken one).
pub fn repeatability(
    soft: &Path,
    rigid: &Path,
    fidelity: Fidelity,
    seeds: u64,
    resume: bool,
    runner: &Runner,
    out: &Path,
) -> Res {
    if seeds < 2 {
        return Err(format!("--seeds must be at least 2 (got {seeds})").into());
    }
    super::studies::create_dir(out)?;
    super::studies::register_font()?;
    let (soft_spec, rigid_spec) = (GripperSpec::load(soft)?, GripperSpec::load(rigid)?);
    let started = Instant::now();
    let csv_path = out.join("data.csv");
    let inputs = study_inputs(fidelity, soft, rigid)?;
    let inputs_path = out.join("inputs.txt");
    let kept = if resume && csv_path.exists() {
        check_resume_inputs(&csv_path, &inputs_path, &inputs)?;
        finished_seeds(&csv_path, seeds)?
    } else {
        Vec::new()
    };
    std::fs::write(&inputs_path, &inputs)?;
    let to_run: Vec<u64> = (1..=seeds)
        .filter(|s| !kept.iter().any(|r| r.chart.seed == *s))
        .collect();
    for r in &kept {
        say(&format!(
            "{} seed {}: holding {:.4} N, kept from {}",
            r.chart.material,
            r.chart.seed,
            r.chart.holding_force,
            csv_path.display()
        ));
    }
    let chart_of = |rows: &[SeedRow]| rows.iter().map(|r| r.chart.clone()).collect::<Vec<_>>();
    let per_seed = runner.run_all(
        to_run.len(),
        |k| {
            let seed = to_run[k];
            let mut specs = [("soft", soft_spec.clone()), ("rigid", rigid_spec.clone())];
            for (_, spec) in &mut specs {
                spec.seed = seed;
            }
            let packings = runner.packings(&[&specs[0].1, &specs[1].1], fidelity)?;
            let mut rows = Vec::new();
            for ((material, spec), (packing, packed)) in specs.iter().zip(&packings) {
                let label = format!("{material} seed {seed}");
                let (r, wall) =
                    run_cycle_from(spec, fidelity, runner.threads, &label, packing.as_ref())
                        .map_err(|e| format!("{label}: {e}"))?;
                say(&format!(
                    "{label}: holding {:.4} N, lifting before pull {:.4} N, valid {}, packing {packed:.1} s, cycle {:.1} s{}",
                    r.holding_force,
                    r.lifting_force_before_pull,
                    r.valid(),
                    wall.cycle,
                    r.failure.as_ref().map_or(String::new(), |f| format!(", failed: {f}"))
                ));
                rows.push(SeedRow::of(material, seed, &r, wall.cycle).map_err(|e| e.to_string())?);
            }
            Ok(rows)
        },
        |so_far| {
            let mut rows = kept.clone();
            rows.extend(so_far.iter().flatten().flatten().cloned());
            if let Err(e) = std::fs::write(&csv_path, repeatability_csv(&rows)) {
                say(&format!("warning: cannot write {}: {e}", csv_path.display()));
            }
            if let Err(e) = draw_repeatability(&out.join("plot.png"), &chart_of(&rows), seeds, fidelity) {
                say(&format!("warning: cannot draw the chart: {e}"));
            }
        },
    )?;
    let mut rows = kept.clone();
    rows.extend(per_seed.into_iter().flatten());
    std::fs::write(&csv_path, repeatability_csv(&rows))?;
    let png = out.join("plot.png");
    let chart = chart_of(&rows);
    draw_repeatability(&png, &chart, seeds, fidelity)?;
    let ((ms, ss), (mr, sr)) = (seed_stats(&chart, "soft"), seed_stats(&chart, "rigid"));
    println!("soft_mean_n: {ms:.5}");
    println!("soft_sd_n: {ss:.5}");
    println!("rigid_mean_n: {mr:.5}");
    println!("rigid_sd_n: {sr:.5}");
    println!("ratio_of_means: {}", ratio_of_means(ms, mr));
    let continuum = chart.first().map_or(0.0, |r| r.continuum);
    println!("continuum_holding_force_n: {continuum:.5}");
    println!("soft_vs_experiment_14n_rel: {:+.4}", ms / 14.0 - 1.0);
    println!("seeds_kept: {}", kept.len() / 2);
    println!("study_wall_time_s: {:.1}", started.elapsed().as_secs_f64());
    println!("csv: {}", csv_path.display());
    println!("plot: {}", png.display());
    Ok(())
}

/// The top of a holding-force chart (N): the largest DEM force (at least 0.1 N), or Eq. 8's
/// `continuum` if that is within 3 x it (else the chart only names Eq. 8), plus a quarter.
pub(super) fn chart_top(continuum: f64, dem: impl Iterator<Item = f64>) -> f64 {
    let dem_top = dem.fold(0.0, f64::max).max(0.1);
    let top = if continuum <= 3.0 * dem_top {
        continuum.max(dem_top)
    } else {
        dem_top
    };
    top * 1.25
}

/// Mean and sample standard deviation of one material's holding forces, N (NaN for fewer
/// than two rows).
fn seed_stats(rows: &[ChartRow], material: &str) -> (f64, f64) {
    let f: Vec<f64> = rows
        .iter()
        .filter(|r| r.material == material)
        .map(|r| r.holding_force)
        .collect();
    let mean = f.iter().sum::<f64>() / f.len() as f64;
    let sd = (f.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (f.len() as f64 - 1.0)).sqrt();
    (mean, sd)
}

/// The soft/rigid ratio of the means as printed, "undefined" when the rigid mean is 0.
fn ratio_of_means(soft: f64, rigid: f64) -> String {
    if rigid > 0.0 {
        format!("{:.4}", soft / rigid)
    } else {
        "undefined (rigid mean 0)".to_string()
    }
}

/// What the Fig. 3 chart needs of one run (from a result or read back from `data.csv`).
#[derive(Debug, Clone, PartialEq)]
struct ChartRow {
    material: String,
    seed: u64,
    holding_force: f64,
    /// Eq. 8 over the hemisphere, N.
    continuum: f64,
    /// Eq. 8 over the cap wrapped at the pull, N (NaN if unknown).
    continuum_cap: f64,
}

/// A study's `data.csv` read back, its columns found by name.
pub(super) struct CsvTable {
    path: PathBuf,
    pub(super) header: Vec<String>,
    /// (line number, fields) of each non-empty data line.
    pub(super) rows: Vec<(usize, Vec<String>)>,
}

impl CsvTable {
    pub(super) fn read(csv: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(csv)
            .map_err(|e| format!("{}: cannot read it: {e}", csv.display()))?;
        let mut lines = text.lines();
        let split = |l: &str| l.split(',').map(str::to_string).collect::<Vec<_>>();
        let header = split(lines.next().unwrap_or_default());
        let rows = lines
            .enumerate()
            .filter(|(_, l)| !l.is_empty())
            .map(|(i, l)| (i + 2, split(l)))
            .collect();
        Ok(CsvTable {
            path: csv.to_path_buf(),
            header,
            rows,
        })
    }

    /// The index of column `name`.
    pub(super) fn col(&self, name: &str) -> Result<usize, String> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| format!("{}: no `{name}` column", self.path.display()))
    }

    pub(super) fn field<'a>(
        &self,
        row: &'a (usize, Vec<String>),
        k: usize,
    ) -> Result<&'a str, String> {
        row.1
            .get(k)
            .map(String::as_str)
            .ok_or_else(|| format!("{} line {}: too few fields", self.path.display(), row.0))
    }

    /// Field `k` of `row` parsed as `T`; an error names the file, the line and the column.
    pub(super) fn parse<T: std::str::FromStr>(
        &self,
        row: &(usize, Vec<String>),
        k: usize,
    ) -> Result<T, String>
    where
        T::Err: std::fmt::Display,
    {
        self.field(row, k)?.parse().map_err(|e| {
            format!(
                "{} line {}: {}: {e}",
                self.path.display(),
                row.0,
                self.header[k]
            )
        })
    }
}

/// Reads the chart rows back from a repeatability `data.csv` (columns found by name; the cap
/// column may be missing in older files).
fn read_chart_rows(csv: &Path) -> Result<Vec<ChartRow>, Box<dyn std::error::Error>> {
    Ok(chart_rows(&CsvTable::read(csv)?)?)
}

/// The chart rows of a repeatability table, one per data line.
fn chart_rows(t: &CsvTable) -> Result<Vec<ChartRow>, String> {
    let (m, s, h, c) = (
        t.col("material")?,
        t.col("seed")?,
        t.col("holding_force_n")?,
        t.col("continuum_holding_force_n")?,
    );
    let cap = t.col("continuum_cap_holding_force_n").ok();
    let mut rows = Vec::new();
    for row in &t.rows {
        rows.push(ChartRow {
            material: t.field(row, m)?.to_string(),
            seed: t.parse(row, s)?,
            holding_force: t.parse(row, h)?,
            continuum: t.parse(row, c)?,
            continuum_cap: cap.map_or(Ok(f64::NAN), |k| t.parse(row, k))?,
        });
    }
    Ok(rows)
}

/// `jamgrip repeatability --plot-only`: redraws `out/plot.png` from `out/data.csv`.
pub fn redraw_repeatability(out: &Path, seeds: u64, fidelity: Fidelity) -> Res {
    super::studies::register_font()?;
    let rows = read_chart_rows(&out.join("data.csv"))?;
    let seeds = rows.iter().map(|r| r.seed).max().unwrap_or(seeds);
    draw_repeatability(&out.join("plot.png"), &rows, seeds, fidelity)?;
    println!("plot: {}", out.join("plot.png").display());
    Ok(())
}

/// The Fig. 3 chart of the rows so far. Left: one bar per material and seed, the means, and
/// Eq. 8's hemisphere value (named in the legend; drawn only when it fits the DEM's scale).
/// Right: each run's holding force against the continuum value over the cap it wrapped, log
/// scales, zeros drawn at the bottom edge.
fn draw_repeatability(png: &Path, rows: &[ChartRow], seeds: u64, fidelity: Fidelity) -> Res {
    let (ms, mr) = (seed_stats(rows, "soft").0, seed_stats(rows, "rigid").0);
    let ratio = ratio_of_means(ms, mr);
    let done = rows.len() / 2;
    let root = BitMapBackend::new(png, (1300, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(760);
    let continuum = rows.first().map_or(0.0, |r| r.continuum);
    let top = chart_top(continuum, rows.iter().map(|r| r.holding_force));
    let packings = if done as u64 == seeds {
        format!("{seeds} packings each")
    } else {
        format!("{done} of {seeds} packings each")
    };
    let mut chart = ChartBuilder::on(&left)
        .caption(
            format!(
                "Holding force, {packings} ({}; paper Fig. 3): ratio of means {ratio}",
                fidelity.name()
            ),
            ("sans-serif", 18),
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
    let green = RGBColor(44, 160, 44);
    let eq8 = if continuum < top {
        format!("continuum Eq. 8: {continuum:.2} N")
    } else {
        format!("continuum Eq. 8: {continuum:.2} N (above the scale)")
    };
    chart
        .draw_series(LineSeries::new(
            [(0.5, continuum), (seeds as f64 + 0.5, continuum)]
                .into_iter()
                .filter(|_| continuum < top),
            green.stroke_width(2),
        ))?
        .label(eq8)
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], green));
    let materials = [
        ("soft", RGBColor(31, 119, 180), -0.15, ms),
        ("rigid", RGBColor(255, 127, 14), 0.15, mr),
    ];
    for (m, colour, dx, mean) in materials {
        chart
            .draw_series(rows.iter().filter(|r| r.material == m).map(|r| {
                Rectangle::new(
                    [
                        (r.seed as f64 + dx - 0.13, 0.0),
                        (r.seed as f64 + dx + 0.13, r.holding_force),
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
    super::studies::draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 14)?;

    // Right panel: DEM against the continuum over the wrapped cap.
    let floor = 1e-3;
    let pts: Vec<(&str, f64, f64)> = rows
        .iter()
        .filter(|r| r.continuum_cap.is_finite())
        .map(|r| {
            (
                r.material.as_str(),
                r.continuum_cap.max(floor),
                r.holding_force.max(floor),
            )
        })
        .collect();
    let hi = pts.iter().flat_map(|p| [p.1, p.2]).fold(1.0, f64::max) * 2.0;
    let mut scatter = ChartBuilder::on(&right)
        .caption("DEM against Eq. 8 over the wrapped cap", ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((floor..hi).log_scale(), (floor..hi).log_scale())?;
    scatter
        .configure_mesh()
        .x_desc("continuum, cap wrapped at the pull [N] (<= 0 at the left edge)")
        .y_desc("DEM holding force [N] (0 at the bottom edge)")
        .label_style(("sans-serif", 13))
        .x_label_formatter(&|x| format!("{x:.0e}"))
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .draw()?;
    scatter
        .draw_series(LineSeries::new(
            [(floor, floor), (hi, hi)],
            RGBColor(150, 150, 150),
        ))?
        .label("DEM = continuum")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RGBColor(150, 150, 150)));
    for (m, colour, _, _) in materials {
        scatter
            .draw_series(
                pts.iter()
                    .filter(|p| p.0 == m)
                    .map(|p| Circle::new((p.1, p.2), 6, colour.filled())),
            )?
            .label(m)
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, colour.filled()));
    }
    super::studies::draw_legend(&mut scatter, SeriesLabelPosition::UpperLeft, 14)?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn chart_rows_read_back_by_column_name_with_or_without_the_cap_column() {
        let dir = std::env::temp_dir().join(format!("jamgrip-rep-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("data.csv");
        std::fs::write(
            &csv,
            "material,seed,holding_force_n,valid,continuum_holding_force_n,continuum_cap_holding_force_n\n\
             soft,1,0.128486,0,13.947001,14.684961\nrigid,1,0.475067,1,13.947001,0.366006\n",
        )
        .unwrap();
        let rows = read_chart_rows(&csv).unwrap();
        println!("{rows:?}");
        assert_eq!(rows.len(), 2);
        assert_eq!((rows[1].material.as_str(), rows[1].seed), ("rigid", 1));
        assert_eq!(rows[1].holding_force, 0.475067);
        assert_eq!(rows[0].continuum_cap, 14.684961);
        std::fs::write(
            &csv,
            "material,seed,holding_force_n,continuum_holding_force_n\nsoft,2,0.5,13.9\n",
        )
        .unwrap();
        assert!(read_chart_rows(&csv).unwrap()[0].continuum_cap.is_nan());
        std::fs::write(
            &csv,
            "material,seed,continuum_holding_force_n\nsoft,2,13.9\n",
        )
        .unwrap();
        let e = read_chart_rows(&csv).unwrap_err().to_string();
        assert!(e.contains("holding_force_n"), "{e}");
        std::fs::write(
            &csv,
            "material,seed,holding_force_n,continuum_holding_force_n\nsoft,x,0.5,13.9\n",
        )
        .unwrap();
        let e = read_chart_rows(&csv).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("seed"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A repeatability row line of this version's columns (values made up).
    fn seed_line(material: &str, seed: u64, holding: f64) -> String {
        format!(
            "{material},{seed},{holding:.6},1,13.947001,0.000000,45.000000,1,0,75.00,70.00,\
             2.000000,0.05000,0,0,9000,1000,800.00"
        )
    }

    #[test]
    fn resume_keeps_the_complete_seeds_verbatim_and_refuses_other_tables_or_inputs() {
        let dir = std::env::temp_dir().join(format!("jamgrip-resume-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("data.csv");
        // Seed 1 complete, seed 2 only soft (a study stopped mid-seed): seed 2 runs again.
        let lines = [
            seed_line("rigid", 1, 0.5),
            seed_line("soft", 1, 2.0),
            seed_line("soft", 2, 3.0),
        ];
        std::fs::write(
            &csv,
            format!("{REPEATABILITY_HEADER}\n{}\n", lines.join("\n")),
        )
        .unwrap();
        let kept = finished_seeds(&csv, 3).unwrap();
        let seeds: Vec<(u64, &str)> = kept
            .iter()
            .map(|r| (r.chart.seed, r.chart.material.as_str()))
            .collect();
        println!("kept {seeds:?}");
        assert_eq!(seeds, vec![(1, "rigid"), (1, "soft")]);
        assert_eq!(kept[0].line, lines[0], "a kept line is the line read");
        assert_eq!(kept[1].chart.holding_force, 2.0);
        // The table is written in seed order, soft first.
        let table = repeatability_csv(&kept);
        assert_eq!(
            table,
            format!("{REPEATABILITY_HEADER}\n{}\n{}\n", lines[1], lines[0])
        );

        // A seed beyond --seeds 3 is refused, not dropped, and the file is left as it was.
        let with_seed_4 = format!(
            "{REPEATABILITY_HEADER}\n{}\n{}\n",
            lines.join("\n"),
            seed_line("soft", 4, 9.0)
        );
        std::fs::write(&csv, &with_seed_4).unwrap();
        let e = finished_seeds(&csv, 3).unwrap_err();
        println!("{e}");
        assert!(
            e.contains("line 5 is seed 4 of soft, outside --seeds 3") && e.contains("--seeds 4"),
            "{e}"
        );
        assert_eq!(
            finished_seeds(&csv, 4).unwrap().len(),
            2,
            "seed 4 alone is not complete"
        );
        // The study itself refuses before it writes or runs anything.
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let (soft, rigid) = (
            root.join("params/gripper_eps.yaml"),
            root.join("params/gripper_glass.yaml"),
        );
        let inputs = study_inputs(Fidelity::Full, &soft, &rigid).unwrap();
        std::fs::write(dir.join("inputs.txt"), &inputs).unwrap();
        let runner = Runner::new(1, 1, None).unwrap();
        let e = repeatability(&soft, &rigid, Fidelity::Full, 3, true, &runner, &dir)
            .unwrap_err()
            .to_string();
        assert!(e.contains("outside --seeds 3"), "{e}");
        assert_eq!(std::fs::read_to_string(&csv).unwrap(), with_seed_4);
        assert_eq!(
            std::fs::read_to_string(dir.join("inputs.txt")).unwrap(),
            inputs
        );
        assert!(!dir.join("plot.png").exists());
        // A seed 0 no --seeds can keep: the error says so instead of naming a --seeds.
        std::fs::write(
            &csv,
            format!("{REPEATABILITY_HEADER}\n{}\n", seed_line("rigid", 0, 0.5)),
        )
        .unwrap();
        let e = finished_seeds(&csv, 3).unwrap_err();
        println!("{e}");
        assert!(
            e.contains("line 2 is seed 0 of rigid") && e.contains("numbered from 1"),
            "{e}"
        );

        // Two rows for the same material and seed.
        std::fs::write(
            &csv,
            format!(
                "{REPEATABILITY_HEADER}\n{}\n{}\n{}\n",
                lines[0], lines[1], lines[1]
            ),
        )
        .unwrap();
        let e = finished_seeds(&csv, 3).unwrap_err();
        println!("{e}");
        assert!(e.contains("two soft rows for seed 1"), "{e}");
        // Another version's columns.
        std::fs::write(
            &csv,
            "material,seed,holding_force_n\nsoft,1,2.0\nrigid,1,0.5\n",
        )
        .unwrap();
        let e = finished_seeds(&csv, 3).unwrap_err();
        println!("{e}");
        assert!(e.contains("--resume") && e.contains("other columns"), "{e}");

        // The inputs: the digests follow the content, not the path.
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let (soft, rigid) = (
            root.join("params/gripper_eps.yaml"),
            root.join("params/gripper_glass.yaml"),
        );
        let copy = dir.join("soft.yaml");
        std::fs::copy(&soft, &copy).unwrap();
        let a = study_inputs(Fidelity::Full, &soft, &rigid).unwrap();
        let b = study_inputs(Fidelity::Full, &copy, &rigid).unwrap();
        println!("{a}{b}");
        assert_ne!(a, b);
        assert!(same_inputs(&a, &b), "same bytes, another path");
        // A comment and a re-indented line change the bytes, not the scene.
        let text = std::fs::read_to_string(&copy).unwrap();
        let edited = format!(
            "# a comment\n{}",
            text.replacen("seed: 1\n", "seed:   1\n", 1)
        );
        assert_ne!(
            edited,
            format!("# a comment\n{text}"),
            "the seed line was re-spaced"
        );
        std::fs::write(&copy, &edited).unwrap();
        let c = study_inputs(Fidelity::Full, &copy, &rigid).unwrap();
        println!("{c}");
        assert!(same_inputs(&a, &c), "a comment is not another input");
        // An inputs.txt from before the content digest: the bytes decide.
        let old_format = |t: &str| -> String {
            t.lines()
                .filter(|l| !l.contains("_yaml_fnv1a64"))
                .map(|l| format!("{l}\n"))
                .collect()
        };
        assert!(same_inputs(&old_format(&a), &b), "old format, same bytes");
        assert!(!same_inputs(&old_format(&a), &c), "old format, a comment");
        // A value is another input.
        std::fs::write(&copy, text.replacen("seed: 1\n", "seed: 2\n", 1)).unwrap();
        let changed = study_inputs(Fidelity::Full, &copy, &rigid).unwrap();
        assert!(
            !same_inputs(&a, &changed),
            "an edited value is another input"
        );
        let d = study_inputs(Fidelity::Coarse, &soft, &rigid).unwrap();
        assert!(!same_inputs(&a, &d), "another fidelity is another input");

        // A complete table resumes without running a cycle; other inputs are refused and change
        // nothing.
        let table = format!(
            "{REPEATABILITY_HEADER}\n{}\n{}\n{}\n{}\n",
            lines[1],
            lines[0],
            seed_line("soft", 2, 3.0),
            seed_line("rigid", 2, 0.0)
        );
        std::fs::write(&csv, &table).unwrap();
        std::fs::write(dir.join("inputs.txt"), &a).unwrap();
        let runner = Runner::new(1, 1, None).unwrap();
        repeatability(&soft, &rigid, Fidelity::Full, 2, true, &runner, &dir).unwrap();
        assert_eq!(std::fs::read_to_string(&csv).unwrap(), table);
        std::fs::write(dir.join("inputs.txt"), &changed).unwrap();
        let e = repeatability(&soft, &rigid, Fidelity::Full, 2, true, &runner, &dir)
            .unwrap_err()
            .to_string();
        println!("{e}");
        assert!(e.contains("other inputs"), "{e}");
        assert_eq!(std::fs::read_to_string(&csv).unwrap(), table);
        assert_eq!(
            std::fs::read_to_string(dir.join("inputs.txt")).unwrap(),
            changed
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The committed Fig. 2 data of the cup scene read back: the holding forces of their run logs
    /// (grain friction 0.16: 1.4367 N soft, 1.0861 N rigid; EPS's 0.5: 12.0063 N soft, the same
    /// rigid run), the six phases in order, and the dot at the holding force.
    #[test]
    fn the_force_signal_chart_reads_back_from_the_committed_csv() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        for (study, logs) in [
            ("force-signal-cup-membrane", [1.4367, 1.0861]),
            ("force-signal", [12.0063, 1.0861]),
        ] {
            let csv = root.join("results").join(study).join("data.csv");
            read_back_signal(&csv, logs);
        }
    }

    fn read_back_signal(csv: &Path, logs: [f64; 2]) {
        let rows = read_signal_rows(csv).unwrap();
        println!("{}", csv.display());
        for ((material, rows), logged) in rows.iter().zip(logs) {
            let c = SignalChart::from_rows(rows);
            let order: Vec<Phase> = c.phases.iter().map(|p| p.0).collect();
            println!(
                "{material}: {} rows, phases {order:?}, holding force {:.6} N (log: {logged} N), dot {:?}",
                c.samples.len(),
                c.holding_force,
                c.dot
            );
            assert_eq!(order, Phase::ALL.to_vec());
            assert!((c.holding_force - logged).abs() < 5e-5, "{material}");
            assert_eq!(c.dot.map(|d| -d.1), Some(c.holding_force));
            assert_eq!(
                c.phases[0].1, rows[0].1,
                "the chart starts with the first row"
            );
        }
    }

    /// A run's chart and the chart read back from the CSV the study writes of it agree: the same
    /// phase starts and samples to the CSV's digits, the same holding force and dot.
    #[test]
    fn the_force_signal_chart_of_a_run_equals_the_one_read_back() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let spec = GripperSpec::load(&root.join("params/gripper_eps.yaml")).unwrap();
        // On 2 threads, where this coarse cycle holds 0.56 N (on 1 thread it holds nothing).
        let (r, _) = run_cycle_from(&spec, Fidelity::Coarse, 2, "soft", None).unwrap();
        let run = SignalChart::of(&r);
        // The rows as the study writes them (time to 1 us, force to 1 uN).
        let rows: Vec<(Phase, f64, f64)> = r
            .signal
            .iter()
            .map(|s| {
                let round =
                    |v: f64, digits: i32| (v * 10f64.powi(digits)).round() / 10f64.powi(digits);
                (s.phase, round(s.time, 6), round(s.force_z, 6))
            })
            .collect();
        let back = SignalChart::from_rows(&rows);
        println!(
            "coarse soft cycle: {} samples, holding {:.6} N (run) / {:.6} N (read back), phases {:?}",
            run.samples.len(),
            run.holding_force,
            back.holding_force,
            back.phases
        );
        assert!(run.holding_force > 0.0, "the coarse cup cycle holds");
        assert_eq!(run.phases.len(), back.phases.len());
        for (a, b) in run.phases.iter().zip(&back.phases) {
            assert_eq!(a.0, b.0);
            assert!(
                (a.1 - b.1).abs() <= 5e-7,
                "{:?} starts at {} s, read back {} s",
                a.0,
                a.1,
                b.1
            );
        }
        assert!((run.holding_force - back.holding_force).abs() <= 5e-7);
        let (d, e) = (run.dot.unwrap(), back.dot.unwrap());
        assert!(
            (d.0 - e.0).abs() <= 5e-7 && (d.1 - e.1).abs() <= 5e-7,
            "{d:?} {e:?}"
        );
    }

    #[test]
    fn force_signal_plot_only_redraws_and_refuses_other_inputs_or_bad_rows() {
        let dir = std::env::temp_dir().join(format!("jamgrip-fs-redraw-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let (soft, rigid) = (
            root.join("params/gripper_eps.yaml"),
            root.join("params/gripper_glass.yaml"),
        );
        let header = "material,time_s,force_z_n,phase\n";
        let good = format!(
            "{header}soft,0.1,0,fluidize\nsoft,0.2,5,immersion\nsoft,0.3,4,pull\nsoft,0.4,-2,pull\n\
             soft,0.5,-1,done\nrigid,0.1,0,fluidize\nrigid,0.2,1,pull\nrigid,0.3,2,done\n"
        );
        std::fs::write(dir.join("data.csv"), &good).unwrap();
        redraw_force_signal(&soft, &rigid, Fidelity::Full, &dir).unwrap();
        assert!(dir.join("plot.png").exists());
        let rows = read_signal_rows(&dir.join("data.csv")).unwrap();
        let c = SignalChart::from_rows(&rows[0].1);
        // The pull periods end at 0.4 s (-2 N) and 0.5 s (-1 N); 0.3 s closes the immersion's.
        assert_eq!(c.dot, Some((0.4, -2.0)));
        assert_eq!(c.holding_force, 2.0);
        assert_eq!(
            SignalChart::from_rows(&rows[1].1).holding_force,
            0.0,
            "a pull that never pulls holds nothing"
        );
        // Other inputs named by inputs.txt.
        let other = study_inputs(Fidelity::Coarse, &soft, &rigid).unwrap();
        std::fs::write(dir.join("inputs.txt"), other).unwrap();
        let e = redraw_force_signal(&soft, &rigid, Fidelity::Full, &dir)
            .unwrap_err()
            .to_string();
        println!("{e}");
        assert!(e.contains("other inputs"), "{e}");
        std::fs::remove_file(dir.join("inputs.txt")).unwrap();
        for (bad, says, line) in [
            ("soft,0.1,0,squeeze\n", "phase `squeeze`", "line 2"),
            (
                "soft,0.1,0,pull\nsoft,0.05,0,pull\n",
                "before the previous soft row",
                "line 3",
            ),
            ("wood,0.1,0,pull\n", "material `wood`", "line 2"),
            ("soft,0.1,x,pull\n", "force_z_n", "line 2"),
        ] {
            std::fs::write(
                dir.join("data.csv"),
                format!("{header}{bad}rigid,0.1,0,pull\n"),
            )
            .unwrap();
            let e = redraw_force_signal(&soft, &rigid, Fidelity::Full, &dir)
                .unwrap_err()
                .to_string();
            println!("{e}");
            assert!(e.contains(says) && e.contains(line), "{e}");
        }
        std::fs::write(dir.join("data.csv"), format!("{header}soft,0.1,0,pull\n")).unwrap();
        let e = read_signal_rows(&dir.join("data.csv")).unwrap_err();
        assert!(e.contains("no rigid rows"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_runner_keeps_task_order_runs_jobs_at_once_and_stops_at_the_first_error() {
        let runner = Runner::new(1, 3, None).unwrap();
        let (running, most) = (AtomicUsize::new(0), AtomicUsize::new(0));
        let mut seen = Vec::new();
        let out = runner
            .run_all(
                7,
                |k| {
                    let now = running.fetch_add(1, Ordering::SeqCst) + 1;
                    most.fetch_max(now, Ordering::SeqCst);
                    // Later tasks finish first, so the order must come from k, not the clock.
                    std::thread::sleep(Duration::from_millis(200 - 20 * k as u64));
                    running.fetch_sub(1, Ordering::SeqCst);
                    Ok(k * 10)
                },
                |so_far| seen.push(so_far.iter().filter(|r| r.is_some()).count()),
            )
            .unwrap();
        let most = most.load(Ordering::SeqCst);
        println!("results {out:?}, at most {most} at once, finished counts {seen:?}");
        assert_eq!(out, vec![0, 10, 20, 30, 40, 50, 60]);
        assert_eq!(most, 3, "3 jobs should run 3 tasks at once");
        assert_eq!(seen, vec![1, 2, 3, 4, 5, 6, 7]);

        let started = AtomicUsize::new(0);
        let serial = Runner::new(1, 1, None).unwrap();
        let e = serial
            .run_all(
                5,
                |k| {
                    started.fetch_add(1, Ordering::SeqCst);
                    if k == 1 {
                        Err("task 1 failed".to_string())
                    } else {
                        Ok(k)
                    }
                },
                |_| {},
            )
            .unwrap_err();
        println!(
            "error {e:?}, {} tasks started",
            started.load(Ordering::SeqCst)
        );
        assert_eq!(e, "task 1 failed");
        assert_eq!(
            started.load(Ordering::SeqCst),
            2,
            "no task starts after an error"
        );
        assert_eq!(
            Runner::new(1, 0, None).unwrap_err(),
            "--jobs must be at least 1 (got 0)"
        );
        assert_eq!(
            Runner::new(0, 1, None).unwrap_err(),
            "--threads must be at least 1 (got 0)"
        );
    }
}
