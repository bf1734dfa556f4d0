//! `rosgraph_msgs`: the sim-time clock.

use crate::builtin_interfaces::Time;
use crate::message;

message! { "rosgraph_msgs/msg/Clock", "rosgraph_msgs/msg/Clock.msg", [Time]
    /// The simulation time on `/clock`.
    pub struct Clock { pub clock: Time }
}
