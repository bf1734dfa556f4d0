//! `ros_bench`: the Rust side of the ROS overhead benchmarks (`tests/ros/bench_ros.py`), with
//! the suite's plumbing, QoS and message types.
//!
//! - `ros_bench server`: a std_srvs/Trigger server on `/bench/trigger` answering at once;
//! - `ros_bench stream RATE SECONDS DELAY`: after DELAY s, publishes RATE Hz of
//!   geometry_msgs/WrenchStamped on `/bench/wrench` (reliable, depth 100) for SECONDS s, each
//!   stamped with the wall clock at sending and numbered in `header.frame_id`.

use std::time::{Duration, Instant};

use msgs::geometry_msgs::{Wrench, WrenchStamped};
use msgs::std_srvs::Trigger;
use nodes::ros::{header, serve, trigger_response, wall_seconds, NodeBuilder};
use nodes::{exit_on_error, qos, NodeError};

#[tokio::main]
async fn main() {
    exit_on_error(nodes::until_signal(run()).await);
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
                    eprintln!("publish {k}: {e:?}");
                }
            }
            eprintln!(
                "sent {n} messages in {:.3} s",
                start.elapsed().as_secs_f64()
            );
            tokio::time::sleep(Duration::from_secs(2)).await;
            Ok(())
        }
        other => Err(NodeError::Args(format!(
            "mode '{other}': expected `server` or `stream RATE SECONDS DELAY`"
        ))),
    }
}
