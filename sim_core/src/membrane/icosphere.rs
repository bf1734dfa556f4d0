//! Icosphere meshes: the regular icosahedron subdivided `level` times, each new vertex pushed
//! out to the sphere. Level `l` has `10 * 4^l + 2` vertices, `20 * 4^l` triangles and
//! `30 * 4^l` edges (level 3: 642, 1280, 1920, the paper's membranes).

use std::collections::HashMap;

use crate::dem::Vec3;

/// A closed triangle mesh with its edges and the hinges (pairs of triangles sharing an edge).
#[derive(Debug, Clone)]
pub struct SphereMesh {
    /// Vertex positions, m.
    pub vertices: Vec<Vec3>,
    /// Triangles as vertex indices, counter-clockwise seen from outside (the normal
    /// `(b - a) x (c - a)` points away from the centre).
    pub triangles: Vec<[u32; 3]>,
    /// Edges `(a, b)` with `a < b`, each once.
    pub edges: Vec<[u32; 2]>,
    /// One hinge per edge: `[edge a, edge b, opposite vertex of the triangle left of a->b,
    /// opposite vertex of the other triangle]`.
    pub hinges: Vec<[u32; 4]>,
}

/// Most subdivision levels accepted (level 6: 40962 vertices).
pub const MAX_LEVEL: u32 = 6;

/// The icosphere of subdivision `level` (0..=[`MAX_LEVEL`]) with centre `center` and radius
/// `radius` (m).
pub fn icosphere(level: u32, center: Vec3, radius: f64) -> SphereMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut unit: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level.min(MAX_LEVEL) {
        let mut midpoint: HashMap<(u32, u32), u32> = HashMap::new();
        let mut mid = |a: u32, b: u32, unit: &mut Vec<Vec3>| -> u32 {
            let key = (a.min(b), a.max(b));
            *midpoint.entry(key).or_insert_with(|| {
                unit.push(((unit[a as usize] + unit[b as usize]) * 0.5).normalize());
                (unit.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(triangles.len() * 4);
        for &[a, b, c] in &triangles {
            let ab = mid(a, b, &mut unit);
            let bc = mid(b, c, &mut unit);
            let ca = mid(c, a, &mut unit);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        triangles = next;
    }
    let vertices = unit.iter().map(|u| center + u * radius).collect();
    let (edges, hinges) = edges_and_hinges(&triangles);
    SphereMesh {
        vertices,
        triangles,
        edges,
        hinges,
    }
}

/// The edges and hinges of a closed, consistently oriented triangle mesh.
fn edges_and_hinges(triangles: &[[u32; 3]]) -> (Vec<[u32; 2]>, Vec<[u32; 4]>) {
    // Directed edge a->b of a triangle, with the triangle's third vertex.
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for &[a, b, c] in triangles {
        directed.insert((a, b), c);
        directed.insert((b, c), a);
        directed.insert((c, a), b);
    }
    let mut keys: Vec<(u32, u32)> = directed.keys().copied().filter(|(a, b)| a < b).collect();
    keys.sort_unstable();
    let mut edges = Vec::with_capacity(keys.len());
    let mut hinges = Vec::with_capacity(keys.len());
    for (a, b) in keys {
        edges.push([a, b]);
        if let (Some(&left), Some(&right)) = (directed.get(&(a, b)), directed.get(&(b, a))) {
            hinges.push([a, b, left, right]);
        }
    }
    (edges, hinges)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_follow_the_subdivision_rule() {
        for level in 0..=4 {
            let m = icosphere(level, Vec3::zeros(), 1.0);
            let f = 4usize.pow(level);
            assert_eq!(m.vertices.len(), 10 * f + 2, "level {level}");
            assert_eq!(m.triangles.len(), 20 * f, "level {level}");
            assert_eq!(m.edges.len(), 30 * f, "level {level}");
            assert_eq!(m.hinges.len(), 30 * f, "level {level}: closed mesh");
        }
    }

    #[test]
    fn triangles_face_outwards_and_vertices_lie_on_the_sphere() {
        let c = Vec3::new(0.1, -0.2, 0.3);
        let m = icosphere(3, c, 0.02);
        for v in &m.vertices {
            assert!(((v - c).norm() - 0.02).abs() < 1e-15);
        }
        for &[a, b, d] in &m.triangles {
            let (a, b, d) = (
                m.vertices[a as usize],
                m.vertices[b as usize],
                m.vertices[d as usize],
            );
            let normal = (b - a).cross(&(d - a));
            assert!(normal.dot(&((a + b + d) / 3.0 - c)) > 0.0);
        }
    }
}
