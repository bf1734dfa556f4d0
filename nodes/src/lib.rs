//! The ROS 2 node suite of the jamming gripper (DESIGN.md section 4): shared plumbing
//! (`--ros-args`, parameters with descriptors, clock, QoS, typed endpoints for the `msgs` types)
//! and the logic of the five nodes, each a binary in `src/bin/`.
//!
//! The node logic that does not need DDS (the pump, the stage profiles, the force filter) lives in
//! plain structs with time as an argument, tested without ROS: [`vacuum::Pump`],
//! [`stage::Stage`], [`force::ForceEstimator`].

pub mod args;
pub mod bag;
pub mod force;
pub mod markers;
pub mod params;
pub mod plant;
pub mod qos;
pub mod ros;
pub mod stage;
pub mod vacuum;

/// `eprintln!` written as one `write` of the whole line. The suite's processes share bringup's
/// stderr, and `eprintln!` writes a formatted line in pieces, so another process's line could
/// land in the middle of one (seen in CI: `bringup: grip_cycle/run replied [Info] [...]:
/// trajectory ...` and the rest of bringup's line after it). A pipe write of up to 4096 bytes
/// is atomic.
#[macro_export]
macro_rules! eprint_line {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut line = format!($($arg)*);
        line.push('\n');
        let _ = std::io::stderr().lock().write_all(line.as_bytes());
    }};
}

/// What stops a node from starting.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("bad command line: {0}")]
    Args(String),
    #[error("bad parameter: {0}")]
    Parameter(String),
    #[error("ROS 2 / DDS: {0}")]
    Ros(String),
    #[error("scene: {0}")]
    Scene(String),
}

/// A node binary's `main`: runs `node` on a tokio runtime with `worker_threads` workers until it
/// returns or SIGINT/SIGTERM arrives, then shuts the runtime down and exits (status 0, or 2 with
/// the error printed).
///
/// The shutdown drops every task of the node and with them its publishers, subscriptions and
/// DDS participant, so rustdds announces on the wire that they are gone (endpoint and participant
/// disposes): peers forget the node at once instead of at its lease (50 s for rustdds), during
/// which their reliable writers would keep waiting on acknowledgements from its readers. Blocking
/// work still running (a DEM packing) gets `SHUTDOWN_GRACE`, then the process exits regardless.
pub fn run_node(
    worker_threads: usize,
    node: impl std::future::Future<Output = Result<(), NodeError>>,
) -> ! {
    run_to_completion(worker_threads, until_signal(node))
}

/// [`run_node`] for a node that handles SIGINT/SIGTERM itself (the recorder closes its bag
/// first): runs `node` to its end, then the same shutdown and exit.
pub fn run_to_completion(
    worker_threads: usize,
    node: impl std::future::Future<Output = Result<(), NodeError>>,
) -> ! {
    const SHUTDOWN_GRACE: std::time::Duration = std::time::Duration::from_secs(2);
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(worker_threads)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprint_line!("error: tokio runtime: {e}");
            std::process::exit(2);
        }
    };
    let result = runtime.block_on(node);
    runtime.shutdown_timeout(SHUTDOWN_GRACE);
    exit_on_error(result)
}

/// Ends a node's `main`: prints a start-up error with its cause and exits with status 2, or
/// exits with 0 at once (not waiting for blocking work such as a DEM packing in progress).
pub fn exit_on_error(r: Result<(), NodeError>) -> ! {
    if let Err(e) = r {
        eprint_line!("error: {e}");
        std::process::exit(2);
    }
    std::process::exit(0);
}

/// Runs `node` until SIGINT or SIGTERM (as `ros2 launch` stops its children), then returns
/// `Ok`. The handlers are installed even where the parent ignored SIGINT (background jobs).
pub async fn until_signal(
    node: impl std::future::Future<Output = Result<(), NodeError>>,
) -> Result<(), NodeError> {
    use tokio::signal::unix::{signal, SignalKind};
    let mut term = signal(SignalKind::terminate())
        .map_err(|e| NodeError::Ros(format!("SIGTERM handler: {e}")))?;
    let mut int = signal(SignalKind::interrupt())
        .map_err(|e| NodeError::Ros(format!("SIGINT handler: {e}")))?;
    tokio::select! {
        r = node => r,
        _ = term.recv() => Ok(()),
        _ = int.recv() => Ok(()),
    }
}
