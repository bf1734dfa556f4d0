//! ROS 2 Jazzy wire types of the gripper suite.
//!
//! One serde struct per ROS 2 message the suite puts on the wire, field for field and in order
//! as in its `.msg` file (CDR follows declaration order), with its ROS type name and its full
//! definition text, and the request/response pairs of the services. The `.msg`/`.srv` files in
//! `msgs/definitions/` are verbatim copies of the Jazzy interface packages; the tests compare
//! them with the installed packages and the CDR bytes with rclpy's.
//!
//! Conversions from the physics types live in `nodes`; this crate depends on serde only.

pub mod builtin_interfaces;
pub mod diagnostic_msgs;
pub mod geometry_msgs;
pub mod rcl_interfaces;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod std_srvs;
pub mod trajectory_msgs;
pub mod visualization_msgs;

/// A ROS 2 message type.
pub trait Message: serde::Serialize + serde::de::DeserializeOwned + Clone + Default {
    /// Full type name, for example `geometry_msgs/msg/WrenchStamped`.
    const TYPE_NAME: &'static str;
    /// The type's own `.msg` text, verbatim.
    const DEFINITION: &'static str;
    /// Adds `(type name, definition)` of every message type this one uses, directly or not, in
    /// depth-first order of first use, skipping those already in `out`.
    fn dependencies(out: &mut Vec<(&'static str, &'static str)>);

    /// The definition with every dependency appended after a line of 80 `=` and
    /// `MSG: pkg/msg/Type`: the `ros2msg` schema text of rosbag2 and MCAP.
    fn full_definition() -> String {
        let mut deps = Vec::new();
        Self::dependencies(&mut deps);
        let mut text = Self::DEFINITION.trim_end().to_string();
        for (name, definition) in deps {
            text.push('\n');
            text.push_str(&"=".repeat(80));
            text.push_str("\nMSG: ");
            // The schema names dependencies without the `msg` part: `pkg/Type`.
            text.push_str(&name.replacen("/msg/", "/", 1));
            text.push('\n');
            text.push_str(definition.trim_end());
        }
        text.push('\n');
        text
    }
}

/// A ROS 2 service type.
pub trait Service {
    /// Full type name, for example `std_srvs/srv/Trigger`.
    const TYPE_NAME: &'static str;
    /// The `.srv` text, verbatim.
    const DEFINITION: &'static str;
    type Request: Message;
    type Response: Message;
}

/// Records `(name, definition)` of `T` and then its dependencies, once each.
pub fn add_dependency<T: Message>(out: &mut Vec<(&'static str, &'static str)>) {
    if out.iter().any(|(name, _)| *name == T::TYPE_NAME) {
        return;
    }
    out.push((T::TYPE_NAME, T::DEFINITION));
    T::dependencies(out);
}

/// Declares a message struct and its [`Message`] impl:
/// `message! { "pkg/msg/Type", "pkg/msg/Type.msg", [Dep, ...] pub struct Type { fields } }`.
macro_rules! message {
    (
        $name:literal, $file:literal, [$($dep:ty),*]
        $(#[$meta:meta])*
        pub struct $ty:ident { $($(#[$fmeta:meta])* pub $field:ident : $fty:ty),* $(,)? }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
        pub struct $ty { $($(#[$fmeta])* pub $field: $fty),* }

        impl $crate::Message for $ty {
            const TYPE_NAME: &'static str = $name;
            const DEFINITION: &'static str =
                include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/definitions/", $file));
            #[allow(unused_variables)]
            fn dependencies(out: &mut Vec<(&'static str, &'static str)>) {
                $($crate::add_dependency::<$dep>(out);)*
            }
        }
    };
}
pub(crate) use message;

/// Declares a service: its request and response messages (type names `pkg/srv/Type_Request`
/// and `_Response`, definitions the two halves of the `.srv` text) and its [`Service`] impl.
macro_rules! service {
    (
        $name:literal, $file:literal, $svc:ident,
        $(#[$rqmeta:meta])* pub struct $req:ident { $($(#[$rqf:meta])* pub $rfield:ident : $rty:ty),* $(,)? }
        $(#[$rsmeta:meta])* pub struct $resp:ident { $($(#[$rsf:meta])* pub $sfield:ident : $sty:ty),* $(,)? }
    ) => {
        $(#[$rqmeta])*
        #[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
        pub struct $req { $($(#[$rqf])* pub $rfield: $rty),* }
        $(#[$rsmeta])*
        #[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
        pub struct $resp { $($(#[$rsf])* pub $sfield: $sty),* }

        #[doc = concat!("The `", $name, "` service.")]
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
        pub struct $svc;

        impl $crate::Service for $svc {
            const TYPE_NAME: &'static str = $name;
            const DEFINITION: &'static str =
                include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/definitions/", $file));
            type Request = $req;
            type Response = $resp;
        }

        impl $crate::Message for $req {
            const TYPE_NAME: &'static str = concat!($name, "_Request");
            const DEFINITION: &'static str = $crate::srv_half(
                include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/definitions/", $file)),
                true,
            );
            fn dependencies(_out: &mut Vec<(&'static str, &'static str)>) {}
        }

        impl $crate::Message for $resp {
            const TYPE_NAME: &'static str = concat!($name, "_Response");
            const DEFINITION: &'static str = $crate::srv_half(
                include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/definitions/", $file)),
                false,
            );
            fn dependencies(_out: &mut Vec<(&'static str, &'static str)>) {}
        }
    };
}
pub(crate) use service;

/// The request (`request = true`) or response half of a `.srv` text, split at the line `---`.
pub const fn srv_half(srv: &'static str, request: bool) -> &'static str {
    let b = srv.as_bytes();
    let mut i = 0;
    // Find "---" at the start of a line.
    while i + 3 <= b.len() {
        let at_line_start = i == 0 || b[i - 1] == b'\n';
        if at_line_start && b[i] == b'-' && b[i + 1] == b'-' && b[i + 2] == b'-' {
            let (head, tail) = srv.split_at(i);
            if request {
                return head;
            }
            let (_, rest) = tail.split_at(3);
            // Skip the rest of the separator line.
            let r = rest.as_bytes();
            let mut j = 0;
            while j < r.len() && r[j] != b'\n' {
                j += 1;
            }
            if j < r.len() {
                j += 1;
            }
            return rest.split_at(j).1;
        }
        i += 1;
    }
    if request {
        srv
    } else {
        ""
    }
}
