//! `visualization_msgs`: markers of the membrane, particles and object.

use crate::builtin_interfaces::Duration;
use crate::geometry_msgs::{Point, Pose, Vector3};
use crate::message;
use crate::sensor_msgs::CompressedImage;
use crate::std_msgs::{ColorRGBA, Header};

message! { "visualization_msgs/msg/UVCoordinate", "visualization_msgs/msg/UVCoordinate.msg", []
    /// A texture coordinate.
    pub struct UVCoordinate { pub u: f32, pub v: f32 }
}

message! { "visualization_msgs/msg/MeshFile", "visualization_msgs/msg/MeshFile.msg", []
    /// An embedded mesh file.
    pub struct MeshFile { pub filename: String, pub data: Vec<u8> }
}

message! { "visualization_msgs/msg/Marker", "visualization_msgs/msg/Marker.msg",
    [Header, Pose, Vector3, ColorRGBA, Duration, Point, CompressedImage, UVCoordinate, MeshFile]
    /// A visualization marker (`type`: see the constants).
    pub struct Marker {
        pub header: Header,
        pub ns: String,
        pub id: i32,
        #[serde(rename = "type")]
        pub r#type: i32,
        pub action: i32,
        pub pose: Pose,
        pub scale: Vector3,
        pub color: ColorRGBA,
        pub lifetime: Duration,
        pub frame_locked: bool,
        pub points: Vec<Point>,
        pub colors: Vec<ColorRGBA>,
        pub texture_resource: String,
        pub texture: CompressedImage,
        pub uv_coordinates: Vec<UVCoordinate>,
        pub text: String,
        pub mesh_resource: String,
        pub mesh_file: MeshFile,
        pub mesh_use_embedded_materials: bool,
    }
}

impl Marker {
    pub const SPHERE: i32 = 2;
    pub const SPHERE_LIST: i32 = 7;
    pub const TRIANGLE_LIST: i32 = 11;
    pub const ADD: i32 = 0;
    pub const DELETEALL: i32 = 3;
}

message! { "visualization_msgs/msg/MarkerArray", "visualization_msgs/msg/MarkerArray.msg", [Marker]
    /// Several markers at once.
    pub struct MarkerArray { pub markers: Vec<Marker> }
}
