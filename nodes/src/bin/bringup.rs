//! `bringup`: starts the five nodes (and the recorder) as child processes, as `ros2 launch`
//! would, and optionally runs one measurement cycle.
//!
//! ```text
//! bringup [--params FILE] [--namespace NS] [--fidelity default|analytic|coarse|medium|full] [--scene S]
//!         [--record DIR] [--grip] [--max-real-time-factor X] [--timeout S] [--resend-after S]
//! ```
//!
//! With `--grip` it waits for gripper_sim to build its scene, calls `grip_cycle/run` (once,
//! unless grip/phase shows the request was lost: [`run_one_cycle`]), prints `holding_force_n:
//! <N>` and `valid: true|false` (and, recording, `bag: <DIR>` and `plot: <DIR>/grip.png` from
//! `bag_plot`), then stops everything; `--timeout` bounds the whole wait. SIGINT or SIGTERM stops the children (SIGINT first, as launch does,
//! so the recorder closes its bag); a child that dies is reported with its name and exit status
//! and the others are stopped.

use std::path::PathBuf;
use std::process::Stdio;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use clap::Parser;
use msgs::sensor_msgs::JointState;
use msgs::std_msgs::String as RosString;
use msgs::std_srvs::{Trigger, TriggerRequest, TriggerResponse};
use nodes::ros::{on_message, NodeBuilder, TriggerClient, Wire};
use nodes::{qos, NodeError};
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
    /// With --grip: the longest wall time, s, from the start to the cycle's reply (building the
    /// scene included: a full-fidelity cup scene packs and settles for minutes first).
    #[arg(long, default_value_t = 3600.0, value_parser = positive_seconds)]
    timeout: f64,
    /// With --grip: a `grip_cycle/run` request after which grip/phase stays `idle` this long
    /// (s of wall time) was lost, and is sent again (at most 5 sends). Once the phase has
    /// moved, the cycle is running and bringup waits for its reply, however long it takes.
    #[arg(long, default_value_t = 30.0, value_parser = positive_seconds)]
    resend_after: f64,
}

/// A positive, finite number of seconds (at most a day).
fn positive_seconds(s: &str) -> Result<f64, String> {
    let x: f64 = s.parse().map_err(|e| format!("{e}"))?;
    if x.is_finite() && x > 0.0 && x <= 86_400.0 {
        Ok(x)
    } else {
        Err(format!("{x} is outside (0, 86400] s"))
    }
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
            nodes::eprint_line!("error: {e}");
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
    nodes::eprint_line!(
        "bringup: started {} in {ns}",
        children
            .iter()
            .map(|c| c.0.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );

    let started_at = Instant::now();
    let timeout = Duration::from_secs_f64(cli.timeout);
    let resend_after = Duration::from_secs_f64(cli.resend_after);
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
        let phase_sub = b
            .subscription::<RosString>("grip/phase", qos::latched())
            .map_err(|e| e.to_string())?;
        let joint_sub = b
            .subscription::<JointState>("stage/joint_states", qos::stream())
            .map_err(|e| e.to_string())?;
        let _node = b.start().map_err(|e| e.to_string())?;
        let phases = Arc::new(Mutex::new(Vec::<String>::new()));
        {
            let phases = phases.clone();
            on_message(phase_sub, move |m: RosString| {
                phases.lock().unwrap().push(m.data)
            });
        }
        let sim_running = Arc::new(AtomicBool::new(false));
        {
            let sim_running = sim_running.clone();
            on_message(joint_sub, move |_: JointState| {
                sim_running.store(true, Ordering::Relaxed)
            });
        }
        // Past discovery and the asymmetric first-sample gap (DESIGN.md section 4).
        tokio::time::sleep(Duration::from_secs(4)).await;
        wait_for_the_simulation(&sim_running, started_at, timeout).await?;
        let r = run_one_cycle(&client, &phases, resend_after, started_at + timeout).await?;
        if !r.success {
            return Err(format!("grip_cycle/run failed: {}", r.message));
        }
        let f = r
            .message
            .split("holding_force_n: ")
            .nth(1)
            .and_then(|s| s.split(';').next())
            .and_then(|s| s.trim().parse::<f64>().ok())
            .ok_or_else(|| format!("no holding force in the reply: {}", r.message))?;
        let valid = !r.message.contains("valid: false");
        nodes::eprint_line!("bringup: {}", r.message);
        Ok((f, valid))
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
                nodes::eprint_line!("bringup: {e}");
                code = 1;
            }
        },
        (name, status) = watch => {
            nodes::eprint_line!("bringup: {name} exited ({status}); stopping the others");
            code = 1;
        }
        _ = term.recv() => nodes::eprint_line!("bringup: SIGTERM, stopping"),
        _ = int.recv() => nodes::eprint_line!("bringup: SIGINT, stopping"),
    }
    stop(&mut children).await;
    if let (true, Some(dir)) = (cli.grip && code == 0, &cli.record) {
        if !dir.join("metadata.yaml").exists() {
            nodes::eprint_line!("bringup: the bag {} was not closed", dir.display());
            code = 1;
        } else {
            // The plot of the recorded grip (bag_plot prints `plot: <path>`).
            match std::process::Command::new(bin_dir.join("bag_plot"))
                .arg(dir)
                .output()
            {
                Ok(o) if o.status.success() => print!("{}", String::from_utf8_lossy(&o.stdout)),
                Ok(o) => {
                    nodes::eprint_line!("bringup: bag_plot: {}", String::from_utf8_lossy(&o.stderr))
                }
                Err(e) => nodes::eprint_line!("bringup: bag_plot: {e}"),
            }
        }
    }
    Ok(code)
}

/// Most `grip_cycle/run` requests sent for one cycle.
const MAX_SENDS: usize = 5;

/// After grip/phase shows `done` or `failed`, grip_cycle vents and stops the stage (each a
/// service call of at most its `service_timeout`, 5 s by default) and replies: a reply that has
/// not come this long after was lost.
const REPLY_GRACE: Duration = Duration::from_secs(120);

/// Waits until `stage/joint_states` flows: gripper_sim has built its scene (the DEM fidelities
/// pack and settle the fill first, minutes at `full`) and its clock runs. grip_cycle waits for
/// the same thing before a cycle; waiting here keeps the request's own wait short.
async fn wait_for_the_simulation(
    running: &AtomicBool,
    started_at: Instant,
    timeout: Duration,
) -> Result<(), String> {
    if running.load(Ordering::Relaxed) {
        return Ok(());
    }
    nodes::eprint_line!("bringup: waiting for gripper_sim to build its scene (stage/joint_states)");
    while !running.load(Ordering::Relaxed) {
        if started_at.elapsed() > timeout {
            return Err(format!(
                "--timeout {:.0} s: gripper_sim built no scene (no stage/joint_states) in that time",
                timeout.as_secs_f64()
            ));
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    nodes::eprint_line!(
        "bringup: the simulation runs ({:.1} s after the start)",
        started_at.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Calls `grip_cycle/run` and waits for its reply.
///
/// No fixed wait on the reply: a cycle at the `full` fidelity takes many minutes of wall time,
/// and a request sent again while the first one runs is refused as busy (and ros2-client drops
/// the reply to a request it is no longer waiting on). Instead `phases` (every grip/phase
/// message received) tells what happened to the request:
/// - the phase stays `idle` for `resend_after` after a send: the request was lost (a
///   discovery gap), and it is sent again, at most [`MAX_SENDS`] times;
/// - the phase has moved: a request of ours runs the cycle. Its reply is awaited until
///   `deadline`, or until [`REPLY_GRACE`] after the phase showed `done` or `failed`. A later
///   request of ours refused as busy is the expected answer to a resend and is passed over.
///
/// A reply to any request sent here ends the wait.
async fn run_one_cycle(
    client: &TriggerClient,
    phases: &Mutex<Vec<String>>,
    resend_after: Duration,
    deadline: Instant,
) -> Result<TriggerResponse, String> {
    let mut seen = phases.lock().unwrap().len(); // phases before the first send say nothing
    let first_send = Instant::now();
    let mut sent = Vec::new();
    let mut last_send = Instant::now();
    let mut running = false;
    let mut ended_at: Option<(Instant, String)> = None;
    loop {
        if !running && (sent.is_empty() || last_send.elapsed() >= resend_after) {
            if sent.len() == MAX_SENDS {
                return Err(format!(
                    "grip/phase stayed idle for {:.1} s after each of {MAX_SENDS} grip_cycle/run \
                     requests: is grip_cycle running in this namespace?",
                    resend_after.as_secs_f64()
                ));
            }
            if !sent.is_empty() {
                nodes::eprint_line!(
                    "bringup: grip/phase still idle {:.1} s after grip_cycle/run request {}: sending it again",
                    resend_after.as_secs_f64(),
                    sent.len()
                );
            }
            let id = client
                .async_send_request(Wire(TriggerRequest::default()))
                .await
                .map_err(|e| format!("grip_cycle/run: {e:?}"))?;
            sent.push(id);
            last_send = Instant::now();
        }
        while let Some((id, Wire(reply))) = client
            .receive_response()
            .map_err(|e| format!("grip_cycle/run reply: {e:?}"))?
        {
            let Some(k) = sent.iter().position(|s| *s == id) else {
                continue; // another client's
            };
            if k > 0 && !reply.success && reply.message.contains("busy") {
                nodes::eprint_line!(
                    "bringup: request {} was refused ({}): an earlier one runs the cycle",
                    k + 1,
                    reply.message
                );
                running = true;
                continue;
            }
            nodes::eprint_line!(
                "bringup: grip_cycle/run replied {:.1} s after the first request, to request {} of {} sent",
                first_send.elapsed().as_secs_f64(),
                k + 1,
                sent.len()
            );
            return Ok(reply);
        }
        {
            let phases = phases.lock().unwrap();
            for p in &phases[seen..] {
                running |= p != "idle";
                if (p == "done" || p == "failed") && ended_at.is_none() {
                    ended_at = Some((Instant::now(), p.clone()));
                }
            }
            seen = phases.len();
        }
        if let Some((at, phase)) = &ended_at {
            if at.elapsed() > REPLY_GRACE {
                return Err(format!(
                    "grip/phase showed {phase} {:.0} s ago, but no grip_cycle/run reply came",
                    at.elapsed().as_secs_f64()
                ));
            }
        }
        if Instant::now() > deadline {
            let last = phases.lock().unwrap().last().cloned();
            return Err(format!(
                "--timeout: no grip_cycle/run reply in time (grip/phase: {})",
                last.as_deref().unwrap_or("none received")
            ));
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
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
    nodes::eprint_line!(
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
                    nodes::eprint_line!("bringup: {name} exited ({status})");
                }
            }
            Ok(_) => {}
            Err(_) => {
                nodes::eprint_line!("bringup: {name} did not stop within 5 s; killing it");
                let _ = c.kill().await;
            }
        }
    }
}

extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}
