//! A box of spheres between plane walls: the LIGGGHTS benchmark scene and its relatives.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::dem::{
    ContactTable, ContactVariant, DemSettings, DemWorld, MaterialId, MaterialSpec, OverlapPolicy,
    PairOverride, Particles, PlaneWall, SpatialOrder, Vec3, VectorInstructions,
};
use crate::error::{check_finite3, check_positive, ConfigError};

/// The `box_scene` block of a parameter file, as written (unvalidated).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSceneSpec {
    /// Time step, s; omitted: the default fraction of the critical step.
    #[serde(default)]
    pub time_step: Option<f64>,
    /// Run even above the critical step.
    #[serde(default)]
    pub force_time_step: bool,
    /// Steps run before timing starts.
    #[serde(default)]
    pub warmup_steps: u64,
    /// Timed steps.
    pub steps: u64,
    /// Gravitational acceleration, m/s^2.
    pub gravity: [f64; 3],
    /// Neighbour-list skin, m (the cell search's candidate list).
    pub neighbor_skin: f64,
    /// Skin of the contact list that the force kernel walks, m, in (0, neighbor_skin]. Default:
    /// an eighth of `neighbor_skin` ([`DemSettings::contact_skin`]). The end state does not
    /// depend on it.
    #[serde(default)]
    pub neighbor_contact_skin: Option<f64>,
    /// Largest valid overlap / radius. Default 0.1.
    #[serde(default = "default_overlap_ratio")]
    pub max_overlap_ratio: f64,
    /// Characteristic impact speed for the Hertz contact time, m/s. Default 1.
    #[serde(default = "default_impact_velocity")]
    pub impact_velocity: f64,
    /// Renumber the spheres spatially every this many cell searches (0: never). Default 0.
    #[serde(default)]
    pub spatial_sort_every: u64,
    /// The order of that renumbering: `morton` (default) or `slabs` (thread chunks across the
    /// packing's smallest cross-section; only at two or more threads).
    #[serde(default)]
    pub spatial_order: SpatialOrder,
    /// The law variant: `consistent` (default) or `liggghts`.
    #[serde(default)]
    pub contact_variant: ContactVariant,
    /// Materials by name.
    pub materials: BTreeMap<String, MaterialSpec>,
    /// Restitution and friction of specific pairs, keyed `a/b`.
    #[serde(default)]
    pub pairs: BTreeMap<String, PairOverride>,
    /// The spheres.
    pub particles: ParticleBlockSpec,
    /// Plane walls by name.
    #[serde(default)]
    pub walls: BTreeMap<String, WallSpec>,
}

/// Spheres of one radius and material at positions read from a CSV file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleBlockSpec {
    /// CSV with header `x_m,y_m,z_m`, relative to the parameter file.
    pub positions_csv: String,
    /// Radius, m.
    pub radius: f64,
    /// Material name.
    pub material: String,
}

/// A plane wall as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// A point of the plane, m.
    pub point: [f64; 3],
    /// Normal towards the spheres (normalised on load).
    pub normal: [f64; 3],
    /// Material name.
    pub material: String,
}

fn default_overlap_ratio() -> f64 {
    0.1
}

fn default_impact_velocity() -> f64 {
    1.0
}

/// A validated box scene.
#[derive(Debug, Clone)]
pub struct BoxScene {
    /// The spheres at their start positions.
    pub particles: Particles,
    /// The walls.
    pub walls: Vec<PlaneWall>,
    /// Contact constants for every material pair.
    pub table: ContactTable,
    /// World settings (threads = 1; set before building).
    pub settings: DemSettings,
    /// Steps before timing.
    pub warmup_steps: u64,
    /// Timed steps.
    pub steps: u64,
}

impl BoxScene {
    /// Loads and validates the `box_scene` block of the parameter file at `path`.
    pub fn load(path: &Path) -> Result<BoxScene, ConfigError> {
        let spec: BoxSceneSpec = super::load_scene_block(path, "box_scene")?;
        let dir = path.parent().unwrap_or(Path::new("."));
        spec.validate(dir)
    }

    /// Builds the world with `threads` worker threads.
    pub fn build(&self, threads: usize) -> Result<DemWorld, ConfigError> {
        let settings = DemSettings {
            threads,
            ..self.settings.clone()
        };
        DemWorld::new(
            self.particles.clone(),
            self.walls.clone(),
            self.table.clone(),
            settings,
        )
    }
}

impl BoxSceneSpec {
    /// Validates every field; relative file names resolve against `dir`.
    pub fn validate(&self, dir: &Path) -> Result<BoxScene, ConfigError> {
        if self.materials.is_empty() {
            return Err(ConfigError::Empty {
                field: "box_scene.materials".into(),
                why: "at least one material is needed",
            });
        }
        let names: Vec<&String> = self.materials.keys().collect();
        let mut materials = Vec::with_capacity(names.len());
        for (name, m) in &self.materials {
            materials.push(m.validate(&format!("box_scene.materials.{name}"))?);
        }
        let id_of = |field: &str, name: &str| -> Result<MaterialId, ConfigError> {
            names
                .iter()
                .position(|n| n.as_str() == name)
                .map(|p| p as MaterialId)
                .ok_or_else(|| ConfigError::UnknownReference {
                    field: field.to_string(),
                    what: "material",
                    name: name.to_string(),
                })
        };
        let mut overrides = Vec::new();
        for (key, o) in &self.pairs {
            let field = format!("box_scene.pairs.{key}");
            let (a, b) = key.split_once('/').ok_or_else(|| ConfigError::Parse {
                path: field.clone(),
                message: "pair keys are 'material_a/material_b'".into(),
            })?;
            let check = MaterialSpec {
                youngs_modulus: 1.0,
                poisson_ratio: 0.0,
                restitution: o.restitution,
                friction: o.friction,
                density: 1.0,
            };
            check.validate(&field)?;
            overrides.push((id_of(&field, a)?, id_of(&field, b)?, *o));
        }
        let table = ContactTable::new(materials, &overrides, self.contact_variant);

        let p = &self.particles;
        let radius = check_positive("box_scene.particles.radius", p.radius)?;
        let mat = id_of("box_scene.particles.material", &p.material)?;
        let positions = super::read_positions_csv(&dir.join(&p.positions_csv))?;
        if positions.is_empty() {
            return Err(ConfigError::Empty {
                field: "box_scene.particles.positions_csv".into(),
                why: "the file lists no position",
            });
        }
        let density = table.material(mat).density;
        let mut particles = Particles::default();
        for x in positions {
            particles.push(Vec3::from(x), radius, density, mat);
        }

        let mut walls = Vec::new();
        for (name, w) in &self.walls {
            let field = format!("box_scene.walls.{name}");
            let point = check_finite3(&format!("{field}.point"), w.point)?;
            let normal = Vec3::from(check_finite3(&format!("{field}.normal"), w.normal)?);
            let len = normal.norm();
            if len <= 0.0 {
                return Err(ConfigError::OutOfRange {
                    field: format!("{field}.normal"),
                    value: len,
                    valid: "a non-zero vector",
                });
            }
            walls.push(PlaneWall {
                point: Vec3::from(point),
                normal: normal / len,
                material: id_of(&format!("{field}.material"), &w.material)?,
            });
        }

        if self.steps == 0 {
            return Err(ConfigError::OutOfRange {
                field: "box_scene.steps".into(),
                value: 0.0,
                valid: "[1, inf)",
            });
        }
        let settings = DemSettings {
            time_step: self
                .time_step
                .map(|dt| check_positive("box_scene.time_step", dt))
                .transpose()?,
            force_time_step: self.force_time_step,
            gravity: Vec3::from(check_finite3("box_scene.gravity", self.gravity)?),
            skin: check_positive("box_scene.neighbor_skin", self.neighbor_skin)?,
            contact_skin: self
                .neighbor_contact_skin
                .map(|s| {
                    let s = check_positive("box_scene.neighbor_contact_skin", s)?;
                    crate::error::check_derived(
                        s <= self.neighbor_skin,
                        "box_scene.neighbor_contact_skin",
                        s,
                        || format!("(0, {}] (neighbor_skin)", self.neighbor_skin),
                    )?;
                    Ok::<f64, ConfigError>(s)
                })
                .transpose()?,
            max_overlap_ratio: check_positive(
                "box_scene.max_overlap_ratio",
                self.max_overlap_ratio,
            )?,
            overlap_policy: OverlapPolicy::Flag,
            impact_velocity: check_positive("box_scene.impact_velocity", self.impact_velocity)?,
            threads: 1,
            // No divergence detector in the benchmark scene: it runs the same work as LIGGGHTS.
            energy_growth_limit: None,
            energy_check_every: 100,
            spatial_sort_every: self.spatial_sort_every,
            spatial_order: self.spatial_order,
            vector_instructions: VectorInstructions::Auto,
        };
        Ok(BoxScene {
            particles,
            walls,
            table,
            settings,
            warmup_steps: self.warmup_steps,
            steps: self.steps,
        })
    }
}
