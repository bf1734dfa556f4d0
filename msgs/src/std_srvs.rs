//! `std_srvs`: Trigger and SetBool.

use crate::service;

service! { "std_srvs/srv/Trigger", "std_srvs/srv/Trigger.srv", Trigger,
    /// Empty request: rosidl gives empty structs one `uint8` member, so it serializes to one
    /// byte.
    pub struct TriggerRequest { pub structure_needs_at_least_one_member: u8 }
    /// Whether the trigger succeeded, and why.
    pub struct TriggerResponse { pub success: bool, pub message: String }
}

service! { "std_srvs/srv/SetBool", "std_srvs/srv/SetBool.srv", SetBool,
    /// The value to set.
    pub struct SetBoolRequest { pub data: bool }
    /// Whether it was set, and why.
    pub struct SetBoolResponse { pub success: bool, pub message: String }
}
