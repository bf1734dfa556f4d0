//! `bag_recorder`: records the suite's topics into a rosbag2 MCAP bag ([`nodes::bag`]).
//!
//! Parameters: `output` (the bag directory; it must not hold a bag), `topics` (names, relative
//! to the namespace or absolute; default: every topic of the contract; an entry `name:pkg/msg/T`
//! records a topic outside the contract), `max_file_size` (bytes, 0: no split),
//! `max_file_duration` (s, 0: no split), `chunk_duration` (s). Everything is checked before
//! recording starts. Log time is the receive time (wall clock, as rosbag2), publish time the
//! header stamp where the type has one. SIGINT or SIGTERM closes the bag cleanly.

use std::sync::{Arc, Mutex};

use msgs::Message;
use nodes::bag::{qos_yaml, to_cdr, BagOptions, BagWriter, TopicSpec};
use nodes::params::{Kind, ParamSpec};
use nodes::ros::{on_message, wall_seconds, LogLevel, NodeBuilder};
use nodes::{qos, NodeError};
use ros2_client::ParameterValue;

/// The contract's topics (DESIGN.md section 4) and their types; latched ones are transient-local.
const CONTRACT: &[(&str, &str, bool)] = &[
    ("/clock", "rosgraph_msgs/msg/Clock", false),
    ("load_cell/wrench", "geometry_msgs/msg/WrenchStamped", false),
    ("sim/markers", "visualization_msgs/msg/MarkerArray", false),
    ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", false),
    ("vacuum/pressure", "sensor_msgs/msg/FluidPressure", false),
    ("stage/joint_states", "sensor_msgs/msg/JointState", false),
    ("stage/command", "std_msgs/msg/Float64", false),
    (
        "stage/joint_trajectory",
        "trajectory_msgs/msg/JointTrajectory",
        false,
    ),
    ("force/estimate", "geometry_msgs/msg/WrenchStamped", false),
    ("force/contact", "std_msgs/msg/Bool", false),
    ("force/holding_force", "std_msgs/msg/Float64", true),
    ("grip/phase", "std_msgs/msg/String", true),
    ("/rosout", "rcl_interfaces/msg/Log", false),
];

fn specs() -> Vec<ParamSpec> {
    vec![
        ParamSpec::string("output", "bags/grip", &[], "Bag directory to create (must not hold a bag)").read_only(),
        ParamSpec {
            name: "topics",
            default: ParameterValue::StringArray(CONTRACT.iter().map(|c| c.0.to_string()).collect()),
            description: "Topics to record (relative to the namespace or absolute; name:pkg/msg/Type for others)",
            kind: Kind::StringArray,
            read_only: true,
        },
        ParamSpec::double("max_file_size", 0.0, Kind::closed(0.0, 1e12), "Split to a new file above this size, bytes (0: never)")
            .read_only(),
        ParamSpec::double("max_file_duration", 0.0, Kind::closed(0.0, 1e6), "Split to a new file after this long, s (0: never)")
            .read_only(),
        ParamSpec::double("chunk_duration", 1.0, Kind::positive_up_to(0.0, 60.0), "Longest zstd chunk, s of receive time")
            .read_only(),
    ]
}

fn main() {
    nodes::run_to_completion(2, run())
}

fn stamp_ns(t: &msgs::builtin_interfaces::Time) -> u64 {
    t.sec.max(0) as u64 * 1_000_000_000 + t.nanosec as u64
}

/// Subscribes `name` as `T` and writes every sample to the bag.
fn record<T, F>(
    b: &mut NodeBuilder,
    name: &str,
    index: usize,
    bag: &Arc<Mutex<Option<BagWriter>>>,
    latched: bool,
    stamp: F,
) -> Result<(), NodeError>
where
    T: Message + Send + Sync + 'static,
    F: Fn(&T) -> Option<u64> + Send + 'static,
{
    let q = if latched {
        qos::recording_latched()
    } else {
        qos::recording()
    };
    let sub = b.subscription::<T>(name, q)?;
    let bag = bag.clone();
    on_message(sub, move |m: T| {
        let log = (wall_seconds() * 1e9) as u64;
        let publish = stamp(&m).unwrap_or(log);
        match to_cdr(&m) {
            Ok(cdr) => {
                if let Some(w) = bag.lock().unwrap().as_mut() {
                    if let Err(e) = w.write(index, log, publish, &cdr) {
                        nodes::eprint_line!("bag write: {e}");
                    }
                }
            }
            Err(e) => nodes::eprint_line!("serialize {}: {e}", T::TYPE_NAME),
        }
    });
    Ok(())
}

macro_rules! by_type {
    ($ty:expr, $b:expr, $name:expr, $i:expr, $bag:expr, $latched:expr, $( $tname:ty => $stamp:expr ),* $(,)?) => {{
        $( if $ty == <$tname>::TYPE_NAME {
            return record::<$tname, _>($b, $name, $i, $bag, $latched, $stamp).map(|()| (<$tname>::TYPE_NAME, <$tname>::full_definition()));
        } )*
        Err(NodeError::Parameter(format!(
            "topics: '{}' has type '{}', which the recorder does not know (known: the types of the msgs crate)",
            $name, $ty
        )))
    }};
}

fn subscribe(
    b: &mut NodeBuilder,
    name: &str,
    ty: &str,
    i: usize,
    bag: &Arc<Mutex<Option<BagWriter>>>,
    latched: bool,
) -> Result<(&'static str, String), NodeError> {
    use msgs::*;
    by_type!(ty, b, name, i, bag, latched,
        rosgraph_msgs::Clock => |m: &rosgraph_msgs::Clock| Some(stamp_ns(&m.clock)),
        geometry_msgs::WrenchStamped => |m: &geometry_msgs::WrenchStamped| Some(stamp_ns(&m.header.stamp)),
        visualization_msgs::MarkerArray => |m: &visualization_msgs::MarkerArray| m.markers.first().map(|k| stamp_ns(&k.header.stamp)),
        diagnostic_msgs::DiagnosticArray => |m: &diagnostic_msgs::DiagnosticArray| Some(stamp_ns(&m.header.stamp)),
        sensor_msgs::FluidPressure => |m: &sensor_msgs::FluidPressure| Some(stamp_ns(&m.header.stamp)),
        sensor_msgs::JointState => |m: &sensor_msgs::JointState| Some(stamp_ns(&m.header.stamp)),
        trajectory_msgs::JointTrajectory => |m: &trajectory_msgs::JointTrajectory| Some(stamp_ns(&m.header.stamp)),
        std_msgs::Float64 => |_: &std_msgs::Float64| None,
        std_msgs::Bool => |_: &std_msgs::Bool| None,
        std_msgs::String => |_: &std_msgs::String| None,
        rcl_interfaces::Log => |m: &rcl_interfaces::Log| Some(stamp_ns(&m.stamp)),
    )
}

async fn run() -> Result<(), NodeError> {
    let mut b = NodeBuilder::new("bag_recorder", specs(), None)?;
    let v = b.params.values();
    let output = std::path::PathBuf::from(v.string("output"));
    let names = match v.0.get("topics") {
        Some(ParameterValue::StringArray(a)) => a.clone(),
        _ => vec![],
    };
    if names.is_empty() {
        return Err(NodeError::Parameter("topics: the list is empty".into()));
    }
    nodes::bag::check_new_bag_dir(&output)
        .map_err(|e| NodeError::Parameter(format!("output: {e}")))?;
    // Resolve every topic and its type before anything is created on disk.
    let mut plan = Vec::new();
    for entry in &names {
        let (name, ty, latched) = match entry.split_once(':') {
            Some((n, t)) => (n.to_string(), t.to_string(), false),
            None => {
                let c = CONTRACT
                    .iter()
                    .find(|c| c.0 == entry || b.resolve(c.0) == b.resolve(entry))
                    .ok_or_else(|| {
                        NodeError::Parameter(format!(
                            "topics: '{entry}' is not a topic of the contract and has no type (write it as name:pkg/msg/Type)"
                        ))
                    })?;
                (entry.clone(), c.1.to_string(), c.2)
            }
        };
        plan.push((name, ty, latched));
    }
    let bag: Arc<Mutex<Option<BagWriter>>> = Arc::new(Mutex::new(None));
    let mut topics = Vec::new();
    for (i, (name, ty, latched)) in plan.iter().enumerate() {
        let (type_name, definition) = subscribe(&mut b, name, ty, i, &bag, *latched)?;
        topics.push(TopicSpec {
            name: b.resolve(name),
            type_name: type_name.to_string(),
            definition,
            offered_qos_profiles: qos_yaml(if *latched { 1 } else { 100 }, *latched),
        });
    }
    let writer = BagWriter::create(
        BagOptions {
            dir: output.clone(),
            max_file_bytes: v.f64("max_file_size") as u64,
            max_file_duration_ns: (v.f64("max_file_duration") * 1e9) as u64,
            chunk_duration_ns: (v.f64("chunk_duration") * 1e9) as u64,
        },
        topics,
    )
    .map_err(|e| NodeError::Parameter(format!("output: {e}")))?;
    *bag.lock().unwrap() = Some(writer);
    let node = b.start()?;
    node.log(
        LogLevel::Info,
        &format!("recording {} topics into {}", plan.len(), output.display()),
    );
    // Until SIGINT/SIGTERM, then close the bag.
    let _ = nodes::until_signal(std::future::pending::<Result<(), NodeError>>()).await;
    let writer = bag.lock().unwrap().take();
    if let Some(w) = writer {
        let counts = w.counts();
        let dir = w
            .close()
            .map_err(|e| NodeError::Ros(format!("closing the bag: {e}")))?;
        let total: u64 = counts.iter().map(|c| c.1).sum();
        nodes::eprint_line!("bag closed: {} ({total} messages)", dir.display());
        for (t, n) in counts {
            nodes::eprint_line!("  {t}: {n}");
        }
    }
    Ok(())
}
