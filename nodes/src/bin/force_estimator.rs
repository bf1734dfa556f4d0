//! `force_estimator`: the load cell processed ([`nodes::force::ForceEstimator`]). For every
//! `load_cell/wrench` sample it publishes `force/estimate` (filtered, tared WrenchStamped, same
//! stamp) and `force/contact` (Bool); when a contact that pulled ends (a release) it publishes
//! the peak pulling force on `force/holding_force` (Float64, N, transient-local depth 1: a late
//! subscriber gets the latest grip) and logs it with the vacuum at the time of the peak.
//! `force/tare` zeroes the current load, `force/reset_peak` starts a new peak.

use std::sync::{Arc, Mutex};

use msgs::geometry_msgs::{Vector3, Wrench, WrenchStamped};
use msgs::sensor_msgs::FluidPressure;
use msgs::std_msgs::{Bool, Float64};
use msgs::std_srvs::Trigger;
use nodes::force::ForceEstimator;
use nodes::params::{Kind, ParamSpec};
use nodes::ros::{on_message, serve, trigger_response, LogLevel, NodeBuilder};
use nodes::{qos, NodeError};

fn specs() -> Vec<ParamSpec> {
    vec![
        ParamSpec::double(
            "cutoff_frequency",
            100.0,
            Kind::positive_up_to(0.0, 10_000.0),
            "Cutoff of the first-order low-pass on the load cell, Hz",
        ),
        ParamSpec::double(
            "contact_threshold",
            0.05,
            Kind::positive_up_to(0.0, 100.0),
            "|force_z| above which the object counts as in contact (off below half of it), N",
        ),
    ]
}

fn v3(a: [f64; 3]) -> Vector3 {
    Vector3 {
        x: a[0],
        y: a[1],
        z: a[2],
    }
}

fn main() {
    nodes::run_node(2, run())
}

struct State {
    estimator: ForceEstimator,
    pressure_difference: f64,
    pressure_at_peak: f64,
    ambient: f64,
}

async fn run() -> Result<(), NodeError> {
    let mut b = NodeBuilder::new("force_estimator", specs(), None)?;
    let estimate_pub = b.publisher::<WrenchStamped>("force/estimate", qos::stream())?;
    let contact_pub = b.publisher::<Bool>("force/contact", qos::stream())?;
    let holding_pub = b.publisher::<Float64>("force/holding_force", qos::latched())?;
    let wrench_sub = b.subscription::<WrenchStamped>("load_cell/wrench", qos::stream())?;
    let pressure_sub = b.subscription::<FluidPressure>("vacuum/pressure", qos::stream())?;
    let tare_srv = b.server::<Trigger>("force/tare")?;
    let reset_srv = b.server::<Trigger>("force/reset_peak")?;
    let node = b.start()?;
    let v = node.params.values();
    let state = Arc::new(Mutex::new(State {
        estimator: ForceEstimator::new(v.f64("cutoff_frequency"), v.f64("contact_threshold")),
        pressure_difference: 0.0,
        pressure_at_peak: 0.0,
        ambient: 101325.0,
    }));
    {
        let state = state.clone();
        on_message(pressure_sub, move |m: FluidPressure| {
            let mut s = state.lock().unwrap();
            s.pressure_difference = s.ambient - m.fluid_pressure;
        });
    }
    {
        let (state, node) = (state.clone(), node.clone());
        on_message(wrench_sub, move |m: WrenchStamped| {
            let f = [m.wrench.force.x, m.wrench.force.y, m.wrench.force.z];
            let t = [m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z];
            let mut s = state.lock().unwrap();
            let peak_before = s.estimator.peak;
            let est = match s.estimator.update(m.header.stamp.seconds(), f, t) {
                Ok(e) => e,
                Err(why) => {
                    drop(s);
                    node.log(LogLevel::Warn, &format!("ignored load_cell/wrench: {why}"));
                    return;
                }
            };
            if s.estimator.peak > peak_before {
                s.pressure_at_peak = s.pressure_difference;
            }
            let at_peak = s.pressure_at_peak;
            drop(s);
            let _ = estimate_pub.publish(WrenchStamped {
                header: m.header.clone(),
                wrench: Wrench {
                    force: v3(est.force),
                    torque: v3(est.torque),
                },
            });
            let _ = contact_pub.publish(Bool { data: est.contact });
            if let Some(peak) = est.released_with {
                let _ = holding_pub.publish(Float64 { data: peak });
                node.log(
                    LogLevel::Info,
                    &format!(
                        "released at t = {:.4} s: holding force {peak:.6} N (vacuum {:.0} Pa below ambient at the peak)",
                        m.header.stamp.seconds(),
                        at_peak
                    ),
                );
            }
        });
    }
    {
        let state = state.clone();
        serve(tare_srv, move |_| {
            let mut s = state.lock().unwrap();
            s.estimator.tare();
            std::future::ready(trigger_response(true, "tared: the current load reads zero"))
        });
    }
    {
        let state = state.clone();
        serve(reset_srv, move |_| {
            let mut s = state.lock().unwrap();
            let old = s.estimator.peak;
            s.estimator.reset_peak();
            std::future::ready(trigger_response(
                true,
                format!("peak reset (was {old:.6} N)"),
            ))
        });
    }
    {
        let (state, node) = (state.clone(), node.clone());
        let mut changes = node.params.subscribe();
        tokio::spawn(async move {
            while changes.changed().await.is_ok() {
                let v = node.params.values();
                let mut s = state.lock().unwrap();
                s.estimator.cutoff_frequency = v.f64("cutoff_frequency");
                s.estimator.contact_threshold = v.f64("contact_threshold");
            }
        });
    }
    node.log(LogLevel::Info, "force_estimator ready");
    std::future::pending::<()>().await;
    Ok(())
}
