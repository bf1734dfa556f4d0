//! The `msgs` crate against real ROS 2 Jazzy (rclpy from PyPI): every wire type serializes to
//! the bytes rclpy's `serialize_message` gives for the same values, decodes rclpy's bytes back to
//! the same value, and carries the `.msg` text of the installed interface package verbatim.
//!
//! Needs the Python environment `tests/run_all.sh` creates (`JAMGRIP_ROS_PYTHON`).

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

use byteorder::LittleEndian;
use msgs::builtin_interfaces::{Duration, Time};
use msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use msgs::geometry_msgs::{Point, Pose, Quaternion, Vector3, Wrench, WrenchStamped};
use msgs::rcl_interfaces::Log;
use msgs::rosgraph_msgs::Clock;
use msgs::sensor_msgs::{CompressedImage, FluidPressure, JointState};
use msgs::std_msgs::{Bool, ColorRGBA, Float64, Header};
use msgs::std_srvs::{
    SetBool, SetBoolRequest, SetBoolResponse, Trigger, TriggerRequest, TriggerResponse,
};
use msgs::trajectory_msgs::{JointTrajectory, JointTrajectoryPoint};
use msgs::visualization_msgs::{Marker, MarkerArray, MeshFile, UVCoordinate};
use msgs::{Message, Service};

fn python() -> PathBuf {
    PathBuf::from(std::env::var("JAMGRIP_ROS_PYTHON").expect(
        "JAMGRIP_ROS_PYTHON is not set: run tests/run_all.sh, which creates the rclpy environment",
    ))
}

fn script() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("ros/cdr_golden.py")
}

/// Decodes a payload and says whether it equals the sample (or why it did not decode).
type Decoder = Box<dyn Fn(&[u8]) -> Result<bool, String>>;

/// One type's check: its JSON sample for rclpy, our bytes, and a decoder of rclpy's bytes.
struct Case {
    type_name: &'static str,
    json: String,
    ours: Vec<u8>,
    decodes: Decoder,
}

fn case<T: Message + PartialEq + std::fmt::Debug + 'static>(sample: T) -> Case {
    let ours = cdr_encoding::to_vec::<T, LittleEndian>(&sample).expect("serializes");
    let json = serde_json::json!({ "type": T::TYPE_NAME, "value": sample }).to_string();
    Case {
        type_name: T::TYPE_NAME,
        json,
        ours,
        decodes: Box::new(move |payload| {
            let (back, _) =
                cdr_encoding::from_bytes::<T, LittleEndian>(payload).map_err(|e| e.to_string())?;
            Ok(back == sample)
        }),
    }
}

fn header(sec: i32, frame: &str) -> Header {
    Header {
        stamp: Time {
            sec,
            nanosec: 123_456_789,
        },
        frame_id: frame.into(),
    }
}

fn marker(id: i32) -> Marker {
    Marker {
        header: header(4, "gripper"),
        ns: "particles".into(),
        id,
        r#type: Marker::SPHERE_LIST,
        action: Marker::ADD,
        pose: Pose {
            position: Point {
                x: 0.1,
                y: -0.2,
                z: 0.3,
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
        scale: Vector3 {
            x: 0.004,
            y: 0.004,
            z: 0.004,
        },
        color: ColorRGBA {
            r: 0.1,
            g: 0.5,
            b: 0.9,
            a: 1.0,
        },
        lifetime: Duration {
            sec: 1,
            nanosec: 500_000_000,
        },
        frame_locked: true,
        points: vec![
            Point {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
            Point {
                x: -1.0,
                y: 0.5,
                z: 0.25,
            },
        ],
        colors: vec![ColorRGBA {
            r: 1.0,
            g: 0.0,
            b: 0.0,
            a: 0.5,
        }],
        texture_resource: String::new(),
        texture: CompressedImage {
            header: header(0, ""),
            format: "png".into(),
            data: vec![1, 2, 3],
        },
        uv_coordinates: vec![UVCoordinate { u: 0.25, v: 0.75 }],
        text: "object".into(),
        mesh_resource: String::new(),
        mesh_file: MeshFile {
            filename: "m.stl".into(),
            data: vec![9, 8, 7, 6, 5],
        },
        mesh_use_embedded_materials: false,
    }
}

fn cases() -> Vec<Case> {
    vec![
        case(Time {
            sec: 12,
            nanosec: 345,
        }),
        case(Duration {
            sec: -2,
            nanosec: 500_000_000,
        }),
        case(header(7, "load_cell")),
        case(Float64 { data: -0.125 }),
        case(Bool { data: true }),
        case(msgs::std_msgs::String {
            data: "evacuation".into(),
        }),
        case(ColorRGBA {
            r: 0.25,
            g: 0.5,
            b: 0.75,
            a: 1.0,
        }),
        case(Vector3 {
            x: 1.5,
            y: -2.5,
            z: 3.25,
        }),
        case(Wrench {
            force: Vector3 {
                x: 0.0,
                y: 0.1,
                z: -13.9,
            },
            torque: Vector3 {
                x: 1e-3,
                y: 0.0,
                z: 0.0,
            },
        }),
        case(WrenchStamped {
            header: header(3, "load_cell"),
            wrench: Wrench {
                force: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: -1.5,
                },
                torque: Vector3::default(),
            },
        }),
        case(FluidPressure {
            header: header(2, ""),
            fluid_pressure: 11_325.0,
            variance: 0.0,
        }),
        case(JointState {
            header: header(5, ""),
            name: vec!["stage_z".into(), "aux".into()],
            position: vec![-0.052, 0.0],
            velocity: vec![0.1],
            effort: vec![],
        }),
        case(JointTrajectory {
            header: header(6, "base"),
            joint_names: vec!["stage_z".into()],
            points: vec![
                JointTrajectoryPoint {
                    positions: vec![-0.05],
                    velocities: vec![0.0],
                    accelerations: vec![],
                    effort: vec![],
                    time_from_start: Duration { sec: 0, nanosec: 0 },
                },
                JointTrajectoryPoint {
                    positions: vec![-0.035],
                    velocities: vec![0.0],
                    accelerations: vec![0.0],
                    effort: vec![],
                    time_from_start: Duration {
                        sec: 0,
                        nanosec: 150_000_000,
                    },
                },
            ],
        }),
        case(marker(1)),
        case(MarkerArray {
            markers: vec![marker(1), marker(2)],
        }),
        case(DiagnosticArray {
            header: header(8, ""),
            status: vec![DiagnosticStatus {
                level: DiagnosticStatus::WARN,
                name: "gripper_sim: physics".into(),
                message: "overlap beyond the valid range".into(),
                hardware_id: "sim".into(),
                values: vec![
                    KeyValue {
                        key: "max_overlap_ratio".into(),
                        value: "0.27".into(),
                    },
                    KeyValue {
                        key: "real_time_factor".into(),
                        value: "0.31".into(),
                    },
                ],
            }],
        }),
        case(Clock {
            clock: Time {
                sec: 1,
                nanosec: 250_000_000,
            },
        }),
        case(Log {
            stamp: Time { sec: 9, nanosec: 1 },
            level: Log::INFO,
            name: "gripper.gripper_sim".into(),
            msg: "scene loaded".into(),
            file: "main.rs".into(),
            function: "main".into(),
            line: 42,
        }),
        case(TriggerRequest::default()),
        case(TriggerResponse {
            success: true,
            message: "holding_force_n: 13.9".into(),
        }),
        case(SetBoolRequest { data: true }),
        case(SetBoolResponse {
            success: false,
            message: "already paused".into(),
        }),
    ]
}

#[test]
fn every_wire_type_matches_rclpy_byte_for_byte_and_decodes_its_bytes() {
    let cases = cases();
    let mut child = Command::new(python())
        .arg(script())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("the rclpy environment's python starts");
    {
        let mut stdin = child.stdin.take().unwrap();
        for c in &cases {
            writeln!(stdin, "{}", c.json).unwrap();
        }
    }
    let out = child.wait_with_output().expect("rclpy answers");
    assert!(out.status.success(), "cdr_golden.py failed");
    let lines: Vec<&str> = std::str::from_utf8(&out.stdout).unwrap().lines().collect();
    assert_eq!(lines.len(), cases.len());
    for (c, hex) in cases.iter().zip(lines) {
        let golden: Vec<u8> = (0..hex.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap())
            .collect();
        // Encapsulation header: CDR little endian, options 0.
        assert_eq!(&golden[..4], &[0, 1, 0, 0], "{}", c.type_name);
        let payload = &golden[4..];
        // rclpy's buffer may run past the message: Fast CDR sizes it by an estimate and the
        // bytes beyond the message are left over (seen: 4 to 12 bytes of old text). Only the
        // message's own length is compared.
        println!(
            "{}: {} bytes (rclpy's buffer {})",
            c.type_name,
            c.ours.len(),
            payload.len()
        );
        assert!(
            payload.len() >= c.ours.len(),
            "{}: rclpy's {} bytes are shorter than ours {}",
            c.type_name,
            payload.len(),
            c.ours.len()
        );
        // Alignment padding inside the message is unspecified too (Fast CDR leaves whatever was
        // in its buffer; we write zeros): bytes may differ only where ours are zero padding, and
        // the decode below then proves every data byte equal.
        let differing: Vec<usize> = (0..c.ours.len())
            .filter(|&i| payload[i] != c.ours[i])
            .collect();
        if !differing.is_empty() {
            println!("  padding bytes that differ: {differing:?}");
        }
        if differing.iter().any(|&i| c.ours[i] != 0) {
            println!("  ours  {:02x?}", c.ours);
            println!("  rclpy {:02x?}", &payload[..c.ours.len()]);
        }
        assert!(
            differing.iter().all(|&i| c.ours[i] == 0),
            "{}: data bytes differ at {differing:?}",
            c.type_name
        );
        assert_eq!(
            (c.decodes)(payload),
            Ok(true),
            "{}: decodes rclpy's bytes",
            c.type_name
        );
    }
}

fn share() -> PathBuf {
    let out = Command::new(python())
        .arg(script())
        .arg("--share")
        .output()
        .expect("python starts");
    PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
}

fn installed(type_name: &str, ext: &str) -> String {
    let path = share().join(format!("{type_name}.{ext}"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn same_definition<T: Message>() {
    assert_eq!(
        T::DEFINITION,
        installed(T::TYPE_NAME, "msg"),
        "{}",
        T::TYPE_NAME
    );
}

#[test]
fn definitions_are_the_installed_interface_files_verbatim() {
    same_definition::<Time>();
    same_definition::<Duration>();
    same_definition::<Header>();
    same_definition::<Float64>();
    same_definition::<Bool>();
    same_definition::<msgs::std_msgs::String>();
    same_definition::<ColorRGBA>();
    same_definition::<Vector3>();
    same_definition::<Point>();
    same_definition::<Quaternion>();
    same_definition::<Pose>();
    same_definition::<Wrench>();
    same_definition::<WrenchStamped>();
    same_definition::<FluidPressure>();
    same_definition::<JointState>();
    same_definition::<CompressedImage>();
    same_definition::<JointTrajectory>();
    same_definition::<JointTrajectoryPoint>();
    same_definition::<Marker>();
    same_definition::<MarkerArray>();
    same_definition::<UVCoordinate>();
    same_definition::<MeshFile>();
    same_definition::<DiagnosticArray>();
    same_definition::<DiagnosticStatus>();
    same_definition::<KeyValue>();
    same_definition::<Clock>();
    same_definition::<Log>();
    assert_eq!(Trigger::DEFINITION, installed(Trigger::TYPE_NAME, "srv"));
    assert_eq!(SetBool::DEFINITION, installed(SetBool::TYPE_NAME, "srv"));
}

#[test]
fn full_definitions_carry_every_dependency_once() {
    let text = WrenchStamped::full_definition();
    let separator = "=".repeat(80);
    let deps: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("MSG: "))
        .collect();
    println!("WrenchStamped depends on {deps:?}");
    assert_eq!(
        deps,
        [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Wrench",
            "geometry_msgs/Vector3"
        ]
    );
    assert_eq!(text.matches(&separator).count(), deps.len());
    assert!(text.starts_with(WrenchStamped::DEFINITION.trim_end()));
    let marker = MarkerArray::full_definition();
    let marker_deps = marker.lines().filter(|l| l.starts_with("MSG: ")).count();
    // Marker, Header, Time, Pose, Point, Quaternion, Vector3, ColorRGBA, Duration,
    // CompressedImage, UVCoordinate, MeshFile.
    assert_eq!(marker_deps, 12, "{marker}");
    // Service halves split at `---`.
    assert!(TriggerRequest::DEFINITION.trim().is_empty());
    assert!(TriggerResponse::DEFINITION.contains("bool success"));
    assert!(SetBoolRequest::DEFINITION.contains("bool data"));
    assert!(!SetBoolRequest::DEFINITION.contains("success"));
    assert_eq!(TriggerRequest::TYPE_NAME, "std_srvs/srv/Trigger_Request");
}

#[test]
fn time_conversions_round_trip() {
    let t = Time::from_seconds(12.345_678_9);
    assert_eq!((t.sec, t.nanosec), (12, 345_678_900));
    let d = Duration::from_seconds(-0.25);
    assert_eq!((d.sec, d.nanosec), (-1, 750_000_000));
    assert!((d.seconds() + 0.25).abs() < 1e-12);
}
