//! `sensor_msgs`: the vacuum pressure, the stage joint and the image a marker may carry.

use crate::message;
use crate::std_msgs::Header;

message! { "sensor_msgs/msg/FluidPressure", "sensor_msgs/msg/FluidPressure.msg", [Header]
    /// Absolute pressure, Pa; variance 0 = unknown.
    pub struct FluidPressure { pub header: Header, pub fluid_pressure: f64, pub variance: f64 }
}

message! { "sensor_msgs/msg/JointState", "sensor_msgs/msg/JointState.msg", [Header]
    /// Joint positions (m or rad), velocities and efforts, by name.
    pub struct JointState {
        pub header: Header,
        pub name: Vec<String>,
        pub position: Vec<f64>,
        pub velocity: Vec<f64>,
        pub effort: Vec<f64>,
    }
}

message! { "sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/CompressedImage.msg", [Header]
    /// A compressed image (a field of Marker).
    pub struct CompressedImage { pub header: Header, pub format: String, pub data: Vec<u8> }
}
