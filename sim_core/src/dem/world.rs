//! The DEM world and its step.

mod boundaries;
mod pair_kernel;

use serde::{Deserialize, Serialize};
use std::ops::Range;

use boundaries::{Boundaries, SphereView};

use super::hertz_mindlin::hertz_elastic_energy;
use super::isa::{isa_dispatch, Isa, VectorInstructions};
use super::kinematic::{KinematicSphere, SphereLoad};
use super::material::{ContactTable, MaterialId};
use super::neighbors::{NeighborList, SpatialOrder};
use super::parallel::{split_front, Team};
use super::particles::Particles;
use super::timestep::{hertz_contact_time, time_step_limits, SphereClass, TimeStepLimits};
use super::walls::PlaneWall;
use super::Vec3;
use crate::error::{check_positive, check_range, ConfigError, SimError};
use crate::membrane::{Membrane, SelfIntersection};

/// What the world does when an overlap exceeds [`DemSettings::max_overlap_ratio`] or a membrane
/// crosses itself (the two invalid-regime detections).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum OverlapPolicy {
    /// Record the first event in [`Diagnostics::invalid_overlap`] (or
    /// [`Diagnostics::self_intersection`]) and go on (the run is flagged).
    #[default]
    Flag,
    /// Stop with [`SimError::InvalidOverlap`] (or [`SimError::SelfIntersection`]).
    Stop,
}

/// Settings of a DEM world (plain data; validated by [`DemWorld::new`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemSettings {
    /// Time step, s. `None` takes the default step (a fraction of the critical step).
    pub time_step: Option<f64>,
    /// Run even if the time step is above the critical step.
    pub force_time_step: bool,
    /// Gravitational acceleration, m/s^2.
    pub gravity: Vec3,
    /// Neighbour-list skin, m: the skin of the cell search's candidate list. Valid: (0, inf).
    pub skin: f64,
    /// Skin of the contact list that the force kernel walks, filtered from the candidates, m
    /// (see [`super::neighbors`]). `None`: [`DemSettings::DEFAULT_CONTACT_SKIN_FRACTION`] of
    /// `skin`. Valid: (0, skin]; equal to `skin` gives a one-level list. The state does not
    /// depend on it; the speed does.
    pub contact_skin: Option<f64>,
    /// Largest overlap / radius inside the contact law's valid range. Default 0.1.
    pub max_overlap_ratio: f64,
    /// What an overlap beyond `max_overlap_ratio` does.
    pub overlap_policy: OverlapPolicy,
    /// Characteristic impact speed for the Hertz contact time, m/s. Default 1.
    pub impact_velocity: f64,
    /// Worker threads for the force computation. Results are bit-identical for a fixed count.
    pub threads: usize,
    /// Divergence detector: the largest rise of the total mechanical energy
    /// ([`DemWorld::total_energy`]) over its value at build, J, before the run stops with
    /// [`SimError::EnergyGrowth`]. `None`: off. Only for worlds whose energy cannot rise
    /// physically (no membranes, no kinematic spheres: the contacts dissipate, walls are fixed).
    /// Valid: (0, inf).
    pub energy_growth_limit: Option<f64>,
    /// Steps between two energy checks of the divergence detector (checked when a `run` ends,
    /// once at least this many steps have passed). Valid: >= 1.
    pub energy_check_every: u64,
    /// Renumber the spheres in [`DemSettings::spatial_order`] every this many cell searches
    /// (0: never); sphere `i` of [`DemWorld::particles`] is then the one with original index
    /// `particles().id[i]`.
    pub spatial_sort_every: u64,
    /// The order of that renumbering. Default [`SpatialOrder::Morton`].
    #[serde(default)]
    pub spatial_order: SpatialOrder,
    /// Instruction sets the hot loops may use ([`super::isa`]). The state does not depend on it,
    /// bit for bit; the speed does.
    pub vector_instructions: VectorInstructions,
}

impl DemSettings {
    /// The contact skin when [`DemSettings::contact_skin`] is `None`, as a fraction of the skin.
    pub const DEFAULT_CONTACT_SKIN_FRACTION: f64 = 0.125;

    /// The contact-list skin in effect, m.
    pub fn contact_skin(&self) -> f64 {
        self.contact_skin
            .unwrap_or(Self::DEFAULT_CONTACT_SKIN_FRACTION * self.skin)
    }
}

impl Default for DemSettings {
    fn default() -> Self {
        DemSettings {
            time_step: None,
            force_time_step: false,
            gravity: Vec3::new(0.0, 0.0, -9.81),
            skin: 0.0008,
            contact_skin: None,
            max_overlap_ratio: 0.1,
            overlap_policy: OverlapPolicy::Flag,
            impact_velocity: 1.0,
            threads: 1,
            energy_growth_limit: None,
            energy_check_every: 100,
            spatial_sort_every: 0,
            spatial_order: SpatialOrder::Morton,
            vector_instructions: VectorInstructions::Auto,
        }
    }
}

/// An overlap beyond the valid range of the contact law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OverlapEvent {
    /// Step at which it was seen.
    pub step: u64,
    /// One of the spheres of the contact.
    pub particle: usize,
    /// Overlap divided by the smaller radius.
    pub ratio: f64,
}

/// What the last step measured, and the first invalid-regime event.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Diagnostics {
    /// Sphere-sphere contacts (overlap > 0) in the last force evaluation.
    pub contacts: usize,
    /// Sphere-wall contacts in the last force evaluation.
    pub wall_contacts: usize,
    /// Sphere-triangle contacts in the last force evaluation.
    pub membrane_contacts: usize,
    /// Contacts of the kinematic spheres (with spheres and triangles) in the last evaluation.
    pub object_contacts: usize,
    /// Largest overlap / smaller radius in the last force evaluation (every kind of contact).
    pub max_overlap_ratio: f64,
    /// Largest overlap ratio seen since the world was built.
    pub peak_overlap_ratio: f64,
    /// The first overlap beyond the valid range, if any.
    pub invalid_overlap: Option<OverlapEvent>,
    /// Contact-list builds so far (filter passes, each cell search included).
    pub neighbor_builds: u64,
    /// Cell searches (candidate-list builds) so far.
    pub neighbor_searches: u64,
    /// Builds of the sphere-triangle candidate lists so far.
    pub membrane_list_builds: u64,
    /// The first membrane self-intersection, if any.
    pub self_intersection: Option<SelfIntersection>,
}

/// Per-chunk output of the contact kernel.
#[derive(Debug, Clone, Copy, Default)]
struct KernelStats {
    contacts: usize,
    wall_contacts: usize,
    max_ratio: f64,
    max_ratio_particle: usize,
}

/// A force and torque on a sphere outside the chunk that computed it, applied after the
/// parallel kernel in chunk order (so the sums stay deterministic).
type Overflow = Vec<(u32, Vec3, Vec3)>;

/// A DEM world: spheres, plane walls and their contacts.
pub struct DemWorld {
    particles: Particles,
    walls: Vec<PlaneWall>,
    /// Tangential history of sphere-wall contacts, `[i * walls.len() + w]`, m.
    wall_history: Vec<Vec3>,
    /// Bit `w` set where sphere `i` touched wall `w` at the last force evaluation.
    wall_touching: Vec<u32>,
    /// Bit `w` set where sphere `i` was within `r + contact_skin` of wall `w` at the last
    /// contact-list build: only these walls can touch it before the next build.
    wall_near: Vec<u32>,
    neighbors: NeighborList,
    table: ContactTable,
    settings: DemSettings,
    dt: f64,
    limits: TimeStepLimits,
    step: u64,
    time: f64,
    chunk_rows: Vec<Range<usize>>,
    overflow: Vec<Overflow>,
    /// Upper bound of the distance any sphere moved since the last contact-list build, m.
    displacement_bound: f64,
    /// Upper bound of the distance any sphere moved since the last cell search, m.
    search_displacement_bound: f64,
    /// True when the velocities are at the full step (after [`DemWorld::run`] returns);
    /// inside a run they lag half a step (leapfrog form of velocity Verlet).
    synchronized: bool,
    /// The worker threads of the fork-joins (only the caller at one thread).
    team: Team,
    /// The instruction set of the hot loops.
    isa: Isa,
    diagnostics: Diagnostics,
    failed: Option<SimError>,
    /// Total energy at build, J (the divergence detector's reference).
    initial_energy: f64,
    /// Step of the last energy check.
    energy_checked_at: u64,
    /// Set when the integrator wrote a non-finite component this step.
    state_bad: bool,
    /// The first non-finite membrane vertex written: (membrane, vertex, quantity).
    vertex_bad: Option<(usize, usize, &'static str)>,
    /// Membranes and kinematic spheres.
    boundaries: Boundaries,
}

/// Most plane walls a world may have (their contact flags are one bit each in a `u32`).
pub const MAX_WALLS: usize = 32;

impl DemWorld {
    /// Builds a world, validating the settings and the time step against the critical step.
    /// Forces of the initial state are evaluated, so the first step is a full velocity-Verlet step.
    pub fn new(
        particles: Particles,
        walls: Vec<PlaneWall>,
        table: ContactTable,
        settings: DemSettings,
    ) -> Result<Self, ConfigError> {
        Self::with_boundaries(particles, walls, Vec::new(), Vec::new(), table, settings)
    }

    /// Builds a world with membranes (their triangles are wall elements for the spheres and the
    /// kinematic spheres) and kinematic spheres (moved by their velocity, their contact load
    /// measured). The critical step includes the spring networks and the triangle contacts.
    pub fn with_boundaries(
        particles: Particles,
        walls: Vec<PlaneWall>,
        membranes: Vec<Membrane>,
        objects: Vec<KinematicSphere>,
        table: ContactTable,
        settings: DemSettings,
    ) -> Result<Self, ConfigError> {
        for (k, m) in membranes.iter().enumerate() {
            check_material(&format!("membranes[{k}].material"), m.material(), &table)?;
        }
        for (k, o) in objects.iter().enumerate() {
            crate::error::check_finite3(&format!("objects[{k}].center"), o.center.into())?;
            crate::error::check_finite3(&format!("objects[{k}].velocity"), o.velocity.into())?;
            check_positive(&format!("objects[{k}].radius"), o.radius)?;
            check_material(&format!("objects[{k}].material"), o.material, &table)?;
        }
        if let Some(limit) = settings.energy_growth_limit {
            check_positive("energy_growth_limit", limit)?;
            if !(membranes.is_empty() && objects.is_empty()) {
                return Err(ConfigError::OutOfRange {
                    field: "energy_growth_limit".into(),
                    value: limit,
                    valid: "unset in scenes with membranes or kinematic spheres (they do work)",
                });
            }
        }
        crate::error::check_at_least_one("energy_check_every", settings.energy_check_every)?;
        if !(membranes.is_empty() && objects.is_empty()) && settings.spatial_sort_every != 0 {
            return Err(ConfigError::OutOfRange {
                field: "spatial_sort_every".into(),
                value: settings.spatial_sort_every as f64,
                valid: "0 in scenes with membranes or kinematic spheres",
            });
        }
        check_positive("skin", settings.skin)?;
        let contact_skin = settings.contact_skin();
        if !contact_skin.is_finite() {
            return Err(ConfigError::NotFinite {
                field: "contact_skin".into(),
                value: contact_skin,
                valid: "(0, skin]",
            });
        }
        crate::error::check_derived(
            contact_skin > 0.0 && contact_skin <= settings.skin,
            "contact_skin",
            contact_skin,
            || format!("(0, {}] (the skin)", settings.skin),
        )?;
        check_positive("max_overlap_ratio", settings.max_overlap_ratio)?;
        check_positive("impact_velocity", settings.impact_velocity)?;
        check_range(
            "threads",
            settings.threads as f64,
            1.0,
            false,
            256.0,
            false,
            "[1, 256]",
        )?;
        crate::error::check_finite3("gravity", settings.gravity.into())?;
        check_range(
            "walls",
            walls.len() as f64,
            0.0,
            false,
            MAX_WALLS as f64,
            false,
            "[0, 32] plane walls",
        )?;
        let limits = limits_for(
            &particles,
            &walls,
            &membranes,
            &objects,
            &table,
            settings.impact_velocity,
        );
        let dt = match settings.time_step {
            Some(dt) => check_positive("time_step", dt)?,
            None => limits.default_step(),
        };
        if !settings.force_time_step {
            step_within(&limits, dt)?;
        }
        let team = Team::new(settings.threads).map_err(|e| ConfigError::ThreadPool {
            threads: settings.threads,
            message: e.to_string(),
        })?;
        let n = particles.len();
        let mut world = DemWorld {
            wall_history: vec![Vec3::zeros(); n * walls.len()],
            neighbors: NeighborList::two_level(settings.skin, settings.contact_skin()),
            overflow: vec![Overflow::new(); settings.threads.max(1)],
            chunk_rows: Vec::new(),
            displacement_bound: 0.0,
            search_displacement_bound: 0.0,
            synchronized: true,
            particles,
            walls,
            table,
            dt,
            limits,
            step: 0,
            time: 0.0,
            team,
            isa: Isa::resolve(settings.vector_instructions),
            diagnostics: Diagnostics::default(),
            failed: None,
            initial_energy: 0.0,
            energy_checked_at: 0,
            state_bad: false,
            vertex_bad: None,
            boundaries: Boundaries::new(membranes, objects, n),
            wall_touching: vec![0; n],
            wall_near: vec![0; n],
            settings,
        };
        world.update_neighbor_list(true);
        world.compute_contact_forces();
        // With the stop policy, a start state that already overlaps too far is refused.
        world
            .check_state()
            .map_err(|e| ConfigError::InvalidInitialState(e.to_string()))?;
        world.initial_energy = world.total_energy();
        Ok(world)
    }

    /// Advances one time step (velocity Verlet).
    pub fn step(&mut self) -> Result<(), SimError> {
        self.run(1)
    }

    /// Advances `steps` time steps. On return the state (positions, velocities, forces) is at
    /// the full step. Stops at the first failure, leaving the state in which it was detected;
    /// the world then refuses to step until rebuilt.
    pub fn run(&mut self, steps: u64) -> Result<(), SimError> {
        if let Some(e) = &self.failed {
            return Err(SimError::AlreadyFailed(Box::new(e.clone())));
        }
        let result = self.run_steps(steps);
        if let Err(e) = &result {
            self.failed = Some(e.clone());
        }
        result
    }

    fn run_steps(&mut self, steps: u64) -> Result<(), SimError> {
        for _ in 0..steps {
            self.advance()?;
        }
        self.synchronize();
        self.check_state()?;
        self.check_energy()
    }

    /// The divergence detector ([`DemSettings::energy_growth_limit`]), at a synchronised state.
    fn check_energy(&mut self) -> Result<(), SimError> {
        let Some(limit) = self.settings.energy_growth_limit else {
            return Ok(());
        };
        if self.step < self.energy_checked_at + self.settings.energy_check_every {
            return Ok(());
        }
        self.energy_checked_at = self.step;
        let gained = self.total_energy() - self.initial_energy;
        if gained > limit || !gained.is_finite() {
            return Err(SimError::EnergyGrowth {
                step: self.step,
                gained,
                limit,
            });
        }
        Ok(())
    }

    /// One step: the phases of velocity Verlet in leapfrog order.
    fn advance(&mut self) -> Result<(), SimError> {
        self.kick_and_drift(); // v(t + dt/2), x(t + dt)
        if self.state_bad || self.vertex_bad.is_some() {
            self.step += 1;
            self.time += self.dt;
            return self.check_state();
        }
        self.update_neighbor_list(false);
        self.compute_contact_forces(); // F(t + dt), torques
        self.step += 1;
        self.time += self.dt;
        self.check_state()
    }

    /// Kick with the current forces (a half kick after a synchronisation, else a full one, which
    /// joins the previous step's closing half kick), then drift.
    fn kick_and_drift(&mut self) {
        let dt = self.dt;
        let kick = if self.synchronized { 0.5 * dt } else { dt };
        self.synchronized = false;
        let (max_v2, bad) = self.integrate(kick, dt);
        self.state_bad = bad;
        self.displacement_bound += max_v2.sqrt() * dt;
        self.search_displacement_bound += max_v2.sqrt() * dt;
        if !self.boundaries.is_empty() {
            self.boundaries.add_particle_motion(max_v2.sqrt() * dt);
            self.vertex_bad = self.boundaries.integrate(kick, dt, self.settings.gravity);
        }
    }

    /// The closing half kick that brings the velocities to the full step.
    fn synchronize(&mut self) {
        if !self.synchronized {
            let (_, bad) = self.integrate(0.5 * self.dt, 0.0);
            self.state_bad |= bad;
            if !self.boundaries.is_empty() {
                self.vertex_bad = self.vertex_bad.or(self.boundaries.integrate(
                    0.5 * self.dt,
                    0.0,
                    self.settings.gravity,
                ));
            }
            self.synchronized = true;
        }
    }

    /// `v += (F/m + g) kick`, `w += T/I kick`, `x += v drift` for every sphere, in parallel
    /// chunks when there are threads. Returns the largest |v|^2 and whether anything written is
    /// not finite.
    fn integrate(&mut self, kick: f64, drift: f64) -> (f64, bool) {
        let g = self.settings.gravity;
        let p = &mut self.particles;
        let (f, t, inv_m, inv_i) = (
            &p.force[..],
            &p.torque[..],
            &p.inv_mass[..],
            &p.inv_inertia[..],
        );
        if self.chunk_rows.len() <= 1 {
            let state = SphereState {
                x: &mut p.position,
                v: &mut p.velocity,
                w: &mut p.angular_velocity,
            };
            return integrate_range(self.isa, state, f, t, inv_m, inv_i, g, kick, drift);
        }
        // NOTE: the same chunks as the force kernel, dispatched the same way, so each worker
        // integrates the spheres whose rows it then evaluates and their data stays in its cache
        // (splitting by count instead cost about a third of the kernel's speed on two cores).
        let mut work = Vec::with_capacity(self.chunk_rows.len());
        let (mut x, mut v, mut w): (&mut [Vec3], &mut [Vec3], &mut [Vec3]) =
            (&mut p.position, &mut p.velocity, &mut p.angular_velocity);
        for rows in &self.chunk_rows {
            let k = rows.len();
            let state = SphereState {
                x: split_front(&mut x, k),
                v: split_front(&mut v, k),
                w: split_front(&mut w, k),
            };
            work.push((rows.clone(), state));
        }
        let isa = self.isa;
        self.team
            .map(work, &|(r, state): (Range<usize>, SphereState)| {
                integrate_range(
                    isa,
                    state,
                    &f[r.clone()],
                    &t[r.clone()],
                    &inv_m[r.clone()],
                    &inv_i[r],
                    g,
                    kick,
                    drift,
                )
            })
            .into_iter()
            .fold((0.0, false), |a, b| (a.0.max(b.0), a.1 | b.1))
    }

    /// Rebuilds the contact list when needed and re-balances the thread chunks.
    ///
    /// The contact list is rebuilt when the displacement bound since its last build exceeds half
    /// the contact skin (or `force`). It is filtered from the candidates of the last cell search
    /// while those still cover it ([`NeighborList::candidates_cover`]); otherwise, or when
    /// `force`, a new cell search comes first (and the spheres are renumbered when due).
    fn update_neighbor_list(&mut self, force: bool) {
        {
            let p = &self.particles;
            self.boundaries
                .update_lists(&p.position, &p.radius, self.neighbors.skin, force);
            self.diagnostics.membrane_list_builds = self.boundaries.builds;
        }
        if !force && self.displacement_bound <= 0.5 * self.neighbors.contact_skin {
            return;
        }
        let p = &self.particles;
        if !force
            && self
                .neighbors
                .candidates_cover(self.search_displacement_bound)
        {
            self.neighbors
                .refilter_on(&p.position, &p.radius, &self.team);
        } else {
            let sort_every = self.settings.spatial_sort_every;
            let order_kind = self.settings.spatial_order;
            // Slabs only serve the thread chunks; one thread keeps the spheres' order.
            let sorts = sort_every > 0
                && (order_kind == SpatialOrder::Morton || self.settings.threads > 1)
                && self.neighbors.searches.is_multiple_of(sort_every);
            if sorts {
                let order = self
                    .neighbors
                    .spatial_order(&p.position, &p.radius, order_kind);
                self.renumber(&order);
                let p = &self.particles;
                self.neighbors
                    .rebuild_on(&p.position, &p.radius, Some(&order), &self.team);
            } else {
                self.neighbors
                    .rebuild_on(&p.position, &p.radius, None, &self.team);
            }
            self.search_displacement_bound = 0.0;
        }
        let p = &self.particles;
        let skin = self.neighbors.contact_skin;
        for (i, near) in self.wall_near.iter_mut().enumerate() {
            *near = 0;
            for (w, wall) in self.walls.iter().enumerate() {
                if wall.distance(&p.position[i]) < p.radius[i] + skin {
                    *near |= 1 << w;
                }
            }
        }
        self.displacement_bound = 0.0;
        self.diagnostics.neighbor_builds = self.neighbors.builds;
        self.diagnostics.neighbor_searches = self.neighbors.searches;
        self.chunk_rows = balanced_rows(
            &self.neighbors.start,
            &self.neighbors.touching,
            &self.wall_near,
            self.overflow.len(),
        );
    }

    /// Applies a renumbering `order[new] = old` to every per-sphere array.
    fn renumber(&mut self, order: &[u32]) {
        self.particles.permute(order);
        let nw = self.walls.len();
        let mut history = Vec::with_capacity(self.wall_history.len());
        for &o in order {
            history.extend_from_slice(&self.wall_history[o as usize * nw..(o as usize + 1) * nw]);
        }
        self.wall_history = history;
        self.wall_touching = order
            .iter()
            .map(|&o| self.wall_touching[o as usize])
            .collect();
    }

    /// Evaluates every sphere-sphere and sphere-wall contact: forces, torques, histories.
    fn compute_contact_forces(&mut self) {
        let n_walls = self.walls.len();
        let p = &mut self.particles;
        let input = KernelInput {
            position: &p.position,
            velocity: &p.velocity,
            angular_velocity: &p.angular_velocity,
            radius: &p.radius,
            inv_mass: &p.inv_mass,
            material: &p.material,
            start: &self.neighbors.start,
            partner: &self.neighbors.partner,
            walls: &self.walls,
            wall_near: &self.wall_near,
            table: &self.table,
            dt: self.dt,
        };
        // Each chunk owns its rows' pair and wall state and its spheres' force and torque slots.
        let mut work = Vec::with_capacity(self.chunk_rows.len());
        let mut hist: &mut [Vec3] = &mut self.neighbors.history;
        let mut touch: &mut [u8] = &mut self.neighbors.touching;
        let mut whist: &mut [Vec3] = &mut self.wall_history;
        let mut wtouch: &mut [u32] = &mut self.wall_touching;
        let mut force: &mut [Vec3] = &mut p.force;
        let mut torque: &mut [Vec3] = &mut p.torque;
        for (rows, overflow) in self.chunk_rows.iter().zip(self.overflow.iter_mut()) {
            let pairs = (input.start[rows.end] - input.start[rows.start]) as usize;
            let spheres = rows.len();
            let state = ChunkState {
                history: split_front(&mut hist, pairs),
                touching: split_front(&mut touch, pairs),
                wall_history: split_front(&mut whist, spheres * n_walls),
                wall_touching: split_front(&mut wtouch, spheres),
                force: split_front(&mut force, spheres),
                torque: split_front(&mut torque, spheres),
                overflow,
            };
            work.push((rows.clone(), state));
        }
        let stats = if work.len() == 1 {
            let (rows, state) = work.pop().expect("one chunk");
            pair_kernel::contact_kernel(self.isa, &input, rows, state)
        } else {
            let stats = self.team.map(work, &|(rows, state)| {
                pair_kernel::contact_kernel(self.isa, &input, rows, state)
            });
            // Forces on spheres of later chunks, in chunk order: deterministic sums.
            for overflow in &self.overflow {
                for &(j, f, t) in overflow {
                    p.force[j as usize] += f;
                    p.torque[j as usize] += t;
                }
            }
            stats
                .into_iter()
                .fold(KernelStats::default(), |a, s| KernelStats {
                    contacts: a.contacts + s.contacts,
                    wall_contacts: a.wall_contacts + s.wall_contacts,
                    max_ratio: a.max_ratio.max(s.max_ratio),
                    max_ratio_particle: if s.max_ratio > a.max_ratio {
                        s.max_ratio_particle
                    } else {
                        a.max_ratio_particle
                    },
                })
        };
        let mut stats = stats;
        let (mut membrane_contacts, mut object_contacts) = (0, 0);
        if !self.boundaries.is_empty() {
            let view = SphereView {
                position: &p.position,
                velocity: &p.velocity,
                angular_velocity: &p.angular_velocity,
                radius: &p.radius,
                inv_mass: &p.inv_mass,
                material: &p.material,
            };
            let b = self.boundaries.compute_forces(
                &view,
                &mut p.force,
                &mut p.torque,
                &self.table,
                self.dt,
                self.step + 1,
                &self.team,
                self.isa,
            );
            membrane_contacts = b.membrane_contacts;
            object_contacts = b.object_contacts;
            if b.max_ratio > stats.max_ratio {
                stats.max_ratio = b.max_ratio;
                stats.max_ratio_particle = b.max_ratio_particle;
            }
        }
        let d = &mut self.diagnostics;
        d.contacts = stats.contacts;
        d.wall_contacts = stats.wall_contacts;
        d.membrane_contacts = membrane_contacts;
        d.object_contacts = object_contacts;
        if d.self_intersection.is_none() {
            d.self_intersection = self
                .boundaries
                .membranes
                .iter()
                .find_map(|m| m.self_intersection());
        }
        d.max_overlap_ratio = stats.max_ratio;
        d.peak_overlap_ratio = d.peak_overlap_ratio.max(stats.max_ratio);
        if stats.max_ratio > self.settings.max_overlap_ratio && d.invalid_overlap.is_none() {
            d.invalid_overlap = Some(OverlapEvent {
                step: self.step + 1,
                particle: stats.max_ratio_particle,
                ratio: stats.max_ratio,
            });
        }
    }

    /// Detects non-finite state and (by policy) overlaps beyond the valid range.
    fn check_state(&self) -> Result<(), SimError> {
        let p = &self.particles;
        // The integrator flags any non-finite component it writes; only then are the spheres
        // scanned to name the first bad one.
        if self.state_bad {
            for i in 0..p.len() {
                for (quantity, value) in [
                    ("position", p.position[i]),
                    ("velocity", p.velocity[i]),
                    ("angular velocity", p.angular_velocity[i]),
                ] {
                    if !value.iter().all(|c| c.is_finite()) {
                        return Err(SimError::NonFinite {
                            particle: i,
                            step: self.step,
                            quantity,
                        });
                    }
                }
            }
        }
        if let Some((membrane, vertex, quantity)) = self.vertex_bad {
            return Err(SimError::NonFiniteVertex {
                membrane,
                vertex,
                step: self.step,
                quantity,
            });
        }
        if let (OverlapPolicy::Stop, Some(ev)) = (
            self.settings.overlap_policy,
            self.diagnostics.self_intersection,
        ) {
            return Err(SimError::SelfIntersection {
                membrane: ev.membrane,
                vertex: ev.vertex,
                triangle: ev.triangle,
                step: ev.step,
            });
        }
        if let (OverlapPolicy::Stop, Some(ev)) = (
            self.settings.overlap_policy,
            self.diagnostics.invalid_overlap,
        ) {
            return Err(SimError::InvalidOverlap {
                particle: ev.particle,
                step: ev.step,
                ratio: ev.ratio,
                limit: self.settings.max_overlap_ratio,
            });
        }
        Ok(())
    }

    /// The spheres (read only: change state through the setters so the world stays consistent).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The plane walls.
    pub fn walls(&self) -> &[PlaneWall] {
        &self.walls
    }

    /// Sets the velocity (m/s) and angular velocity (rad/s) of sphere `i`.
    pub fn set_velocity(&mut self, i: usize, v: Vec3, w: Vec3) -> Result<(), ConfigError> {
        crate::error::check_index(
            "particle",
            i,
            self.particles.len(),
            "[0, number of particles)",
        )?;
        crate::error::check_finite3("velocity", v.into())?;
        crate::error::check_finite3("angular_velocity", w.into())?;
        self.particles.velocity[i] = v;
        self.particles.angular_velocity[i] = w;
        Ok(())
    }

    /// The time step, s.
    pub fn time_step(&self) -> f64 {
        self.dt
    }

    /// Changes the time step (s), refusing a step above the critical one unless `force` is set.
    /// Nothing changes on error.
    pub fn set_time_step(&mut self, dt: f64, force: bool) -> Result<(), ConfigError> {
        let dt = check_positive("time_step", dt)?;
        if !force {
            step_within(&self.limits, dt)?;
        }
        self.dt = dt;
        Ok(())
    }

    /// Mass scaling for quasi-static phases: multiplies the mass and moment of inertia of every
    /// sphere and every membrane vertex by `factor` and divides gravity by it, so every weight
    /// and every static force stays as it was while the dynamics slow down. The critical step
    /// grows by `factor^(1/2)` where the Rayleigh or the spring limit binds and by
    /// `factor^(2/5)` where the Hertz contact time does (`t_c ~ m*^(2/5)`); the limits are
    /// recomputed, the step itself is the caller's to change with [`DemWorld::set_time_step`]. Contact damping follows the reduced masses and
    /// the membrane dashpots are rescaled, so restitution and damping ratios are unchanged. It is
    /// valid while inertia forces stay small beside the contact forces: the caller's claim, to
    /// be measured against an unscaled run. The divergence detector's energy reference is taken
    /// anew. `factor` must be finite and in [1e-6, 1e6]; nothing changes on error.
    pub fn scale_inertia(&mut self, factor: f64) -> Result<(), ConfigError> {
        check_range("mass_scale", factor, 1e-6, false, 1e6, false, "[1e-6, 1e6]")?;
        self.particles.scale_mass(factor);
        for m in &mut self.boundaries.membranes {
            m.scale_mass(factor);
        }
        self.settings.gravity /= factor;
        self.refresh_limits_and_energy();
        Ok(())
    }

    /// The spheres' density times `factor`, the membrane and gravity as they are: every
    /// sphere's mass and moment of inertia are multiplied by `factor`, so its weight is too
    /// (unlike [`DemWorld::scale_inertia`], this changes the physics, not only its pace). The
    /// critical-step limits are recomputed (the Rayleigh step goes as `factor^(1/2)`, the Hertz
    /// contact time as the reduced mass's `^(2/5)`); the step itself is the caller's to change
    /// with [`DemWorld::set_time_step`]. Contact damping follows the reduced masses, so the
    /// restitution coefficients hold. The divergence detector's energy reference is taken anew.
    /// `factor` must be finite and in [1e-6, 1e6]; nothing changes on error.
    pub fn scale_sphere_density(&mut self, factor: f64) -> Result<(), ConfigError> {
        check_range(
            "sphere_density_scale",
            factor,
            1e-6,
            false,
            1e6,
            false,
            "[1e-6, 1e6]",
        )?;
        self.particles.scale_mass(factor);
        self.refresh_limits_and_energy();
        Ok(())
    }

    /// The critical-step limits and the energy reference after the masses or gravity changed.
    fn refresh_limits_and_energy(&mut self) {
        self.limits = limits_for(
            &self.particles,
            &self.walls,
            &self.boundaries.membranes,
            &self.boundaries.objects,
            &self.table,
            self.settings.impact_velocity,
        );
        self.initial_energy = self.total_energy();
    }

    /// Sets the gravitational acceleration, m/s² (every component finite); the divergence
    /// detector's energy reference is taken anew, since the potential energy changes with it.
    /// Nothing changes on error.
    pub fn set_gravity(&mut self, gravity: Vec3) -> Result<(), ConfigError> {
        crate::error::check_finite3("gravity", gravity.into())?;
        self.settings.gravity = gravity;
        self.initial_energy = self.total_energy();
        Ok(())
    }

    /// The membranes (read only; set the pressure with [`DemWorld::set_pressure_difference`]).
    pub fn membranes(&self) -> &[Membrane] {
        &self.boundaries.membranes
    }

    /// Replaces the contact table (a table of the same materials with other constants, for
    /// example the friction switched off while the granulate is fluidized). The time-step
    /// limits are recomputed; a table whose critical step is below the current step is refused
    /// and nothing changes. Contact histories are kept (a cap of zero friction empties them).
    pub fn set_contact_table(&mut self, table: ContactTable) -> Result<(), ConfigError> {
        crate::error::check_derived(
            table.len() == self.table.len(),
            "contact_table",
            table.len() as f64,
            || format!("{} materials, as the world's table", self.table.len()),
        )?;
        let limits = limits_for(
            &self.particles,
            &self.walls,
            &self.boundaries.membranes,
            &self.boundaries.objects,
            &table,
            self.settings.impact_velocity,
        );
        step_within(&limits, self.dt)?;
        self.table = table;
        self.limits = limits;
        Ok(())
    }

    /// `k` is the index of a membrane.
    fn check_membrane(&self, k: usize) -> Result<usize, ConfigError> {
        let n = self.boundaries.membranes.len();
        crate::error::check_index("membrane", k, n, "[0, number of membranes)")
    }

    /// Makes membrane `k`'s current shape its springs' rest state, lengths × `slack`
    /// ([`Membrane::relax_springs`]). The energy reference restarts from here.
    pub fn relax_membrane_springs(&mut self, k: usize, slack: f64) -> Result<(), ConfigError> {
        self.check_membrane(k)?;
        self.boundaries.membranes[k].relax_springs(slack)?;
        self.initial_energy = self.total_energy();
        Ok(())
    }

    /// The kinematic spheres.
    pub fn objects(&self) -> &[KinematicSphere] {
        &self.boundaries.objects
    }

    /// The contact load on each kinematic sphere in the last force evaluation.
    pub fn object_loads(&self) -> &[SphereLoad] {
        &self.boundaries.loads
    }

    /// Sets the pressure difference across membrane `k` (Pa, finite; negative is overpressure on
    /// the evacuated side). It acts from the next force evaluation on.
    pub fn set_pressure_difference(&mut self, k: usize, dp: f64) -> Result<(), ConfigError> {
        self.check_membrane(k)?;
        let dp = check_range(
            "pressure_difference",
            dp,
            f64::NEG_INFINITY,
            true,
            f64::INFINITY,
            true,
            "finite",
        )?;
        self.boundaries.membranes[k].pressure_difference = dp;
        Ok(())
    }

    /// Sets the prescribed velocity of kinematic sphere `k` (m/s, finite).
    pub fn set_object_velocity(&mut self, k: usize, v: Vec3) -> Result<(), ConfigError> {
        self.object_mut(k, "object_velocity", v)?.velocity = v;
        Ok(())
    }

    /// Moves kinematic sphere `k` to `center` (m, finite) between steps, for placing it (its
    /// contacts are found by a full search every step, so no list needs rebuilding).
    pub fn set_object_center(&mut self, k: usize, center: Vec3) -> Result<(), ConfigError> {
        self.object_mut(k, "object_center", center)?.center = center;
        Ok(())
    }

    /// Kinematic sphere `k`, after checking the index and that `value` (named `field`) is finite.
    fn object_mut(
        &mut self,
        k: usize,
        field: &str,
        value: Vec3,
    ) -> Result<&mut KinematicSphere, ConfigError> {
        let n = self.boundaries.objects.len();
        crate::error::check_index("object", k, n, "[0, number of kinematic spheres)")?;
        crate::error::check_finite3(field, value.into())?;
        Ok(&mut self.boundaries.objects[k])
    }

    /// Sets the velocity of vertex `v` of membrane `k` (m/s, finite).
    pub fn set_vertex_velocity(
        &mut self,
        k: usize,
        v: usize,
        velocity: Vec3,
    ) -> Result<(), ConfigError> {
        self.check_membrane(k)?;
        let m = &mut self.boundaries.membranes[k];
        crate::error::check_index("vertex", v, m.velocity.len(), "[0, number of vertices)")?;
        crate::error::check_finite3("vertex_velocity", velocity.into())?;
        m.velocity[v] = velocity;
        Ok(())
    }

    /// Kinetic energy of the spheres (translation and rotation) and the membrane vertices, J.
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        p.translational_energy() + p.rotational_energy() + self.boundaries.kinetic_energy()
    }

    /// The critical-step limits of this world.
    pub fn limits(&self) -> TimeStepLimits {
        self.limits
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Pairs in the contact list the force kernel walks (touching or within the contact skin).
    pub fn listed_pairs(&self) -> usize {
        self.neighbors.partner.len()
    }

    /// What the last step measured.
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diagnostics
    }

    /// The settings the world was built with.
    pub fn settings(&self) -> &DemSettings {
        &self.settings
    }

    /// The instruction set the hot loops run with ([`DemSettings::vector_instructions`] on this
    /// CPU).
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// The contact table.
    pub fn contact_table(&self) -> &ContactTable {
        &self.table
    }

    /// Mean number of sphere-sphere contacts per sphere (walls excluded), as LIGGGHTS's
    /// `compute contact/atom` averaged over atoms: `2 * contacts / N`.
    pub fn mean_coordination(&self) -> f64 {
        if self.particles.is_empty() {
            0.0
        } else {
            2.0 * self.diagnostics.contacts as f64 / self.particles.len() as f64
        }
    }

    /// Elastic (Hertz) energy stored in all current sphere-sphere and sphere-wall overlaps, J.
    /// The tangential springs are not included (zero in frictionless scenes).
    pub fn elastic_energy(&self) -> f64 {
        let p = &self.particles;
        let mut e = 0.0;
        for i in 0..p.len() {
            for k in self.neighbors.start[i] as usize..self.neighbors.start[i + 1] as usize {
                let j = self.neighbors.partner[k] as usize;
                let rs = p.radius[i] + p.radius[j];
                let d = (p.position[j] - p.position[i]).norm();
                if d < rs {
                    let r_star = p.radius[i] * p.radius[j] / rs;
                    let c = self.table.get(p.material[i], p.material[j]);
                    e += hertz_elastic_energy(c, r_star, rs - d);
                }
            }
            for w in &self.walls {
                let overlap = p.radius[i] - w.distance(&p.position[i]);
                if overlap > 0.0 {
                    let c = self.table.get(p.material[i], w.material);
                    e += hertz_elastic_energy(c, p.radius[i], overlap);
                }
            }
        }
        e
    }

    /// Total mechanical energy: kinetic (translation + rotation) + elastic + gravitational
    /// (relative to the origin), J.
    pub fn total_energy(&self) -> f64 {
        let p = &self.particles;
        let potential: f64 = p
            .position
            .iter()
            .zip(&p.mass)
            .map(|(x, m)| -m * x.dot(&self.settings.gravity))
            .sum();
        p.translational_energy() + p.rotational_energy() + self.elastic_energy() + potential
    }

    /// Heap bytes held by the world's per-sphere and per-pair data.
    pub fn heap_bytes(&self) -> usize {
        let v3 = std::mem::size_of::<Vec3>();
        self.particles.heap_bytes()
            + self.neighbors.heap_bytes()
            + v3 * self.wall_history.capacity()
            + std::mem::size_of::<u32>()
                * (self.wall_touching.capacity() + self.wall_near.capacity())
            + self
                .overflow
                .iter()
                .map(|o| o.capacity() * std::mem::size_of::<(u32, Vec3, Vec3)>())
                .sum::<usize>()
            + self.boundaries.heap_bytes()
    }

    /// The world's whole state as plain data, to be stepped on later by
    /// [`DemWorld::from_snapshot`] (the settled gripper of [`crate::scene::settled_file`]).
    /// Refused for a world that has failed.
    pub fn snapshot(&self) -> Result<WorldSnapshot, SimError> {
        if let Some(e) = &self.failed {
            return Err(SimError::AlreadyFailed(Box::new(e.clone())));
        }
        Ok(WorldSnapshot {
            particles: self.particles.clone(),
            walls: self.walls.clone(),
            wall_history: self.wall_history.clone(),
            wall_touching: self.wall_touching.clone(),
            wall_near: self.wall_near.clone(),
            neighbors: self.neighbors.clone(),
            table: self.table.clone(),
            settings: self.settings.clone(),
            dt: self.dt,
            limits: self.limits,
            step: self.step,
            time: self.time,
            chunk_rows: self.chunk_rows.clone(),
            overflow: self.overflow.clone(),
            displacement_bound: self.displacement_bound,
            search_displacement_bound: self.search_displacement_bound,
            synchronized: self.synchronized,
            diagnostics: self.diagnostics,
            initial_energy: self.initial_energy,
            energy_checked_at: self.energy_checked_at,
            boundaries: self.boundaries.clone(),
        })
    }

    /// The world of a [`DemWorld::snapshot`]: it steps on bit for bit as the world the
    /// snapshot was taken of would have (same thread count: the settings carry it; the
    /// instruction set is chosen again and does not change results). The arrays are checked
    /// against each other first, so a damaged snapshot is an error, not a panic later.
    pub fn from_snapshot(s: WorldSnapshot) -> Result<Self, ConfigError> {
        s.check()
            .map_err(|e| ConfigError::InvalidInitialState(format!("snapshot: {e}")))?;
        let team = Team::new(s.settings.threads).map_err(|e| ConfigError::ThreadPool {
            threads: s.settings.threads,
            message: e.to_string(),
        })?;
        Ok(DemWorld {
            particles: s.particles,
            walls: s.walls,
            wall_history: s.wall_history,
            wall_touching: s.wall_touching,
            wall_near: s.wall_near,
            neighbors: s.neighbors,
            table: s.table,
            dt: s.dt,
            limits: s.limits,
            step: s.step,
            time: s.time,
            chunk_rows: s.chunk_rows,
            overflow: s.overflow,
            displacement_bound: s.displacement_bound,
            search_displacement_bound: s.search_displacement_bound,
            synchronized: s.synchronized,
            team,
            isa: Isa::resolve(s.settings.vector_instructions),
            diagnostics: s.diagnostics,
            failed: None,
            initial_energy: s.initial_energy,
            energy_checked_at: s.energy_checked_at,
            state_bad: false,
            vertex_bad: None,
            boundaries: s.boundaries,
            settings: s.settings,
        })
    }
}

/// The state of a [`DemWorld`] as plain data ([`DemWorld::snapshot`]): everything it steps
/// from, contact histories, neighbour lists and thread chunks included. Not in it: the thread
/// team and the instruction set, which are set up again from the settings.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WorldSnapshot {
    particles: Particles,
    walls: Vec<PlaneWall>,
    wall_history: Vec<Vec3>,
    wall_touching: Vec<u32>,
    wall_near: Vec<u32>,
    neighbors: NeighborList,
    table: ContactTable,
    settings: DemSettings,
    dt: f64,
    limits: TimeStepLimits,
    step: u64,
    time: f64,
    chunk_rows: Vec<Range<usize>>,
    overflow: Vec<Overflow>,
    displacement_bound: f64,
    search_displacement_bound: f64,
    synchronized: bool,
    diagnostics: Diagnostics,
    initial_energy: f64,
    energy_checked_at: u64,
    boundaries: Boundaries,
}

impl WorldSnapshot {
    /// Number of spheres.
    pub fn particle_count(&self) -> usize {
        self.particles.len()
    }

    /// Steps taken when the snapshot was taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Checks that the arrays fit each other (lengths and indices), so stepping cannot index
    /// out of bounds.
    fn check(&self) -> Result<(), String> {
        let threads = self.settings.threads;
        if !(1..=256).contains(&threads) {
            return Err(format!("threads {threads} outside [1, 256]"));
        }
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return Err(format!("time step {} is not a positive number", self.dt));
        }
        let p = &self.particles;
        let n = p.len();
        let lengths = [
            ("velocity", p.velocity.len()),
            ("angular_velocity", p.angular_velocity.len()),
            ("radius", p.radius.len()),
            ("mass", p.mass.len()),
            ("inv_mass", p.inv_mass.len()),
            ("inv_inertia", p.inv_inertia.len()),
            ("material", p.material.len()),
            ("force", p.force.len()),
            ("torque", p.torque.len()),
            ("id", p.id.len()),
            ("wall_touching", self.wall_touching.len()),
            ("wall_near", self.wall_near.len()),
        ];
        for (name, len) in lengths {
            if len != n {
                return Err(format!("{name} has {len} entries for {n} spheres"));
            }
        }
        if self.wall_history.len() != n * self.walls.len() {
            return Err(format!(
                "wall_history has {} entries for {n} spheres and {} walls",
                self.wall_history.len(),
                self.walls.len()
            ));
        }
        if let Some(&m) = p.material.iter().find(|&&m| m as usize >= self.table.len()) {
            return Err(format!(
                "material {m} is not in the table of {}",
                self.table.len()
            ));
        }
        self.neighbors.check(n)?;
        let mut next = 0;
        for r in &self.chunk_rows {
            if r.start != next || r.end < r.start || r.end > n {
                return Err(format!(
                    "thread chunk {r:?} does not follow {next} within {n}"
                ));
            }
            next = r.end;
        }
        if !self.chunk_rows.is_empty() && next != n {
            return Err(format!("thread chunks end at {next}, not at {n}"));
        }
        if self.chunk_rows.len() > self.overflow.len() {
            return Err(format!(
                "{} thread chunks but {} overflow lists",
                self.chunk_rows.len(),
                self.overflow.len()
            ));
        }
        self.boundaries.check(n, self.table.len())
    }
}

/// A step `dt` (s) at or below the critical step of `limits`, else the error that names both.
fn step_within(limits: &TimeStepLimits, dt: f64) -> Result<(), ConfigError> {
    if dt > limits.critical() {
        return Err(ConfigError::TimeStepAboveCritical {
            field: "time_step".into(),
            value: dt,
            limit: limits.critical(),
            rayleigh: limits.rayleigh,
            hertz: limits.hertz_contact,
            membrane: limits.membrane,
        });
    }
    Ok(())
}

fn check_material(field: &str, id: MaterialId, table: &ContactTable) -> Result<(), ConfigError> {
    if (id as usize) < table.len() {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            field: field.into(),
            value: id as f64,
            valid: "an index of the contact table's materials",
        })
    }
}

fn limits_for(
    particles: &Particles,
    walls: &[PlaneWall],
    membranes: &[Membrane],
    objects: &[KinematicSphere],
    table: &ContactTable,
    v: f64,
) -> TimeStepLimits {
    // The smallest sphere of each material sets that material's limits.
    let mut classes: Vec<SphereClass> = Vec::new();
    for i in 0..particles.len() {
        let (m, r) = (particles.material[i], particles.radius[i]);
        match classes.iter_mut().find(|c| c.material == m) {
            Some(c) if r < c.radius => {
                c.radius = r;
                c.mass = particles.mass[i];
            }
            Some(_) => {}
            None => classes.push(SphereClass {
                material: m,
                radius: r,
                mass: particles.mass[i],
            }),
        }
    }
    let mut wall_materials: Vec<MaterialId> = walls
        .iter()
        .map(|w| w.material)
        .chain(objects.iter().map(|o| o.material))
        .collect();
    wall_materials.sort_unstable();
    wall_materials.dedup();
    let mut limits = if classes.is_empty() {
        TimeStepLimits {
            rayleigh: f64::INFINITY,
            hertz_contact: f64::INFINITY,
            membrane: f64::INFINITY,
        }
    } else {
        time_step_limits(table, &classes, &wall_materials, v)
    };
    // A triangle hit at a corner moves that vertex alone: the lightest vertex bounds the contact
    // time of spheres and kinematic spheres against the membrane.
    for m in membranes {
        limits.membrane = limits.membrane.min(m.critical_time_step());
        let m_v = m.min_vertex_mass();
        for c in &classes {
            let pair = table.get(c.material, m.material());
            let m_star = c.mass * m_v / (c.mass + m_v);
            limits.hertz_contact = limits.hertz_contact.min(hertz_contact_time(
                m_star,
                c.radius,
                pair.effective_youngs,
                v,
            ));
        }
        for o in objects {
            let pair = table.get(o.material, m.material());
            limits.hertz_contact = limits.hertz_contact.min(hertz_contact_time(
                m_v,
                o.radius,
                pair.effective_youngs,
                v,
            ));
        }
    }
    limits
}

/// Work of a touching pair relative to a listed pair that does not touch (measured: the
/// contact law costs about ten distance checks).
const CONTACT_WEIGHT: usize = 10;

/// Splits the rows into `chunks` contiguous ranges of about equal work: listed pairs, touching
/// pairs (weighted by [`CONTACT_WEIGHT`]), near walls, and one per sphere. Depends only on the
/// state, so a fixed thread count always gives the same split (and bit-identical results).
fn balanced_rows(
    start: &[u32],
    touching: &[u8],
    wall_near: &[u32],
    chunks: usize,
) -> Vec<Range<usize>> {
    let n = start.len() - 1;
    let chunks = chunks.max(1);
    if chunks == 1 || n < 2 * chunks {
        return vec![0..n];
    }
    let mut cumulative = Vec::with_capacity(n + 1);
    let mut total = 0usize;
    cumulative.push(0);
    for i in 0..n {
        let row = start[i] as usize..start[i + 1] as usize;
        let touching_pairs: usize = touching[row.clone()].iter().map(|&t| t as usize).sum();
        total += 1
            + row.len()
            + CONTACT_WEIGHT * touching_pairs
            + (CONTACT_WEIGHT / 2) * wall_near[i].count_ones() as usize;
        cumulative.push(total);
    }
    let mut rows = Vec::with_capacity(chunks);
    let mut lo = 0;
    for c in 1..chunks {
        let target = total * c / chunks;
        let hi = lo + cumulative[lo..=n].partition_point(|&w| w < target);
        let hi = hi.min(n);
        rows.push(lo..hi);
        lo = hi;
    }
    rows.push(lo..n);
    rows
}

/// Read-only inputs of the contact kernel.
struct KernelInput<'a> {
    position: &'a [Vec3],
    velocity: &'a [Vec3],
    angular_velocity: &'a [Vec3],
    radius: &'a [f64],
    inv_mass: &'a [f64],
    material: &'a [MaterialId],
    start: &'a [u32],
    partner: &'a [u32],
    walls: &'a [PlaneWall],
    wall_near: &'a [u32],
    table: &'a ContactTable,
    dt: f64,
}

/// The contact state owned by one chunk of rows.
struct ChunkState<'a> {
    /// Pair histories of the chunk's rows.
    history: &'a mut [Vec3],
    /// Pair touching flags of the chunk's rows.
    touching: &'a mut [u8],
    /// Wall histories of the chunk's spheres, `[(i - first) * n_walls + w]`.
    wall_history: &'a mut [Vec3],
    /// Wall touching bits of the chunk's spheres.
    wall_touching: &'a mut [u32],
    /// Force slots of the chunk's spheres.
    force: &'a mut [Vec3],
    /// Torque slots of the chunk's spheres.
    torque: &'a mut [Vec3],
    /// Forces on spheres beyond the chunk.
    overflow: &'a mut Overflow,
}

/// The integrated state of a range of spheres.
struct SphereState<'a> {
    x: &'a mut [Vec3],
    v: &'a mut [Vec3],
    w: &'a mut [Vec3],
}

isa_dispatch! {
    /// `v += (F/m + g) kick`, `w += T/I kick`, `x += v drift` over one range of spheres, compiled
    /// for `isa`. Returns the largest |v|^2 and whether a written component is not finite.
    fn integrate_range = integrate_range_body(
        s: SphereState, f: &[Vec3], t: &[Vec3], inv_m: &[f64], inv_i: &[f64], g: Vec3,
        kick: f64, drift: f64
    ) -> (f64, bool)
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn integrate_range_body(
    s: SphereState,
    f: &[Vec3],
    t: &[Vec3],
    inv_m: &[f64],
    inv_i: &[f64],
    g: Vec3,
    kick: f64,
    drift: f64,
) -> (f64, bool) {
    let n = s.x.len();
    let (x, v, w) = (s.x, &mut s.v[..n], &mut s.w[..n]);
    let (f, t, inv_m, inv_i) = (&f[..n], &t[..n], &inv_m[..n], &inv_i[..n]);
    let mut max_v2 = 0.0f64;
    let mut bad = false;
    for i in 0..n {
        // NOTE: all loads before any store. The arrays are equal-sized allocations, so x[i],
        // v[i] and w[i] share their address modulo 4096; a load after a store to an aliasing
        // address stalls on a false dependency (measured: ~40 % of this loop).
        let (xi, vi, wi) = (x[i], v[i], w[i]);
        let vn = vi + (f[i] * inv_m[i] + g) * kick;
        let wn = wi + t[i] * (inv_i[i] * kick);
        let xn = xi + vn * drift;
        x[i] = xn;
        v[i] = vn;
        w[i] = wn;
        // NOTE: a plain comparison, not `f64::max`, whose NaN handling the loop paid for on
        // every sphere; the result is the same (a NaN |v|^2 is skipped either way, and the bad
        // flag below reports it).
        let v2 = vn.norm_squared();
        if v2 > max_v2 {
            max_v2 = v2;
        }
        // x * 0 is 0 for a finite x and NaN for an infinite or NaN one, so the sum of the nine
        // products is NaN exactly when some component is not finite: one test instead of nine.
        // (The products come first: a sum of finite components could overflow.)
        let zero = xn * 0.0 + vn * 0.0 + wn * 0.0;
        bad |= (zero.x + zero.y + zero.z).is_nan();
    }
    (max_v2, bad)
}
