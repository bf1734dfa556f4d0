//! `sim/markers`: the scene as RViz markers (membrane triangles, particles, object), split into
//! several `MarkerArray` messages of at most [`MAX_MESSAGE_BYTES`] each, because rustdds sends
//! large samples as 1452-byte fragments that a stock Fast DDS reader (212 KB socket buffer) loses
//! above about 100 KB (DESIGN.md section 4). Markers keep their namespace and id across messages,
//! so RViz assembles the scene from the parts.

use msgs::builtin_interfaces::Time;
use msgs::geometry_msgs::{Point, Pose, Quaternion, Vector3};
use msgs::std_msgs::{ColorRGBA, Header};
use msgs::visualization_msgs::{Marker, MarkerArray};

/// Largest serialized size of one `sim/markers` message, bytes.
pub const MAX_MESSAGE_BYTES: usize = 60_000;
/// CDR bytes of one `geometry_msgs/Point`.
const POINT_BYTES: usize = 24;
/// Generous CDR size of a marker without points (header, strings, pose, empty sequences).
const MARKER_OVERHEAD: usize = 400;

/// What the simulation shows, m, in the gripper frame (z up).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SceneView {
    pub membrane_vertices: Vec<[f64; 3]>,
    pub membrane_triangles: Vec<[u32; 3]>,
    pub particle_centers: Vec<[f64; 3]>,
    /// Radius drawn for every particle, m.
    pub particle_radius: f64,
    pub object_center: [f64; 3],
    pub object_radius: f64,
}

fn point(p: [f64; 3]) -> Point {
    Point {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

fn marker(
    frame: &str,
    stamp: &Time,
    ns: &str,
    id: i32,
    kind: i32,
    scale: f64,
    color: [f32; 4],
) -> Marker {
    Marker {
        header: Header {
            stamp: stamp.clone(),
            frame_id: frame.to_string(),
        },
        ns: ns.to_string(),
        id,
        r#type: kind,
        action: Marker::ADD,
        pose: Pose {
            position: Point::default(),
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
        scale: Vector3 {
            x: scale,
            y: scale,
            z: scale,
        },
        color: ColorRGBA {
            r: color[0],
            g: color[1],
            b: color[2],
            a: color[3],
        },
        ..Marker::default()
    }
}

/// The markers of `view`, as messages each under [`MAX_MESSAGE_BYTES`]: the object
/// (`ns` `object`, a SPHERE), the membrane (`membrane`, TRIANGLE_LISTs) and the particles
/// (`particles`, SPHERE_LISTs).
pub fn scene_markers(view: &SceneView, frame: &str, stamp: &Time) -> Vec<MarkerArray> {
    let per_marker_points = (MAX_MESSAGE_BYTES - 2 * MARKER_OVERHEAD) / POINT_BYTES;
    let mut object = marker(
        frame,
        stamp,
        "object",
        0,
        Marker::SPHERE,
        2.0 * view.object_radius,
        [0.8, 0.8, 0.85, 1.0],
    );
    object.pose.position = point(view.object_center);
    let mut out = vec![MarkerArray {
        markers: vec![object],
    }];
    let tri_points: Vec<Point> = view
        .membrane_triangles
        .iter()
        .flat_map(|t| t.map(|v| point(view.membrane_vertices[v as usize])))
        .collect();
    // Whole triangles per marker.
    let per_tri_marker = per_marker_points / 3 * 3;
    for (id, chunk) in tri_points.chunks(per_tri_marker.max(3)).enumerate() {
        let mut m = marker(
            frame,
            stamp,
            "membrane",
            id as i32,
            Marker::TRIANGLE_LIST,
            1.0,
            [0.9, 0.6, 0.2, 0.6],
        );
        m.points = chunk.to_vec();
        out.push(MarkerArray { markers: vec![m] });
    }
    for (id, chunk) in view.particle_centers.chunks(per_marker_points).enumerate() {
        let mut m = marker(
            frame,
            stamp,
            "particles",
            id as i32,
            Marker::SPHERE_LIST,
            2.0 * view.particle_radius,
            [0.2, 0.5, 0.9, 1.0],
        );
        m.points = chunk.iter().copied().map(point).collect();
        out.push(MarkerArray { markers: vec![m] });
    }
    // The object's message carries the first membrane part when both fit.
    if out.len() > 1
        && out[1].markers[0].points.len() * POINT_BYTES + 2 * MARKER_OVERHEAD
            <= MAX_MESSAGE_BYTES - MARKER_OVERHEAD
    {
        let first = out.remove(1);
        out[0].markers.extend(first.markers);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_message_stays_under_the_limit_and_nothing_is_lost() {
        let mesh = sim_core::membrane::icosphere::icosphere(
            3,
            sim_core::dem::Vec3::new(0.0, 0.0, 0.04),
            0.04,
        );
        let view = SceneView {
            membrane_vertices: mesh.vertices.iter().map(|v| [v.x, v.y, v.z]).collect(),
            membrane_triangles: mesh.triangles.clone(),
            particle_centers: (0..5000).map(|k| [k as f64 * 1e-5, 0.0, 0.0]).collect(),
            particle_radius: 0.002,
            object_center: [0.0, 0.0, -0.01],
            object_radius: 0.01,
        };
        let msgs = scene_markers(&view, "gripper", &Time::default());
        let mut triangles = 0;
        let mut particles = 0;
        for m in &msgs {
            let bytes = cdr_size(m);
            println!("message of {} markers: {bytes} bytes", m.markers.len());
            assert!(bytes <= MAX_MESSAGE_BYTES, "{bytes}");
            for mk in &m.markers {
                match mk.ns.as_str() {
                    "membrane" => triangles += mk.points.len() / 3,
                    "particles" => particles += mk.points.len(),
                    _ => {}
                }
            }
        }
        assert_eq!((triangles, particles), (1280, 5000));
    }

    /// Upper bound of the CDR size: every field as written plus worst-case alignment.
    fn cdr_size(m: &MarkerArray) -> usize {
        m.markers
            .iter()
            .map(|mk| {
                MARKER_OVERHEAD / 2
                    + mk.header.frame_id.len()
                    + mk.ns.len()
                    + mk.points.len() * POINT_BYTES
                    + mk.colors.len() * 16
            })
            .sum::<usize>()
            + 4
    }
}
