//! The QoS profiles of the suite. Streams are reliable and volatile (a rustdds transient-local
//! writer was seen to hand late joiners stale samples, DESIGN.md section 4); latched state
//! (`force/holding_force`, `grip/phase`) is reliable, transient-local, depth 1, checked by a late
//! rclpy subscriber in the interop tests. A late joiner gets the latest sample only thanks to the
//! vendored rustdds fix (`vendor/README.md`, tested by `nodes/tests/late_joiner.rs`).

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::QosProfile;

fn reliable(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// Sensor and state streams (wrench, joint states, pressure, estimates): reliable, depth 100,
/// so a 1 kHz stream survives 0.1 s of a slow reader.
pub fn stream() -> QosProfile {
    reliable(100)
}

/// Commands (stage targets, trajectories): reliable, depth 10 (rclpy's default).
pub fn command() -> QosProfile {
    reliable(10)
}

/// Latched state: reliable, transient-local, depth 1.
pub fn latched() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// `/clock`: reliable, depth 10 (a best-effort `/clock` reader such as rclpy's TimeSource
/// matches a reliable writer).
pub fn clock() -> QosProfile {
    reliable(10)
}

/// Services: rmw's default (reliable, volatile, depth 10).
pub fn services() -> QosProfile {
    reliable(10)
}

/// Markers and diagnostics: reliable, depth 10.
pub fn status() -> QosProfile {
    reliable(10)
}
