//! `vacuum_controller`: the pump. Publishes `vacuum/pressure` (sensor_msgs/FluidPressure, the
//! absolute pressure inside the membrane, Pa) on every clock tick, following its setpoint as a
//! first-order lag ([`nodes::vacuum::Pump`]); `vacuum/evacuate`, `vacuum/vent` and
//! `vacuum/fluidize` (std_srvs/Trigger) select the setpoint.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use msgs::sensor_msgs::FluidPressure;
use msgs::std_srvs::Trigger;
use nodes::params::{Kind, ParamSpec, Values};
use nodes::ros::{header, serve, trigger_response, LogLevel, NodeBuilder, Ticker};
use nodes::vacuum::{Mode, Pump, PumpSpec};
use nodes::{qos, NodeError};

fn specs() -> Vec<ParamSpec> {
    vec![
        ParamSpec::double(
            "ambient_pressure",
            101325.0,
            Kind::closed(50e3, 120e3),
            "Ambient (atmospheric) pressure, Pa",
        ),
        ParamSpec::double(
            "max_vacuum",
            90e3,
            Kind::positive_up_to(0.0, 90e3),
            "Pressure below ambient when evacuated, Pa (the pump reaches at most 90 kPa)",
        ),
        ParamSpec::double(
            "time_constant",
            0.02,
            Kind::positive_up_to(0.0, 10.0),
            "Time constant of the pump's first-order lag, s",
        ),
        ParamSpec::double(
            "fluidize_pressure",
            1000.0,
            Kind::closed(0.0, 20e3),
            "Overpressure above ambient while fluidizing, Pa",
        ),
    ]
}

fn pump_spec(v: &Values) -> PumpSpec {
    PumpSpec {
        ambient_pressure: v.f64("ambient_pressure"),
        max_vacuum: v.f64("max_vacuum"),
        time_constant: v.f64("time_constant"),
        fluidize_pressure: v.f64("fluidize_pressure"),
    }
}

fn main() {
    nodes::run_node(2, run())
}

async fn run() -> Result<(), NodeError> {
    let mut b = NodeBuilder::new("vacuum_controller", specs(), None)?;
    let pressure_pub = b.publisher::<FluidPressure>("vacuum/pressure", qos::stream())?;
    let servers = [
        (Mode::Evacuated, b.server::<Trigger>("vacuum/evacuate")?),
        (Mode::Vented, b.server::<Trigger>("vacuum/vent")?),
        (Mode::Fluidized, b.server::<Trigger>("vacuum/fluidize")?),
    ];
    let node = b.start()?;
    let pump = Arc::new(Mutex::new(Pump::new(
        pump_spec(&node.params.values()),
        node.now(),
    )));
    for (mode, server) in servers {
        let (pump, node) = (pump.clone(), node.clone());
        serve(server, move |_req| {
            let now = node.now();
            let mut p = pump.lock().unwrap();
            let was = p.mode;
            p.set_mode(mode, now);
            let msg = format!(
                "{} at t = {now:.4} s: setpoint {:.1} Pa (was {}), pressure now {:.1} Pa",
                mode.name(),
                p.setpoint(),
                was.name(),
                p.pressure
            );
            drop(p);
            node.log(LogLevel::Info, &msg);
            std::future::ready(trigger_response(true, msg))
        });
    }
    // Parameter changes take effect from the next tick.
    {
        let (pump, node) = (pump.clone(), node.clone());
        let mut changes = node.params.subscribe();
        tokio::spawn(async move {
            while changes.changed().await.is_ok() {
                let spec = pump_spec(&node.params.values());
                let mut p = pump.lock().unwrap();
                p.advance(node.now());
                p.spec = spec;
            }
        });
    }
    node.log(LogLevel::Info, "vacuum_controller ready (vented)");
    let mut ticker = Ticker::new(&node, Duration::from_millis(1));
    loop {
        let stamp = ticker.tick().await;
        let pressure = pump.lock().unwrap().advance(stamp.seconds());
        let msg = FluidPressure {
            header: header(&stamp, "gripper"),
            fluid_pressure: pressure,
            variance: 0.0,
        };
        if let Err(e) = pressure_pub.publish(msg) {
            nodes::eprint_line!("vacuum/pressure: {e:?}");
        }
    }
}
