//! What `gripper_sim` simulates, behind one interface whatever the fidelity: the continuum
//! gripper ([`sim_core::grip::AnalyticGripper::load`]) or the DEM rig
//! ([`sim_core::scene::GripperRig`]), driven one control period at a time by the stage position
//! and the pressure difference, in sim time.

use std::path::{Path, PathBuf};

use sim_core::grip::{AnalyticGripper, Fidelity};
use sim_core::scene::{packing_file, settled_file};
use sim_core::scene::{GripperRig, GripperSpec};

use crate::markers::SceneView;

/// The directory of the suite's parameter files: `$JAMGRIP_PARAMS`, else the repository's
/// `params/`.
pub fn params_dir() -> PathBuf {
    std::env::var_os("JAMGRIP_PARAMS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../params"))
}

/// The file of scene `scene`: a path (it has a `/` or ends in `.yaml`), or a name in
/// [`params_dir`] (`gripper_eps_free` is `params/gripper_eps_free.yaml`).
pub fn scene_path(scene: &str) -> PathBuf {
    if scene.contains('/') || scene.ends_with(".yaml") {
        PathBuf::from(scene)
    } else {
        params_dir().join(format!("{scene}.yaml"))
    }
}

/// Loads and validates the gripper scene `scene` with its seed replaced by `seed`.
pub fn load_scene(scene: &str, seed: u64) -> Result<GripperSpec, String> {
    let path = scene_path(scene);
    let mut spec = GripperSpec::load(&path)
        .map_err(|e| format!("scene '{scene}' ({}): {e}", path.display()))?;
    spec.seed = seed;
    spec.validate()
        .map_err(|e| format!("scene '{scene}': {e}"))?;
    Ok(spec)
}

/// The value of `gripper_sim`'s `fidelity` parameter that stands for the scene's own
/// `default_fidelity` (the cheapest level within its error bound).
pub const SCENE_DEFAULT_FIDELITY: &str = "default";

/// The level a `fidelity` parameter value asks for: a level's name, or
/// [`SCENE_DEFAULT_FIDELITY`] for the scene's `default_fidelity`.
pub fn resolve_fidelity(value: &str, spec: &GripperSpec) -> Result<Fidelity, String> {
    if value == SCENE_DEFAULT_FIDELITY {
        Ok(spec.default_fidelity)
    } else {
        value.parse().map_err(|e| format!("{e}"))
    }
}

/// One control period's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Force of the stage on the object along +z, N (the load cell).
    pub force_z: f64,
    pub in_contact: bool,
    /// Largest overlap / radius in the last period (0 at the analytic fidelity).
    pub max_overlap_ratio: f64,
    /// Kinetic energy of particles and membrane, J (0 at the analytic fidelity).
    pub kinetic_energy: f64,
    /// DEM steps taken.
    pub steps: u64,
    /// The run has left the contact law's valid range: the first overlap beyond the scene's
    /// `max_overlap_ratio` (the second field). The run goes on, as `jamgrip` runs do, and its
    /// results are marked invalid (`None` at the analytic fidelity).
    pub invalid_regime: Option<(sim_core::dem::OverlapEvent, f64)>,
}

impl Output {
    /// Why the run is outside the contact law's valid range, if it is.
    pub fn invalid_regime_text(&self) -> Option<String> {
        self.invalid_regime.map(|(ev, limit)| {
            format!(
                "overlap / radius {:.4} of sphere {} at step {} beyond the valid {limit}",
                ev.ratio, ev.particle, ev.step
            )
        })
    }
}

/// The simulated gripper.
pub enum Plant {
    Analytic {
        gripper: AnalyticGripper,
        /// The bag (undeformed) for the markers.
        bag: SceneView,
    },
    Dem {
        rig: Box<GripperRig>,
        particle_radius: f64,
    },
}

impl Plant {
    /// Builds the plant of `spec` at `fidelity` (packing and settling at the DEM levels: seconds
    /// to minutes). With `packing_dir`, the DEM levels start from the settled fill kept there
    /// ([`settled_file::file_name`], the files of `jamgrip grip --settled`), or settle the fill
    /// of the packing file there ([`packing_file::file_name`], the files of `jamgrip grip
    /// --packing`; packed and written if missing) and keep it; the second value then says
    /// which (`packing read from <path>; settled fill written to <path>`, or `settled fill
    /// read from <path>`).
    pub fn build(
        spec: &GripperSpec,
        fidelity: Fidelity,
        threads: usize,
        packing_dir: Option<&Path>,
    ) -> Result<(Plant, Option<String>), String> {
        match fidelity {
            Fidelity::Analytic => {
                let gripper = spec.analytic();
                gripper.validate("scene").map_err(|e| e.to_string())?;
                let r = spec.bag_radius;
                let mesh = sim_core::membrane::icosphere::icosphere(
                    3,
                    sim_core::dem::Vec3::new(0.0, 0.0, r),
                    r,
                );
                let bag = SceneView {
                    membrane_vertices: mesh.vertices.iter().map(|v| [v.x, v.y, v.z]).collect(),
                    membrane_triangles: mesh.triangles,
                    particle_centers: vec![],
                    particle_radius: 0.0,
                    object_center: [0.0, 0.0, 0.0],
                    object_radius: spec.object_radius,
                };
                Ok((Plant::Analytic { gripper, bag }, None))
            }
            level => {
                let spec = spec.at_fidelity(level);
                let (mut rig, note) = match packing_dir {
                    Some(dir) => {
                        std::fs::create_dir_all(dir).map_err(|e| {
                            format!("packing_dir: cannot create {}: {e}", dir.display())
                        })?;
                        let packing_path = dir.join(packing_file::file_name(&spec));
                        let settled_path = dir.join(settled_file::file_name(&spec, threads));
                        let mut packing_note = None;
                        let mut pack = || {
                            let (packing, origin) =
                                packing_file::load_or_pack(&spec, &packing_path)?;
                            packing_note = Some(format!(
                                "packing {} {}; ",
                                origin.preposition(),
                                packing_path.display()
                            ));
                            Ok(packing)
                        };
                        let (fill, origin) = settled_file::load_or_settle(
                            &spec,
                            threads,
                            &settled_path,
                            &mut pack,
                            &mut |_, _| {},
                        )
                        .map_err(|e| format!("packing_dir: {e}"))?;
                        let note = format!(
                            "{}{}",
                            packing_note.unwrap_or_default(),
                            origin.describe(&settled_path)
                        );
                        let rig = spec.rig_from_settled(fill).map_err(|e| e.to_string())?;
                        (rig, Some(note))
                    }
                    None => {
                        let packing = spec.pack().map_err(|e| e.to_string())?;
                        let rig = spec
                            .rig(&packing, threads, &mut |_, _| {})
                            .map_err(|e| e.to_string())?;
                        (rig, None)
                    }
                };
                if let Some(f) = rig.failure.take() {
                    return Err(format!("settling failed: {f}"));
                }
                Ok((
                    Plant::Dem {
                        rig: Box::new(rig),
                        particle_radius: spec.particle_radius,
                    },
                    note,
                ))
            }
        }
    }

    /// The control period nearest `requested` (s) the plant can run: the DEM rig's is a whole
    /// number of steps. The scene's own `control_period` (the process updates of `jamgrip`,
    /// 0.2 ms) is not used here: each period is a lockstep exchange with the controllers, and
    /// at 5 kHz those exchanges alone kept the DEM below real time.
    pub fn period(&self, requested: f64) -> f64 {
        match self {
            Plant::Analytic { .. } => requested,
            Plant::Dem { rig, .. } => rig.period_near(requested),
        }
    }

    /// One control period from stage position `z` (m) moving at `v` (m/s) under pressure
    /// difference `dp` (Pa), `period` s long. An error is a detected failure (the run stops):
    /// a non-finite input or state, a membrane self-intersection. An overlap beyond the valid
    /// range is not: it is reported in [`Output::invalid_regime`].
    pub fn advance(&mut self, z: f64, v: f64, dp: f64, period: f64) -> Result<Output, String> {
        match self {
            Plant::Analytic { gripper, .. } => {
                let load = gripper
                    .load(z, v, dp)
                    .map_err(|e| format!("non-finite input: {e}"))?;
                Ok(Output {
                    force_z: load.force_z,
                    in_contact: load.in_contact,
                    max_overlap_ratio: 0.0,
                    kinetic_energy: 0.0,
                    steps: 0,
                    invalid_regime: None,
                })
            }
            Plant::Dem { rig, .. } => {
                let before = rig.world.step_count();
                let load = rig.advance_over(z + v * period, dp, period)?;
                let d = rig.world.diagnostics();
                if let Some(si) = &d.self_intersection {
                    return Err(format!("membrane self-intersection: {si:?}"));
                }
                let e = rig.world.kinetic_energy();
                if !e.is_finite() {
                    return Err("diverged: non-finite kinetic energy".into());
                }
                Ok(Output {
                    force_z: load.force_z,
                    in_contact: load.in_contact,
                    max_overlap_ratio: d.max_overlap_ratio,
                    kinetic_energy: e,
                    steps: rig.world.step_count() - before,
                    invalid_regime: d
                        .invalid_overlap
                        .map(|ev| (ev, rig.world.settings().max_overlap_ratio)),
                })
            }
        }
    }

    /// The scene for the markers at stage position `z` (m), in the gripper frame (z up, origin
    /// at the bag's lowest point).
    pub fn view(&self, z: f64) -> SceneView {
        match self {
            Plant::Analytic { bag, .. } => {
                let mut v = bag.clone();
                v.object_center = [0.0, 0.0, z - v.object_radius];
                v
            }
            Plant::Dem {
                rig,
                particle_radius,
            } => {
                let o = rig.lowest_point();
                let shift = |x: &sim_core::dem::Vec3| [x.x, x.y, x.z - o];
                let m = &rig.world.membranes()[0];
                let obj = &rig.world.objects()[0];
                SceneView {
                    membrane_vertices: m.positions().iter().map(shift).collect(),
                    membrane_triangles: m.triangles().to_vec(),
                    particle_centers: rig.world.particles().position.iter().map(shift).collect(),
                    particle_radius: *particle_radius,
                    object_center: shift(&obj.center),
                    object_radius: obj.radius,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_fidelity_is_the_scenes_own_choice_and_names_pass_through() {
        let spec = load_scene("gripper_eps_free", 1).expect("the shipped scene loads");
        assert_eq!(
            resolve_fidelity(SCENE_DEFAULT_FIDELITY, &spec).unwrap(),
            spec.default_fidelity
        );
        for f in Fidelity::ALL {
            assert_eq!(resolve_fidelity(f.name(), &spec).unwrap(), f);
        }
        let e = resolve_fidelity("best", &spec).unwrap_err();
        assert!(e.contains("fidelity") && e.contains("medium"), "{e}");
    }
}
