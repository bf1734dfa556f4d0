//! The settled gripper on disk ([`SettledFill`]): the fill consolidated and settled in its bag,
//! kept whole (every sphere's and vertex's state, the contact histories, the neighbour lists,
//! the thread chunks), so a grip that starts from it runs bit for bit as one that settled
//! first. The settling takes 1.5-4.5 minutes at full fidelity, once per filled gripper.
//!
//! What the settling depends on is the file's key ([`key`]): the scene without the parts that
//! act only after it (the process, `membrane_slack`, `process_mass_scale`,
//! `fluidized_friction`, `control_period`, `bulk_poisson_ratio`, `default_fidelity`), and the
//! thread count, which changes the order of the force sums. So the cup scene and its faster
//! protocol share one file, as do the mass-scaling and slack variants of a scene. The
//! instruction set does not enter: the state is the same with every set ("The DEM core").
//!
//! The format is CBOR (binary, every number exact): a version line, the key, and the state.
//! A file written by another version of the simulator can hold a state that version would
//! have reached and this one would not; the version line changes with the format, not with
//! the physics, so delete the files when the DEM changes (as with the packing files).
//!
//! `jamgrip grip --settled` and `gripper_sim`'s `packing_dir` use these files.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::dem::{DemWorld, WorldSnapshot};
use crate::grip::Phase;
use crate::scene::packing_file::PackingFileError;
use crate::scene::{GripperError, GripperSpec, Packing, SettledFill};

const MAGIC: &str = "jamgrip settled gripper v1";

/// Fields that act only after the settling and were added to the scene after settled files
/// were first written: removed before [`AFTER_SETTLING`]'s, keeping the order of the others, so
/// the key is the one a scene without the field had.
const ADDED_AFTER_SETTLING: [&str; 2] = ["weightless_process", "process_grain_density"];

/// Scene fields that act only after the settling ([`GripperSpec::rig_from_settled`] and the
/// process), left out of the key. They are removed as `Mapping::remove` does, which moves the
/// last field into the removed one's place, so this list and its order are part of every key
/// written: a field added to it would reorder the keys of the settled files on disk.
const AFTER_SETTLING: [&str; 7] = [
    "process",
    "membrane_slack",
    "process_mass_scale",
    "fluidized_friction",
    "control_period",
    "bulk_poisson_ratio",
    "default_fidelity",
];

/// Why a settled-gripper file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum SettledFileError {
    #[error("settled gripper file {}: cannot read it: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("settled gripper file {}: cannot write it: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("settled gripper file {}: settled for another scene: it has `{got}` where the scene needs `{want}`; delete it or name another file", path.display())]
    OtherKey {
        path: PathBuf,
        got: String,
        want: String,
    },
    #[error("settled gripper file {}: {what}", path.display())]
    Format { path: PathBuf, what: String },
    /// The packing the settling needs.
    #[error(transparent)]
    Packing(#[from] PackingFileError),
    /// Settling anew failed to start (the scene's own check).
    #[error(transparent)]
    Settle(#[from] GripperError),
}

/// Where [`load_or_settle`]'s fill came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SettledOrigin {
    /// Read from the file.
    Read,
    /// Settled anew and written to the file.
    Written,
    /// Settled anew, and not written, because the settling failed.
    Failed,
}

impl SettledOrigin {
    /// A log line: `settled fill read from <path>`, `... written to <path>`, or why not.
    pub fn describe(self, path: &Path) -> String {
        match self {
            SettledOrigin::Read => format!("settled fill read from {}", path.display()),
            SettledOrigin::Written => format!("settled fill written to {}", path.display()),
            SettledOrigin::Failed => format!(
                "settled fill not written to {} (the settling failed)",
                path.display()
            ),
        }
    }
}

#[derive(Serialize, Deserialize)]
struct FileBody {
    magic: String,
    key: String,
    consolidation_steps: u64,
    world: WorldSnapshot,
}

/// What the settled fill of `spec` (a spec at its fidelity) on `threads` threads depends on:
/// the scene as YAML without [`ADDED_AFTER_SETTLING`]'s and [`AFTER_SETTLING`]'s fields, and
/// the thread count.
pub fn key(spec: &GripperSpec, threads: usize) -> String {
    let mut value = serde_yaml_ng::to_value(spec).expect("a scene is plain data");
    if let serde_yaml_ng::Value::Mapping(m) = &mut value {
        for field in ADDED_AFTER_SETTLING {
            m.shift_remove(field);
        }
        for field in AFTER_SETTLING {
            m.remove(field);
        }
    }
    let yaml = serde_yaml_ng::to_string(&value).expect("a scene is plain data");
    format!("{yaml}threads: {threads}\n")
}

/// The file name of the settled fill of `spec` on `threads` threads in a directory: the seed,
/// a 64-bit FNV-1a hash of the [`key`], and the threads.
pub fn file_name(spec: &GripperSpec, threads: usize) -> String {
    let hash = key(spec, threads)
        .bytes()
        .fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        });
    format!(
        "settled_seed{}_{hash:016x}_threads{threads}.cbor",
        spec.seed
    )
}

/// Reads the settled fill at `path` if the file exists, else settles the fill of `pack()`
/// for `spec` (a spec at its fidelity) and writes it there unless the settling failed. A file
/// settled for another key is refused with the first line in which the keys differ.
pub fn load_or_settle(
    spec: &GripperSpec,
    threads: usize,
    path: &Path,
    pack: &mut dyn FnMut() -> Result<Packing, PackingFileError>,
    progress: &mut dyn FnMut(f64, Phase),
) -> Result<(SettledFill, SettledOrigin), SettledFileError> {
    let want = key(spec, threads);
    if path.exists() {
        return Ok((read(path, &want)?, SettledOrigin::Read));
    }
    let packing = pack()?;
    let fill = spec.settle_fill(&packing, threads, progress)?;
    if fill.failure.is_some() {
        return Ok((fill, SettledOrigin::Failed));
    }
    write(path, &want, &fill)?;
    Ok((fill, SettledOrigin::Written))
}

/// Writes `fill` (settled for the key `key`) to `path`, whole or not at all.
pub fn write(path: &Path, key: &str, fill: &SettledFill) -> Result<(), SettledFileError> {
    let world = fill
        .world
        .snapshot()
        .map_err(|e| SettledFileError::Format {
            path: path.to_path_buf(),
            what: format!("the settled world cannot be kept: {e}"),
        })?;
    let body = FileBody {
        magic: MAGIC.into(),
        key: key.into(),
        consolidation_steps: fill.consolidation_steps,
        world,
    };
    let mut bytes = Vec::new();
    ciborium::into_writer(&body, &mut bytes).map_err(|e| SettledFileError::Format {
        path: path.to_path_buf(),
        what: format!("cannot encode the state: {e}"),
    })?;
    // Whole or not at all, as the packing files: a reader never sees half a file.
    let partial = path.with_extension(format!("partial.{}", std::process::id()));
    std::fs::write(&partial, bytes)
        .and_then(|()| std::fs::rename(&partial, path))
        .map_err(|source| SettledFileError::Write {
            path: path.to_path_buf(),
            source,
        })
}

/// Reads the settled fill at `path`, refusing one of a key other than `want`.
pub fn read(path: &Path, want: &str) -> Result<SettledFill, SettledFileError> {
    let bytes = std::fs::read(path).map_err(|source| SettledFileError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |what: String| SettledFileError::Format {
        path: path.to_path_buf(),
        what,
    };
    let body: FileBody =
        ciborium::from_reader(&bytes[..]).map_err(|e| bad(format!("not a `{MAGIC}` file: {e}")))?;
    if body.magic != MAGIC {
        return Err(bad(format!("`{}` is not `{MAGIC}`", body.magic)));
    }
    if body.key != want {
        let (got, want) = first_difference(&body.key, want);
        return Err(SettledFileError::OtherKey {
            path: path.to_path_buf(),
            got,
            want,
        });
    }
    let world = DemWorld::from_snapshot(body.world).map_err(|e| bad(e.to_string()))?;
    Ok(SettledFill {
        world,
        consolidation_steps: body.consolidation_steps,
        failure: None,
    })
}

/// The first line in which two keys differ, each with its YAML path (`grain.youngs_modulus:
/// 10000000.0`).
fn first_difference(got: &str, want: &str) -> (String, String) {
    let (g, w): (Vec<&str>, Vec<&str>) = (got.lines().collect(), want.lines().collect());
    let k = (0..g.len().max(w.len()))
        .find(|&k| g.get(k) != w.get(k))
        .unwrap_or(0);
    let with_path = |lines: &[&str]| -> String {
        let Some(line) = lines.get(k) else {
            return "nothing".into();
        };
        let indent = |l: &str| l.len() - l.trim_start().len();
        let mut path = vec![line.trim().to_string()];
        let mut level = indent(line);
        for l in lines[..k].iter().rev() {
            if indent(l) < level && l.trim_end().ends_with(':') {
                path.push(l.trim().trim_end_matches(':').to_string());
                level = indent(l);
            }
        }
        path.reverse();
        path.join(".")
    };
    (with_path(&g), with_path(&w))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_difference_is_named_by_its_yaml_path() {
        let a = "seed: 1\ngrain:\n  youngs_modulus: 1.0\n  friction: 0.5\nmembrane:\n  youngs_modulus: 2.0\nthreads: 1\n";
        let b = a.replace("  youngs_modulus: 2.0", "  youngs_modulus: 3.0");
        assert_eq!(
            first_difference(a, &b),
            (
                "membrane.youngs_modulus: 2.0".into(),
                "membrane.youngs_modulus: 3.0".into()
            )
        );
        let c = a.replace("threads: 1", "threads: 2");
        assert_eq!(
            first_difference(a, &c),
            ("threads: 1".into(), "threads: 2".into())
        );
        assert_eq!(
            first_difference("seed: 1\n", "seed: 1\nthreads: 2\n"),
            ("nothing".into(), "threads: 2".into())
        );
    }
}
