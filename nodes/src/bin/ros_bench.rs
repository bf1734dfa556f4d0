//! `ros_bench`: the Rust side of the ROS overhead benchmarks (`tests/ros/bench_ros.py`), with
//! the suite's plumbing, QoS and message types.
//!
//! - `ros_bench server`: a std_srvs/Trigger server on `/bench/trigger` answering at once;
//! - `ros_bench stream RATE SECONDS DELAY`: after DELAY s, publishes RATE Hz of
//!   geometry_msgs/WrenchStamped on `/bench/wrench` (reliable, depth 100) for SECONDS s, each
//!   stamped with the wall clock at sending and numbered in `header.frame_id`;
//! - `ros_bench bag N DIR`: the recorder's write path alone: N WrenchStamped serialized to CDR and
//!   written into a new bag DIR ([`nodes::bag::BagWriter`], zstd chunks), prints messages/s.

use std::time::{Duration, Instant};

use msgs::geometry_msgs::{Wrench, WrenchStamped};
use msgs::std_srvs::Trigger;
use nodes::ros::{header, serve, trigger_response, wall_seconds, NodeBuilder};
use nodes::{qos, NodeError};

fn main() {
    nodes::run_node(2, run())
}

async fn run() -> Result<(), NodeError> {
    let mut b = NodeBuilder::new("ros_bench", vec![], None)?;
    let mode = b.args.other.first().cloned().unwrap_or_default();
    let num = |k: usize, default: f64| -> f64 {
        b.args
            .other
            .get(k)
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    };
    match mode.as_str() {
        "server" => {
            let srv = b.server::<Trigger>("/bench/trigger")?;
            let _node = b.start()?;
            serve(srv, |_| std::future::ready(trigger_response(true, "")));
            std::future::pending::<()>().await;
            Ok(())
        }
        "stream" => {
            let (rate, seconds, delay) = (num(1, 1000.0), num(2, 30.0), num(3, 5.0));
            let publisher = b.publisher::<WrenchStamped>("/bench/wrench", qos::stream())?;
            let _node = b.start()?;
            tokio::time::sleep(Duration::from_secs_f64(delay)).await;
            let n = (rate * seconds).round() as u64;
            let period = Duration::from_secs_f64(1.0 / rate);
            let start = Instant::now();
            for k in 0..n {
                let due = start + period * k as u32;
                let now = Instant::now();
                if due > now {
                    tokio::time::sleep(due - now).await;
                }
                let stamp = msgs::builtin_interfaces::Time::from_seconds(wall_seconds());
                let msg = WrenchStamped {
                    header: header(&stamp, &k.to_string()),
                    wrench: Wrench::default(),
                };
                if let Err(e) = publisher.publish(msg) {
                    nodes::eprint_line!("publish {k}: {e:?}");
                }
            }
            nodes::eprint_line!(
                "sent {n} messages in {:.3} s",
                start.elapsed().as_secs_f64()
            );
            tokio::time::sleep(Duration::from_secs(2)).await;
            Ok(())
        }
        "bag" => {
            let n = num(1, 100_000.0) as u64;
            let dir = std::path::PathBuf::from(
                b.args
                    .other
                    .get(2)
                    .cloned()
                    .unwrap_or_else(|| "bench_bag".into()),
            );
            bag_throughput(n, &dir)
        }
        other => Err(NodeError::Args(format!(
            "mode '{other}': expected `server`, `stream RATE SECONDS DELAY` or `bag N DIR`"
        ))),
    }
}

fn bag_throughput(n: u64, dir: &std::path::Path) -> Result<(), NodeError> {
    use msgs::Message;
    use nodes::bag::{qos_yaml, to_cdr, BagOptions, BagWriter, TopicSpec};
    let err = |e: nodes::bag::BagError| NodeError::Args(e.to_string());
    let mut bag = BagWriter::create(
        BagOptions {
            dir: dir.to_path_buf(),
            max_file_bytes: 0,
            max_file_duration_ns: 0,
            chunk_duration_ns: 1_000_000_000,
        },
        vec![TopicSpec {
            name: "/gripper/load_cell/wrench".into(),
            type_name: WrenchStamped::TYPE_NAME.into(),
            definition: WrenchStamped::full_definition(),
            offered_qos_profiles: qos_yaml(100, false),
        }],
    )
    .map_err(err)?;
    let start = Instant::now();
    for k in 0..n {
        let t_ns = k * 1_000_000;
        let msg = WrenchStamped {
            header: header(
                &msgs::builtin_interfaces::Time::from_seconds(t_ns as f64 * 1e-9),
                "gripper",
            ),
            wrench: Wrench {
                force: msgs::geometry_msgs::Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: -(k as f64) * 1e-4,
                },
                torque: Default::default(),
            },
        };
        let cdr = to_cdr(&msg).map_err(NodeError::Args)?;
        bag.write(0, t_ns, t_ns, &cdr).map_err(err)?;
    }
    bag.close().map_err(err)?;
    let s = start.elapsed().as_secs_f64();
    println!("messages: {n}");
    println!("seconds: {s:.4}");
    println!("messages_per_second: {:.0}", n as f64 / s);
    Ok(())
}
