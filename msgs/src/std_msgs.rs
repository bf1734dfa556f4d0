//! `std_msgs`: header and the plain value messages the suite uses.

use crate::builtin_interfaces::Time;
use crate::message;

message! { "std_msgs/msg/Header", "std_msgs/msg/Header.msg", [Time]
    /// Stamp and coordinate frame of a message.
    pub struct Header { pub stamp: Time, pub frame_id: std::string::String }
}

message! { "std_msgs/msg/Float64", "std_msgs/msg/Float64.msg", []
    /// One float64.
    pub struct Float64 { pub data: f64 }
}

message! { "std_msgs/msg/Bool", "std_msgs/msg/Bool.msg", []
    /// One bool.
    pub struct Bool { pub data: bool }
}

message! { "std_msgs/msg/String", "std_msgs/msg/String.msg", []
    /// One string.
    pub struct String { pub data: std::string::String }
}

message! { "std_msgs/msg/ColorRGBA", "std_msgs/msg/ColorRGBA.msg", []
    /// A colour, components in [0, 1].
    pub struct ColorRGBA { pub r: f32, pub g: f32, pub b: f32, pub a: f32 }
}
