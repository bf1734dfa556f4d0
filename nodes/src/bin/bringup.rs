//! `bringup`: starts the five nodes (and the recorder) as child processes, as `ros2 launch`
//! would, and optionally runs one measurement cycle.
//!
//! ```text
//! bringup [--params FILE] [--namespace NS] [--fidelity default|analytic|coarse|medium|full] [--scene S]
//!         [--record DIR] [--grip] [--max-real-time-factor X]
//! ```
//!
//! With `--grip` it calls `grip_cycle/run`, prints `holding_force_n: <N>` and `valid: true|false` (and, recording,
//! `bag: <DIR>` and `plot: <DIR>/grip.png` from `bag_plot`), then stops everything. SIGINT or SIGTERM stops the children (SIGINT first, as launch does,
//! so the recorder closes its bag); a child that dies is reported with its name and exit status
//! and the others are stopped.

use std::path::PathBuf;
use std::process::Stdio;
use std::time::Duration;

use clap::Parser;
use msgs::std_srvs::Trigger;
use nodes::ros::{call_trigger, NodeBuilder};
use nodes::NodeError;
use tokio::process::{Child, Command};

#[derive(Parser, Debug)]
#[command(about = "Start the jamming gripper node suite (and optionally run one grip)")]
struct Cli {
    /// ROS 2 parameter file for every node.
    #[arg(long, default_value = "params/default.yaml")]
    params: PathBuf,
    /// Namespace of the gripper.
    #[arg(long, default_value = "/gripper")]
    namespace: String,
    /// gripper_sim fidelity (default: the parameter file's; `default` is the scene's own level).
    #[arg(long, value_parser = ["default", "analytic", "coarse", "medium", "full"])]
    fidelity: Option<String>,
    /// gripper_sim scene (a name in params/ or a YAML path).
    #[arg(long)]
    scene: Option<String>,
    /// Record a bag into this directory (it must not hold a bag).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Run one measurement cycle, print the holding force, and shut down.
    #[arg(long)]
    grip: bool,
    /// gripper_sim's max_real_time_factor (0: unthrottled).
    #[arg(long)]
    max_real_time_factor: Option<f64>,
}

/// Pause after starting each child before the next (see the start loop).
const START_GAP: Duration = Duration::from_millis(300);

const NODES: [&str; 5] = [
    "gripper_sim",
    "vacuum_controller",
    "stage_controller",
    "force_estimator",
    "grip_cycle",
];

#[tokio::main]
async fn main() {
    let code = match run().await {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    };
    std::process::exit(code);
}

async fn run() -> Result<i32, NodeError> {
    let cli = Cli::parse();
    if !cli.params.is_file() {
        return Err(NodeError::Args(format!(
            "--params {}: no such file",
            cli.params.display()
        )));
    }
    let ns = nodes::args::normalize_namespace(&cli.namespace)?;
    if let Some(dir) = &cli.record {
        nodes::bag::check_new_bag_dir(dir)
            .map_err(|e| NodeError::Args(format!("--record: {e}")))?;
    }
    let bin_dir = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("."));
    let mut children: Vec<(String, Child)> = Vec::new();
    let mut names: Vec<&str> = Vec::new();
    if cli.record.is_some() {
        names.push("bag_recorder"); // first, so it sees the first samples
    }
    names.extend(NODES);
    ensure_built(&bin_dir, &names)?;
    for name in names {
        let mut args: Vec<String> = vec![
            "--ros-args".into(),
            "-r".into(),
            format!("__ns:={ns}"),
            "--params-file".into(),
            cli.params.display().to_string(),
        ];
        if name == "gripper_sim" {
            if let Some(f) = &cli.fidelity {
                args.extend(["-p".into(), format!("fidelity:={f}")]);
            }
            if let Some(sc) = &cli.scene {
                args.extend(["-p".into(), format!("scene:={sc}")]);
            }
            if let Some(x) = cli.max_real_time_factor {
                args.extend(["-p".into(), format!("max_real_time_factor:={x}")]);
            }
        }
        if name == "bag_recorder" {
            let dir = cli.record.as_ref().unwrap();
            args.extend(["-p".into(), format!("output:={}", dir.display())]);
        }
        let child = Command::new(bin_dir.join(name))
            .args(&args)
            .stdin(Stdio::null())
            .kill_on_drop(true)
            .spawn()
            .map_err(|e| NodeError::Args(format!("starting {name}: {e}")))?;
        children.push((name.to_string(), child));
        // One node at a time: a node's endpoints announced while other participants discover
        // each other in a burst were seen missing for good from a Fast DDS peer's graph
        // (README, "Known interop limits"); a pause per node lets each burst settle.
        tokio::time::sleep(START_GAP).await;
    }
    eprintln!(
        "bringup: started {} in {ns}",
        children
            .iter()
            .map(|c| c.0.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );

    let grip = async {
        if !cli.grip {
            return std::future::pending::<Result<(f64, bool), String>>().await;
        }
        let mut b = NodeBuilder::with_args(
            "bringup",
            vec![],
            None,
            nodes::args::RosArgs {
                namespace: Some(ns.clone()),
                ..Default::default()
            },
        )
        .map_err(|e| e.to_string())?;
        let client = b
            .client::<Trigger>("grip_cycle/run")
            .map_err(|e| e.to_string())?;
        let _node = b.start().map_err(|e| e.to_string())?;
        // Past discovery and the asymmetric first-sample gap (DESIGN.md section 4).
        tokio::time::sleep(Duration::from_secs(4)).await;
        for attempt in 1..=5 {
            match call_trigger(&client, Duration::from_secs(600)).await {
                Ok(r) if r.success => {
                    let f = r
                        .message
                        .split("holding_force_n: ")
                        .nth(1)
                        .and_then(|s| s.split(';').next())
                        .and_then(|s| s.trim().parse::<f64>().ok())
                        .ok_or_else(|| format!("no holding force in the reply: {}", r.message))?;
                    let valid = !r.message.contains("valid: false");
                    eprintln!("bringup: {}", r.message);
                    return Ok((f, valid));
                }
                Ok(r) => return Err(format!("grip_cycle/run failed: {}", r.message)),
                Err(e) => eprintln!("bringup: grip_cycle/run attempt {attempt}: {e}"),
            }
        }
        Err("grip_cycle/run did not answer".to_string())
    };

    use tokio::signal::unix::{signal, SignalKind};
    let mut term = signal(SignalKind::terminate()).map_err(|e| NodeError::Ros(e.to_string()))?;
    let mut int = signal(SignalKind::interrupt()).map_err(|e| NodeError::Ros(e.to_string()))?;
    let watch = async {
        loop {
            for (name, child) in children.iter_mut() {
                if let Ok(Some(status)) = child.try_wait() {
                    return (name.clone(), status);
                }
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    };
    let mut code = 0;
    tokio::select! {
        r = grip => match r {
            Ok((f, valid)) => {
                println!("holding_force_n: {f}");
                println!("valid: {valid}");
                if let Some(dir) = &cli.record {
                    println!("bag: {}", dir.display());
                }
            }
            Err(e) => {
                eprintln!("bringup: {e}");
                code = 1;
            }
        },
        (name, status) = watch => {
            eprintln!("bringup: {name} exited ({status}); stopping the others");
            code = 1;
        }
        _ = term.recv() => eprintln!("bringup: SIGTERM, stopping"),
        _ = int.recv() => eprintln!("bringup: SIGINT, stopping"),
    }
    stop(&mut children).await;
    if let (true, Some(dir)) = (cli.grip && code == 0, &cli.record) {
        if !dir.join("metadata.yaml").exists() {
            eprintln!("bringup: the bag {} was not closed", dir.display());
            code = 1;
        } else {
            // The plot of the recorded grip (bag_plot prints `plot: <path>`).
            match std::process::Command::new(bin_dir.join("bag_plot"))
                .arg(dir)
                .output()
            {
                Ok(o) if o.status.success() => print!("{}", String::from_utf8_lossy(&o.stdout)),
                Ok(o) => eprintln!("bringup: bag_plot: {}", String::from_utf8_lossy(&o.stderr)),
                Err(e) => eprintln!("bringup: bag_plot: {e}"),
            }
        }
    }
    Ok(code)
}

/// `cargo run --bin bringup` builds bringup alone: on a fresh clone the nodes it starts are not
/// there yet. Builds them (the `nodes` package, the profile bringup was built in) with the cargo
/// that built bringup.
fn ensure_built(bin_dir: &std::path::Path, names: &[&str]) -> Result<(), NodeError> {
    let missing: Vec<&str> = names
        .iter()
        .chain(["bag_plot"].iter())
        .filter(|n| !bin_dir.join(n).exists())
        .copied()
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    eprintln!(
        "bringup: building the node binaries ({} not in {})",
        missing.join(", "),
        bin_dir.display()
    );
    // target/<dir>/bringup: the profile is the directory's name, except dev's `debug`.
    let profile = match bin_dir.file_name().and_then(|n| n.to_str()) {
        Some("debug") | None => "dev",
        Some(dir) => dir,
    };
    let mut cmd = std::process::Command::new(env!("CARGO"));
    cmd.args([
        "build",
        "-p",
        "nodes",
        "--bins",
        "--profile",
        profile,
        "--manifest-path",
    ])
    .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/../Cargo.toml"));
    let status = cmd
        .status()
        .map_err(|e| NodeError::Args(format!("building the nodes: {e}")))?;
    if !status.success() {
        return Err(NodeError::Args(format!(
            "building the nodes failed ({status})"
        )));
    }
    Ok(())
}

/// SIGINT to every child still running (the recorder last, so it records the shutdown), then
/// SIGKILL after 5 s.
async fn stop(children: &mut [(String, Child)]) {
    let order: Vec<usize> = (0..children.len()).rev().collect();
    for &i in &order {
        let (_, c) = &children[i];
        if let Some(pid) = c.id() {
            // SAFETY: kill(2) on our own child's pid.
            unsafe {
                libc_kill(pid as i32, 2);
            }
        }
    }
    for (name, c) in children.iter_mut() {
        match tokio::time::timeout(Duration::from_secs(5), c.wait()).await {
            Ok(Ok(status)) if !status.success() && status.code() != Some(0) => {
                if status.code().is_some() {
                    eprintln!("bringup: {name} exited ({status})");
                }
            }
            Ok(_) => {}
            Err(_) => {
                eprintln!("bringup: {name} did not stop within 5 s; killing it");
                let _ = c.kill().await;
            }
        }
    }
}

extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}
