//! `trajectory_msgs`: time-stamped stage profiles.

use crate::builtin_interfaces::Duration;
use crate::message;
use crate::std_msgs::Header;

message! { "trajectory_msgs/msg/JointTrajectoryPoint", "trajectory_msgs/msg/JointTrajectoryPoint.msg", [Duration]
    /// One point of a trajectory, reached `time_from_start` after the header stamp.
    pub struct JointTrajectoryPoint {
        pub positions: Vec<f64>,
        pub velocities: Vec<f64>,
        pub accelerations: Vec<f64>,
        pub effort: Vec<f64>,
        pub time_from_start: Duration,
    }
}

message! { "trajectory_msgs/msg/JointTrajectory", "trajectory_msgs/msg/JointTrajectory.msg", [Header, JointTrajectoryPoint]
    /// A trajectory of named joints.
    pub struct JointTrajectory {
        pub header: Header,
        pub joint_names: Vec<String>,
        pub points: Vec<JointTrajectoryPoint>,
    }
}
