//! The grip process (paper section 2, Figs. 2 and 3; section 3.2, Fig. 10) behind one interface
//! for every fidelity: a [`GripCycle`] state machine drives either the continuum model
//! ([`analytic`]) or the DEM gripping scene ([`crate::scene::gripper`]), and both return a
//! [`GripResult`].

pub mod analytic;
pub mod process;

use serde::{Deserialize, Serialize};

pub use analytic::{run_analytic, AnalyticGripper, AnalyticLoad};
pub use process::{
    Command, GripCycle, GripProcessSpec, Measurement, Phase, PhaseBoundary, SettleSpec,
};

pub use crate::fidelity::Fidelity;

use crate::dem::{SphereLoad, LOAD_BANDS};

/// Where the gripper presses the object: its contact load by bands of polar angle, 10 degrees
/// each from the object's top (the pole facing the mount; [`SphereLoad::band_of`]), averaged
/// over one control period. The continuum model puts the counterpressure p_c (Eq. 3) on every
/// band of the wrapped cap; this is what the DEM puts there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactProfile {
    /// End of the control period, s.
    pub time: f64,
    /// The phase the period ran in (set by the grip process; `None` from a rig driven from
    /// outside, such as the `gripper_sim` node).
    pub phase: Option<Phase>,
    /// Object radius, m (for the band areas).
    pub object_radius: f64,
    /// Normal-force magnitudes on each band, N.
    pub normal_force: [f64; LOAD_BANDS],
    /// z component of the contact force on the object from each band, N (positive: up, into
    /// the gripper, i.e. holding the object against the stage; the load cell reads minus their
    /// sum).
    pub force_z: [f64; LOAD_BANDS],
    /// Of `force_z`, the part of the friction (tangential) forces, N.
    pub friction_z: [f64; LOAD_BANDS],
}

impl ContactProfile {
    /// No contact, for an object of `object_radius` (m), at `time` (s).
    pub fn empty(time: f64, object_radius: f64) -> Self {
        ContactProfile {
            time,
            phase: None,
            object_radius,
            normal_force: [0.0; LOAD_BANDS],
            force_z: [0.0; LOAD_BANDS],
            friction_z: [0.0; LOAD_BANDS],
        }
    }

    /// Adds `load` (one step's) with weight `w` (1 / steps of the period, for the mean).
    pub fn add(&mut self, load: &SphereLoad, w: f64) {
        for k in 0..LOAD_BANDS {
            self.normal_force[k] += w * load.band_normal_force[k];
            self.force_z[k] += w * load.band_force_z[k];
            self.friction_z[k] += w * load.band_friction_z[k];
        }
    }

    /// Mean contact pressure on band `k`, Pa.
    pub fn pressure(&self, k: usize) -> f64 {
        self.normal_force[k] / SphereLoad::band_area(self.object_radius, k)
    }
}

/// One sample of the load-cell signal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GripSample {
    /// Time, s.
    pub time: f64,
    /// Force of the stage on the object along z (positive: pushing into the gripper), N; the
    /// mean over the control period before `time`.
    pub force_z: f64,
    /// Stage position, m.
    pub stage_position: f64,
    /// Pressure difference across the membrane, Pa (negative: overpressure).
    pub pressure_difference: f64,
    /// The cycle's phase from `time` on. The instantaneous fields (stage position, volume,
    /// wrap) belong to it, so the first sample of a phase is the state that phase starts
    /// from; `force_z`, the mean over the period before, belongs to the phase of the sample
    /// before ([`GripResult::periods`] pairs them).
    pub phase: Phase,
    /// Volume enclosed by the membrane, m^3 (NaN at the analytic fidelity): shows the gripper
    /// shrinking under the vacuum.
    pub bag_volume: f64,
    /// How far the membrane wraps the object: the largest polar angle, from the object's top
    /// (the pole facing the mount), of a membrane vertex within 5 % of the object radius of its
    /// surface, degrees (90: down to the equator; 0 when nothing is that close; NaN at the
    /// analytic fidelity).
    pub wrap_angle_deg: f64,
}

/// What a grip cycle measured, at any fidelity.
#[derive(Debug, Clone, PartialEq)]
pub struct GripResult {
    pub fidelity: Fidelity,
    /// Largest pulling force during the pull, N (>= 0).
    pub holding_force: f64,
    /// The continuum model's holding force (Eq. 8) for the same geometry, friction and vacuum, N.
    pub continuum_holding_force: f64,
    /// The continuum model over the cap the membrane actually wraps when the pull starts
    /// (Eq. 8 integrated over the cap of half-angle [`GripResult::wrap_at`]`(Phase::Pull)`,
    /// at the full vacuum and the same counterpressure and friction), N; negative when a cap
    /// that small presses the object out; NaN at the analytic fidelity or without a pull.
    pub continuum_cap_holding_force: f64,
    /// Largest lifting force before the pull, N (>= 0; the gripper shrinking onto the object).
    pub lifting_force_before_pull: f64,
    /// The object was released within the pull distance.
    pub released: bool,
    /// Phase boundaries in order (fluidize first; done last if the cycle completed).
    pub phases: Vec<PhaseBoundary>,
    /// Time of first contact and of release, s.
    pub contact_established: Option<f64>,
    pub contact_lost: Option<f64>,
    /// Relaxation and evacuation ended by the settle criterion, not by their time limit.
    pub relaxation_settled: bool,
    pub evacuation_settled: bool,
    /// The load-cell signal.
    pub signal: Vec<GripSample>,
    /// Simulated time at the end, s.
    pub end_time: f64,
    /// DEM steps of the whole cycle, the fill's consolidation and settling included (0 at the
    /// analytic fidelity), and the step, s.
    pub steps: u64,
    pub time_step: f64,
    /// Granulate spheres (0 at the analytic fidelity).
    pub particles: usize,
    /// Largest overlap / radius seen.
    pub peak_overlap_ratio: f64,
    /// The overlap detector flagged the run.
    pub invalid_overlap: bool,
    /// The membrane crossed itself.
    pub self_intersection: bool,
    /// Mean spring strain of the settled membrane (`None` at the analytic fidelity).
    pub settled_membrane_strain: Option<f64>,
    /// Of `steps`, those of the consolidation, which has a clock of its own: `end_time` and the
    /// phase times count from the second settling (0 at the analytic fidelity).
    pub consolidation_steps: u64,
    /// The failure that stopped the run, if one did.
    pub failure: Option<String>,
    /// The contact profile on the object of every control period from the start of the
    /// evacuation on (empty at the analytic fidelity).
    pub profiles: Vec<ContactProfile>,
}

impl GripResult {
    /// The largest force of the stage on the object during the immersion, N (the peak of
    /// Fig. 2's immersion; 0 when nothing was touched).
    pub fn peak_immersion_force(&self) -> f64 {
        self.periods()
            .filter(|(phase, _)| *phase == Phase::Immersion)
            .map(|(_, s)| s.force_z)
            .fold(0.0, f64::max)
    }

    /// Each control period as the phase it ran in (that of the sample before) and the sample
    /// that closes it, whose [`GripSample::force_z`] is the period's mean load-cell force. The
    /// largest `-force_z` of the pull's periods is the holding force.
    pub fn periods(&self) -> impl Iterator<Item = (Phase, &GripSample)> + '_ {
        self.signal.windows(2).map(|w| (w[0].phase, &w[1]))
    }

    /// The result of a finished `cycle`: its holding force, phases, contacts and settle flags,
    /// with the continuum value, the signal and the end time; the DEM fields (steps, particles,
    /// detector flags) empty, for the caller to fill.
    pub fn from_cycle(
        fidelity: Fidelity,
        cycle: &GripCycle,
        continuum_holding_force: f64,
        signal: Vec<GripSample>,
        end_time: f64,
    ) -> Self {
        let (relaxation_settled, evacuation_settled) = cycle.settled();
        GripResult {
            fidelity,
            holding_force: cycle.holding_force(),
            continuum_holding_force,
            continuum_cap_holding_force: f64::NAN,
            lifting_force_before_pull: cycle.lifting_force_before_pull(),
            released: cycle.released(),
            phases: cycle.boundaries().to_vec(),
            contact_established: cycle.contact_established(),
            contact_lost: cycle.contact_lost(),
            relaxation_settled,
            evacuation_settled,
            signal,
            end_time,
            steps: 0,
            time_step: 0.0,
            particles: 0,
            peak_overlap_ratio: 0.0,
            invalid_overlap: false,
            self_intersection: false,
            settled_membrane_strain: None,
            consolidation_steps: 0,
            failure: None,
            profiles: Vec::new(),
        }
    }

    /// The cycle completed (done reached, object released) with no failure and no invalid-regime
    /// flag.
    pub fn valid(&self) -> bool {
        self.released
            && self.failure.is_none()
            && !self.invalid_overlap
            && !self.self_intersection
            && self.phases.last().is_some_and(|b| b.phase == Phase::Done)
    }

    /// The wrap angle (deg, [`GripSample::wrap_angle_deg`]) of the first sample of `phase`;
    /// `None` if the cycle never reached it or has no wrap (the analytic fidelity).
    pub fn wrap_at(&self, phase: Phase) -> Option<f64> {
        self.signal
            .iter()
            .find(|s| s.phase == phase)
            .map(|s| s.wrap_angle_deg)
            .filter(|w| w.is_finite())
    }

    /// The contact profile of the last control period before the pull: the evacuated grip,
    /// whose load the pull starts from. `None` if the cycle did not get to the pull.
    pub fn profile_before_pull(&self) -> Option<&ContactProfile> {
        self.phase_start(Phase::Pull)?;
        self.profiles
            .iter()
            .rev()
            .find(|p| p.phase == Some(Phase::Evacuation))
    }

    /// The contact profile of the period of the holding force: the pull's period whose contacts
    /// lift the object most (their z forces sum to minus the load cell's reading). `None`
    /// without a holding force.
    pub fn profile_at_holding_force(&self) -> Option<&ContactProfile> {
        let lift = |p: &ContactProfile| p.force_z.iter().sum::<f64>();
        self.profiles
            .iter()
            .filter(|p| p.phase == Some(Phase::Pull) && lift(p) > 0.0)
            .max_by(|a, b| lift(a).total_cmp(&lift(b)))
            .filter(|_| self.holding_force > 0.0)
    }

    /// Start time of `phase`, s.
    pub fn phase_start(&self, phase: Phase) -> Option<f64> {
        self.phases
            .iter()
            .find(|b| b.phase == phase)
            .map(|b| b.time)
    }
}
