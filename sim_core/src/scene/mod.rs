//! Scenes: plain data read from ROS 2 parameter YAML files in `params/`, validated once at the
//! boundary into typed configurations the core then trusts.
//!
//! A scene file is a ROS 2 parameter file (`node_name: ros__parameters: ...`) whose parameters
//! hold one scene block (for example `box_scene`), so the same file can be handed to the
//! `gripper_sim` node with `--params-file` and to `jamgrip` with `--scene`.

pub mod box_scene;
pub mod gripper;
pub mod hollow_sphere;
pub mod packing;
pub mod packing_file;
pub mod settled_file;

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::ConfigError;

pub use box_scene::{BoxScene, BoxSceneSpec};
pub use gripper::{GripperError, GripperRig, GripperSpec, RigLoad, SettledFill};
pub use hollow_sphere::{HollowSphereResult, HollowSphereSpec};
pub use packing::{pack_shell, Packing, PackingError, ShellPackingSpec};
pub use packing_file::{PackingFileError, PackingOrigin};

/// Reads a ROS 2 parameter file and returns the `ros__parameters` mapping of the first node
/// that has the key `block`, as a YAML value.
pub fn read_scene_block(path: &Path, block: &str) -> Result<serde_yaml_ng::Value, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    let doc: BTreeMap<String, serde_yaml_ng::Value> =
        serde_yaml_ng::from_str(&text).map_err(|e| ConfigError::Parse {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
    for node in doc.values() {
        if let Some(value) = node.get("ros__parameters").and_then(|p| p.get(block)) {
            return Ok(value.clone());
        }
    }
    Err(ConfigError::Empty {
        field: format!("{}: <node>.ros__parameters.{block}", path.display()),
        why: "no node of this parameter file defines this scene block",
    })
}

/// Reads scene block `block` of a parameter file ([`read_scene_block`]) into `T`; a field that
/// does not parse is an error naming the block.
pub fn load_scene_block<T: serde::de::DeserializeOwned>(
    path: &Path,
    block: &str,
) -> Result<T, ConfigError> {
    let value = read_scene_block(path, block)?;
    serde_yaml_ng::from_value(value).map_err(|e| ConfigError::Parse {
        path: path.display().to_string(),
        message: format!("{block}: {e}"),
    })
}

/// Parses a CSV file of `x_m,y_m,z_m` rows (one header line) into positions, m.
pub fn read_positions_csv(path: &Path) -> Result<Vec<[f64; 3]>, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    let mut out = Vec::new();
    for (line_no, line) in text.lines().enumerate().skip(1) {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let mut xyz = [0.0; 3];
        let mut fields = line.split(',');
        for (k, c) in xyz.iter_mut().enumerate() {
            let f = fields.next().ok_or_else(|| ConfigError::Parse {
                path: path.display().to_string(),
                message: format!("line {}: expected 3 columns x_m,y_m,z_m", line_no + 1),
            })?;
            *c = f.trim().parse().map_err(|e| ConfigError::Parse {
                path: path.display().to_string(),
                message: format!("line {} column {}: {e}", line_no + 1, k + 1),
            })?;
        }
        crate::error::check_finite3(&format!("{}:{}", path.display(), line_no + 1), xyz)?;
        out.push(xyz);
    }
    Ok(out)
}

/// Checks a scene's `time_step_fraction` (in (0, 1] of the critical step, and only when no
/// absolute `time_step` is given); `block` names the scene block in the message.
pub(crate) fn check_step_fraction(
    block: &str,
    time_step: Option<f64>,
    fraction: Option<f64>,
) -> Result<(), ConfigError> {
    let Some(f) = fraction else {
        return Ok(());
    };
    let field = format!("{block}.time_step_fraction");
    crate::error::check_range(
        &field,
        f,
        0.0,
        true,
        1.0,
        false,
        "(0, 1] of the critical step",
    )?;
    if time_step.is_some() {
        return Err(ConfigError::OutOfRange {
            field,
            value: f,
            valid: "null when the scene's time_step is set",
        });
    }
    Ok(())
}
