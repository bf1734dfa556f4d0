//! `rcl_interfaces`: log records on `/rosout`.

use crate::builtin_interfaces::Time;
use crate::message;

message! { "rcl_interfaces/msg/Log", "rcl_interfaces/msg/Log.msg", [Time]
    /// One log record (`level`: DEBUG 10, INFO 20, WARN 30, ERROR 40, FATAL 50).
    pub struct Log {
        pub stamp: Time,
        pub level: u8,
        pub name: String,
        pub msg: String,
        pub file: String,
        pub function: String,
        pub line: u32,
    }
}

impl Log {
    pub const DEBUG: u8 = 10;
    pub const INFO: u8 = 20;
    pub const WARN: u8 = 30;
    pub const ERROR: u8 = 40;
    pub const FATAL: u8 = 50;
}
