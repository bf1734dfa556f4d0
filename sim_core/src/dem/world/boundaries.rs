//! Membranes and kinematic spheres inside the DEM world: the paper's five steps per time step.
//!
//! 1. The wall elements (triangles) take their corners and velocities from the vertices (they
//!    are read from the vertex arrays directly, so there is nothing to copy).
//! 2. Contacts of the triangles with spheres and kinematic spheres are found and evaluated with
//!    the Hertz-Mindlin law of the DEM core (a triangle is a flat body: `R* = r` of the sphere;
//!    its mass at the contact point is `1 / sum_k w_k^2 / m_k`, the point-impulse mass of three
//!    vertices joined by the barycentric weights `w_k`). The pressure loads are added here too.
//! 3. The force on a triangle goes to its vertices by the barycentric weights of the contact
//!    point ([`crate::membrane::triangle::spread`]), conserving force and torque.
//! 4. Spring and bending forces are added to the vertices.
//! 5. The vertices are integrated with the spheres (same velocity-Verlet step).
//!
//! A sphere near an edge or corner of the mesh is closest to the same point of several
//! triangles, or to the interior of one and the shared edge of the next; such an edge or corner
//! contact counts once, and not at all when a triangle that contains the point is nearer (see
//! `select_contacts`). Face contacts with several triangles (a sphere in a fold) all count.
//!
//! Candidate sphere-triangle pairs (within `r + skin`) and vertex-triangle pairs for the
//! self-intersection tracking (within `skin`) come from a hash grid of the triangles, rebuilt
//! when the spheres and vertices together may have moved a skin; a point outside a triangle's
//! bounding box grown by the reach skips the exact distance (half the builds' cost in the
//! coarse grip, README "Fidelity levels").

use serde::{Deserialize, Serialize};
use std::collections::HashMap;

use super::super::hertz_mindlin::{hertz_mindlin, ContactGeometry};
use super::super::isa::{isa_dispatch, Isa};
use super::super::kinematic::{KinematicSphere, SphereLoad};
use super::super::material::{ContactTable, MaterialId};
use super::super::parallel::{split_front, Team};
use super::super::Vec3;
use crate::membrane::triangle::{closest_point, spread, ClosestPoint, Feature};
use crate::membrane::{side_if_above, Membrane, TrackedPair};

/// Least boundary work (candidate pairs + [`Membrane::elastic_work`]) for which the sphere-side
/// contacts run on the thread team; below it they run on the calling thread, as on one thread.
/// A third fork-join per step costs more than it saves when the threads share their cores with
/// other work: `jamgrip grip --fidelity medium --threads 2` with one core busy took 198 s with
/// the split against 104-114 s without, while alone it took 25.7 s against 30.7 s. The full
/// level-3 bag (about 3600 pairs + 960) is above the bound, the medium recipe (about 830 pairs
/// + 240) below.
const PARALLEL_MIN_WORK: usize = 1500;

/// A candidate sphere-triangle pair with its contact history.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct TrianglePair {
    particle: u32,
    membrane: u16,
    triangle: u32,
    touching: bool,
    history: Vec3,
}

impl TrianglePair {
    fn key(&self) -> (u32, u16, u32) {
        (self.particle, self.membrane, self.triangle)
    }
}

/// One evaluated candidate of a contact group (one body against one membrane).
#[derive(Debug, Clone, Copy)]
struct Candidate {
    /// Index of the pair (or triangle) the candidate came from.
    slot: usize,
    triangle: u32,
    cp: ClosestPoint,
    distance: f64,
    active: bool,
}

/// What the boundary contacts measured in the last force evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct BoundaryStats {
    pub membrane_contacts: usize,
    pub object_contacts: usize,
    pub max_ratio: f64,
    pub max_ratio_particle: usize,
}

/// Sphere state the boundary contacts read.
pub(super) struct SphereView<'a> {
    pub position: &'a [Vec3],
    pub velocity: &'a [Vec3],
    pub angular_velocity: &'a [Vec3],
    pub radius: &'a [f64],
    pub inv_mass: &'a [f64],
    pub material: &'a [MaterialId],
}

/// Membranes and kinematic spheres with their contact state.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub(super) struct Boundaries {
    pub membranes: Vec<Membrane>,
    pub objects: Vec<KinematicSphere>,
    pub loads: Vec<SphereLoad>,
    pairs: Vec<TrianglePair>,
    /// Sphere-object histories and flags, `[i * objects + o]`.
    object_history: Vec<Vec3>,
    object_touching: Vec<bool>,
    /// Object-triangle histories and flags, `[o][triangle_offset[m] + t]`.
    object_triangle_history: Vec<Vec<Vec3>>,
    object_triangle_touching: Vec<Vec<bool>>,
    triangle_offset: Vec<usize>,
    /// Upper bounds of the distance spheres / vertices moved since the last list build, m.
    particle_bound: f64,
    vertex_bound: f64,
    pub builds: u64,
    /// Longest mesh edge at the last list build, m (infinite before the first).
    longest_edge: f64,
    #[serde(skip)]
    scratch: Vec<Candidate>,
    #[serde(skip)]
    slot_of: Vec<u32>,
    /// One per thread of the sphere-side contacts (see [`Boundaries::compute_forces`]).
    #[serde(skip)]
    tasks: Vec<TaskScratch>,
}

/// What one thread of the sphere-side contacts keeps from step to step, and what it measured.
#[derive(Debug, Clone, Default)]
struct TaskScratch {
    cands: Vec<Candidate>,
    slot_of: Vec<u32>,
    /// Forces of this task's contacts (and of the elastic forces, if it runs them) on each
    /// membrane's vertices, `[m][v]`, N.
    vertex_force: Vec<Vec<Vec3>>,
    /// Loads of this task's spheres on each object.
    loads: Vec<SphereLoad>,
    stats: BoundaryStats,
}

/// One thread's share of the sphere-side contacts: the spheres `first..first + force.len()`,
/// their triangle pairs, force and torque slots and object contact state.
struct SphereTask<'a> {
    first: usize,
    pairs: &'a mut [TrianglePair],
    force: &'a mut [Vec3],
    torque: &'a mut [Vec3],
    object_history: &'a mut [Vec3],
    object_touching: &'a mut [bool],
    scratch: &'a mut TaskScratch,
    /// Whether this task also adds the membranes' spring and bending forces.
    elastic: bool,
}

impl Boundaries {
    pub fn new(
        membranes: Vec<Membrane>,
        objects: Vec<KinematicSphere>,
        n_particles: usize,
    ) -> Self {
        let mut triangle_offset = Vec::with_capacity(membranes.len() + 1);
        let mut total = 0;
        for m in &membranes {
            triangle_offset.push(total);
            total += m.triangles.len();
        }
        triangle_offset.push(total);
        let n_obj = objects.len();
        Boundaries {
            loads: vec![SphereLoad::default(); n_obj],
            object_history: vec![Vec3::zeros(); n_particles * n_obj],
            object_touching: vec![false; n_particles * n_obj],
            object_triangle_history: vec![vec![Vec3::zeros(); total]; n_obj],
            object_triangle_touching: vec![vec![false; total]; n_obj],
            triangle_offset,
            membranes,
            objects,
            longest_edge: f64::INFINITY,
            ..Default::default()
        }
    }

    pub fn is_empty(&self) -> bool {
        self.membranes.is_empty() && self.objects.is_empty()
    }

    /// Step 5 for the vertices (`v += (F/m + g) kick`, `x += v drift`; pinned vertices stay) and
    /// the kinematic motion of the objects. Returns the first non-finite vertex as
    /// `(membrane, vertex, quantity)`.
    pub fn integrate(
        &mut self,
        kick: f64,
        drift: f64,
        gravity: Vec3,
    ) -> Option<(usize, usize, &'static str)> {
        let mut bad = None;
        let mut max_v2 = 0.0f64;
        for (k, m) in self.membranes.iter_mut().enumerate() {
            for i in 0..m.position.len() {
                if m.inv_mass[i] == 0.0 {
                    continue; // pinned to the mount
                }
                let v = m.velocity[i] + (m.force[i] * m.inv_mass[i] + gravity) * kick;
                let x = m.position[i] + v * drift;
                m.velocity[i] = v;
                m.position[i] = x;
                max_v2 = max_v2.max(v.norm_squared());
                if bad.is_none() {
                    if !v.iter().all(|c| c.is_finite()) {
                        bad = Some((k, i, "velocity"));
                    } else if !x.iter().all(|c| c.is_finite()) {
                        bad = Some((k, i, "position"));
                    }
                }
            }
        }
        self.vertex_bound += max_v2.sqrt() * drift;
        for o in &mut self.objects {
            o.center += o.velocity * drift;
        }
        bad
    }

    /// Records that the spheres moved at most `d` (m) this step.
    pub fn add_particle_motion(&mut self, d: f64) {
        self.particle_bound += d;
    }

    /// Rebuilds the candidate lists if spheres and vertices may have moved a skin (or `force`).
    pub fn update_lists(&mut self, position: &[Vec3], radius: &[f64], skin: f64, force: bool) {
        if self.membranes.is_empty() {
            return;
        }
        if !force && self.particle_bound + 2.0 * self.vertex_bound <= skin {
            return;
        }
        self.rebuild(position, radius, skin);
        self.particle_bound = 0.0;
        self.vertex_bound = 0.0;
        self.builds += 1;
    }

    fn rebuild(&mut self, position: &[Vec3], radius: &[f64], skin: f64) {
        let r_max = radius.iter().copied().fold(0.0, f64::max);
        let margin = r_max + skin;
        let mut longest = 0.0f64;
        for m in &self.membranes {
            for s in &m.springs {
                let [a, b] = s.vertices.map(|v| m.position[v as usize]);
                longest = longest.max((b - a).norm());
            }
        }
        self.longest_edge = longest;
        let cell = longest.max(margin).max(1e-9);
        let key = |x: &Vec3| -> [i64; 3] {
            [
                (x.x / cell).floor() as i64,
                (x.y / cell).floor() as i64,
                (x.z / cell).floor() as i64,
            ]
        };
        // Each triangle goes into every cell its box, grown by the margin, touches; a point then
        // only looks at its own cell.
        let mut grid: HashMap<[i64; 3], Vec<(u16, u32)>> = HashMap::new();
        let boxes = triangle_boxes(&self.membranes);
        for (mi, m) in self.membranes.iter().enumerate() {
            for t in 0..m.triangles.len() {
                let (lo, hi) = boxes[mi][t];
                let lo = lo.add_scalar(-margin);
                let hi = hi.add_scalar(margin);
                let (kl, kh) = (key(&lo), key(&hi));
                for x in kl[0]..=kh[0] {
                    for y in kl[1]..=kh[1] {
                        for z in kl[2]..=kh[2] {
                            grid.entry([x, y, z])
                                .or_default()
                                .push((mi as u16, t as u32));
                        }
                    }
                }
            }
        }
        let mut pairs = Vec::with_capacity(self.pairs.len().max(16));
        for (i, x) in position.iter().enumerate() {
            let Some(list) = grid.get(&key(x)) else {
                continue;
            };
            let reach = radius[i] + skin;
            for &(mi, t) in list {
                if !near_box(&boxes[mi as usize][t as usize], x, reach) {
                    continue;
                }
                let [a, b, c] = self.membranes[mi as usize].corners(t as usize);
                let d = (closest_point(x, &a, &b, &c).point - x).norm();
                if d < reach {
                    pairs.push(TrianglePair {
                        particle: i as u32,
                        membrane: mi,
                        triangle: t,
                        touching: false,
                        history: Vec3::zeros(),
                    });
                }
            }
        }
        // Cells list triangles in increasing (membrane, triangle) order, so `pairs` is sorted
        // like the old list; carry the histories over by a merge.
        let mut k = 0;
        for p in pairs.iter_mut() {
            while k < self.pairs.len() && self.pairs[k].key() < p.key() {
                k += 1;
            }
            if k < self.pairs.len() && self.pairs[k].key() == p.key() {
                p.touching = self.pairs[k].touching;
                p.history = self.pairs[k].history;
            }
        }
        self.pairs = pairs;

        // Vertex-triangle pairs for the self-intersection tracking.
        for (mi, m) in self.membranes.iter_mut().enumerate() {
            let mut tracked = Vec::new();
            for (v, x) in m.position.iter().enumerate() {
                let Some(list) = grid.get(&key(x)) else {
                    continue;
                };
                for &(mj, t) in list {
                    if mj as usize != mi
                        || !near_box(&boxes[mi][t as usize], x, skin)
                        || m.vertex_triangles[v].contains(&t)
                    {
                        continue;
                    }
                    let [a, b, c] = m.triangles[t as usize].map(|q| m.position[q as usize]);
                    if (closest_point(x, &a, &b, &c).point - x).norm() < skin {
                        let old = m
                            .tracked
                            .iter()
                            .find(|p| p.vertex == v as u32 && p.triangle == t)
                            .map_or(0, |p| p.side);
                        let side = side_if_above(x, &a, &b, &c).unwrap_or(old);
                        tracked.push(TrackedPair {
                            vertex: v as u32,
                            triangle: t,
                            side,
                        });
                    }
                }
            }
            m.tracked = tracked;
        }
    }

    /// Steps 1-4: evaluates every sphere-triangle, sphere-object and object-triangle contact
    /// (adding the sphere forces to `force`/`torque`), then the springs, hinges and pressure
    /// loads, and tracks self-intersection.
    ///
    /// The sphere-side contacts run on the `team`: the spheres are split into one contiguous
    /// range per thread, balanced by their triangle pairs. Each thread writes only its own
    /// spheres' slots and pair state, and the vertex forces into a buffer of its own; the buffers
    /// are summed in thread order, so the result is deterministic for a given thread count. With
    /// more than one thread the last also adds the springs and hinges (into its buffer), which
    /// take about as long as 960 pairs in the level-3 bag (`Membrane::elastic_work`). On
    /// one thread the sums run in the order of the sequential algorithm (contacts, object,
    /// springs, hinges, pressure), so its results do not depend on this split.
    #[allow(clippy::too_many_arguments)]
    pub fn compute_forces(
        &mut self,
        s: &SphereView,
        force: &mut [Vec3],
        torque: &mut [Vec3],
        table: &ContactTable,
        dt: f64,
        step: u64,
        team: &Team,
        isa: Isa,
    ) -> BoundaryStats {
        let n = s.position.len();
        let n_tasks = if self.pairs.len() + self.elastic_work() >= PARALLEL_MIN_WORK {
            team.size().max(1)
        } else {
            1
        };
        let elastic_on_team = n_tasks > 1;
        let bounds = self.split_spheres(n, n_tasks, elastic_on_team);
        let n_obj = self.objects.len();
        self.tasks.resize_with(n_tasks, TaskScratch::default);
        let mut work = Vec::with_capacity(n_tasks);
        let (mut pairs, mut f, mut t): (&mut [TrianglePair], &mut [Vec3], &mut [Vec3]) =
            (&mut self.pairs, force, torque);
        let mut oh: &mut [Vec3] = &mut self.object_history;
        let mut ot: &mut [bool] = &mut self.object_touching;
        for (k, scratch) in self.tasks.iter_mut().enumerate() {
            scratch
                .vertex_force
                .resize_with(self.membranes.len(), Vec::new);
            for (buf, m) in scratch.vertex_force.iter_mut().zip(&self.membranes) {
                buf.clear();
                buf.resize(m.position.len(), Vec3::zeros());
            }
            scratch.loads.clear();
            scratch.loads.resize(n_obj, SphereLoad::default());
            scratch.stats = BoundaryStats::default();
            let (lo, hi) = (bounds[k], bounds[k + 1]);
            let in_range = pairs.partition_point(|p| (p.particle as usize) < hi);
            work.push(SphereTask {
                first: lo,
                pairs: split_front(&mut pairs, in_range),
                force: split_front(&mut f, hi - lo),
                torque: split_front(&mut t, hi - lo),
                object_history: split_front(&mut oh, (hi - lo) * n_obj),
                object_touching: split_front(&mut ot, (hi - lo) * n_obj),
                scratch,
                elastic: elastic_on_team && k == n_tasks - 1,
            });
        }
        let (membranes, objects) = (&self.membranes, &self.objects);
        team.map(work, &|task: SphereTask| {
            sphere_task(isa, task, s, membranes, objects, table, dt)
        });

        // Sums in thread order: the first buffer becomes the vertex forces as it is.
        let mut stats = BoundaryStats::default();
        let (first, rest) = self.tasks.split_at_mut(1);
        for (mi, m) in self.membranes.iter_mut().enumerate() {
            std::mem::swap(&mut m.force, &mut first[0].vertex_force[mi]);
            for task in rest.iter() {
                for (f, g) in m.force.iter_mut().zip(&task.vertex_force[mi]) {
                    *f += *g;
                }
            }
        }
        self.loads.copy_from_slice(&first[0].loads);
        stats.merge(&first[0].stats);
        for task in rest.iter() {
            stats.merge(&task.stats);
            for (load, part) in self.loads.iter_mut().zip(&task.loads) {
                load.merge(part);
            }
        }
        self.object_triangle_contacts(table, dt, &mut stats);
        for (mi, m) in self.membranes.iter_mut().enumerate() {
            if m.seal_object_contacts {
                let base = self.triangle_offset[mi];
                for t in 0..m.triangles.len() {
                    m.sealed[t] = self.object_triangle_touching.iter().any(|o| o[base + t]);
                }
            }
            if elastic_on_team {
                let mut force = std::mem::take(&mut m.force);
                m.add_pressure_forces(&mut force);
                m.force = force;
            } else {
                internal_forces(isa, m);
            }
        }
        for (k, m) in self.membranes.iter_mut().enumerate() {
            m.track_self_intersection(step, k);
        }
        stats
    }

    /// The membranes' spring and hinge work in candidate pairs ([`Membrane::elastic_work`]).
    fn elastic_work(&self) -> usize {
        self.membranes.iter().map(Membrane::elastic_work).sum()
    }

    /// Bounds `b_0 = 0 <= b_1 <= ... <= b_tasks = n` of the sphere ranges of the threads:
    /// each range holds the whole pair list of its spheres, and the ranges hold about equal
    /// work, counted in pairs, the last thread's elastic forces included if `elastic`.
    fn split_spheres(&self, n: usize, tasks: usize, elastic: bool) -> Vec<usize> {
        let pairs = self.pairs.len();
        let extra = if elastic { self.elastic_work() } else { 0 };
        let total = pairs + extra;
        let mut bounds = Vec::with_capacity(tasks + 1);
        bounds.push(0);
        for k in 1..tasks {
            let target = (k * total).div_ceil(tasks);
            let b = if target < pairs {
                self.pairs[target].particle as usize
            } else {
                n
            };
            bounds.push(b.max(*bounds.last().expect("b_0")));
        }
        bounds.push(n);
        bounds
    }

    fn object_triangle_contacts(
        &mut self,
        table: &ContactTable,
        dt: f64,
        stats: &mut BoundaryStats,
    ) {
        let mut cands = std::mem::take(&mut self.scratch);
        let mut slot_of = std::mem::take(&mut self.slot_of);
        for (o, obj) in self.objects.iter().enumerate() {
            let load = &mut self.loads[o];
            for (mi, m) in self.membranes.iter_mut().enumerate() {
                let base = self.triangle_offset[mi];
                let history = &mut self.object_triangle_history[o][base..];
                let touching = &mut self.object_triangle_touching[o][base..];
                cands.clear();
                // No point of a triangle is farther from its first corner than its longest
                // edge, which is at most the longest at the last build plus twice the vertices'
                // motion since.
                let far = obj.radius + self.longest_edge + 2.0 * self.vertex_bound;
                for t in 0..m.triangles.len() {
                    let first = m.position[m.triangles[t][0] as usize];
                    if (first - obj.center).norm_squared() > far * far {
                        touching[t] = false;
                        continue;
                    }
                    let [a, b, c] = m.corners(t);
                    // Cheap rejection: a triangle wholly farther than the radius.
                    let reach =
                        obj.radius + (b - a).norm_squared().max((c - a).norm_squared()).sqrt();
                    if (a - obj.center).norm_squared() > reach * reach {
                        touching[t] = false;
                        continue;
                    }
                    let cp = closest_point(&obj.center, &a, &b, &c);
                    let distance = (cp.point - obj.center).norm();
                    cands.push(Candidate {
                        slot: t,
                        triangle: t as u32,
                        cp,
                        distance,
                        active: distance < obj.radius,
                    });
                }
                for cand in cands.iter().filter(|c| c.active) {
                    stats.max_ratio = stats.max_ratio.max(1.0 - cand.distance / obj.radius);
                }
                select_contacts(&mut cands, m, &mut slot_of);
                let c = *table.get(obj.material, m.material);
                for cand in cands.iter() {
                    let t = cand.slot;
                    if !cand.active {
                        touching[t] = false;
                        continue;
                    }
                    if !touching[t] {
                        history[t] = Vec3::zeros();
                        touching[t] = true;
                    }
                    let tri = m.triangles[t];
                    let w = cand.cp.weights;
                    // Normal from the object (body i) to the triangle (body j).
                    let n = (cand.cp.point - obj.center) / cand.distance;
                    let (v_tri, inv_m_tri) = m.point_motion(tri, &w);
                    let overlap = obj.radius - cand.distance;
                    let geom = ContactGeometry {
                        overlap,
                        normal: n,
                        reduced_radius: obj.radius,
                        // A triangle of pinned vertices is fixed like the kinematic object:
                        // its damping then uses the object's mass scale (radius^3 rho).
                        reduced_mass: if inv_m_tri > 0.0 {
                            1.0 / inv_m_tri
                        } else {
                            table.material(obj.material).density * obj.radius.powi(3)
                        },
                        relative_velocity: v_tri - obj.velocity,
                    };
                    let cf = hertz_mindlin(&c, &geom, &mut history[t], dt);
                    load.add_contact(&n, cf.force_on_i, cf.tangential_on_i, cf.normal_force);
                    load.torque += n.cross(&cf.tangential_on_i) * obj.radius;
                    spread(&-cf.force_on_i, &w, tri, &mut m.force);
                    stats.object_contacts += 1;
                }
            }
        }
        self.scratch = cands;
        self.slot_of = slot_of;
    }

    /// Kinetic energy of all vertices, J.
    pub fn kinetic_energy(&self) -> f64 {
        self.membranes.iter().map(Membrane::kinetic_energy).sum()
    }

    /// Heap bytes of the contact state.
    /// Checks that the contact state fits `n` spheres and `materials` materials (a restored
    /// snapshot's boundaries).
    pub fn check(&self, n: usize, materials: usize) -> Result<(), String> {
        let (n_obj, n_mem) = (self.objects.len(), self.membranes.len());
        for m in &self.membranes {
            m.check()?;
            if m.material as usize >= materials {
                return Err(format!(
                    "membrane material {} is not in the table",
                    m.material
                ));
            }
        }
        if let Some(o) = self
            .objects
            .iter()
            .find(|o| o.material as usize >= materials)
        {
            return Err(format!(
                "object material {} is not in the table",
                o.material
            ));
        }
        let total: usize = self.membranes.iter().map(|m| m.triangles.len()).sum();
        let offsets_fit = self.triangle_offset.len() == n_mem + 1
            && self.triangle_offset.last() == Some(&total)
            && self.membranes.iter().enumerate().all(|(k, m)| {
                self.triangle_offset[k + 1] - self.triangle_offset[k] == m.triangles.len()
            });
        if !offsets_fit
            || self.loads.len() != n_obj
            || self.object_history.len() != n * n_obj
            || self.object_touching.len() != n * n_obj
            || self.object_triangle_history.len() != n_obj
            || self.object_triangle_touching.len() != n_obj
            || self
                .object_triangle_history
                .iter()
                .any(|h| h.len() != total)
            || self
                .object_triangle_touching
                .iter()
                .any(|h| h.len() != total)
        {
            return Err("object contact state does not fit the spheres and triangles".into());
        }
        let pair_fits = |p: &TrianglePair| {
            (p.particle as usize) < n
                && self
                    .membranes
                    .get(p.membrane as usize)
                    .is_some_and(|m| (p.triangle as usize) < m.triangles.len())
        };
        if !self.pairs.iter().all(pair_fits)
            || self.pairs.windows(2).any(|w| w[0].key() > w[1].key())
        {
            return Err("sphere-triangle pairs do not fit the spheres and membranes".into());
        }
        Ok(())
    }

    pub fn heap_bytes(&self) -> usize {
        self.pairs.capacity() * std::mem::size_of::<TrianglePair>()
            + self.object_history.capacity() * std::mem::size_of::<Vec3>()
            + self.object_touching.capacity()
    }
}

impl BoundaryStats {
    /// Adds `other`'s counts; keeps the larger overlap (the earlier one on a tie).
    fn merge(&mut self, other: &BoundaryStats) {
        self.membrane_contacts += other.membrane_contacts;
        self.object_contacts += other.object_contacts;
        if other.max_ratio > self.max_ratio {
            self.max_ratio = other.max_ratio;
            self.max_ratio_particle = other.max_ratio_particle;
        }
    }
}

isa_dispatch! {
    /// One task's sphere-triangle and sphere-object contacts (and the membranes' spring and
    /// hinge forces if it has them), compiled for `isa`.
    fn sphere_task = sphere_task_body(
        task: SphereTask, s: &SphereView, membranes: &[Membrane], objects: &[KinematicSphere],
        table: &ContactTable, dt: f64
    ) -> ()
}

isa_dispatch! {
    /// A membrane's spring, hinge and pressure forces, compiled for `isa`.
    fn internal_forces = internal_forces_body(m: &mut Membrane) -> ()
}

#[inline(always)]
fn internal_forces_body(m: &mut Membrane) {
    m.add_internal_forces();
}

#[inline(always)]
fn sphere_task_body(
    task: SphereTask,
    s: &SphereView,
    membranes: &[Membrane],
    objects: &[KinematicSphere],
    table: &ContactTable,
    dt: f64,
) {
    let SphereTask {
        first,
        pairs,
        force,
        torque,
        object_history,
        object_touching,
        scratch,
        elastic,
    } = task;
    sphere_triangle_contacts(
        s, membranes, first, pairs, force, torque, scratch, table, dt,
    );
    sphere_object_contacts(
        s,
        objects,
        first,
        force,
        torque,
        object_history,
        object_touching,
        scratch,
        table,
        dt,
    );
    if elastic {
        for (m, buf) in membranes.iter().zip(scratch.vertex_force.iter_mut()) {
            m.add_elastic_forces(buf);
        }
    }
}

/// The sphere-triangle contacts of `pairs` (sorted by sphere, then membrane, then triangle;
/// every sphere in `first..first + force.len()`): forces on the spheres into `force`/`torque`
/// (indexed from `first`), on the vertices into the task's buffers.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn sphere_triangle_contacts(
    s: &SphereView,
    membranes: &[Membrane],
    first: usize,
    pairs: &mut [TrianglePair],
    force: &mut [Vec3],
    torque: &mut [Vec3],
    scratch: &mut TaskScratch,
    table: &ContactTable,
    dt: f64,
) {
    let TaskScratch {
        cands,
        slot_of,
        vertex_force,
        stats,
        ..
    } = scratch;
    let mut start = 0;
    while start < pairs.len() {
        let (pi, mi) = (pairs[start].particle, pairs[start].membrane);
        let mut end = start;
        while end < pairs.len() && pairs[end].particle == pi && pairs[end].membrane == mi {
            end += 1;
        }
        let i = pi as usize;
        let m = &membranes[mi as usize];
        let vertex_force = &mut vertex_force[mi as usize];
        let (xi, ri) = (s.position[i], s.radius[i]);
        cands.clear();
        for (slot, p) in pairs[start..end].iter().enumerate() {
            let [a, b, c] = m.corners(p.triangle as usize);
            let cp = closest_point(&xi, &a, &b, &c);
            let distance = (cp.point - xi).norm();
            cands.push(Candidate {
                slot: start + slot,
                triangle: p.triangle,
                cp,
                distance,
                active: distance < ri,
            });
        }
        for cand in cands.iter().filter(|c| c.active) {
            let ratio = (ri - cand.distance) / ri;
            if ratio > stats.max_ratio {
                stats.max_ratio = ratio;
                stats.max_ratio_particle = i;
            }
        }
        select_contacts(cands, m, slot_of);
        let c = *table.get(s.material[i], m.material);
        for cand in cands.iter() {
            let pair = &mut pairs[cand.slot];
            if !cand.active {
                pair.touching = false;
                continue;
            }
            if !pair.touching {
                pair.history = Vec3::zeros();
                pair.touching = true;
            }
            let tri = m.triangles[cand.triangle as usize];
            let w = cand.cp.weights;
            let n = (cand.cp.point - xi) / cand.distance;
            let (v_tri, inv_m_tri) = m.point_motion(tri, &w);
            let rel = v_tri - s.velocity[i] - (s.angular_velocity[i] * ri).cross(&n);
            let overlap = ri - cand.distance;
            let geom = ContactGeometry {
                overlap,
                normal: n,
                reduced_radius: ri,
                reduced_mass: 1.0 / (s.inv_mass[i] + inv_m_tri),
                relative_velocity: rel,
            };
            let cf = hertz_mindlin(&c, &geom, &mut pair.history, dt);
            force[i - first] += cf.force_on_i;
            torque[i - first] += n.cross(&cf.tangential_on_i) * ri;
            spread(&-cf.force_on_i, &w, tri, vertex_force);
            stats.membrane_contacts += 1;
        }
        start = end;
    }
}

/// The contacts of the spheres `first..first + force.len()` with the kinematic spheres: forces
/// into `force`/`torque` (indexed from `first`), loads into the task's.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn sphere_object_contacts(
    s: &SphereView,
    objects: &[KinematicSphere],
    first: usize,
    force: &mut [Vec3],
    torque: &mut [Vec3],
    history: &mut [Vec3],
    touching: &mut [bool],
    scratch: &mut TaskScratch,
    table: &ContactTable,
    dt: f64,
) {
    let n_obj = objects.len();
    let stats = &mut scratch.stats;
    for (o, obj) in objects.iter().enumerate() {
        if !obj.touches_spheres {
            // Its flags stay clear (they start clear and nothing sets them).
            continue;
        }
        let load = &mut scratch.loads[o];
        for k in 0..force.len() {
            let i = first + k;
            let d = obj.center - s.position[i];
            let (ri, big_r) = (s.radius[i], obj.radius);
            let rs = ri + big_r;
            let slot = k * n_obj + o;
            let dist2 = d.norm_squared();
            if dist2 >= rs * rs {
                touching[slot] = false;
                continue;
            }
            if !touching[slot] {
                history[slot] = Vec3::zeros();
                touching[slot] = true;
            }
            let dist = dist2.sqrt();
            let n = d / dist;
            let overlap = rs - dist;
            let rel = obj.velocity - s.velocity[i] - (s.angular_velocity[i] * ri).cross(&n);
            let geom = ContactGeometry {
                overlap,
                normal: n,
                reduced_radius: ri * big_r / rs,
                reduced_mass: 1.0 / s.inv_mass[i],
                relative_velocity: rel,
            };
            let c = table.get(s.material[i], obj.material);
            let cf = hertz_mindlin(c, &geom, &mut history[slot], dt);
            force[k] += cf.force_on_i;
            torque[k] += n.cross(&cf.tangential_on_i) * ri;
            // n points from the sphere to the object, so the contact lies at -n from its centre.
            load.add_contact(&-n, -cf.force_on_i, -cf.tangential_on_i, cf.normal_force);
            load.torque += n.cross(&cf.tangential_on_i) * big_r;
            stats.object_contacts += 1;
            let ratio = overlap / ri.min(big_r);
            if ratio > stats.max_ratio {
                stats.max_ratio = ratio;
                stats.max_ratio_particle = i;
            }
        }
    }
}

/// `[m][t]`: the axis-aligned bounding box `(lo, hi)` of triangle `t` of membrane `m`.
fn triangle_boxes(membranes: &[Membrane]) -> Vec<Vec<(Vec3, Vec3)>> {
    membranes
        .iter()
        .map(|m| {
            (0..m.triangles.len())
                .map(|t| {
                    let [a, b, c] = m.corners(t);
                    (a.inf(&b).inf(&c), a.sup(&b).sup(&c))
                })
                .collect()
        })
        .collect()
}

/// Whether `x` lies in the box `(lo, hi)` grown by `reach` (m): a point within `reach` of a
/// triangle always does, so a point outside is farther, and the exact distance is not needed.
#[inline]
fn near_box((lo, hi): &(Vec3, Vec3), x: &Vec3, reach: f64) -> bool {
    (0..3).all(|k| x[k] >= lo[k] - reach && x[k] <= hi[k] + reach)
}

/// Decides which overlapping candidates of one body against one membrane are contacts. A face
/// contact always counts. An edge or corner contact is redundant when another overlapping
/// triangle sharing that edge or corner (so containing the same point) is at least as close:
/// that triangle's contact already pushes the body away from the shared edge or corner; equal
/// distances keep the lowest triangle, so a point shared by several triangles counts once. An
/// edge or corner elsewhere (a fold or a spike of the membrane pressed between spheres) still
/// counts. `slot_of` is scratch of one entry per triangle, `u32::MAX` on entry and on return.
#[inline(always)]
fn select_contacts(cands: &mut [Candidate], m: &Membrane, slot_of: &mut Vec<u32>) {
    slot_of.resize(m.triangles.len(), u32::MAX);
    for (k, c) in cands.iter().enumerate() {
        if c.active {
            slot_of[c.triangle as usize] = k as u32;
        }
    }
    for k in 0..cands.len() {
        if !cands[k].active {
            continue;
        }
        let tri = m.triangles[cands[k].triangle as usize];
        let shared: &[u32] = match cands[k].cp.feature {
            Feature::Face => continue,
            Feature::Vertex(v) => &tri[v as usize..v as usize + 1],
            Feature::Edge(opposite) => {
                let o = opposite as usize;
                &[tri[(o + 1) % 3], tri[(o + 2) % 3]][..]
            }
        };
        let d = cands[k].distance;
        let redundant = m.vertex_triangles[shared[0] as usize].iter().any(|&t| {
            let j = slot_of[t as usize];
            if j == u32::MAX || j as usize == k {
                return false;
            }
            // For an edge, the triangle must hold both of its vertices.
            if shared.len() == 2 && !m.triangles[t as usize].contains(&shared[1]) {
                return false;
            }
            let c = &cands[j as usize];
            c.active && (c.distance < d || (c.distance == d && c.triangle < cands[k].triangle))
        });
        if redundant {
            cands[k].active = false;
        }
    }
    for c in cands.iter() {
        slot_of[c.triangle as usize] = u32::MAX;
    }
    // A zero distance has no normal: the centre lies on the membrane, far outside the valid
    // range of the law; it is left out here and reported by the overlap statistics.
    for c in cands.iter_mut() {
        if c.active && c.distance <= 0.0 {
            c.active = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::membrane::{EvacuatedSide, MembraneSpec};

    fn boundaries_with_pairs(particles: &[u32]) -> Boundaries {
        let spec = MembraneSpec {
            center: [0.0; 3],
            radius: 0.04,
            level: 3,
            thickness: 3e-4,
            youngs_modulus: 1.25e6,
            poisson_ratio: 0.33,
            density: 1000.0,
            spring_damping_ratio: 0.3,
            bending_scale: 1.0,
            evacuated_side: EvacuatedSide::Inside,
            material: "latex".into(),
        };
        let m = Membrane::new(&spec, 1, "bag").expect("membrane");
        let mut b = Boundaries::new(vec![m], vec![], 100);
        b.pairs = particles
            .iter()
            .enumerate()
            .map(|(t, &p)| TrianglePair {
                particle: p,
                membrane: 0,
                triangle: t as u32,
                touching: false,
                history: Vec3::zeros(),
            })
            .collect();
        b
    }

    /// The sphere ranges cover every sphere once, keep each sphere's pairs together and share
    /// the pairs (and the elastic work) about evenly.
    #[test]
    fn sphere_ranges_cover_all_spheres_and_balance_the_pairs() {
        // Spheres 10..90, 30 pairs each, and a crowd of 40 more pairs on sphere 50.
        let mut owners: Vec<u32> = (10..90).flat_map(|p| [p; 30]).collect();
        let at = owners.iter().position(|&p| p == 50).expect("sphere 50");
        owners.splice(at..at, [50; 40]);
        let b = boundaries_with_pairs(&owners);
        let elastic = b.membranes[0].elastic_work();
        for (tasks, with_elastic) in [(1, false), (2, false), (2, true), (3, true), (8, true)] {
            let bounds = b.split_spheres(100, tasks, with_elastic);
            assert_eq!(bounds.len(), tasks + 1);
            assert_eq!((bounds[0], bounds[tasks]), (0, 100));
            assert!(bounds.windows(2).all(|w| w[0] <= w[1]), "{bounds:?}");
            let work: Vec<usize> = bounds
                .windows(2)
                .enumerate()
                .map(|(k, w)| {
                    let pairs = owners
                        .iter()
                        .filter(|&&p| (w[0]..w[1]).contains(&(p as usize)))
                        .count();
                    pairs
                        + if with_elastic && k == tasks - 1 {
                            elastic
                        } else {
                            0
                        }
                })
                .collect();
            let total: usize = work.iter().sum();
            println!("{tasks} tasks (elastic {with_elastic}): bounds {bounds:?}, work {work:?}");
            assert_eq!(total, owners.len() + if with_elastic { elastic } else { 0 });
            // Ranges split only between spheres, so a share is off by at most the largest
            // sphere's pairs (70 on sphere 50), or holds the elastic work alone.
            let even = total / tasks;
            for &w in &work {
                assert!(w <= even + 71 || w == elastic, "{work:?}");
            }
        }
    }
}
