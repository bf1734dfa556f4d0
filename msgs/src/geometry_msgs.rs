//! `geometry_msgs`: vectors, poses and the load-cell wrench.

use crate::message;
use crate::std_msgs::Header;

message! { "geometry_msgs/msg/Vector3", "geometry_msgs/msg/Vector3.msg", []
    /// A free vector.
    pub struct Vector3 { pub x: f64, pub y: f64, pub z: f64 }
}

message! { "geometry_msgs/msg/Point", "geometry_msgs/msg/Point.msg", []
    /// A position, m.
    pub struct Point { pub x: f64, pub y: f64, pub z: f64 }
}

message! { "geometry_msgs/msg/Quaternion", "geometry_msgs/msg/Quaternion.msg", []
    /// An orientation (the default is not a unit quaternion: set `w = 1`).
    pub struct Quaternion { pub x: f64, pub y: f64, pub z: f64, pub w: f64 }
}

message! { "geometry_msgs/msg/Pose", "geometry_msgs/msg/Pose.msg", [Point, Quaternion]
    /// Position and orientation.
    pub struct Pose { pub position: Point, pub orientation: Quaternion }
}

message! { "geometry_msgs/msg/Wrench", "geometry_msgs/msg/Wrench.msg", [Vector3]
    /// Force (N) and torque (N m).
    pub struct Wrench { pub force: Vector3, pub torque: Vector3 }
}

message! { "geometry_msgs/msg/WrenchStamped", "geometry_msgs/msg/WrenchStamped.msg", [Header, Wrench]
    /// A wrench with its stamp and frame (the load cell's).
    pub struct WrenchStamped { pub header: Header, pub wrench: Wrench }
}
