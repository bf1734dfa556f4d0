//! The elastic membrane as a mass-spring network on an icosphere (paper, section "Simulation
//! technique"; Kot et al. 2017 for the spring constant).
//!
//! - Vertices are mass points (lumped: a third of the adjacent triangles' mass each). They
//!   interact with nothing but their springs: every contact goes through the triangles.
//! - Distance springs along every edge, `k = 3 t E / (2 sqrt 3)` N/m (paper: 324.76 N/m for
//!   t = 0.3 mm, E = 1.25 MPa): a triangular lattice of such springs has the in-plane Young's
//!   modulus `E t` and Poisson's ratio 1/3. A dashpot along each spring,
//!   `c = 2 zeta sqrt(k m_a m_b / (m_a + m_b))`, damps the membrane's own oscillations.
//! - Bending between neighbouring triangles ([`bending`], Bridson et al. 2003) with
//!   `k_b = 12 D`, `D = E t^3 / (12 (1 - nu^2))`.
//! - Pressure: a triangle of area `A` carries `A dp` along its normal pointing to the evacuated
//!   side, shared equally by its vertices.
//! - Triangles are the wall elements of the contacts (see `DemWorld::with_boundaries`); a
//!   contact force is spread to the vertices by the barycentric weights of the contact point.
//! - Self-intersection: each vertex is tracked against the triangles near it (not its own); a
//!   change of side while its projection lies inside the triangle is a crossing.

pub mod bending;
pub mod icosphere;
pub mod triangle;

use serde::{Deserialize, Serialize};

use crate::dem::{MaterialId, Vec3};
use crate::error::{check_positive, check_range, ConfigError};
use bending::{add_bending_forces, sin_half_angle, Hinge};
pub use icosphere::{icosphere, SphereMesh, MAX_LEVEL};

/// Which side of the membrane is evacuated: the pressure difference pushes the membrane towards
/// it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EvacuatedSide {
    /// The inside (a gripper bag: the membrane is pressed onto the granulate inside).
    #[default]
    Inside,
    /// The outside (the inner membrane of the hollow sphere: granulate outside it).
    Outside,
}

/// A spherical membrane as plain data (m, Pa, kg/m^3). Validated by [`Membrane::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MembraneSpec {
    /// Centre of the sphere, m.
    pub center: [f64; 3],
    /// Radius of the vertices, m.
    pub radius: f64,
    /// Icosphere subdivision level, 0..=6 (3: 642 vertices, 1280 triangles).
    pub level: u32,
    /// Thickness t, m.
    pub thickness: f64,
    /// Young's modulus of the membrane sheet E, Pa (sets the spring and bending constants).
    pub youngs_modulus: f64,
    /// Poisson's ratio of the sheet (for the bending stiffness; the spring lattice itself has 1/3).
    #[serde(default = "default_membrane_poisson")]
    pub poisson_ratio: f64,
    /// Density of the sheet, kg/m^3 (latex: about 1000).
    pub density: f64,
    /// Damping ratio zeta of the spring dashpots, [0, 1].
    #[serde(default = "default_spring_damping")]
    pub spring_damping_ratio: f64,
    /// Scale of the bending stiffness relative to the plate value 12 D, [0, inf).
    #[serde(default = "one")]
    pub bending_scale: f64,
    /// Which side is evacuated.
    #[serde(default)]
    pub evacuated_side: EvacuatedSide,
    /// Name of the contact material of the triangles (a key of the scene's materials).
    pub material: String,
}

fn default_membrane_poisson() -> f64 {
    1.0 / 3.0
}
fn default_spring_damping() -> f64 {
    0.1
}
fn one() -> f64 {
    1.0
}

/// Spring constant of a triangular lattice representing a sheet of thickness `t` (m) and
/// Young's modulus `e` (Pa): `k = 3 t E / (2 sqrt 3)`, N/m (Kot et al. 2017; the paper's
/// `E = 2 sqrt(3) k / (3 t)`).
pub fn lattice_spring_constant(thickness: f64, youngs_modulus: f64) -> f64 {
    3.0 * thickness * youngs_modulus / (2.0 * 3f64.sqrt())
}

/// One distance spring.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Spring {
    /// Vertex indices.
    pub vertices: [u32; 2],
    /// Rest length, m.
    pub rest_length: f64,
    /// Dashpot coefficient, kg/s.
    pub damping: f64,
}

/// A vertex crossing a triangle of its own membrane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SelfIntersection {
    /// Index of the membrane in the world.
    pub membrane: usize,
    /// Step at which the crossing was seen.
    pub step: u64,
    /// The crossing vertex.
    pub vertex: usize,
    /// The crossed triangle.
    pub triangle: usize,
}

/// A vertex-triangle pair tracked for self-intersection: the side (+1/-1) the vertex was on
/// when its projection last fell inside the triangle (0: not yet seen inside).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub(crate) struct TrackedPair {
    pub vertex: u32,
    pub triangle: u32,
    pub side: i8,
}

/// A membrane: mass points, springs, hinges, triangles.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Membrane {
    /// Vertex positions, m.
    pub(crate) position: Vec<Vec3>,
    /// Vertex velocities, m/s.
    pub(crate) velocity: Vec<Vec3>,
    /// Force accumulated in the current step, N.
    pub(crate) force: Vec<Vec3>,
    pub(crate) mass: Vec<f64>,
    pub(crate) inv_mass: Vec<f64>,
    pub(crate) triangles: Vec<[u32; 3]>,
    pub(crate) springs: Vec<Spring>,
    pub(crate) spring_constant: f64,
    pub(crate) hinges: Vec<Hinge>,
    pub(crate) hinge_rest: Vec<f64>,
    pub(crate) bending_stiffness: f64,
    pub(crate) evacuated_side: EvacuatedSide,
    /// Pressure difference dp >= 0 (ambient minus evacuated side), Pa.
    pub(crate) pressure_difference: f64,
    pub(crate) material: MaterialId,
    /// Triangles incident to each vertex (excluded from its self-intersection tracking).
    pub(crate) vertex_triangles: Vec<Vec<u32>>,
    pub(crate) tracked: Vec<TrackedPair>,
    pub(crate) self_intersection: Option<SelfIntersection>,
    /// Triangles an object touched in the current step (set by the world's contact pass).
    pub(crate) sealed: Vec<bool>,
    /// No pressure load on triangles an object touches (an air-tight contact: suction).
    pub(crate) seal_object_contacts: bool,
}

impl Membrane {
    /// Builds a membrane from its spec; `material` is the resolved contact material of the
    /// triangles. `field` prefixes the names in errors (for example `membranes.outer`).
    pub fn new(
        spec: &MembraneSpec,
        material: MaterialId,
        field: &str,
    ) -> Result<Self, ConfigError> {
        let f = |name: &str| format!("{field}.{name}");
        crate::error::check_finite3(&f("center"), spec.center)?;
        check_positive(&f("radius"), spec.radius)?;
        check_range(
            &f("level"),
            spec.level as f64,
            0.0,
            false,
            MAX_LEVEL as f64,
            false,
            "[0, 6]",
        )?;
        check_positive(&f("thickness"), spec.thickness)?;
        check_positive(&f("youngs_modulus"), spec.youngs_modulus)?;
        check_range(
            &f("poisson_ratio"),
            spec.poisson_ratio,
            -1.0,
            true,
            0.5,
            true,
            "(-1, 0.5)",
        )?;
        check_positive(&f("density"), spec.density)?;
        check_range(
            &f("spring_damping_ratio"),
            spec.spring_damping_ratio,
            0.0,
            false,
            1.0,
            false,
            "[0, 1]",
        )?;
        crate::error::check_non_negative(&f("bending_scale"), spec.bending_scale)?;
        let mesh = icosphere(spec.level, Vec3::from(spec.center), spec.radius);
        let plate = spec.youngs_modulus * spec.thickness.powi(3)
            / (12.0 * (1.0 - spec.poisson_ratio * spec.poisson_ratio));
        Ok(Self::from_mesh(
            mesh,
            lattice_spring_constant(spec.thickness, spec.youngs_modulus),
            12.0 * plate * spec.bending_scale,
            spec.density * spec.thickness,
            spec.spring_damping_ratio,
            spec.evacuated_side,
            material,
        ))
    }

    /// Builds a membrane from a closed mesh: spring constant `k` (N/m), bending stiffness `k_b`
    /// (N m), areal density (kg/m^2), dashpot damping ratio. The mesh as given is the rest state.
    pub fn from_mesh(
        mesh: SphereMesh,
        spring_constant: f64,
        bending_stiffness: f64,
        areal_density: f64,
        damping_ratio: f64,
        evacuated_side: EvacuatedSide,
        material: MaterialId,
    ) -> Self {
        let n = mesh.vertices.len();
        let mut mass = vec![0.0; n];
        let mut vertex_triangles = vec![Vec::new(); n];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|v| mesh.vertices[v as usize]);
            let area = 0.5 * (b - a).cross(&(c - a)).norm();
            for &v in tri {
                mass[v as usize] += areal_density * area / 3.0;
                vertex_triangles[v as usize].push(t as u32);
            }
        }
        let springs = mesh
            .edges
            .iter()
            .map(|&[a, b]| {
                let (ma, mb) = (mass[a as usize], mass[b as usize]);
                Spring {
                    vertices: [a, b],
                    rest_length: (mesh.vertices[b as usize] - mesh.vertices[a as usize]).norm(),
                    damping: 2.0 * damping_ratio * (spring_constant * ma * mb / (ma + mb)).sqrt(),
                }
            })
            .collect();
        let hinge_rest = mesh
            .hinges
            .iter()
            .map(|h| sin_half_angle(&mesh.vertices, h))
            .collect();
        Membrane {
            velocity: vec![Vec3::zeros(); n],
            force: vec![Vec3::zeros(); n],
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            mass,
            position: mesh.vertices,
            triangles: mesh.triangles,
            springs,
            spring_constant,
            hinges: mesh.hinges,
            hinge_rest,
            bending_stiffness,
            evacuated_side,
            pressure_difference: 0.0,
            material,
            vertex_triangles,
            tracked: Vec::new(),
            self_intersection: None,
            sealed: Vec::new(),
            seal_object_contacts: false,
        }
    }

    /// Vertex positions, m.
    pub fn positions(&self) -> &[Vec3] {
        &self.position
    }

    /// Vertex velocities, m/s.
    pub fn velocities(&self) -> &[Vec3] {
        &self.velocity
    }

    /// Vertex forces of the last force evaluation (contacts, springs, bending, pressure), N.
    pub fn forces(&self) -> &[Vec3] {
        &self.force
    }

    /// Vertex masses, kg.
    pub fn masses(&self) -> &[f64] {
        &self.mass
    }

    /// Triangles (vertex indices, counter-clockwise from outside).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The distance springs.
    pub fn springs(&self) -> &[Spring] {
        &self.springs
    }

    /// Spring constant k, N/m.
    pub fn spring_constant(&self) -> f64 {
        self.spring_constant
    }

    /// Bending stiffness k_b, N m.
    pub fn bending_stiffness(&self) -> f64 {
        self.bending_stiffness
    }

    /// Contact material of the triangles.
    pub fn material(&self) -> MaterialId {
        self.material
    }

    /// Pressure difference across the membrane, Pa.
    pub fn pressure_difference(&self) -> f64 {
        self.pressure_difference
    }

    /// Which side is evacuated.
    pub fn evacuated_side(&self) -> EvacuatedSide {
        self.evacuated_side
    }

    /// The first self-intersection seen, if any.
    pub fn self_intersection(&self) -> Option<SelfIntersection> {
        self.self_intersection
    }

    /// The three corners of triangle `t`, m.
    #[inline]
    pub fn corners(&self, t: usize) -> [Vec3; 3] {
        self.triangles[t].map(|v| self.position[v as usize])
    }

    /// Velocity (m/s) and inverse point-impulse mass `sum_k w_k^2 / m_k` (1/kg) of the point
    /// with barycentric weights `w` on triangle `tri` (its vertex indices).
    #[inline]
    pub(crate) fn point_motion(&self, tri: [u32; 3], w: &[f64; 3]) -> (Vec3, f64) {
        let mut v = Vec3::zeros();
        let mut inv_m = 0.0;
        for k in 0..3 {
            let i = tri[k] as usize;
            v += self.velocity[i] * w[k];
            inv_m += w[k] * w[k] * self.inv_mass[i];
        }
        (v, inv_m)
    }

    /// Multiplies every vertex mass by `factor` (mass scaling, see
    /// [`crate::dem::DemWorld::scale_inertia`]); the dashpots are scaled by `sqrt(factor)` so
    /// each spring keeps its damping ratio. Pinned vertices stay pinned.
    pub(crate) fn scale_mass(&mut self, factor: f64) {
        for (m, inv) in self.mass.iter_mut().zip(&mut self.inv_mass) {
            *m *= factor;
            *inv /= factor;
        }
        let root = factor.sqrt();
        for s in &mut self.springs {
            s.damping *= root;
        }
    }

    /// Fixes vertices to a rigid mount: they keep their position (zero velocity, infinite mass:
    /// forces on them are taken by the mount). Indices out of range are an error naming the
    /// index; nothing is pinned then.
    pub fn pin(&mut self, vertices: &[usize]) -> Result<(), ConfigError> {
        for &v in vertices {
            crate::error::check_index("pinned vertex", v, self.position.len(), "[0, vertices)")?;
        }
        for &v in vertices {
            self.inv_mass[v] = 0.0;
            self.velocity[v] = Vec3::zeros();
        }
        Ok(())
    }

    /// Scales the vertex positions about `center` by `factor` (> 0) without changing the rest
    /// lengths: `factor > 1` pre-stretches the membrane (it then pulls inward with the tension
    /// of the strain `factor - 1`).
    pub fn stretch(&mut self, center: &Vec3, factor: f64) -> Result<(), ConfigError> {
        check_positive("stretch factor", factor)?;
        for x in &mut self.position {
            *x = center + (*x - center) * factor;
        }
        Ok(())
    }

    /// With `true`, the pressure difference does not load triangles a kinematic object touches:
    /// the contact is air-tight (the paper's roughened object lets the air in instead: `false`,
    /// the default, loads every triangle). Only the membrane's side is modelled: the load the
    /// triangles no longer carry is not put on the object, so an object's measured load lacks
    /// the suction of Δp over the sealed patch.
    pub fn set_sealed_object_contacts(&mut self, sealed: bool) {
        self.seal_object_contacts = sealed;
        self.sealed = vec![false; self.triangles.len()];
    }

    /// True for a vertex fixed by [`Membrane::pin`].
    pub fn is_pinned(&self, v: usize) -> bool {
        self.inv_mass[v] == 0.0
    }

    /// Sum of the forces the pinned vertices pass to the mount in the last force evaluation, N.
    pub fn mount_force(&self) -> Vec3 {
        (0..self.position.len())
            .filter(|&v| self.inv_mass[v] == 0.0)
            .map(|v| self.force[v])
            .sum()
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// Kinetic energy of the vertices, J.
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self
            .velocity
            .iter()
            .zip(&self.mass)
            .map(|(v, m)| m * v.norm_squared())
            .sum::<f64>()
    }

    /// Elastic energy of the springs, J.
    pub fn spring_energy(&self) -> f64 {
        self.springs
            .iter()
            .map(|s| {
                let [a, b] = s.vertices;
                let d = (self.position[b as usize] - self.position[a as usize]).norm();
                0.5 * self.spring_constant * (d - s.rest_length).powi(2)
            })
            .sum()
    }

    /// Mean engineering strain of the distance springs, (length − rest length) / rest length
    /// averaged over the springs (> 0: the membrane is stretched).
    pub fn mean_strain(&self) -> f64 {
        self.springs
            .iter()
            .map(|s| {
                let [a, b] = s.vertices;
                (self.position[b as usize] - self.position[a as usize]).norm() / s.rest_length - 1.0
            })
            .sum::<f64>()
            / self.springs.len().max(1) as f64
    }

    /// Makes the current shape the springs' rest state, lengths × `slack` (> 0): 1 leaves the
    /// membrane stress-free as it is, above 1 slack (a bag larger than its fill), below 1
    /// stretched. The bending rest angles are kept (the mesh as built).
    pub fn relax_springs(&mut self, slack: f64) -> Result<(), ConfigError> {
        check_positive("slack", slack)?;
        for s in &mut self.springs {
            let [a, b] = s.vertices;
            s.rest_length = slack * (self.position[b as usize] - self.position[a as usize]).norm();
        }
        Ok(())
    }

    /// Enclosed volume (divergence theorem over the triangles), m^3.
    pub fn volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|tri| {
                let [a, b, c] = tri.map(|v| self.position[v as usize]);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Centroid of the vertices, m.
    pub fn vertex_centroid(&self) -> Vec3 {
        self.position.iter().sum::<Vec3>() / self.position.len() as f64
    }

    /// Mean distance of the vertices from `center`, m.
    pub fn mean_radius(&self, center: &Vec3) -> f64 {
        self.position
            .iter()
            .map(|x| (x - center).norm())
            .sum::<f64>()
            / self.position.len() as f64
    }

    /// Generalised winding number of the closed surface around `p` (van Oosterom-Strackee solid
    /// angles): 1 inside, 0 outside, to rounding for a closed surface that does not cross itself.
    pub fn winding_number(&self, p: &Vec3) -> f64 {
        let mut omega = 0.0;
        for tri in &self.triangles {
            let [a, b, c] = tri.map(|v| self.position[v as usize] - p);
            let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
            let num = a.dot(&b.cross(&c));
            let den = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
            omega += 2.0 * num.atan2(den);
        }
        omega / (4.0 * std::f64::consts::PI)
    }

    /// Spring, bending and pressure forces added to the vertex force accumulators (the paper's
    /// step 4, with the pressure load of step 2).
    #[inline(always)]
    pub(crate) fn add_internal_forces(&mut self) {
        let mut force = std::mem::take(&mut self.force);
        self.add_elastic_forces(&mut force);
        self.add_pressure_forces(&mut force);
        self.force = force;
    }

    /// Adds the spring (with dashpot) and bending forces of the current state to `force`
    /// (one entry per vertex), N.
    #[inline(always)]
    pub(crate) fn add_elastic_forces(&self, force: &mut [Vec3]) {
        let (x, v) = (&self.position, &self.velocity);
        let k = self.spring_constant;
        for s in &self.springs {
            let [a, b] = s.vertices.map(|i| i as usize);
            let d = x[b] - x[a];
            let len = d.norm();
            if len == 0.0 {
                continue;
            }
            let n = d / len;
            let f = n * (k * (len - s.rest_length) + s.damping * (v[b] - v[a]).dot(&n));
            force[a] += f;
            force[b] -= f;
        }
        if self.bending_stiffness > 0.0 {
            add_bending_forces(
                x,
                &self.hinges,
                &self.hinge_rest,
                self.bending_stiffness,
                force,
            );
        }
    }

    /// Adds the pressure load `A dp` along each triangle's inward normal (outward when the
    /// outside is evacuated), a third to each corner, to `force`, N; sealed triangles carry none.
    #[inline(always)]
    pub(crate) fn add_pressure_forces(&self, force: &mut [Vec3]) {
        if self.pressure_difference == 0.0 {
            return;
        }
        let x = &self.position;
        // Outward normal N = (b - a) x (c - a) has |N| = 2 A, so A dp n = dp N / 2; a third
        // to each vertex.
        let sign = match self.evacuated_side {
            EvacuatedSide::Inside => -1.0,
            EvacuatedSide::Outside => 1.0,
        };
        let scale = sign * self.pressure_difference / 6.0;
        for (t, tri) in self.triangles.iter().enumerate() {
            if self.seal_object_contacts && self.sealed.get(t).copied().unwrap_or(false) {
                continue;
            }
            let [a, b, c] = tri.map(|i| i as usize);
            let f = (x[b] - x[a]).cross(&(x[c] - x[a])) * scale;
            force[a] += f;
            force[b] += f;
            force[c] += f;
        }
    }

    /// The cost of [`Membrane::add_elastic_forces`] in sphere-triangle candidate pairs, for
    /// balancing it against the contacts on another thread: (springs + 2 hinges) / 6, from a
    /// `perf record` of the full-fidelity gripper (level 3: 5760 springs and hinge units took
    /// 5.1 % of the samples, its 3600 candidate pairs 19.5 %). Measured before the hinges went
    /// into vector lanes (`bending::add_bending_forces`; the 1-thread step 5 % faster), and
    /// kept: the split decides the order of the vertex-force sums on two threads, so a new
    /// weight would change every committed 2-thread result in its last digits.
    pub(crate) fn elastic_work(&self) -> usize {
        (self.springs.len() + 2 * self.hinges.len()) / 6
    }

    /// Largest stable step of the spring network alone (explicit central differences): the
    /// Gershgorin bound `omega^2 <= max_v 2 sum_springs(v) k / m_min` gives `dt = 2 / omega`, s.
    pub fn critical_time_step(&self) -> f64 {
        let mut degree = vec![0usize; self.position.len()];
        for s in &self.springs {
            degree[s.vertices[0] as usize] += 1;
            degree[s.vertices[1] as usize] += 1;
        }
        let m_min = self.mass.iter().copied().fold(f64::INFINITY, f64::min);
        let d_max = degree.iter().copied().max().unwrap_or(0) as f64;
        if d_max == 0.0 {
            return f64::INFINITY;
        }
        2.0 / (2.0 * d_max * self.spring_constant / m_min).sqrt()
    }

    /// The smallest vertex mass, kg.
    pub fn min_vertex_mass(&self) -> f64 {
        self.mass.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Checks that the arrays fit each other and every index names a vertex or triangle there
    /// (a restored snapshot's membrane).
    pub(crate) fn check(&self) -> Result<(), String> {
        let nv = self.position.len();
        let nt = self.triangles.len();
        for (name, len) in [
            ("velocity", self.velocity.len()),
            ("force", self.force.len()),
            ("mass", self.mass.len()),
            ("inv_mass", self.inv_mass.len()),
            ("vertex_triangles", self.vertex_triangles.len()),
        ] {
            if len != nv {
                return Err(format!(
                    "membrane {name} has {len} entries for {nv} vertices"
                ));
            }
        }
        let vertex = |v: u32| (v as usize) < nv;
        if !self.triangles.iter().flatten().copied().all(vertex)
            || !self.springs.iter().flat_map(|s| s.vertices).all(vertex)
            || !self.hinges.iter().flatten().copied().all(vertex)
            || !self
                .tracked
                .iter()
                .all(|p| vertex(p.vertex) && (p.triangle as usize) < nt)
            || !self
                .vertex_triangles
                .iter()
                .flatten()
                .all(|&t| (t as usize) < nt)
        {
            return Err("membrane names a vertex or triangle it does not have".into());
        }
        if self.hinge_rest.len() != self.hinges.len() || self.sealed.len() > nt {
            return Err("membrane hinge or seal arrays do not fit its mesh".into());
        }
        Ok(())
    }

    /// Checks the vertex-triangle pairs for a change of side (the paper's self-intersection
    /// tracking). Records the first crossing at `step`.
    pub(crate) fn track_self_intersection(&mut self, step: u64, membrane: usize) {
        for pair in self.tracked.iter_mut() {
            let x = self.position[pair.vertex as usize];
            let [a, b, c] =
                self.triangles[pair.triangle as usize].map(|v| self.position[v as usize]);
            let Some(side) = side_if_above(&x, &a, &b, &c) else {
                continue;
            };
            if pair.side != 0 && side != pair.side && self.self_intersection.is_none() {
                self.self_intersection = Some(SelfIntersection {
                    membrane,
                    step,
                    vertex: pair.vertex as usize,
                    triangle: pair.triangle as usize,
                });
            }
            pair.side = side;
        }
    }
}

/// The side (+1 along the normal, -1 against) of `x` relative to triangle `(a, b, c)` if its
/// projection onto the triangle's plane lies inside the triangle; `None` otherwise.
pub(crate) fn side_if_above(x: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> Option<i8> {
    let n = (b - a).cross(&(c - a));
    let q = n.norm_squared();
    if q == 0.0 {
        return None;
    }
    let p = x - a;
    let h = p.dot(&n);
    // Barycentric coordinates of the projection.
    let wb = (p.cross(&(c - a))).dot(&n) / q;
    let wc = ((b - a).cross(&p)).dot(&n) / q;
    if wb < 0.0 || wc < 0.0 || wb + wc > 1.0 {
        return None;
    }
    Some(if h >= 0.0 { 1 } else { -1 })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> MembraneSpec {
        MembraneSpec {
            center: [0.0; 3],
            radius: 0.034,
            level: 3,
            thickness: 3e-4,
            youngs_modulus: 1.25e6,
            poisson_ratio: 0.33,
            density: 1000.0,
            spring_damping_ratio: 0.1,
            bending_scale: 1.0,
            evacuated_side: EvacuatedSide::Inside,
            material: "latex".into(),
        }
    }

    #[test]
    fn paper_spring_constant() {
        // Paper: k = 324.76 N/m for t = 0.3 mm and E = 1.25e6 Pa.
        let k = lattice_spring_constant(3e-4, 1.25e6);
        println!("k = {k} N/m (paper 324.76)");
        assert!((k - 324.76).abs() < 0.01);
    }

    #[test]
    fn level_three_membrane_has_the_papers_resolution_and_its_mass() {
        let m = Membrane::new(&spec(), 0, "membrane").unwrap();
        assert_eq!(m.positions().len(), 642);
        assert_eq!(m.triangles().len(), 1280);
        let sheet = 4.0 * std::f64::consts::PI * 0.034f64.powi(2) * 3e-4 * 1000.0;
        // The flat triangles cover slightly less than the sphere.
        let rel = (m.total_mass() - sheet) / sheet;
        println!("mass {} kg vs sheet {sheet} kg ({rel:e})", m.total_mass());
        assert!(rel < 0.0 && rel > -0.01);
    }

    #[test]
    fn relaxed_springs_make_the_current_shape_the_rest_state() {
        let mut m = Membrane::new(&spec(), 0, "membrane").unwrap();
        assert!(m.mean_strain().abs() < 1e-12);
        m.stretch(&Vec3::zeros(), 1.05).unwrap();
        println!("stretched by 5 %: mean strain {}", m.mean_strain());
        assert!((m.mean_strain() - 0.05).abs() < 1e-12);
        m.relax_springs(1.0).unwrap();
        assert!(m.mean_strain().abs() < 1e-12);
        m.add_internal_forces();
        let spring_free = m.force.iter().map(|f| f.norm()).fold(0.0, f64::max);
        println!("largest vertex force after relaxing: {spring_free:e} N");
        assert!(
            spring_free < 1e-9,
            "a uniform stretch keeps the hinge angles, so nothing is left"
        );
        // A slack bag: its springs are 10 % longer than the shape, so it is compressed.
        m.relax_springs(1.1).unwrap();
        assert!((m.mean_strain() - (1.0 / 1.1 - 1.0)).abs() < 1e-12);
        let e = m.relax_springs(-1.0).unwrap_err().to_string();
        assert!(e.contains("slack"), "{e}");
    }

    #[test]
    fn winding_number_separates_inside_from_outside() {
        let m = Membrane::new(&spec(), 0, "membrane").unwrap();
        for (p, w) in [
            (Vec3::zeros(), 1.0),
            (Vec3::new(0.03, 0.0, 0.01), 1.0),
            (Vec3::new(0.05, 0.0, 0.0), 0.0),
            (Vec3::new(0.0, -0.2, 0.1), 0.0),
        ] {
            assert!((m.winding_number(&p) - w).abs() < 1e-9, "{p:?}");
        }
    }

    #[test]
    fn internal_forces_of_the_rest_state_are_the_pressure_alone_and_sum_to_zero() {
        let mut m = Membrane::new(&spec(), 0, "membrane").unwrap();
        m.add_internal_forces();
        assert!(
            m.force.iter().all(|f| f.norm() < 1e-12),
            "rest state is force free"
        );
        m.pressure_difference = 9e4;
        m.add_internal_forces();
        let total: Vec3 = m.force.iter().sum();
        let inward: f64 = m
            .force
            .iter()
            .zip(&m.position)
            .map(|(f, x)| -f.dot(&x.normalize()))
            .sum();
        // Total inward load = dp * (area of the faceted surface), close to dp 4 pi r^2.
        let expect = 9e4 * 4.0 * std::f64::consts::PI * 0.034f64.powi(2);
        println!("net {total:?} N, inward {inward} N vs {expect} N");
        assert!(total.norm() < 1e-9 * expect);
        assert!((inward / expect - 1.0).abs() < 0.01);
    }

    #[test]
    fn a_sealed_triangle_carries_no_pressure_load() {
        let mut m = Membrane::new(&spec(), 0, "membrane").unwrap();
        m.pressure_difference = 9e4;
        m.add_internal_forces();
        let open: Vec<Vec3> = m.force.clone();
        m.set_sealed_object_contacts(true);
        m.sealed[7] = true;
        m.force.fill(Vec3::zeros());
        m.add_internal_forces();
        // The difference is exactly triangle 7's load dp A n, a third on each corner.
        let [a, b, c] = m.corners(7);
        let load = (b - a).cross(&(c - a)) * (-9e4 / 6.0);
        for (v, (f_open, f_sealed)) in open.iter().zip(&m.force).enumerate() {
            let expected = if m.triangles[7].contains(&(v as u32)) {
                load
            } else {
                Vec3::zeros()
            };
            assert!((f_open - f_sealed - expected).norm() < 1e-12, "vertex {v}");
        }
        println!(
            "sealed triangle 7: {:.4e} N per corner removed",
            load.norm()
        );
    }

    #[test]
    fn invalid_specs_name_the_field() {
        let mut s = spec();
        s.thickness = -1.0;
        let e = Membrane::new(&s, 0, "membranes.outer")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("membranes.outer.thickness") && e.contains("(0, inf)"),
            "{e}"
        );
        let mut s = spec();
        s.level = 9;
        let e = Membrane::new(&s, 0, "m").unwrap_err().to_string();
        assert!(e.contains("m.level") && e.contains("[0, 6]"), "{e}");
        let mut s = spec();
        s.center[1] = f64::NAN;
        assert!(Membrane::new(&s, 0, "m")
            .unwrap_err()
            .to_string()
            .contains("m.center[1]"));
    }
}
