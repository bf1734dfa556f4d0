//! `jamgrip`: the study and benchmark command line of the physics core.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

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

#[derive(Subcommand)]
enum Command {
    /// Run a box scene and print throughput and end-state figures, one `key: value` per line.
    Bench {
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
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bench {
            scene,
            threads,
            steps,
            warmup_steps,
        } => bench(&scene, threads, steps, warmup_steps),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("jamgrip: error: {e}");
            ExitCode::FAILURE
        }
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

fn bench(
    path: &std::path::Path,
    threads: usize,
    steps: Option<u64>,
    warmup: Option<u64>,
) -> Result<(), Box<dyn std::error::Error>> {
    let scene = BoxScene::load(path)?;
    let steps = steps.unwrap_or(scene.steps);
    let warmup = warmup.unwrap_or(scene.warmup_steps);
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
    println!("bytes_per_particle: {:.1}", held as f64 / n as f64);
    if let Some(ev) = d.invalid_overlap {
        println!(
            "invalid_overlap: step {} particle {} ratio {:.4}",
            ev.step, ev.particle, ev.ratio
        );
    }
    Ok(())
}
