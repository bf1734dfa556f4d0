//! `diagnostic_msgs`: the simulation's health on `/diagnostics`.

use crate::message;
use crate::std_msgs::Header;

message! { "diagnostic_msgs/msg/KeyValue", "diagnostic_msgs/msg/KeyValue.msg", []
    /// One named value.
    pub struct KeyValue { pub key: String, pub value: String }
}

message! { "diagnostic_msgs/msg/DiagnosticStatus", "diagnostic_msgs/msg/DiagnosticStatus.msg", [KeyValue]
    /// The state of one component (`level`: OK, WARN, ERROR, STALE).
    pub struct DiagnosticStatus {
        pub level: u8,
        pub name: String,
        pub message: String,
        pub hardware_id: String,
        pub values: Vec<KeyValue>,
    }
}

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const STALE: u8 = 3;
}

message! { "diagnostic_msgs/msg/DiagnosticArray", "diagnostic_msgs/msg/DiagnosticArray.msg", [Header, DiagnosticStatus]
    /// Several statuses with one stamp.
    pub struct DiagnosticArray { pub header: Header, pub status: Vec<DiagnosticStatus> }
}
