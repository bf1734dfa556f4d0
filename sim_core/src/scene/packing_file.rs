//! A gripper fill ([`Packing`]) on disk, so grip runs that differ only in materials, process
//! or membrane rest state pack once (a full-fidelity packing takes minutes).
//!
//! The format is text: a `# jamgrip gripper packing v1` line, a `# key:` line naming what the
//! packing depends on (seed, particle radius, bag radius, membrane level, fill fraction), a
//! `# stats:` line, the header `x_m,y_m,z_m` and one sphere centre per line, every number
//! written so it reads back bit-identically.
//!
//! `jamgrip grip --packing`, the studies' `--packing-dir` and `gripper_sim`'s `packing_dir`
//! parameter share these files.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::dem::Vec3;
use crate::scene::{GripperError, GripperSpec, Packing};

const MAGIC: &str = "# jamgrip gripper packing v1";

/// Why a packing file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum PackingFileError {
    #[error("packing file {}: cannot read it: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("packing file {}: cannot write it: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("packing file {}: packed for `{got}`, but the scene needs `{want}`; delete it or name another file", path.display())]
    OtherKey {
        path: PathBuf,
        got: String,
        want: String,
    },
    #[error("packing file {}: {what}", path.display())]
    Format { path: PathBuf, what: String },
    /// Packing anew failed (the scene's own check).
    #[error(transparent)]
    Pack(#[from] GripperError),
}

/// Where [`load_or_pack`]'s packing came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PackingOrigin {
    /// Read from the file.
    Read,
    /// Packed anew and written to the file.
    Written,
}

impl PackingOrigin {
    /// `read from` or `written to`, for a log line `packing <this> <path>`.
    pub fn preposition(self) -> &'static str {
        match self {
            PackingOrigin::Read => "read from",
            PackingOrigin::Written => "written to",
        }
    }
}

/// What a packing depends on, as written in the file's `# key:` line.
pub fn key(spec: &GripperSpec) -> String {
    format!(
        "seed={} particle_radius={:?} bag_radius={:?} membrane_level={} fill_fraction={:?}",
        spec.seed, spec.particle_radius, spec.bag_radius, spec.membrane.level, spec.fill_fraction
    )
}

/// Reads the packing at `path` if the file exists, else packs for `spec` (a spec already at
/// its fidelity) and writes it there. A file packed for another key is refused with both keys.
pub fn load_or_pack(
    spec: &GripperSpec,
    path: &Path,
) -> Result<(Packing, PackingOrigin), PackingFileError> {
    let want = key(spec);
    if path.exists() {
        return Ok((read(path, &want)?, PackingOrigin::Read));
    }
    let packing = spec.pack()?;
    write(path, &want, &packing).map_err(|source| PackingFileError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    Ok((packing, PackingOrigin::Written))
}

/// The file name a study gives the packing of `spec` (a spec at its fidelity) in its packing
/// directory: every part of the key, so packings of different seeds or geometries never share
/// a name.
pub fn file_name(spec: &GripperSpec) -> String {
    format!(
        "packing_seed{}_r{:?}_bag{:?}_level{}_fill{:?}.csv",
        spec.seed, spec.particle_radius, spec.bag_radius, spec.membrane.level, spec.fill_fraction
    )
}

fn write(path: &Path, key: &str, p: &Packing) -> std::io::Result<()> {
    let mut s = format!(
        "{MAGIC}\n# key: {key}\n# stats: core_fraction={:?} inserted={} volume_fraction={:?} steps={}\nx_m,y_m,z_m\n",
        p.core_fraction, p.inserted, p.volume_fraction, p.steps
    );
    for x in &p.positions {
        let _ = writeln!(s, "{:?},{:?},{:?}", x.x, x.y, x.z);
    }
    // Whole or not at all: two runs packing the same seed at once (two nodes, or a node and a
    // study, on one directory) must never let a third read half a file.
    let partial = path.with_extension(format!("partial.{}", std::process::id()));
    std::fs::write(&partial, s)?;
    std::fs::rename(&partial, path)
}

fn read(path: &Path, want: &str) -> Result<Packing, PackingFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| PackingFileError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |what: String| PackingFileError::Format {
        path: path.to_path_buf(),
        what,
    };
    let mut lines = text.lines();
    if lines.next() != Some(MAGIC) {
        return Err(bad(format!("the first line is not `{MAGIC}`")));
    }
    let got = lines
        .next()
        .and_then(|l| l.strip_prefix("# key: "))
        .ok_or_else(|| bad("no `# key:` line".into()))?;
    if got != want {
        return Err(PackingFileError::OtherKey {
            path: path.to_path_buf(),
            got: got.to_string(),
            want: want.to_string(),
        });
    }
    let stats = lines
        .next()
        .and_then(|l| l.strip_prefix("# stats: "))
        .ok_or_else(|| bad("no `# stats:` line".into()))?;
    fn stat<T: std::str::FromStr>(stats: &str, name: &str) -> Result<T, String>
    where
        T::Err: std::fmt::Display,
    {
        let v = stats
            .split(' ')
            .find_map(|kv| kv.strip_prefix(name).and_then(|v| v.strip_prefix('=')))
            .ok_or_else(|| format!("no `{name}` in the stats line"))?;
        v.parse().map_err(|e| format!("`{name}={v}`: {e}"))
    }
    let mut packing = Packing {
        core_fraction: stat(stats, "core_fraction").map_err(bad)?,
        positions: Vec::new(),
        inserted: stat(stats, "inserted").map_err(bad)?,
        volume_fraction: stat(stats, "volume_fraction").map_err(bad)?,
        steps: stat(stats, "steps").map_err(bad)?,
    };
    if lines.next() != Some("x_m,y_m,z_m") {
        return Err(bad("no `x_m,y_m,z_m` header".into()));
    }
    for (i, line) in lines.enumerate() {
        let v: Vec<f64> = line
            .split(',')
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|e| bad(format!("sphere {i}: {e}")))?;
        match v[..] {
            [x, y, z] if v.iter().all(|c| c.is_finite()) => {
                packing.positions.push(Vec3::new(x, y, z))
            }
            _ => {
                return Err(bad(format!(
                    "sphere {i}: `{line}` is not three finite numbers"
                )))
            }
        }
    }
    if packing.positions.is_empty() {
        return Err(bad("no spheres".into()));
    }
    Ok(packing)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> GripperSpec {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../params/gripper_eps_free.yaml");
        GripperSpec::load(&root).expect("the shipped scene loads")
    }

    #[test]
    fn a_written_packing_reads_back_bit_identically_and_only_for_its_key() {
        let dir = std::env::temp_dir().join(format!("jamgrip-packing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.csv");
        let s = spec();
        let p = Packing {
            core_fraction: 0.6123456789,
            positions: vec![
                Vec3::new(0.1, -1.0 / 3.0, 2e-17),
                Vec3::new(-0.0, 1e300, 0.7),
            ],
            inserted: 9,
            volume_fraction: 0.1 + 0.2,
            steps: 12345,
        };
        write(&path, &key(&s), &p).unwrap();
        let q = read(&path, &key(&s)).unwrap();
        assert_eq!(q.positions, p.positions);
        assert_eq!(q.core_fraction.to_bits(), p.core_fraction.to_bits());
        assert_eq!(q.volume_fraction.to_bits(), p.volume_fraction.to_bits());
        assert_eq!((q.inserted, q.steps), (9, 12345));
        let mut other = s.clone();
        other.seed += 1;
        let e = read(&path, &key(&other)).unwrap_err().to_string();
        println!("refused: {e}");
        assert!(e.contains("seed=2") && e.contains("seed=1"), "{e}");
        std::fs::write(&path, format!("{MAGIC}\n# key: {}\n# stats: core_fraction=0.6 inserted=1 volume_fraction=0.5 steps=1\nx_m,y_m,z_m\n1,2\n", key(&s))).unwrap();
        let e = read(&path, &key(&s)).unwrap_err().to_string();
        assert!(e.contains("sphere 0"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
