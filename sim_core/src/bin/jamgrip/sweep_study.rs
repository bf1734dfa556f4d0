//! `jamgrip holding-force-sweep`: the holding force against the granulate's Young's modulus
//! (paper Fig. 10, fig:fSim), over one packing or several.
//!
//! Each cycle is one (modulus, seed) pair: the scene with its grains' `youngs_modulus` set and
//! its `seed` (the packing) set. With one packing, one cycle's chaos is the whole scatter: the
//! six packings of the EPS cup scene hold 9.0-12.7 N (README), so a trend in E smaller than
//! that spread needs several packings per modulus. The study then reports, per modulus, the
//! mean and the sample standard deviation over the seeds, and reads the paper's two numbers
//! (the log-log slope over [1e7, 1e8] Pa and the plateau above 1e8 Pa) off the means.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use plotters::prelude::*;
use rand_core::{Rng, SeedableRng};

use super::grip_studies::{
    chart_top, check_resume_inputs, inputs_of, say, time_bar, CsvTable, Runner,
};
use sim_core::grip::{Fidelity, GripResult, Phase};
use sim_core::scene::{GripperSpec, Packing};

type Res = Result<(), Box<dyn std::error::Error>>;

/// The columns of the sweep `data.csv`, in order, one row per cycle. `fit_holding_force_n` is
/// the fit over every valid row of the file, recomputed each time it is written; `seed` is the
/// packing's seed (files written before it was added lack it: one seed, the scene's).
const SWEEP_HEADER: &str =
    "youngs_modulus_pa,holding_force_n,valid,continuum_holding_force_n,fit_holding_force_n,\
     lifting_force_before_pull_n,peak_immersion_force_n,released,failed,invalid_overlap,\
     self_intersection,peak_overlap_ratio,wrap_at_evacuation_deg,wrap_at_pull_deg,\
     continuum_cap_holding_force_n,steps,time_step_s,wall_time_s,seed";

/// The columns of `means.csv`, one row per modulus.
const MEANS_HEADER: &str = "youngs_modulus_pa,seeds,holding_force_mean_n,holding_force_sd_n,\
                            valid,valid_seeds,lifting_force_before_pull_mean_n,fit_holding_force_n";

/// What the Fig. 10 chart and the per-modulus means need of one cycle (from a result or read
/// back from `data.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct SweepPoint {
    /// Pa.
    youngs_modulus: f64,
    /// The packing's seed (None in a file from before the column existed).
    seed: Option<u64>,
    /// N.
    holding_force: f64,
    valid: bool,
    /// Eq. 8 over the hemisphere, N.
    continuum: f64,
    /// The force lifting the object at the end of the evacuation, N (NaN if not in the file).
    lifting_force: f64,
}

/// One cycle's row of `data.csv`: its fields before and after the fit column, and its point.
/// Rows of this run are formatted from their result; rows kept by `--resume` are the fields
/// read back, verbatim.
#[derive(Debug, Clone, PartialEq)]
struct SweepRow {
    head: String,
    tail: String,
    point: SweepPoint,
}

impl SweepRow {
    /// The row of one finished cycle at modulus `e` (Pa) and packing `seed`; `wall` is its
    /// wall time, s.
    fn of(e: f64, seed: u64, r: &GripResult, wall: f64) -> Result<Self, std::fmt::Error> {
        let (mut head, mut tail) = (String::new(), String::new());
        write!(
            head,
            "{e:e},{:.6},{},{:.6}",
            r.holding_force,
            u8::from(r.valid()),
            r.continuum_holding_force
        )?;
        write!(
            tail,
            "{:.6},{:.6},{},{},{},{},{:.5},{:.2},{:.2},{:.6},{},{:e},{wall:.2},{seed}",
            r.lifting_force_before_pull,
            r.peak_immersion_force(),
            u8::from(r.released),
            u8::from(r.failure.is_some()),
            u8::from(r.invalid_overlap),
            u8::from(r.self_intersection),
            r.peak_overlap_ratio,
            r.wrap_at(Phase::Evacuation).unwrap_or(f64::NAN),
            r.wrap_at(Phase::Pull).unwrap_or(f64::NAN),
            r.continuum_cap_holding_force,
            r.steps,
            r.time_step,
        )?;
        // The point carries the forces as written (6 decimals), so the fit and the means of an
        // unbroken sweep are those a resume computes from the rows it reads back.
        let as_written = |x: f64| format!("{x:.6}").parse::<f64>().unwrap_or(x);
        Ok(SweepRow {
            head,
            tail,
            point: SweepPoint {
                youngs_modulus: e,
                seed: Some(seed),
                holding_force: as_written(r.holding_force),
                valid: r.valid(),
                continuum: as_written(r.continuum_holding_force),
                lifting_force: as_written(r.lifting_force_before_pull),
            },
        })
    }
}

/// The sweep CSV of `rows`, ascending in E and then seed, with the fit's value at each E.
fn sweep_csv(rows: &[SweepRow], fit: Option<(f64, f64)>) -> String {
    let mut sorted: Vec<&SweepRow> = rows.iter().collect();
    sorted.sort_by(|a, b| {
        a.point
            .youngs_modulus
            .total_cmp(&b.point.youngs_modulus)
            .then(a.point.seed.cmp(&b.point.seed))
    });
    let mut csv = format!("{SWEEP_HEADER}\n");
    for r in sorted {
        let f = fit.map_or(f64::NAN, |(a, b)| a / r.point.youngs_modulus + b);
        csv.push_str(&format!("{},{f:.6},{}\n", r.head, r.tail));
    }
    csv
}

/// The points of a sweep table (columns found by name; `seed` and
/// `lifting_force_before_pull_n` may be missing in older files).
fn sweep_points(t: &CsvTable) -> Result<Vec<SweepPoint>, String> {
    let (e, h, v, c) = (
        t.col("youngs_modulus_pa")?,
        t.col("holding_force_n")?,
        t.col("valid")?,
        t.col("continuum_holding_force_n")?,
    );
    let (seed, lift) = (
        t.col("seed").ok(),
        t.col("lifting_force_before_pull_n").ok(),
    );
    let mut points = Vec::new();
    for row in &t.rows {
        points.push(SweepPoint {
            youngs_modulus: t.parse(row, e)?,
            seed: seed.map(|k| t.parse(row, k)).transpose()?,
            holding_force: t.parse(row, h)?,
            valid: t.parse::<u8>(row, v)? == 1,
            continuum: t.parse(row, c)?,
            lifting_force: lift.map_or(Ok(f64::NAN), |k| t.parse(row, k))?,
        });
    }
    Ok(points)
}

/// Reads the chart points back from a sweep `data.csv`.
fn read_sweep_points(csv: &Path) -> Result<Vec<SweepPoint>, Box<dyn std::error::Error>> {
    Ok(sweep_points(&CsvTable::read(csv)?)?)
}

/// Whether two moduli are the same sweep point (they are printed with `{:e}`, which round-trips).
fn same_modulus(a: f64, b: f64) -> bool {
    (a / b - 1.0).abs() < 1e-9
}

/// The cycles of a sweep `data.csv` that `--resume` keeps: all of them, whatever their seed,
/// so a resume with fewer `--seeds` than the table has (say the stiff end on two packings of a
/// table that has a third at 1e7 and 1e8 Pa) keeps the other packings' rows instead of dropping
/// them. The file must have this version's columns exactly, so that the kept fields and the new
/// ones form one table; a row at a modulus that is not one of `moduli` (Pa) and two rows of one
/// (modulus, seed) are refused, since neither can come from this sweep.
fn finished_cycles(csv: &Path, moduli: &[f64]) -> Result<Vec<SweepRow>, String> {
    let table = CsvTable::read(csv)?;
    if table.header.join(",") != SWEEP_HEADER {
        return Err(format!(
            "--resume: {} has other columns than this version writes ({SWEEP_HEADER}); move it \
             away or run without --resume",
            csv.display()
        ));
    }
    let points = sweep_points(&table)?;
    let fit_col = table.col("fit_holding_force_n")?;
    let mut kept: Vec<SweepRow> = Vec::new();
    for ((line, fields), point) in table.rows.iter().zip(points) {
        if !moduli
            .iter()
            .any(|&e| same_modulus(e, point.youngs_modulus))
        {
            let list: Vec<String> = moduli.iter().rev().map(|e| format!("{e:.3e}")).collect();
            return Err(format!(
                "--resume: {} line {line} is at E = {:e} Pa, which is not one of this sweep's \
                 {} moduli ({} Pa); move the row or the file away",
                csv.display(),
                point.youngs_modulus,
                moduli.len(),
                list.join(", ")
            ));
        }
        if kept.iter().any(|k| {
            k.point.seed == point.seed && same_modulus(k.point.youngs_modulus, point.youngs_modulus)
        }) {
            return Err(format!(
                "--resume: {} has two rows for E = {:e} Pa, seed {}",
                csv.display(),
                point.youngs_modulus,
                point.seed.unwrap_or_default()
            ));
        }
        kept.push(SweepRow {
            head: fields[..fit_col].join(","),
            tail: fields[fit_col + 1..].join(","),
            point,
        });
    }
    Ok(kept)
}

/// The fit as text, `F = a / E + b` with the intercept's sign as the operator (`- 0.042`, not
/// `+ -0.042`), a with `digits_a` and b with `digits_b` decimals.
fn fit_formula(a: f64, b: f64, digits_a: usize, digits_b: usize) -> String {
    let op = if b < 0.0 { '-' } else { '+' };
    format!("F = {a:.digits_a$e} / E {op} {:.digits_b$}", b.abs())
}

/// The hyperbolic fit F = a / E + b over the valid cycles (None for fewer than two).
fn sweep_fit(points: &[SweepPoint]) -> Option<(f64, f64)> {
    let valid: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.valid)
        .map(|p| (p.youngs_modulus, p.holding_force))
        .collect();
    super::studies::fit_hyperbola(&valid)
}

/// The cycles of one modulus over the seeds.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ModulusMean {
    /// Pa.
    youngs_modulus: f64,
    /// Cycles (packings) at this modulus.
    seeds: usize,
    /// Mean holding force, N.
    mean: f64,
    /// Sample standard deviation of the holding force, N (NaN for one seed).
    sd: f64,
    /// Valid cycles at this modulus; the mean is valid if all are.
    valid_seeds: usize,
    /// Mean lifting force before the pull, N.
    lifting_mean: f64,
}

impl ModulusMean {
    fn valid(&self) -> bool {
        self.valid_seeds == self.seeds
    }
}

/// The per-modulus means of `points`, ascending in E.
fn modulus_means(points: &[SweepPoint]) -> Vec<ModulusMean> {
    let mut moduli: Vec<f64> = Vec::new();
    for p in points {
        if !moduli.iter().any(|&e| same_modulus(e, p.youngs_modulus)) {
            moduli.push(p.youngs_modulus);
        }
    }
    moduli.sort_by(f64::total_cmp);
    moduli
        .into_iter()
        .map(|e| {
            let at: Vec<&SweepPoint> = points
                .iter()
                .filter(|p| same_modulus(p.youngs_modulus, e))
                .collect();
            let n = at.len() as f64;
            let mean = at.iter().map(|p| p.holding_force).sum::<f64>() / n;
            let sd = if at.len() > 1 {
                (at.iter()
                    .map(|p| (p.holding_force - mean).powi(2))
                    .sum::<f64>()
                    / (n - 1.0))
                    .sqrt()
            } else {
                f64::NAN
            };
            ModulusMean {
                youngs_modulus: e,
                seeds: at.len(),
                mean,
                sd,
                valid_seeds: at.iter().filter(|p| p.valid).count(),
                lifting_mean: at.iter().map(|p| p.lifting_force).sum::<f64>() / n,
            }
        })
        .collect()
}

/// `means.csv`: one row per modulus, with the fit's value at it.
fn means_csv(means: &[ModulusMean], fit: Option<(f64, f64)>) -> String {
    let mut csv = format!("{MEANS_HEADER}\n");
    for m in means {
        let f = fit.map_or(f64::NAN, |(a, b)| a / m.youngs_modulus + b);
        csv.push_str(&format!(
            "{:e},{},{:.6},{:.6},{},{},{:.6},{f:.6}\n",
            m.youngs_modulus,
            m.seeds,
            m.mean,
            m.sd,
            u8::from(m.valid()),
            m.valid_seeds,
            m.lifting_mean
        ));
    }
    csv
}

/// The paper's two readings of Fig. 10, off the per-modulus means.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SweepReading {
    /// d ln F / d ln E between the means nearest 1e7 and 1e8 Pa; if either mean is 0, the
    /// error holds the two (modulus, mean) pairs, Pa and N. None when the table has no mean
    /// within a factor of 2 of 1e7 or of 1e8 Pa (a sweep run in parts, `--min-youngs`).
    slope: Option<Result<f64, [(f64, f64); 2]>>,
    /// The two moduli the slope is read between, Pa (None with `slope`).
    slope_moduli: Option<(f64, f64)>,
    /// Mean of the means above 1e8 Pa, N (None if there are none).
    plateau: Option<f64>,
}

/// The readings of `means` (None when there are none).
fn sweep_reading(means: &[ModulusMean]) -> Option<SweepReading> {
    if means.is_empty() {
        return None;
    }
    // The mean nearest `target` Pa, if within a factor of 2 of it.
    let near = |target: f64| {
        means
            .iter()
            .min_by(|x, y| {
                (x.youngs_modulus / target)
                    .ln()
                    .abs()
                    .total_cmp(&(y.youngs_modulus / target).ln().abs())
            })
            .filter(|m| (m.youngs_modulus / target).ln().abs() < 2f64.ln())
            .map(|m| (m.youngs_modulus, m.mean))
    };
    let ends = near(1e7).zip(near(1e8));
    let slope = ends.map(|((e_lo, f_lo), (e_hi, f_hi))| {
        if f_lo > 0.0 && f_hi > 0.0 {
            Ok((f_hi / f_lo).ln() / (e_hi / e_lo).ln())
        } else {
            Err([(e_lo, f_lo), (e_hi, f_hi)])
        }
    });
    let above: Vec<f64> = means
        .iter()
        .filter(|m| m.youngs_modulus > 1.01e8)
        .map(|m| m.mean)
        .collect();
    let plateau = (!above.is_empty()).then(|| above.iter().sum::<f64>() / above.len() as f64);
    Some(SweepReading {
        slope,
        slope_moduli: ends.map(|((e_lo, _), (e_hi, _))| (e_lo, e_hi)),
        plateau,
    })
}

/// The slope of the means over [1e7, 1e8] Pa when the packings are resampled: how far the
/// packings' scatter leaves it uncertain.
#[derive(Debug, Clone, PartialEq)]
struct SlopeSpread {
    /// The two moduli the slope runs between, Pa.
    moduli: (f64, f64),
    /// Each packing with a row at both moduli: its seed and its own slope (None if it holds
    /// 0 N at either end).
    per_packing: Vec<(u64, Option<f64>)>,
    /// 2.5 and 97.5 percentiles of the resampled slopes (None if fewer than 3 packings, or if
    /// fewer than 20 resamples had a slope).
    interval: Option<(f64, f64)>,
    /// Resamples drawn, and those whose mean was 0 N at either end (no slope).
    resamples: usize,
    undefined: usize,
}

/// Resamples of [`slope_spread`], and the seed of their generator (fixed: the interval is a
/// function of data.csv).
const SLOPE_RESAMPLES: usize = 10_000;
const SLOPE_RESAMPLE_SEED: u64 = 20_261_224;

/// The per-packing slopes and a percentile bootstrap of the slope of the means between the
/// moduli `reading` took its slope from: the packings with a row at both are drawn with
/// replacement, as many as there are, and each draw's two means give a slope. None when
/// `reading` has no slope or no packing (seed) has both rows.
fn slope_spread(points: &[SweepPoint], reading: &SweepReading) -> Option<SlopeSpread> {
    let (e_lo, e_hi) = reading.slope_moduli?;
    let force_at = |seed: u64, e: f64| {
        points
            .iter()
            .find(|p| p.seed == Some(seed) && same_modulus(p.youngs_modulus, e))
            .map(|p| p.holding_force)
    };
    let mut seeds: Vec<u64> = points.iter().filter_map(|p| p.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let pairs: Vec<(u64, f64, f64)> = seeds
        .into_iter()
        .filter_map(|s| Some((s, force_at(s, e_lo)?, force_at(s, e_hi)?)))
        .collect();
    if pairs.is_empty() {
        return None;
    }
    let slope =
        |lo: f64, hi: f64| (lo > 0.0 && hi > 0.0).then(|| (hi / lo).ln() / (e_hi / e_lo).ln());
    let per_packing = pairs
        .iter()
        .map(|&(s, lo, hi)| (s, slope(lo, hi)))
        .collect();
    let n = pairs.len();
    let (mut slopes, mut undefined) = (Vec::new(), 0);
    let resamples = if n >= 3 { SLOPE_RESAMPLES } else { 0 };
    let mut rng = rand_pcg::Pcg64::seed_from_u64(SLOPE_RESAMPLE_SEED);
    for _ in 0..resamples {
        let (mut lo, mut hi) = (0.0, 0.0);
        for _ in 0..n {
            // n is small, so the modulo bias of a 64-bit draw is below 1e-17.
            let k = (rng.next_u64() % n as u64) as usize;
            lo += pairs[k].1;
            hi += pairs[k].2;
        }
        match slope(lo, hi) {
            Some(s) => slopes.push(s),
            None => undefined += 1,
        }
    }
    slopes.sort_by(f64::total_cmp);
    let interval = (slopes.len() >= 20).then(|| {
        let at = |q: f64| slopes[((q * (slopes.len() - 1) as f64).round()) as usize];
        (at(0.025), at(0.975))
    });
    Some(SlopeSpread {
        moduli: (e_lo, e_hi),
        per_packing,
        interval,
        resamples,
        undefined,
    })
}

/// Prints the sweep's readings off `points`: the fit, the means per modulus (with more than
/// one packing), the slope with its spread over the packings, and the plateau.
fn print_readings(points: &[SweepPoint], seeds: u64) {
    if let Some((a, b)) = sweep_fit(points) {
        println!("fit: {}", fit_formula(a, b, 6, 6));
    }
    let means = modulus_means(points);
    if seeds > 1 {
        for m in &means {
            println!(
                "modulus_mean: E {:.3e} Pa, {} seeds, holding {:.5} +- {:.5} N, valid {}/{}, lifting {:.5} N",
                m.youngs_modulus, m.seeds, m.mean, m.sd, m.valid_seeds, m.seeds, m.lifting_mean
            );
        }
    }
    let Some(reading) = sweep_reading(&means) else {
        return;
    };
    match reading.slope {
        None => println!(
            "loglog_slope_1e7_1e8: not read (data.csv has no modulus within a factor of 2 \
             of 1e7 Pa and of 1e8 Pa)"
        ),
        Some(Ok(slope)) => println!("loglog_slope_1e7_1e8: {slope:.4}"),
        Some(Err([(e_lo, f_lo), (e_hi, f_hi)])) => println!(
            "loglog_slope_1e7_1e8: undefined (holding force {f_lo:.4} N at E = {e_lo:.3e} \
             Pa, {f_hi:.4} N at {e_hi:.3e} Pa)"
        ),
    }
    if let Some(spread) = slope_spread(points, &reading) {
        let list: Vec<String> = spread
            .per_packing
            .iter()
            .map(|(s, k)| match k {
                Some(k) => format!("seed {s} {k:.4}"),
                None => format!("seed {s} undefined (0 N at an end)"),
            })
            .collect();
        println!("loglog_slope_per_packing: {}", list.join(", "));
        match spread.interval {
            Some((lo, hi)) => println!(
                "loglog_slope_1e7_1e8_bootstrap_95: [{lo:.4}, {hi:.4}] ({} packings drawn \
                 with replacement, {} resamples, {} without a slope)",
                spread.per_packing.len(),
                spread.resamples,
                spread.undefined
            ),
            None => println!(
                "loglog_slope_1e7_1e8_bootstrap_95: not read ({} packings with both moduli; \
                 at least 3 are needed)",
                spread.per_packing.len()
            ),
        }
    }
    if let Some(p) = reading.plateau {
        println!("plateau_mean_above_1e8_n: {p:.5}");
    }
}

/// `jamgrip holding-force-sweep --plot-only`: redraws `out/plot.png` from `out/data.csv` and
/// prints the readings.
pub fn redraw_sweep(out: &Path, fidelity: Fidelity) -> Res {
    super::studies::register_font()?;
    let points = read_sweep_points(&out.join("data.csv"))?;
    let png = out.join("plot.png");
    draw_sweep(&png, &points, sweep_fit(&points), points.len(), fidelity)?;
    let packings = {
        let mut s: Vec<u64> = points.iter().filter_map(|p| p.seed).collect();
        s.sort_unstable();
        s.dedup();
        s.len() as u64
    };
    print_readings(&points, packings);
    println!("plot: {}", png.display());
    Ok(())
}

/// Which cycles one `holding-force-sweep` run covers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepPlan {
    /// Moduli of the whole sweep, log spaced over [1e6, 1e10] Pa (at least 9).
    pub points: usize,
    /// Packings per modulus: the scene's seed S to S + seeds - 1.
    pub seeds: u64,
    /// Keep the (modulus, seed) cycles `data.csv` already has.
    pub resume: bool,
    /// Run only the sweep's moduli inside this range; the others are neither run nor dropped.
    pub youngs_range: YoungsRange,
}

/// A closed range of the granulate's Young's modulus, Pa (`--min-youngs`, `--max-youngs`). It
/// picks which of the sweep's moduli one run adds: the sweep itself (its moduli, `inputs.txt`,
/// the cycles `--resume` keeps) does not change, so a sweep can be run in parts, the cheap soft
/// end first and the stiff end (the step scales as 1/sqrt(E)) when there is time for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YoungsRange {
    /// Pa; None: from the softest modulus.
    pub min: Option<f64>,
    /// Pa; None: to the stiffest modulus.
    pub max: Option<f64>,
}

impl YoungsRange {
    /// Every modulus of the sweep.
    pub const ALL: YoungsRange = YoungsRange {
        min: None,
        max: None,
    };

    /// Whether modulus `e` (Pa) is inside the range; the bounds are inclusive, to a relative
    /// 1e-9, so a bound written as a sweep modulus (`1e9`) includes that modulus.
    fn contains(&self, e: f64) -> bool {
        self.min.is_none_or(|lo| e >= lo * (1.0 - 1e-9))
            && self.max.is_none_or(|hi| e <= hi * (1.0 + 1e-9))
    }

    /// Refuses a bound that is not a finite positive modulus, a minimum above the maximum, and a
    /// range that holds none of `moduli` (Pa), naming the option and the valid values.
    fn check(&self, moduli: &[f64]) -> Result<(), String> {
        for (name, bound) in [("--min-youngs", self.min), ("--max-youngs", self.max)] {
            if let Some(v) = bound {
                if !(v.is_finite() && v > 0.0) {
                    return Err(format!(
                        "{name} must be a finite modulus > 0 Pa (got {v:e})"
                    ));
                }
            }
        }
        if let (Some(lo), Some(hi)) = (self.min, self.max) {
            if lo > hi {
                return Err(format!(
                    "--min-youngs ({lo:e} Pa) must not exceed --max-youngs ({hi:e} Pa)"
                ));
            }
        }
        if !moduli.iter().any(|&e| self.contains(e)) {
            let list: Vec<String> = moduli.iter().rev().map(|e| format!("{e:.3e}")).collect();
            return Err(format!(
                "--min-youngs/--max-youngs: the range [{}, {}] Pa holds none of the sweep's moduli ({} Pa)",
                self.min.map_or("-".into(), |v| format!("{v:e}")),
                self.max.map_or("-".into(), |v| format!("{v:e}")),
                list.join(", ")
            ));
        }
        Ok(())
    }
}

/// The (modulus, seed) cycles a run adds: every pair of `moduli` (Pa, stiffest first) inside
/// `range` and `seeds` that `kept` lacks, stiffest first, then by seed.
fn cycles_to_run(
    moduli: &[f64],
    seeds: &[u64],
    kept: &[SweepRow],
    range: YoungsRange,
) -> Vec<(f64, u64)> {
    moduli
        .iter()
        .filter(|&&e| range.contains(e))
        .flat_map(|&e| seeds.iter().map(move |&s| (e, s)))
        .filter(|&(e, s)| {
            !kept
                .iter()
                .any(|r| r.point.seed == Some(s) && same_modulus(r.point.youngs_modulus, e))
        })
        .collect()
}

/// The modulus of sweep point `k` of `points` (Pa): log spaced over [1e6, 1e10], the stiffest
/// (the longest cycle) first.
fn sweep_modulus(k: usize, points: usize) -> f64 {
    10f64.powf(6.0 + 4.0 * (points - 1 - k) as f64 / (points - 1) as f64)
}

/// `jamgrip holding-force-sweep`: holding force against the granulate modulus (Fig. 10) at
/// `plan.points` moduli over the packings of `plan.seeds` consecutive seeds from the scene's
/// own, `runner.jobs` cycles at a time, only those inside `plan.youngs_range`. The stiffest
/// modulus runs first: the step scales as 1/sqrt(E), so it is the longest cycle, and starting
/// the longest first keeps the jobs busy to the end. `data.csv` (one row per cycle) and
/// `plot.png` are rewritten as each cycle finishes, so a stopped sweep keeps its finished
/// cycles, and `plan.resume` runs only the (modulus, seed) pairs `data.csv` does not have yet
/// (the cycles are deterministic for a thread count, so a resumed sweep equals an unbroken
/// one). `means.csv` holds the per-modulus means.
pub fn holding_force_sweep(
    scene: &Path,
    fidelity: Fidelity,
    plan: SweepPlan,
    runner: &Runner,
    out: &Path,
) -> Res {
    let SweepPlan {
        points,
        seeds,
        resume,
        youngs_range,
    } = plan;
    if points < 9 {
        return Err(format!("--points must be at least 9 (got {points})").into());
    }
    if seeds == 0 {
        return Err("--seeds must be at least 1 (got 0)".into());
    }
    let moduli: Vec<f64> = (0..points).map(|k| sweep_modulus(k, points)).collect();
    youngs_range.check(&moduli)?;
    super::studies::create_dir(out)?;
    super::studies::register_font()?;
    let base = GripperSpec::load(scene)?.at_fidelity(fidelity);
    let seed_list: Vec<u64> = (base.seed..base.seed + seeds).collect();
    let started = Instant::now();
    let csv_path = out.join("data.csv");
    let inputs = inputs_of(
        fidelity,
        &[("points", points.to_string())],
        &[("scene", scene)],
    )?;
    let inputs_path = out.join("inputs.txt");
    let kept = if resume && csv_path.exists() {
        check_resume_inputs(&csv_path, &inputs_path, &inputs)?;
        finished_cycles(&csv_path, &moduli)?
    } else {
        Vec::new()
    };
    std::fs::write(&inputs_path, &inputs)?;
    for r in &kept {
        let seed = r.point.seed.unwrap_or_default();
        say(&format!(
            "E {:.3e} Pa seed {seed}: holding {:.4} N, kept from {}{}",
            r.point.youngs_modulus,
            r.point.holding_force,
            csv_path.display(),
            if seed_list.contains(&seed) {
                ""
            } else {
                " (a packing beyond --seeds: kept, not run)"
            }
        ));
    }
    let tasks = cycles_to_run(&moduli, &seed_list, &kept, youngs_range);
    let packing_seeds: Vec<u64> = seed_list
        .iter()
        .copied()
        .filter(|s| tasks.iter().any(|t| t.1 == *s))
        .collect();
    let packings: Vec<Packing> = runner.run_all(
        packing_seeds.len(),
        |k| {
            let mut spec = base.clone();
            spec.seed = packing_seeds[k];
            let t0 = Instant::now();
            let p = runner.pack(&spec)?;
            say(&format!(
                "packing seed {}: {} spheres, {:.1} s",
                spec.seed,
                p.positions.len(),
                t0.elapsed().as_secs_f64()
            ));
            Ok(p)
        },
        |_| {},
    )?;
    let packing_of = |seed: u64| {
        let k = packing_seeds
            .iter()
            .position(|&s| s == seed)
            .expect("every task's seed is packed");
        &packings[k]
    };
    let png = out.join("plot.png");
    let cycles = kept.len() + tasks.len();
    let write = |rows: &[SweepRow]| -> Result<(), String> {
        let chart: Vec<SweepPoint> = rows.iter().map(|r| r.point).collect();
        let fit = sweep_fit(&chart);
        std::fs::write(&csv_path, sweep_csv(rows, fit))
            .map_err(|e| format!("{}: {e}", csv_path.display()))?;
        std::fs::write(
            out.join("means.csv"),
            means_csv(&modulus_means(&chart), fit),
        )
        .map_err(|e| format!("{}: {e}", out.join("means.csv").display()))?;
        draw_sweep(&png, &chart, fit, cycles, fidelity).map_err(|e| e.to_string())
    };
    let done = runner.run_all(
        tasks.len(),
        |k| {
            let (e, seed) = tasks[k];
            let mut spec = base.clone();
            spec.grain.youngs_modulus = e;
            spec.seed = seed;
            spec.validate().map_err(|err| err.to_string())?;
            let bar = time_bar(1.0);
            let t0 = Instant::now();
            let mut r = spec
                .run(packing_of(seed), runner.threads, &mut |t, phase| {
                    bar.set_position((t * 1e6) as u64);
                    bar.set_message(format!("E {e:.2e} seed {seed} {}", phase.name()));
                })
                .map_err(|err| format!("E {e:.3e} Pa seed {seed}: {err}"))?;
            bar.finish_and_clear();
            r.fidelity = fidelity;
            let wall = t0.elapsed().as_secs_f64();
            say(&format!(
                "E {e:.3e} Pa seed {seed}: holding {:.4} N, lifting before pull {:.4} N, valid {}, peak overlap {:.4}, {} steps, {wall:.1} s{}",
                r.holding_force,
                r.lifting_force_before_pull,
                r.valid(),
                r.peak_overlap_ratio,
                r.steps,
                r.failure.as_ref().map_or(String::new(), |f| format!(", failed: {f}"))
            ));
            SweepRow::of(e, seed, &r, wall).map_err(|e| e.to_string())
        },
        |so_far| {
            let mut rows = kept.clone();
            rows.extend(so_far.iter().flatten().cloned());
            if let Err(e) = write(&rows) {
                say(&format!("warning: {e}"));
            }
        },
    )?;
    let mut rows = kept.clone();
    rows.extend(done);
    write(&rows)?;
    let chart: Vec<SweepPoint> = rows.iter().map(|r| r.point).collect();
    print_readings(&chart, seeds);
    println!("cycles_kept: {}", kept.len());
    println!("cycles_run: {}", tasks.len());
    // The sweep's cycles this run's range left out and data.csv still lacks.
    let left = cycles_to_run(&moduli, &seed_list, &rows, YoungsRange::ALL);
    if !left.is_empty() {
        let list: Vec<String> = left
            .iter()
            .map(|(e, s)| format!("{e:.3e} Pa seed {s}"))
            .collect();
        println!("cycles_not_run: {} ({})", left.len(), list.join(", "));
    }
    println!("sweep_wall_time_s: {:.1}", started.elapsed().as_secs_f64());
    println!("csv: {}", csv_path.display());
    println!("means: {}", out.join("means.csv").display());
    println!("plot: {}", png.display());
    Ok(())
}

/// The Fig. 10 chart of the cycles so far: holding force against E at the DEM's scale, the fit
/// over the range of E it was fitted to, Eq. 8 drawn when within 3 x the largest DEM force and
/// only named otherwise. With several seeds, each cycle is a small mark and the per-modulus
/// mean a black dot with a bar of ±1 standard deviation.
fn draw_sweep(
    png: &Path,
    rows: &[SweepPoint],
    fit: Option<(f64, f64)>,
    cycles: usize,
    fidelity: Fidelity,
) -> Res {
    let root = BitMapBackend::new(png, (900, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let cont = rows.first().map_or(0.0, |r| r.continuum);
    let top = chart_top(cont, rows.iter().map(|r| r.holding_force));
    let means = modulus_means(rows);
    let seeds = means.iter().map(|m| m.seeds).max().unwrap_or(1);
    let packings = if seeds > 1 {
        format!(", {seeds} packings")
    } else {
        String::new()
    };
    let done = if rows.len() == cycles {
        String::new()
    } else {
        format!(" ({} of {cycles} cycles)", rows.len())
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Holding force vs particle stiffness (paper Fig. 10), {}{packings}{done}",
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
    let green = RGBColor(44, 160, 44);
    let eq8 = if cont < top {
        format!("continuum Eq. 8: {cont:.2} N (independent of E)")
    } else {
        format!("continuum Eq. 8: {cont:.2} N (independent of E; above the scale)")
    };
    chart
        .draw_series(LineSeries::new(
            [(5e5, cont), (2e10, cont)]
                .into_iter()
                .filter(|_| cont < top),
            green.stroke_width(2),
        ))?
        .label(eq8)
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], green));
    if let Some((a, b)) = fit {
        // Over the valid moduli only: below them the fit says nothing.
        let valid_e = rows.iter().filter(|r| r.valid).map(|r| r.youngs_modulus);
        let (lo, hi) = valid_e.fold((f64::INFINITY, 0.0f64), |(lo, hi), e| {
            (lo.min(e), hi.max(e))
        });
        chart
            .draw_series(LineSeries::new(
                super::studies::hyperbola_curve(a, b, lo.log10(), hi.log10(), top),
                RGBColor(120, 120, 120).stroke_width(2),
            ))?
            .label(format!(
                "fit {} (valid runs, {lo:.0e}-{hi:.0e} Pa)",
                fit_formula(a, b, 3, 3)
            ))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RGBColor(120, 120, 120)));
    }
    let mark = if seeds > 1 { 4 } else { 6 };
    chart
        .draw_series(
            rows.iter()
                .filter(|r| r.valid)
                .map(|r| Circle::new((r.youngs_modulus, r.holding_force), mark, BLUE.filled())),
        )?
        .label(if seeds > 1 {
            "valid runs, one per packing"
        } else {
            "valid runs"
        })
        .legend(move |(x, y)| Circle::new((x + 10, y), mark.min(5), BLUE.filled()));
    chart
        .draw_series(rows.iter().filter(|r| !r.valid).map(|r| {
            Cross::new(
                (r.youngs_modulus, r.holding_force),
                mark + 1,
                RED.stroke_width(2),
            )
        }))?
        .label("flagged: overlap beyond the valid range, failure or not released")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, RED.stroke_width(2)));
    if seeds > 1 {
        chart
            .draw_series(means.iter().filter(|m| m.seeds > 1).map(|m| {
                ErrorBar::new_vertical(
                    m.youngs_modulus,
                    (m.mean - m.sd).max(0.0),
                    m.mean,
                    (m.mean + m.sd).min(top),
                    BLACK.stroke_width(2),
                    10,
                )
            }))?
            .label("mean over the packings, ±1 standard deviation")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, BLACK.filled()));
        chart.draw_series(
            means
                .iter()
                .map(|m| Circle::new((m.youngs_modulus, m.mean), 5, BLACK.filled())),
        )?;
    }
    super::studies::draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 14)?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_prints_a_negative_intercept_as_a_minus() {
        let cases = [
            (1.43e7, 0.33, "F = 1.430000e7 / E + 0.330000"),
            (-5.2e6, -0.042, "F = -5.200000e6 / E - 0.042000"),
            (1.0e7, 0.0, "F = 1.000000e7 / E + 0.000000"),
        ];
        for (a, b, want) in cases {
            assert_eq!(fit_formula(a, b, 6, 6), want);
        }
    }

    #[test]
    fn the_sweep_runs_the_stiffest_modulus_first_and_charts_at_the_dem_scale() {
        let e: Vec<f64> = (0..9).map(|k| sweep_modulus(k, 9)).collect();
        println!("sweep moduli in task order: {e:?}");
        assert!((e[0] / 1e10 - 1.0).abs() < 1e-12 && (e[8] / 1e6 - 1.0).abs() < 1e-12);
        for w in e.windows(2) {
            assert!((w[0] / w[1] / 10f64.sqrt() - 1.0).abs() < 1e-12, "{w:?}");
        }
        // Eq. 8 far above the DEM forces: the chart keeps the DEM's scale.
        assert!((chart_top(13.95, [0.2, 0.6].into_iter()) - 0.75).abs() < 1e-12);
        // Within 3 x: Eq. 8 sets the scale; all zero: at least 0.1 N.
        assert!((chart_top(1.5, [0.2, 0.6].into_iter()) - 1.875).abs() < 1e-12);
        assert!((chart_top(13.95, [0.0].into_iter()) - 0.125).abs() < 1e-12);
    }

    #[test]
    fn sweep_points_read_back_by_column_name() {
        let dir = std::env::temp_dir().join(format!("jamgrip-sweep-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("data.csv");
        // A file from before the seed column: one packing, no seed.
        std::fs::write(
            &csv,
            "youngs_modulus_pa,holding_force_n,valid,continuum_holding_force_n,steps\n\
             1e7,0.000000,0,13.947001,103398\n1e8,0.121472,1,13.947001,231217\n\n",
        )
        .unwrap();
        let points = read_sweep_points(&csv).unwrap();
        println!("{points:?}");
        assert_eq!(points.len(), 2);
        assert_eq!(
            (
                points[1].youngs_modulus,
                points[1].seed,
                points[1].holding_force,
                points[1].valid,
                points[1].continuum
            ),
            (1e8, None, 0.121472, true, 13.947001)
        );
        assert!(points[1].lifting_force.is_nan());
        assert!(!points[0].valid);
        std::fs::write(
            &csv,
            "youngs_modulus_pa,seed,holding_force_n,valid,continuum_holding_force_n,\
             lifting_force_before_pull_n\n1e7,3,5.5,1,13.9,4.25\n",
        )
        .unwrap();
        let p = read_sweep_points(&csv).unwrap()[0];
        assert_eq!((p.seed, p.lifting_force), (Some(3), 4.25));
        std::fs::write(&csv, "youngs_modulus_pa,holding_force_n\n1e7,0\n").unwrap();
        let e = read_sweep_points(&csv).unwrap_err().to_string();
        assert!(e.contains("`valid`"), "{e}");
        std::fs::write(
            &csv,
            "youngs_modulus_pa,holding_force_n,valid,continuum_holding_force_n\n1e7,x,0,13.9\n",
        )
        .unwrap();
        let e = read_sweep_points(&csv).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("holding_force_n"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    fn point(e: f64, seed: u64, holding: f64, valid: bool) -> SweepPoint {
        SweepPoint {
            youngs_modulus: e,
            seed: Some(seed),
            holding_force: holding,
            valid,
            continuum: 13.947001,
            lifting_force: holding / 2.0,
        }
    }

    /// The slope's spread over the packings: each packing's own slope, and a bootstrap
    /// interval that holds the slope of the means, is the same on every call, counts the draws
    /// without a slope, collapses onto the slope when the packings agree, and is not read from
    /// fewer than three packings.
    #[test]
    fn the_slope_spread_resamples_the_packings() {
        // Packings falling as E^-1, E^-0.5 and not at all, and a fourth holding 0 N at 1e8.
        let mut pts = Vec::new();
        for (seed, lo, hi) in [
            (1, 10.0, 1.0),
            (2, 4.0, 4.0 / 10f64.sqrt()),
            (3, 2.0, 2.0),
            (4, 1.0, 0.0),
        ] {
            pts.push(point(1e7, seed, lo, true));
            pts.push(point(1e8, seed, hi, true));
        }
        pts.push(point(1e9, 1, 0.5, true));
        let reading = sweep_reading(&modulus_means(&pts)).unwrap();
        let slope = reading.slope.unwrap().unwrap();
        let spread = slope_spread(&pts, &reading).unwrap();
        println!("slope of the means {slope:.4}; {spread:?}");
        assert_eq!(spread.moduli, (1e7, 1e8));
        let own: Vec<(u64, Option<f64>)> = spread.per_packing.clone();
        assert_eq!(own.iter().map(|p| p.0).collect::<Vec<_>>(), [1, 2, 3, 4]);
        for (got, want) in own.iter().zip([Some(-1.0), Some(-0.5), Some(0.0), None]) {
            match (got.1, want) {
                (Some(g), Some(w)) => assert!((g - w).abs() < 1e-12, "{got:?}"),
                (g, w) => assert_eq!(g, w),
            }
        }
        let (lo, hi) = spread.interval.unwrap();
        assert!(lo < slope && slope < hi, "[{lo}, {hi}] misses {slope}");
        // A draw of packing 4 alone, (1/4)^4 of them, has no mean at 1e8: about 39 of 10000.
        assert_eq!(spread.resamples, SLOPE_RESAMPLES);
        assert!(
            spread.undefined > 10 && spread.undefined < 100,
            "{}",
            spread.undefined
        );
        assert_eq!(slope_spread(&pts, &reading), Some(spread));
        // Packings that agree leave no spread.
        let same: Vec<SweepPoint> = (1..=3)
            .flat_map(|s| [point(1e7, s, 3.0, true), point(1e8, s, 0.3, true)])
            .collect();
        let r = sweep_reading(&modulus_means(&same)).unwrap();
        let (lo, hi) = slope_spread(&same, &r).unwrap().interval.unwrap();
        assert!(
            (lo + 1.0).abs() < 1e-12 && (hi + 1.0).abs() < 1e-12,
            "[{lo}, {hi}]"
        );
        // Two packings: their slopes, no interval.
        let two = &same[..4];
        let r = sweep_reading(&modulus_means(two)).unwrap();
        let spread = slope_spread(two, &r).unwrap();
        assert_eq!(
            (spread.per_packing.len(), spread.interval, spread.resamples),
            (2, None, 0)
        );
    }

    /// The means, spreads and the two readings of Fig. 10 against values worked by hand.
    #[test]
    fn the_means_group_the_packings_of_each_modulus_and_give_the_readings() {
        // 1e7: 4, 6, 8 N (mean 6, sd 2); 1e8: 0.5, 0.7, 0.9 N (mean 0.7, sd 0.2), one flagged;
        // 1e9 and 1e10 one seed each: 0.3 and 0.1 N.
        let pts = [
            point(1e8, 2, 0.7, true),
            point(1e7, 1, 4.0, false),
            point(1e7, 2, 6.0, false),
            point(1e8, 1, 0.5, true),
            point(1e7, 3, 8.0, false),
            point(1e8, 3, 0.9, false),
            point(1e9, 1, 0.3, true),
            point(1e10, 1, 0.1, true),
        ];
        let means = modulus_means(&pts);
        println!("{means:#?}");
        let e: Vec<f64> = means.iter().map(|m| m.youngs_modulus).collect();
        assert_eq!(e, [1e7, 1e8, 1e9, 1e10]);
        let m7 = means[0];
        assert_eq!((m7.seeds, m7.valid_seeds, m7.valid()), (3, 0, false));
        assert!((m7.mean - 6.0).abs() < 1e-12 && (m7.sd - 2.0).abs() < 1e-12);
        assert!((m7.lifting_mean - 3.0).abs() < 1e-12);
        let m8 = means[1];
        assert_eq!((m8.seeds, m8.valid_seeds, m8.valid()), (3, 2, false));
        assert!((m8.mean - 0.7).abs() < 1e-12 && (m8.sd - 0.2).abs() < 1e-12);
        assert!(means[2].sd.is_nan() && means[2].valid());
        let reading = sweep_reading(&means).unwrap();
        println!("{reading:?}");
        // ln(0.7 / 6) / ln(10) = -0.93305...
        let slope = reading.slope.unwrap().unwrap();
        assert!((slope - (0.7f64 / 6.0).log10()).abs() < 1e-12, "{slope}");
        assert!((reading.plateau.unwrap() - 0.2).abs() < 1e-12);
        // A zero mean at either end leaves the slope undefined and says where.
        let zero = modulus_means(&[point(1e7, 1, 0.0, true), point(1e8, 1, 0.5, true)]);
        let r = sweep_reading(&zero).unwrap();
        assert_eq!(r.slope, Some(Err([(1e7, 0.0), (1e8, 0.5)])));
        assert_eq!(r.plateau, None);
        // A table without 1e8 Pa (a sweep run in parts) has no slope, not one read off the
        // nearest moduli (1e7 and 1e7, or 1e7 and 1e9); the plateau is read all the same.
        let parts = modulus_means(&[
            point(1e6, 1, 2.0, true),
            point(1e7, 1, 1.0, true),
            point(1e9, 1, 0.5, true),
        ]);
        let r = sweep_reading(&parts).unwrap();
        println!("{r:?}");
        assert_eq!(r.slope, None);
        assert_eq!(r.plateau, Some(0.5));
        assert_eq!(sweep_reading(&[]), None);
        let text = means_csv(&means, Some((1e7, 0.1)));
        println!("{text}");
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], MEANS_HEADER);
        assert_eq!(lines[1], "1e7,3,6.000000,2.000000,0,0,3.000000,1.100000");
        assert_eq!(lines[3], "1e9,1,0.300000,NaN,1,1,0.150000,0.110000");
    }

    /// A data line of this version's columns at `e` and `seed` (values made up, fit column
    /// `fit`).
    fn cycle_line(e: &str, seed: u64, holding: f64, valid: u8, fit: &str) -> String {
        format!(
            "{e},{holding:.6},{valid},13.947001,{fit},2.500000,70.000000,1,0,0,0,0.05000,66.00,\
             70.00,3.300000,500000,1.7e-6,800.00,{seed}"
        )
    }

    #[test]
    fn resume_keeps_the_finished_cycles_verbatim_and_refuses_other_tables_or_inputs() {
        let dir = std::env::temp_dir().join(format!("jamgrip-sweep-resume-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("data.csv");
        let moduli: Vec<f64> = (0..9).map(|k| sweep_modulus(k, 9)).collect();
        let e10 = format!("{:e}", moduli[0]);
        let e9 = format!("{:e}", moduli[2]);
        assert_eq!((e10.as_str(), e9.as_str()), ("1e10", "1e9"));
        // Seed 4 is a packing beyond a resume's --seeds 2: kept (the table is not cut down to
        // the seeds one run adds to it).
        let lines = [
            cycle_line(&e10, 2, 2.0, 1, "9.000000"),
            cycle_line(&e9, 1, 1.0, 1, "NaN"),
            cycle_line(&e10, 4, 3.0, 1, "1.0"),
        ];
        std::fs::write(&csv, format!("{SWEEP_HEADER}\n{}\n", lines.join("\n"))).unwrap();
        let kept = finished_cycles(&csv, &moduli).unwrap();
        println!("{kept:#?}");
        let cycles: Vec<(f64, Option<u64>)> = kept
            .iter()
            .map(|r| (r.point.youngs_modulus, r.point.seed))
            .collect();
        assert_eq!(
            cycles,
            vec![(1e10, Some(2)), (1e9, Some(1)), (1e10, Some(4))]
        );
        // Only the missing cycles of the run's seeds run; seed 4's row is neither run nor dropped.
        let todo = cycles_to_run(&moduli[..3], &[1, 2], &kept, YoungsRange::ALL);
        println!("to run: {todo:?}");
        assert_eq!(todo.len(), 4);
        assert!(todo
            .iter()
            .all(|&(e, s)| (s == 1 || s == 2) && !(e == 1e10 && s == 2)));
        assert!(!todo.contains(&(1e9, 1)));
        // Written back, the kept fields are the lines read, the fit column recomputed: over
        // (1e9, 1 N), (1e10, 2 N) and (1e10, 3 N), F = -1.666...e9 / E + 2.666... N.
        let points: Vec<SweepPoint> = kept.iter().map(|r| r.point).collect();
        let (a, b) = sweep_fit(&points).unwrap();
        println!("fit a {a:e} b {b}");
        assert!((a / (-5e9 / 3.0) - 1.0).abs() < 1e-9 && (b - 8.0 / 3.0).abs() < 1e-9);
        let text = sweep_csv(&kept, Some((a, b)));
        println!("{text}");
        let out: Vec<&str> = text.lines().collect();
        assert_eq!(out[0], SWEEP_HEADER);
        assert_eq!(out[1], cycle_line(&e9, 1, 1.0, 1, "1.000000"));
        assert_eq!(out[2], cycle_line(&e10, 2, 2.0, 1, "2.500000"));
        assert_eq!(out[3], cycle_line(&e10, 4, 3.0, 1, "2.500000"));
        // A modulus that is not one of the sweep's: refused, naming the line and the moduli.
        std::fs::write(
            &csv,
            format!(
                "{SWEEP_HEADER}\n{}\n{}\n",
                lines[0],
                cycle_line("5e9", 1, 3.0, 1, "1")
            ),
        )
        .unwrap();
        let e = finished_cycles(&csv, &moduli).unwrap_err();
        println!("{e}");
        assert!(
            e.contains("line 3")
                && e.contains("5e9 Pa")
                && e.contains("9 moduli")
                && e.contains("3.162e9"),
            "{e}"
        );
        // Two rows of one cycle, or another version's columns: refused.
        std::fs::write(
            &csv,
            format!(
                "{SWEEP_HEADER}\n{}\n{}\n",
                lines[0],
                cycle_line(&e10, 2, 5.0, 1, "1")
            ),
        )
        .unwrap();
        let e = finished_cycles(&csv, &moduli).unwrap_err();
        println!("{e}");
        assert!(e.contains("two rows") && e.contains("seed 2"), "{e}");
        std::fs::write(&csv, "youngs_modulus_pa,holding_force_n,valid\n1e10,1,1\n").unwrap();
        let e = finished_cycles(&csv, &moduli).unwrap_err();
        assert!(e.contains("other columns"), "{e}");

        // A complete table resumes without running a cycle (and without packing): the file is
        // rewritten with its fit and means; a scene whose values were edited since is refused and
        // changes nothing.
        let scene = dir.join("sweep.yaml");
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        std::fs::copy(root.join("params/gripper_sweep_cup_friction.yaml"), &scene).unwrap();
        let all: Vec<String> = moduli
            .iter()
            .enumerate()
            .map(|(k, e)| cycle_line(&format!("{e:e}"), 1, 1.0 + k as f64, 1, "0"))
            .collect();
        std::fs::write(&csv, format!("{SWEEP_HEADER}\n{}\n", all.join("\n"))).unwrap();
        let runner = Runner::new(1, 1, None).unwrap();
        holding_force_sweep(&scene, Fidelity::Full, whole_sweep(1, true), &runner, &dir).unwrap();
        let table = std::fs::read_to_string(&csv).unwrap();
        let rows = read_sweep_points(&csv).unwrap();
        assert_eq!(rows.len(), 9);
        assert!(table.lines().skip(1).all(|l| l.ends_with(",1")), "{table}");
        let means = std::fs::read_to_string(dir.join("means.csv")).unwrap();
        assert_eq!(means.lines().count(), 10, "{means}");
        let inputs = std::fs::read_to_string(dir.join("inputs.txt")).unwrap();
        println!("{inputs}");
        assert!(inputs.contains("points: 9") && inputs.contains("scene_yaml_fnv1a64: "));
        // A comment is not another input: the table resumes as it is.
        let text = std::fs::read_to_string(&scene).unwrap();
        std::fs::write(&scene, format!("{text}\n# edited\n")).unwrap();
        holding_force_sweep(&scene, Fidelity::Full, whole_sweep(1, true), &runner, &dir).unwrap();
        assert_eq!(std::fs::read_to_string(&csv).unwrap(), table);
        // A value is.
        let edited = text.replacen("bulk_poisson_ratio: 0.3 ", "bulk_poisson_ratio: 0.31 ", 1);
        assert_ne!(edited, text);
        std::fs::write(&scene, edited).unwrap();
        let e = holding_force_sweep(&scene, Fidelity::Full, whole_sweep(1, true), &runner, &dir)
            .unwrap_err()
            .to_string();
        println!("{e}");
        assert!(e.contains("other inputs"), "{e}");
        assert_eq!(std::fs::read_to_string(&csv).unwrap(), table);
        assert!(
            holding_force_sweep(&scene, Fidelity::Full, whole_sweep(0, true), &runner, &dir)
                .unwrap_err()
                .to_string()
                .contains("--seeds must be at least 1")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A row's point is what a resume reads back from its line, so the fit and the means of a
    /// resumed sweep are those of the unbroken one to the last bit (before, the unbroken sweep
    /// fitted the unrounded forces and its fit column moved in the 7th digit on a resume).
    #[test]
    fn a_row_carries_its_forces_as_written() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let spec = GripperSpec::load(&root.join("params/gripper_sweep.yaml")).unwrap();
        let mut r = spec.grip(Fidelity::Analytic, 1, &mut |_, _| {}).unwrap();
        let rows: Vec<SweepRow> = [(1e7, 1.234_567_89), (1e8, 0.456_789_49)]
            .iter()
            .map(|&(e, f)| {
                r.holding_force = f;
                r.lifting_force_before_pull = f / 3.0;
                SweepRow::of(e, 1, &r, 1.0).unwrap()
            })
            .collect();
        let points: Vec<SweepPoint> = rows.iter().map(|r| r.point).collect();
        println!("{points:?}");
        assert_eq!(points[0].holding_force, 1.234568);
        assert_eq!(points[1].holding_force, 0.456789);
        let fit = sweep_fit(&points);
        let dir =
            std::env::temp_dir().join(format!("jamgrip-sweep-written-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("data.csv");
        std::fs::write(&csv, sweep_csv(&rows, fit)).unwrap();
        let read = read_sweep_points(&csv).unwrap();
        assert_eq!(read, points, "the points read back are the points written");
        assert_eq!(sweep_fit(&read), fit);
        assert_eq!(
            means_csv(&modulus_means(&read), sweep_fit(&read)),
            means_csv(&modulus_means(&points), fit)
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The whole 9-point sweep on `seeds` packings.
    fn whole_sweep(seeds: u64, resume: bool) -> SweepPlan {
        SweepPlan {
            points: 9,
            seeds,
            resume,
            youngs_range: YoungsRange::ALL,
        }
    }

    #[test]
    fn a_modulus_range_picks_sweep_moduli_and_bad_bounds_are_refused_by_name() {
        let moduli: Vec<f64> = (0..9).map(|k| sweep_modulus(k, 9)).collect();
        let range = |min, max| YoungsRange { min, max };
        // Inclusive bounds, to a relative 1e-9: a bound written as a sweep modulus takes it.
        let soft = cycles_to_run(&moduli, &[1, 2], &[], range(None, Some(1e7)));
        let picked: Vec<String> = soft.iter().map(|(e, s)| format!("{e:.3e}/{s}")).collect();
        println!("E <= 1e7: {picked:?}");
        assert_eq!(soft.len(), 6);
        assert!(soft.iter().all(|(e, _)| *e <= 1e7 * (1.0 + 1e-12)));
        assert_eq!(soft[0], (1e7, 1));
        let middle = cycles_to_run(&moduli, &[1], &[], range(Some(3.2e7), Some(3.2e8)));
        assert_eq!(middle.len(), 2, "{middle:?}"); // 1e8 and 3.16e8, not 3.16e7 < 3.2e7
        assert_eq!(cycles_to_run(&moduli, &[1], &[], YoungsRange::ALL).len(), 9);
        assert!(range(Some(1e6), Some(1e10)).check(&moduli).is_ok());
        for (bad, option) in [
            (range(Some(f64::NAN), None), "--min-youngs"),
            (range(None, Some(-1e9)), "--max-youngs"),
            (range(None, Some(f64::INFINITY)), "--max-youngs"),
            (range(Some(0.0), None), "--min-youngs"),
        ] {
            let e = bad.check(&moduli).unwrap_err();
            println!("{e}");
            assert!(
                e.starts_with(option) && e.contains("finite modulus > 0 Pa"),
                "{e}"
            );
        }
        let e = range(Some(1e9), Some(1e8)).check(&moduli).unwrap_err();
        println!("{e}");
        assert!(
            e.contains("--min-youngs (1e9 Pa) must not exceed --max-youngs (1e8 Pa)"),
            "{e}"
        );
        let e = range(Some(4e6), Some(9e6)).check(&moduli).unwrap_err();
        println!("{e}");
        assert!(
            e.contains("holds none of the sweep's moduli") && e.contains("3.162e6"),
            "{e}"
        );
        // Refused before anything is written.
        let dir = std::env::temp_dir().join(format!("jamgrip-sweep-range-{}", std::process::id()));
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let plan = SweepPlan {
            youngs_range: range(Some(4e6), Some(9e6)),
            ..whole_sweep(1, false)
        };
        let runner = Runner::new(1, 1, None).unwrap();
        let e = holding_force_sweep(
            &root.join("params/gripper_sweep_free.yaml"),
            Fidelity::Coarse,
            plan,
            &runner,
            &dir,
        )
        .unwrap_err();
        assert!(e.to_string().contains("holds none"), "{e}");
        assert!(!dir.exists());
    }

    /// The lines of a sweep table without the wall-time and fit columns (the wall time differs
    /// between two runs of the same cycles, the fit between tables of other cycles), of seed
    /// `seed` only if given.
    fn cycle_fields(table: &str, seed: Option<u64>) -> Vec<String> {
        let col = |name: &str| SWEEP_HEADER.split(',').position(|c| c == name).unwrap();
        let (wall, fit) = (col("wall_time_s"), col("fit_holding_force_n"));
        table
            .lines()
            .skip(1)
            .filter(|l| seed.is_none_or(|s| l.ends_with(&format!(",{s}"))))
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                let kept: Vec<&str> = f
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| *k != wall && *k != fit)
                    .map(|(_, x)| *x)
                    .collect();
                kept.join(",")
            })
            .collect()
    }

    /// Real cycles at the coarse level (the shipped sweep scene, about a second each): a sweep
    /// over two packings runs each packing's cycles as a one-packing sweep of a scene with that
    /// seed does (so sweeps of single seeds can be joined into one table), and a resumed sweep
    /// runs only the missing cycles and ends with the table of an unbroken one.
    #[test]
    fn a_two_packing_sweep_equals_its_single_packing_sweeps_and_resumes_to_the_same_table() {
        let dir = std::env::temp_dir().join(format!("jamgrip-sweep-seeds-{}", std::process::id()));
        let (both, second, resumed) = (dir.join("both"), dir.join("second"), dir.join("resumed"));
        std::fs::create_dir_all(&dir).unwrap();
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let scene = root.join("params/gripper_sweep_free.yaml");
        let text = std::fs::read_to_string(&scene).unwrap();
        assert_eq!(text.matches("      seed: 1\n").count(), 1);
        let seed2 = dir.join("seed2.yaml");
        std::fs::write(&seed2, text.replace("      seed: 1\n", "      seed: 2\n")).unwrap();
        let runner = Runner::new(1, 2, None).unwrap();
        let t0 = Instant::now();
        holding_force_sweep(
            &scene,
            Fidelity::Coarse,
            whole_sweep(2, false),
            &runner,
            &both,
        )
        .unwrap();
        holding_force_sweep(
            &seed2,
            Fidelity::Coarse,
            whole_sweep(1, false),
            &runner,
            &second,
        )
        .unwrap();
        let table = std::fs::read_to_string(both.join("data.csv")).unwrap();
        println!("{table}");
        assert_eq!(table.lines().count(), 19);
        let alone = std::fs::read_to_string(second.join("data.csv")).unwrap();
        assert_eq!(cycle_fields(&table, Some(2)), cycle_fields(&alone, None));
        assert_eq!(cycle_fields(&table, Some(1)).len(), 9);
        // Drop three cycles (lines 1, 6 and 8: both seeds) and resume: those three run.
        std::fs::create_dir_all(&resumed).unwrap();
        let kept: Vec<&str> = table
            .lines()
            .enumerate()
            .filter(|(k, _)| ![1, 6, 8].contains(k))
            .map(|(_, l)| l)
            .collect();
        std::fs::write(resumed.join("data.csv"), kept.join("\n") + "\n").unwrap();
        std::fs::copy(both.join("inputs.txt"), resumed.join("inputs.txt")).unwrap();
        holding_force_sweep(
            &scene,
            Fidelity::Coarse,
            whole_sweep(2, true),
            &runner,
            &resumed,
        )
        .unwrap();
        let again = std::fs::read_to_string(resumed.join("data.csv")).unwrap();
        assert_eq!(cycle_fields(&again, None), cycle_fields(&table, None));
        // The kept cycles' lines are verbatim, wall time included (the fit is the same: the
        // same cycles).
        for line in &kept[1..] {
            assert!(again.lines().any(|l| l == *line), "{line} not kept");
        }
        assert_eq!(
            std::fs::read_to_string(resumed.join("means.csv")).unwrap(),
            std::fs::read_to_string(both.join("means.csv")).unwrap()
        );
        // In parts: the soft end (E <= 1e7 Pa) first, then with --resume the stiff end
        // (E >= 1e9 Pa). Each part runs only its moduli, the second keeps the first's cycles,
        // and together they are the unbroken sweep's cycles at those moduli.
        let parts = dir.join("parts");
        let soft = SweepPlan {
            youngs_range: YoungsRange {
                min: None,
                max: Some(1e7),
            },
            ..whole_sweep(2, false)
        };
        holding_force_sweep(&scene, Fidelity::Coarse, soft, &runner, &parts).unwrap();
        let first = std::fs::read_to_string(parts.join("data.csv")).unwrap();
        assert_eq!(first.lines().count(), 7, "{first}");
        let stiff = SweepPlan {
            youngs_range: YoungsRange {
                min: Some(1e9),
                max: None,
            },
            ..whole_sweep(2, true)
        };
        holding_force_sweep(&scene, Fidelity::Coarse, stiff, &runner, &parts).unwrap();
        let second = std::fs::read_to_string(parts.join("data.csv")).unwrap();
        println!("{second}");
        let mut got = cycle_fields(&second, None);
        let mut want: Vec<String> = cycle_fields(&table, None)
            .into_iter()
            .filter(|l| {
                let e: f64 = l.split(',').next().unwrap().parse().unwrap();
                e <= 1e7 * (1.0 + 1e-9) || e >= 1e9 * (1.0 - 1e-9)
            })
            .collect();
        got.sort();
        want.sort();
        assert_eq!(got.len(), 12);
        assert_eq!(got, want);
        let first_cycles = cycle_fields(&first, None);
        assert!(first_cycles.iter().all(|l| got.contains(l)));
        println!(
            "wall time of the five sweeps: {:.1} s",
            t0.elapsed().as_secs_f64()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
