//! `jamgrip`: the study and benchmark command line of the physics core.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use clap::{Args, Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use sim_core::dem::VectorInstructions;
use sim_core::scene::BoxScene;

/// Counts live heap bytes so `bench` can report the memory a world really holds.
struct CountingAllocator;

static LIVE_BYTES: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts sizes.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LIVE_BYTES.fetch_add(layout.size(), Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE_BYTES.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LIVE_BYTES.fetch_add(new_size, Ordering::Relaxed);
        LIVE_BYTES.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

#[derive(Parser)]
#[command(
    name = "jamgrip",
    about = "Granular jamming gripper studies and benchmarks",
    version
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The box-scene run of `bench` and `bench-isa`.
#[derive(Args)]
struct BoxRun {
    /// Scene parameter file (a `box_scene` block).
    #[arg(long, default_value = "params/bench_box.yaml")]
    scene: PathBuf,
    /// Worker threads for the force computation.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Timed steps (default: the scene's `steps`); the scene's warm-up steps run first.
    #[arg(long)]
    steps: Option<u64>,
    /// Warm-up steps before timing (default: the scene's `warmup_steps`).
    #[arg(long)]
    warmup_steps: Option<u64>,
}

impl BoxRun {
    /// The scene with its timed and warm-up step counts.
    fn load(&self) -> Result<(BoxScene, u64, u64), sim_core::ConfigError> {
        let scene = BoxScene::load(&self.scene)?;
        let steps = self.steps.unwrap_or(scene.steps);
        let warmup = self.warmup_steps.unwrap_or(scene.warmup_steps);
        Ok((scene, steps, warmup))
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run a box scene and print throughput and end-state figures, one `key: value` per line.
    Bench {
        #[command(flatten)]
        run: BoxRun,
        /// Instruction sets of the hot loops: `auto` (the best this CPU has: AVX-512, AVX2 or
        /// the baseline) or `baseline` (SSE2). The end state is the same
        /// bit for bit; the speed is not.
        #[arg(long, value_enum, default_value_t = VectorChoice::Auto)]
        vector_instructions: VectorChoice,
    },
    /// Run a box scene twice in one process, interleaved in blocks of steps: once with the best
    /// instruction set of this CPU and once with the x86-64 baseline. Prints both throughputs,
    /// their ratio and whether the end states are bit-identical, one `key: value` per line.
    /// (Both runs see the same host state, so the ratio holds on a host whose speed drifts.)
    BenchIsa {
        #[command(flatten)]
        run: BoxRun,
        /// Steps per block: the runs take turns after each block.
        #[arg(long, default_value_t = 500)]
        block: u64,
    },
    /// The cache-line round trip between two CPUs of this machine (a spin hand-over through one
    /// atomic word), one `key: value` per line. On a VM it shows where the host placed the
    /// vCPUs, which decides how well two threads scale.
    CoreLatency {
        /// The two CPUs, pinned.
        #[arg(long, num_args = 2, value_names = ["A", "B"], default_values_t = [0, 1])]
        cpus: Vec<usize>,
        /// Round trips per batch.
        #[arg(long, default_value_t = 200_000)]
        round_trips: u64,
        /// Batches (the median is printed).
        #[arg(long, default_value_t = 5)]
        batches: usize,
    },
    /// The continuum model: counterpressure and holding force of the evacuated hollow sphere
    /// (paper Eqs. 1, 3 and 8), one `key: value` per line.
    Continuum {
        /// Inner radius r_in (the object's radius), m.
        #[arg(long)]
        r_in: f64,
        /// Outer radius r_out > r_in, m.
        #[arg(long)]
        r_out: f64,
        /// Poisson's ratio of the jammed bulk, in (-1, 0.5].
        #[arg(long)]
        nu: f64,
        /// Vacuum: pressure difference across the membrane, Pa.
        #[arg(long, default_value_t = 90e3)]
        p_vac: f64,
        /// Friction coefficient between membrane and object.
        #[arg(long)]
        mu: f64,
        /// Half-angle of the cap of the object the gripper covers, degrees in (0, 180]: prints
        /// the holding force of Eq. 8 integrated over that cap (90: Eq. 8 itself; past 90 the
        /// cap reaches below the equator).
        #[arg(long, default_value_t = 90.0)]
        wrap_angle: f64,
    },
    /// The hollow-sphere scene (paper Fig. 9): pressure on the rigid inner sphere at rest, for
    /// one granulate modulus or, with --sweep, for log-spaced moduli from 1e6 to 1e10 Pa
    /// (CSV and PNG with a hyperbolic fit in --out).
    HollowSphere {
        /// Scene parameter file (a `hollow_sphere` block).
        #[arg(long, default_value = "params/hollow_sphere.yaml")]
        scene: std::path::PathBuf,
        /// Granulate Young's modulus for a single run, Pa (default: the scene's).
        #[arg(long)]
        youngs: Option<f64>,
        /// Sweep E from 1e6 to 1e10 Pa.
        #[arg(long)]
        sweep: bool,
        /// Points of the sweep (log spaced, at least 9).
        #[arg(long, default_value_t = 9)]
        points: usize,
        /// Worker threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Output directory of the sweep.
        #[arg(long, default_value = "results/hollow-sphere")]
        out: std::path::PathBuf,
        /// Override the scene's initial gap between inner membrane and rigid sphere, m.
        #[arg(long)]
        inner_gap: Option<f64>,
        /// Fidelity: analytic, coarse, medium or full (default: the scene's default_fidelity).
        #[arg(long)]
        fidelity: Option<sim_core::grip::Fidelity>,
    },
    /// The hollow-sphere sweep over E (paper Fig. 9) for several initial gaps between the inner
    /// membrane and the rigid sphere: data.csv, summary.csv (slopes, vanishing ratio per gap) and
    /// a log-log plot.png in --out.
    HollowSphereGaps {
        /// Scene parameter file (a `hollow_sphere` block).
        #[arg(long, default_value = "params/hollow_sphere.yaml")]
        scene: std::path::PathBuf,
        /// Initial gaps, m, comma separated.
        #[arg(long, value_delimiter = ',', default_values_t = [0.0, 2e-4, 4e-4, 6e-4, 8e-4])]
        gaps: Vec<f64>,
        /// Points of each sweep (log spaced from 1e6 to 1e10 Pa, at least 9).
        #[arg(long, default_value_t = 9)]
        points: usize,
        /// Worker threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Output directory.
        #[arg(long, default_value = "results/hollow-sphere-gaps")]
        out: std::path::PathBuf,
        /// Fidelity: coarse, medium or full (default: the scene's default_fidelity).
        #[arg(long)]
        fidelity: Option<sim_core::grip::Fidelity>,
    },
    /// The sign map of the counterpressure (paper Fig. 6): p_c / p_vac over r_out / r_in and
    /// nu, with the sign lines r_out / r_in = 2^(1/3) (printed Eq. 3) and nu = 1/2 (CSV and PNG).
    CounterpressureMap {
        /// Output directory.
        #[arg(long, default_value = "results/counterpressure-map")]
        out: std::path::PathBuf,
        /// Grid points per axis.
        #[arg(long, default_value_t = 121)]
        resolution: usize,
    },
    /// Where the DEM fails: a small drop scene over time step / critical step (0.05 to 2) and
    /// particle E (1e5 to 1e10 Pa), each run classified by the truth (energy gain, non-finite
    /// state, overlap beyond the valid range) and by the simulator's own detector.
    StabilityMap {
        /// Output directory.
        #[arg(long, default_value = "results/stability-map")]
        out: std::path::PathBuf,
        /// Runs in parallel (each run is single-threaded).
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// One grip cycle of a gripping scene (paper section 3.2): holding force, phase times and
    /// diagnostics, one `key: value` per line.
    Grip {
        /// Scene parameter file (a `gripper` block).
        #[arg(long, default_value = "params/gripper_eps.yaml")]
        scene: PathBuf,
        /// Fidelity: analytic, coarse, medium or full (default: the scene's default_fidelity).
        #[arg(long)]
        fidelity: Option<sim_core::grip::Fidelity>,
        /// Granulate Young's modulus, Pa (default: the scene's).
        #[arg(long)]
        youngs: Option<f64>,
        /// Worker threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Write the load-cell signal to this CSV file.
        #[arg(long)]
        signal: Option<PathBuf>,
        /// Packing file: read the fill from it if it exists (it must have been packed for the
        /// same seed, particle radius, bag radius, membrane level and fill fraction), else pack
        /// and write it there, so runs that differ in anything else share one packing.
        #[arg(long)]
        packing: Option<PathBuf>,
        /// Settled-gripper file: start the process from the fill settled in its bag kept there
        /// (it must have been settled for the same scene up to the settling, and the same
        /// --threads; the process, membrane_slack and process_mass_scale may differ), else
        /// settle and write it there. The run is then the same to the last digit, without the
        /// settling's minutes. The packing (--packing) is needed only to settle anew. An
        /// existing directory holds the file under its own name (settled_seed<S>_<key
        /// hash>_threads<T>.cbor), as gripper_sim's packing_dir does, so the two share it.
        #[arg(long)]
        settled: Option<PathBuf>,
        /// Write the contact profile on the object to this CSV: for every control period from
        /// the evacuation on and each 10-degree band of polar angle from its top, the normal
        /// force, pressure, z force and its friction part (the periods before the pull and at
        /// the holding force marked).
        #[arg(long)]
        profile: Option<PathBuf>,
    },
    /// The load-cell force through one grip cycle for soft and rigid particles, phases shaded
    /// (paper Fig. 2): CSV and PNG in --out.
    ForceSignal {
        /// Soft-particle scene.
        #[arg(long, default_value = "params/gripper_eps.yaml")]
        soft: PathBuf,
        /// Rigid-particle scene.
        #[arg(long, default_value = "params/gripper_glass.yaml")]
        rigid: PathBuf,
        /// Fidelity: coarse, medium or full (default: the soft scene's default_fidelity;
        /// analytic has no signal dynamics).
        #[arg(long)]
        fidelity: Option<sim_core::grip::Fidelity>,
        /// Worker threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Output directory.
        #[arg(long, default_value = "results/force-signal")]
        out: PathBuf,
        /// Cycles run at once, each on --threads workers (2 jobs of 1 thread use two cores
        /// better than 1 job of 2 threads).
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Keep the packings here: each is read if its file exists, else packed and written
        /// (packing_seed<S>_r<..>_bag<..>_level<L>_fill<F>.csv; the grip command's --packing
        /// reads the same files).
        #[arg(long)]
        packing_dir: Option<PathBuf>,
        /// Only redraw --out/plot.png from --out/data.csv (no runs; the scenes give the titles'
        /// E and must match --out/inputs.txt where it exists).
        #[arg(long)]
        plot_only: bool,
    },
    /// Holding forces of independent packings (seeds 1..=N) for soft and rigid particles, their
    /// means and the ratio of the means (paper Fig. 3): CSV and PNG in --out.
    Repeatability {
        #[arg(long, default_value = "params/gripper_eps.yaml")]
        soft: PathBuf,
        #[arg(long, default_value = "params/gripper_glass.yaml")]
        rigid: PathBuf,
        /// Fidelity: analytic, coarse, medium or full (default: the soft scene's
        /// default_fidelity).
        #[arg(long)]
        fidelity: Option<sim_core::grip::Fidelity>,
        /// Packings per material.
        #[arg(long, default_value_t = 6)]
        seeds: u64,
        #[arg(long, default_value_t = 2)]
        threads: usize,
        #[arg(long, default_value = "results/repeatability")]
        out: PathBuf,
        /// Only redraw --out/plot.png from --out/data.csv (no runs).
        #[arg(long)]
        plot_only: bool,
        /// Keep the seeds --out/data.csv already has (both materials) and run only the others;
        /// refused if --out/inputs.txt names other scene files or another fidelity.
        #[arg(long)]
        resume: bool,
        /// Cycles run at once, each on --threads workers (2 jobs of 1 thread use two cores
        /// better than 1 job of 2 threads).
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Keep the packings here: each is read if its file exists, else packed and written
        /// (packing_seed<S>_r<..>_bag<..>_level<L>_fill<F>.csv; the grip command's --packing
        /// reads the same files).
        #[arg(long)]
        packing_dir: Option<PathBuf>,
    },
    /// Holding force against the granulate's Young's modulus, log spaced from 1e6 to 1e10 Pa,
    /// with a hyperbolic fit and the continuum value (paper Fig. 10): CSV and PNG in --out.
    HoldingForceSweep {
        #[arg(long, default_value = "params/gripper_sweep_cup_light.yaml")]
        scene: PathBuf,
        /// Fidelity: coarse, medium or full (default: the scene's default_fidelity).
        #[arg(long)]
        fidelity: Option<sim_core::grip::Fidelity>,
        /// Points of the sweep (at least 9).
        #[arg(long, default_value_t = 9)]
        points: usize,
        /// Packings per modulus: seeds S to S + N - 1, S the scene's seed; with more than one,
        /// the chart and means.csv give each modulus's mean and standard deviation.
        #[arg(long, default_value_t = 1)]
        seeds: u64,
        #[arg(long, default_value_t = 2)]
        threads: usize,
        #[arg(long, default_value = "results/holding-force-sweep")]
        out: PathBuf,
        /// Only redraw --out/plot.png from --out/data.csv (no runs).
        #[arg(long)]
        plot_only: bool,
        /// Keep the (modulus, seed) cycles --out/data.csv already has and run only the others;
        /// refused if --out/inputs.txt names another scene file, fidelity or point count.
        #[arg(long)]
        resume: bool,
        /// Run only the sweep's moduli at or above this (Pa; the sweep's other cycles are not
        /// run, and with --resume the ones data.csv has are kept).
        #[arg(long)]
        min_youngs: Option<f64>,
        /// Run only the sweep's moduli at or below this (Pa): for example `--max-youngs 1e9`
        /// leaves out the two stiffest, longest cycles of each packing.
        #[arg(long)]
        max_youngs: Option<f64>,
        /// Cycles run at once, each on --threads workers (2 jobs of 1 thread use two cores
        /// better than 1 job of 2 threads).
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Keep the packings here: each is read if its file exists, else packed and written
        /// (packing_seed<S>_r<..>_bag<..>_level<L>_fill<F>.csv; the grip command's --packing
        /// reads the same files).
        #[arg(long)]
        packing_dir: Option<PathBuf>,
    },
    /// Speed against accuracy: every fidelity level of a scene at time steps of 0.05 to 0.8 of
    /// the critical step, wall time and the error of the headline number against `full` at the
    /// finest step (CSV rows of the scene merged into --out/data.csv; Pareto chart plot.png).
    SpeedAccuracy {
        /// A scene name in params/ (hollow_sphere, gripper_eps_free, gripper_glass_free, gripper_sweep_free) or a YAML path.
        #[arg(long, required_unless_present = "plot_only")]
        scene: Option<String>,
        /// Time steps as fractions of the critical step (each level's recipe step is added).
        #[arg(long, value_delimiter = ',', default_values_t = speed_accuracy::DT_FRACTIONS)]
        dt_fractions: Vec<f64>,
        /// Relative error bound for choosing the cheapest level.
        #[arg(long, default_value_t = 0.15)]
        error_bound: f64,
        #[arg(long, default_value_t = 2)]
        threads: usize,
        #[arg(long, default_value = "results/speed-accuracy")]
        out: PathBuf,
        /// Only redraw --out/plot.png from --out/data.csv (no runs; --scene is not read).
        #[arg(long)]
        plot_only: bool,
    },
    /// Write a benchmark box of any size for jamgrip and LIGGGHTS: the bench scene's lattice
    /// (4.6 mm, seeded jitter up to 0.2 mm per axis, about 12 layers), footprint scaled with N.
    MakeBox {
        /// Number of spheres.
        #[arg(long)]
        particles: usize,
        /// Seed of the lattice jitter.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output directory (created): box.yaml, box_positions.csv, box_positions.data, liggghts_box.in.
        #[arg(long)]
        out: PathBuf,
    },
}

mod core_latency;
mod gap_study;
mod grip_studies;
mod make_box;
mod speed_accuracy;
mod stability_map;
mod studies;
mod sweep_study;

/// Restores the default action of SIGPIPE, which the Rust runtime ignores: then `jamgrip ... |
/// head` ends when `head` closes the pipe, as Unix tools do, instead of a failed `println!`
/// panicking (and, with the release profile's `panic = "abort"`, aborting with a core dump).
fn default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called first in `main`, before any thread exists; SIG_DFL is a valid action.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    default_sigpipe();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bench {
            run,
            vector_instructions,
        } => bench(&run, vector_instructions.into()),
        Command::BenchIsa { run, block } => bench_isa(&run, block).map(|r| r.print()),
        Command::CoreLatency {
            cpus,
            round_trips,
            batches,
        } => core_latency::measure(cpus[0], cpus[1], round_trips, batches)
            .map(|m| m.print())
            .map_err(Into::into),
        Command::MakeBox {
            particles,
            seed,
            out,
        } => make_box::make_box(particles, seed, &out).map(|_| ()),
        Command::Continuum {
            r_in,
            r_out,
            nu,
            p_vac,
            mu,
            wrap_angle,
        } => continuum(r_in, r_out, nu, p_vac, mu, wrap_angle),
        Command::HollowSphere {
            scene,
            youngs,
            sweep,
            points,
            threads,
            out,
            inner_gap,
            fidelity,
        } => studies::hollow_sphere(
            &scene, youngs, sweep, points, threads, &out, inner_gap, fidelity,
        ),
        Command::HollowSphereGaps {
            scene,
            gaps,
            points,
            threads,
            out,
            fidelity,
        } => gap_study::hollow_sphere_gaps(&scene, &gaps, points, threads, &out, fidelity),
        Command::Grip {
            scene,
            fidelity,
            youngs,
            threads,
            signal,
            packing,
            settled,
            profile,
        } => gripper_level(&scene, fidelity).and_then(|f| {
            grip_studies::grip(
                &scene,
                f,
                youngs,
                threads,
                signal.as_deref(),
                packing.as_deref(),
                settled.as_deref(),
                profile.as_deref(),
            )
        }),
        Command::ForceSignal {
            soft,
            rigid,
            fidelity,
            threads,
            out,
            jobs,
            packing_dir,
            plot_only,
        } => gripper_level(&soft, fidelity).and_then(|f| {
            if plot_only {
                return grip_studies::redraw_force_signal(&soft, &rigid, f, &out);
            }
            let runner = grip_studies::Runner::new(threads, jobs, packing_dir)?;
            grip_studies::force_signal(&soft, &rigid, f, &runner, &out)
        }),
        Command::Repeatability {
            soft,
            rigid,
            fidelity,
            seeds,
            threads,
            out,
            jobs,
            packing_dir,
            plot_only,
            resume,
        } => gripper_level(&soft, fidelity).and_then(|f| {
            if plot_only {
                return grip_studies::redraw_repeatability(&out, seeds, f);
            }
            let runner = grip_studies::Runner::new(threads, jobs, packing_dir)?;
            grip_studies::repeatability(&soft, &rigid, f, seeds, resume, &runner, &out)
        }),
        Command::HoldingForceSweep {
            scene,
            fidelity,
            points,
            seeds,
            threads,
            out,
            jobs,
            packing_dir,
            plot_only,
            resume,
            min_youngs,
            max_youngs,
        } => gripper_level(&scene, fidelity).and_then(|f| {
            if plot_only {
                return sweep_study::redraw_sweep(&out, f);
            }
            let runner = grip_studies::Runner::new(threads, jobs, packing_dir)?;
            let plan = sweep_study::SweepPlan {
                points,
                seeds,
                resume,
                youngs_range: sweep_study::YoungsRange {
                    min: min_youngs,
                    max: max_youngs,
                },
            };
            sweep_study::holding_force_sweep(&scene, f, plan, &runner, &out)
        }),
        Command::CounterpressureMap { out, resolution } => {
            studies::counterpressure_map(&out, resolution)
        }
        Command::StabilityMap { out, threads } => stability_map::stability_map(&out, threads),
        Command::SpeedAccuracy {
            scene,
            dt_fractions,
            error_bound,
            threads,
            out,
            plot_only,
        } => {
            if plot_only {
                speed_accuracy::redraw(&out)
            } else {
                let scene = scene.unwrap_or_default();
                speed_accuracy::speed_accuracy(&scene, &dt_fractions, error_bound, threads, &out)
            }
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("jamgrip: error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `fidelity`, or the gripping scene's `default_fidelity` when none is given.
fn gripper_level(
    scene: &std::path::Path,
    fidelity: Option<sim_core::grip::Fidelity>,
) -> Result<sim_core::grip::Fidelity, Box<dyn std::error::Error>> {
    match fidelity {
        Some(f) => Ok(f),
        None => Ok(sim_core::scene::GripperSpec::load(scene)?.default_fidelity),
    }
}

fn progress(total: u64, label: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{msg:>8} [{bar:40}] {pos}/{len} steps, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(label.to_string());
    bar
}

/// Runs `steps` steps in blocks, advancing the bar after each block.
fn run_with_progress(
    world: &mut sim_core::dem::DemWorld,
    steps: u64,
    bar: &ProgressBar,
) -> Result<(), sim_core::SimError> {
    const BLOCK: u64 = 1000;
    let mut left = steps;
    while left > 0 {
        let k = left.min(BLOCK);
        world.run(k)?;
        bar.inc(k);
        left -= k;
    }
    Ok(())
}

/// `--vector-instructions` of `jamgrip bench`.
#[derive(Clone, Copy, ValueEnum)]
enum VectorChoice {
    Auto,
    Baseline,
}

impl From<VectorChoice> for VectorInstructions {
    fn from(c: VectorChoice) -> Self {
        match c {
            VectorChoice::Auto => VectorInstructions::Auto,
            VectorChoice::Baseline => VectorInstructions::Baseline,
        }
    }
}

/// What `jamgrip bench-isa` measured.
#[derive(Debug)]
struct IsaComparison {
    best: sim_core::dem::Isa,
    best_rate: f64,
    baseline_rate: f64,
    bit_identical: bool,
    threads: usize,
    steps: u64,
}

impl IsaComparison {
    fn print(&self) {
        println!("threads: {}", self.threads);
        println!("steps: {}", self.steps);
        println!("vector_instructions: {}", self.best);
        println!("particle_steps_per_second: {:.0}", self.best_rate);
        println!(
            "baseline_particle_steps_per_second: {:.0}",
            self.baseline_rate
        );
        println!("speedup: {:.4}", self.best_rate / self.baseline_rate);
        println!("end_states_bit_identical: {}", self.bit_identical);
    }
}

fn bench_isa(run: &BoxRun, block: u64) -> Result<IsaComparison, Box<dyn std::error::Error>> {
    if block == 0 {
        return Err("--block: must be at least 1".into());
    }
    let (scene, steps, warmup) = run.load()?;
    let threads = run.threads;
    let build = |choice| {
        let mut s = scene.clone();
        s.settings.vector_instructions = choice;
        s.build(threads)
    };
    let mut runs = [
        build(VectorInstructions::Auto)?,
        build(VectorInstructions::Baseline)?,
    ];
    let n = runs[0].particles().len() as f64;
    let bar = progress(2 * (warmup + steps), "bench-isa");
    let mut seconds = [0.0f64; 2];
    for (total, timed) in [(warmup, false), (steps, true)] {
        let mut done = 0;
        while done < total {
            let k = block.min(total - done);
            for (world, s) in runs.iter_mut().zip(&mut seconds) {
                let t0 = Instant::now();
                world.run(k)?;
                if timed {
                    *s += t0.elapsed().as_secs_f64();
                }
                bar.inc(k);
            }
            done += k;
        }
    }
    bar.finish_and_clear();
    let state = |w: &sim_core::dem::DemWorld| {
        let p = w.particles();
        (0..p.len())
            .flat_map(|i| [p.position[i], p.velocity[i], p.angular_velocity[i]])
            .flat_map(|v| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()])
            .collect::<Vec<u64>>()
    };
    Ok(IsaComparison {
        best: runs[0].isa(),
        best_rate: n * steps as f64 / seconds[0],
        baseline_rate: n * steps as f64 / seconds[1],
        bit_identical: state(&runs[0]) == state(&runs[1]),
        threads,
        steps,
    })
}

fn bench(
    run: &BoxRun,
    vector_instructions: VectorInstructions,
) -> Result<(), Box<dyn std::error::Error>> {
    let (mut scene, steps, warmup) = run.load()?;
    scene.settings.vector_instructions = vector_instructions;
    let threads = run.threads;
    let before = LIVE_BYTES.load(Ordering::Relaxed);
    let mut world = scene.build(threads)?;
    let n = world.particles().len();

    let bar = progress(warmup + steps, "bench");
    run_with_progress(&mut world, warmup, &bar)?;
    let t0 = Instant::now();
    run_with_progress(&mut world, steps, &bar)?;
    let elapsed = t0.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let held = LIVE_BYTES.load(Ordering::Relaxed).saturating_sub(before);

    let d = world.diagnostics();
    println!("particles: {n}");
    println!("threads: {threads}");
    println!("vector_instructions: {}", world.isa());
    println!("time_step_s: {:e}", world.time_step());
    println!("critical_time_step_s: {:e}", world.limits().critical());
    println!("steps: {steps}");
    println!("wall_time_s: {elapsed:.3}");
    println!(
        "particle_steps_per_second: {:.0}",
        (n as f64 * steps as f64) / elapsed
    );
    println!(
        "kinetic_energy_j: {:.10e}",
        world.particles().translational_energy()
    );
    println!(
        "rotational_energy_j: {:.10e}",
        world.particles().rotational_energy()
    );
    println!("mean_height_m: {:.9}", world.particles().mean_height());
    println!("mean_coordination: {:.6}", world.mean_coordination());
    println!("max_overlap_ratio: {:.6}", d.peak_overlap_ratio);
    println!("neighbor_builds: {}", d.neighbor_builds);
    println!("neighbor_searches: {}", d.neighbor_searches);
    println!("bytes_per_particle: {:.1}", held as f64 / n as f64);
    if let Some(ev) = d.invalid_overlap {
        println!(
            "invalid_overlap: step {} particle {} ratio {:.4}",
            ev.step, ev.particle, ev.ratio
        );
    }
    Ok(())
}

/// Prints the continuum model's figures (see `Command::Continuum`).
fn continuum(
    r_in: f64,
    r_out: f64,
    nu: f64,
    p_vac: f64,
    mu: f64,
    wrap_angle: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    use sim_core::continuum::{
        cap_holding_force, counterpressure_as_published, critical_wrap_angle, HollowSphere,
        CRITICAL_FRICTION,
    };
    if !(wrap_angle.is_finite() && wrap_angle > 0.0 && wrap_angle <= 180.0) {
        return Err(format!(
            "wrap_angle = {wrap_angle} is out of range: valid range is (0, 180] degrees"
        )
        .into());
    }
    if !(p_vac.is_finite() && p_vac >= 0.0) {
        return Err(format!("p_vac = {p_vac} is out of range: valid range is [0, inf)").into());
    }
    if !(mu.is_finite() && mu >= 0.0) {
        return Err(format!("mu = {mu} is out of range: valid range is [0, inf)").into());
    }
    // E does not enter p_c or F_z; any positive value validates the geometry.
    let shell = HollowSphere::new(r_in, r_out, 1.0, nu)?;
    println!("counterpressure_pa: {:.6}", shell.counterpressure(p_vac));
    println!("holding_force_n: {:.6}", shell.holding_force(p_vac, mu));
    println!("critical_friction: {CRITICAL_FRICTION:.12}");
    println!(
        "counterpressure_as_published_pa: {:.6}",
        counterpressure_as_published(r_out / r_in, nu, p_vac)
    );
    println!(
        "cap_holding_force_n: {:.6}",
        cap_holding_force(
            r_in,
            shell.counterpressure(p_vac),
            mu,
            wrap_angle.to_radians()
        )
    );
    match critical_wrap_angle(mu) {
        Some(w) => println!("critical_wrap_angle_deg: {:.6}", w.to_degrees()),
        None => println!("critical_wrap_angle_deg: none"),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three gripper studies run without options are the studies the README shows: the
    /// shipped cup scenes (Figs. 2, 3) and the Fig. 10 sweep scene, whose committed directories
    /// are the defaults' `--out`, made from the same scene content at the scene's default
    /// fidelity, so `--resume` (and `--plot-only`) accept them. An edit of a shipped scene's
    /// values without a re-run fails here.
    #[test]
    fn the_gripper_studies_default_to_the_scenes_and_directories_of_the_committed_results() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let fidelity_of = |scene: &std::path::Path| {
            sim_core::scene::GripperSpec::load(&root.join(scene))
                .unwrap()
                .default_fidelity
        };
        /// A study's scene files by role, its output directory and its parameters.
        type DefaultStudy = (
            Vec<(&'static str, PathBuf)>,
            PathBuf,
            Vec<(&'static str, String)>,
        );
        let mut checked = Vec::new();
        for study in ["force-signal", "repeatability", "holding-force-sweep"] {
            let cli = Cli::try_parse_from(["jamgrip", study]).expect("the defaults parse");
            let (scenes, out, params): DefaultStudy = match cli.command {
                Command::ForceSignal {
                    soft, rigid, out, ..
                }
                | Command::Repeatability {
                    soft, rigid, out, ..
                } => (vec![("soft", soft), ("rigid", rigid)], out, vec![]),
                Command::HoldingForceSweep {
                    scene, out, points, ..
                } => (
                    vec![("scene", scene)],
                    out,
                    vec![("points", points.to_string())],
                ),
                _ => unreachable!(),
            };
            let files: Vec<(&str, PathBuf)> =
                scenes.iter().map(|(n, p)| (*n, root.join(p))).collect();
            let file_refs: Vec<(&str, &std::path::Path)> =
                files.iter().map(|(n, p)| (*n, p.as_path())).collect();
            let inputs =
                grip_studies::inputs_of(fidelity_of(&scenes[0].1), &params, &file_refs).unwrap();
            let dir = root.join(&out);
            println!("{study}: {scenes:?} -> {}", out.display());
            // check_resume_inputs only warns when inputs.txt is missing: here it must be there.
            for file in ["data.csv", "inputs.txt"] {
                assert!(dir.join(file).exists(), "{}/{file}", dir.display());
            }
            grip_studies::check_resume_inputs(
                &dir.join("data.csv"),
                &dir.join("inputs.txt"),
                &inputs,
            )
            .unwrap();
            checked.push(scenes);
        }
        let name = |p: &PathBuf| p.display().to_string();
        assert_eq!(name(&checked[1][0].1), "params/gripper_eps.yaml");
        assert_eq!(name(&checked[1][1].1), "params/gripper_glass.yaml");
        assert_eq!(
            checked[0], checked[1],
            "Fig. 2 and Fig. 3 grip the same scenes"
        );
        assert_eq!(
            name(&checked[2][0].1),
            "params/gripper_sweep_cup_light.yaml"
        );
    }

    /// `bench-isa` on the bench box for a few blocks: both runs advance, and the best instruction
    /// set ends in the baseline's state bit for bit.
    #[test]
    fn bench_isa_runs_both_sets_to_the_same_state() {
        let scene =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../params/bench_box.yaml");
        let run = |threads, steps, warmup_steps| BoxRun {
            scene: scene.clone(),
            threads,
            steps: Some(steps),
            warmup_steps: Some(warmup_steps),
        };
        let r = bench_isa(&run(2, 300, 100), 150).expect("bench-isa");
        println!("{r:?}");
        assert_eq!(r.best, sim_core::dem::Isa::detect());
        assert!(r.best_rate > 0.0 && r.baseline_rate > 0.0);
        assert!(r.bit_identical);
        assert!(
            bench_isa(&run(1, 10, 0), 0).is_err(),
            "--block 0 is refused"
        );
    }
}
