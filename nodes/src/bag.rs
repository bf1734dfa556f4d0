//! rosbag2 bags in MCAP (DESIGN.md section 5): a bag directory with `metadata.yaml`
//! (`rosbag2_bagfile_information`, storage `mcap`) and `NAME_0.mcap`, `NAME_1.mcap`, ... with
//! profile `ros2`, one `ros2msg` schema per type (the `.msg` text and its dependencies), message
//! encoding `cdr`, channel metadata `offered_qos_profiles`, the `rosbag2` metadata record, and
//! zstd chunks closed at least every `chunk_duration` of receive time, so a recorder killed with
//! SIGKILL leaves every chunk before the last one readable.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// What can go wrong with a bag; every variant names the path or topic.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error(
        "{path}: already holds a bag ({what}); choose another directory, nothing was overwritten"
    )]
    Exists { path: String, what: String },
    #[error("{path}: cannot write: {why}")]
    Unwritable { path: String, why: String },
    #[error("topic '{topic}': {why}")]
    Topic { topic: String, why: String },
    #[error("MCAP: {0}")]
    Mcap(String),
}

/// One recorded topic.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicSpec {
    /// Fully qualified name.
    pub name: String,
    /// `pkg/msg/Type`.
    pub type_name: String,
    /// The `ros2msg` schema text (`full_definition()`).
    pub definition: String,
    /// rosbag2's `offered_qos_profiles` YAML.
    pub offered_qos_profiles: String,
}

/// Where and how to write.
#[derive(Debug, Clone, PartialEq)]
pub struct BagOptions {
    pub dir: PathBuf,
    /// Start a new file above this many bytes (0: never).
    pub max_file_bytes: u64,
    /// Start a new file after this much receive time, ns (0: never).
    pub max_file_duration_ns: u64,
    /// Close the current chunk after this much receive time, ns.
    pub chunk_duration_ns: u64,
}

/// The QoS YAML rosbag2 (Jazzy) writes for a reliable publisher of `depth`, `transient_local` or
/// volatile.
pub fn qos_yaml(depth: usize, transient_local: bool) -> String {
    let inf = "\n    sec: 9223372036\n    nsec: 854775807";
    format!(
        "- history: keep_last\n  depth: {depth}\n  reliability: reliable\n  durability: {}\n  \
         deadline:{inf}\n  lifespan:{inf}\n  liveliness: automatic\n  liveliness_lease_duration:{inf}\n  \
         avoid_ros_namespace_conventions: false",
        if transient_local { "transient_local" } else { "volatile" }
    )
}

#[derive(Debug, Clone, Default)]
struct FileStats {
    path: String,
    start_ns: Option<u64>,
    end_ns: u64,
    messages: u64,
}

/// An open bag.
pub struct BagWriter {
    opts: BagOptions,
    name: String,
    topics: Vec<TopicSpec>,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channels: Vec<u16>,
    counts: Vec<u64>,
    files: Vec<FileStats>,
    sequence: u32,
    chunk_start_ns: Option<u64>,
}

impl BagWriter {
    /// Creates the bag directory `opts.dir` (it must not hold a bag) and its first file.
    pub fn create(opts: BagOptions, topics: Vec<TopicSpec>) -> Result<BagWriter, BagError> {
        let dir = &opts.dir;
        let path = dir.display().to_string();
        if dir.exists() {
            let entries: Vec<String> = std::fs::read_dir(dir)
                .map_err(|e| BagError::Unwritable {
                    path: path.clone(),
                    why: e.to_string(),
                })?
                .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
                .filter(|n| n == "metadata.yaml" || n.ends_with(".mcap") || n.ends_with(".db3"))
                .collect();
            if !entries.is_empty() {
                return Err(BagError::Exists {
                    path,
                    what: entries.join(", "),
                });
            }
        } else {
            std::fs::create_dir_all(dir).map_err(|e| BagError::Unwritable {
                path: path.clone(),
                why: e.to_string(),
            })?;
        }
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "bag".into());
        let mut seen = std::collections::BTreeSet::new();
        for t in &topics {
            if !seen.insert(t.name.clone()) {
                return Err(BagError::Topic {
                    topic: t.name.clone(),
                    why: "listed twice".into(),
                });
            }
        }
        let n = topics.len();
        let mut bag = BagWriter {
            opts,
            name,
            topics,
            writer: None,
            channels: vec![0; n],
            counts: vec![0; n],
            files: Vec::new(),
            sequence: 0,
            chunk_start_ns: None,
        };
        bag.open_file()?;
        Ok(bag)
    }

    fn open_file(&mut self) -> Result<(), BagError> {
        let file_name = format!("{}_{}.mcap", self.name, self.files.len());
        let path = self.opts.dir.join(&file_name);
        let file = File::create_new(&path).map_err(|e| BagError::Unwritable {
            path: path.display().to_string(),
            why: e.to_string(),
        })?;
        let m = |e: mcap::McapError| BagError::Mcap(e.to_string());
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .library("jamgrip bag_recorder")
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(4 << 20))
            .create(BufWriter::new(file))
            .map_err(m)?;
        w.write_metadata(&mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: BTreeMap::from([
                ("ROS_DISTRO".to_string(), "jazzy".to_string()),
                ("serialization_format".to_string(), "cdr".to_string()),
            ]),
        })
        .map_err(m)?;
        let mut schemas: BTreeMap<String, u16> = BTreeMap::new();
        for (k, t) in self.topics.iter().enumerate() {
            let schema = match schemas.get(&t.type_name) {
                Some(id) => *id,
                None => {
                    let id = w
                        .add_schema(&t.type_name, "ros2msg", t.definition.as_bytes())
                        .map_err(m)?;
                    schemas.insert(t.type_name.clone(), id);
                    id
                }
            };
            let meta = BTreeMap::from([(
                "offered_qos_profiles".to_string(),
                t.offered_qos_profiles.clone(),
            )]);
            self.channels[k] = w.add_channel(schema, &t.name, "cdr", &meta).map_err(m)?;
        }
        self.writer = Some(w);
        self.files.push(FileStats {
            path: file_name,
            ..Default::default()
        });
        self.chunk_start_ns = None;
        Ok(())
    }

    /// Index of topic `name`.
    pub fn topic_index(&self, name: &str) -> Option<usize> {
        self.topics.iter().position(|t| t.name == name)
    }

    /// Writes one message of topic `topic` (index), CDR bytes with the encapsulation header,
    /// received at `log_time_ns` and stamped `publish_time_ns`.
    pub fn write(
        &mut self,
        topic: usize,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<(), BagError> {
        let m = |e: mcap::McapError| BagError::Mcap(e.to_string());
        // Split by size or duration before writing.
        let file = self.files.last().unwrap();
        let too_long = self.opts.max_file_duration_ns > 0
            && file
                .start_ns
                .is_some_and(|s| log_time_ns.saturating_sub(s) >= self.opts.max_file_duration_ns);
        let too_big = self.opts.max_file_bytes > 0
            && std::fs::metadata(self.opts.dir.join(&file.path)).map_or(0, |md| md.len())
                >= self.opts.max_file_bytes;
        if (too_long || too_big) && file.messages > 0 {
            self.finish_file()?;
            self.open_file()?;
        }
        let w = self.writer.as_mut().expect("open");
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: self.channels[topic],
                sequence: self.sequence,
                log_time: log_time_ns,
                publish_time: publish_time_ns,
            },
            cdr,
        )
        .map_err(m)?;
        self.sequence = self.sequence.wrapping_add(1);
        self.counts[topic] += 1;
        let f = self.files.last_mut().unwrap();
        f.start_ns = Some(f.start_ns.map_or(log_time_ns, |s| s.min(log_time_ns)));
        f.end_ns = f.end_ns.max(log_time_ns);
        f.messages += 1;
        // Bounded chunks: close the chunk after chunk_duration of receive time.
        let start = *self.chunk_start_ns.get_or_insert(log_time_ns);
        if log_time_ns.saturating_sub(start) >= self.opts.chunk_duration_ns {
            w.flush().map_err(m)?;
            self.chunk_start_ns = None;
        }
        Ok(())
    }

    fn finish_file(&mut self) -> Result<(), BagError> {
        if let Some(mut w) = self.writer.take() {
            w.finish().map_err(|e| BagError::Mcap(e.to_string()))?;
        }
        Ok(())
    }

    /// Messages written per topic so far.
    pub fn counts(&self) -> Vec<(String, u64)> {
        self.topics
            .iter()
            .map(|t| t.name.clone())
            .zip(self.counts.iter().copied())
            .collect()
    }

    /// Finishes the last file and writes `metadata.yaml`; returns the bag directory.
    pub fn close(mut self) -> Result<PathBuf, BagError> {
        self.finish_file()?;
        let start = self
            .files
            .iter()
            .filter_map(|f| f.start_ns)
            .min()
            .unwrap_or(0);
        let end = self
            .files
            .iter()
            .map(|f| f.end_ns)
            .max()
            .unwrap_or(start)
            .max(start);
        let total: u64 = self.counts.iter().sum();
        let mut y = String::new();
        y += "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n";
        y += &format!("  duration:\n    nanoseconds: {}\n", end - start);
        y += &format!("  starting_time:\n    nanoseconds_since_epoch: {start}\n");
        y += &format!("  message_count: {total}\n  topics_with_message_count:\n");
        for (t, n) in self.topics.iter().zip(&self.counts) {
            y += &format!(
                "    - topic_metadata:\n        name: {}\n        type: {}\n        serialization_format: cdr\n        \
                 offered_qos_profiles: {}\n        type_description_hash: \"\"\n      message_count: {n}\n",
                t.name,
                t.type_name,
                yaml_quote(&t.offered_qos_profiles)
            );
        }
        y += "  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n";
        for f in &self.files {
            y += &format!("    - {}\n", f.path);
        }
        y += "  files:\n";
        for f in &self.files {
            let s = f.start_ns.unwrap_or(start);
            y += &format!(
                "    - path: {}\n      starting_time:\n        nanoseconds_since_epoch: {s}\n      duration:\n        \
                 nanoseconds: {}\n      message_count: {}\n",
                f.path,
                f.end_ns.max(s) - s,
                f.messages
            );
        }
        y += "  custom_data: ~\n  ros_distro: jazzy\n";
        let path = self.opts.dir.join("metadata.yaml");
        std::fs::write(&path, y).map_err(|e| BagError::Unwritable {
            path: path.display().to_string(),
            why: e.to_string(),
        })?;
        Ok(self.opts.dir.clone())
    }
}

fn yaml_quote(s: &str) -> String {
    format!(
        "\"{}\"",
        s.replace('\\', "\\\\")
            .replace('"', "\\\"")
            .replace('\n', "\\n")
    )
}

/// CDR bytes of `value` as rosbag2 stores them: the 4-byte encapsulation header (CDR little
/// endian) and the body.
pub fn to_cdr<T: serde::Serialize>(value: &T) -> Result<Vec<u8>, String> {
    let body =
        cdr_encoding::to_vec::<T, byteorder::LittleEndian>(value).map_err(|e| e.to_string())?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0, 1, 0, 0]);
    out.extend_from_slice(&body);
    Ok(out)
}

/// `dir` as a bag directory for a new recording: an error if it holds a bag.
pub fn check_new_bag_dir(dir: &Path) -> Result<(), BagError> {
    if dir.join("metadata.yaml").exists() {
        return Err(BagError::Exists {
            path: dir.display().to_string(),
            what: "metadata.yaml".into(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::Message;

    #[test]
    fn a_bag_is_written_split_and_never_overwrites() {
        let dir = std::env::temp_dir().join(format!("jamgrip-bag-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let topics = vec![TopicSpec {
            name: "/gripper/force/contact".into(),
            type_name: msgs::std_msgs::Bool::TYPE_NAME.into(),
            definition: msgs::std_msgs::Bool::full_definition(),
            offered_qos_profiles: qos_yaml(100, false),
        }];
        let opts = BagOptions {
            dir: dir.clone(),
            max_file_bytes: 0,
            max_file_duration_ns: 1_000_000_000,
            chunk_duration_ns: 100_000_000,
        };
        let mut bag = BagWriter::create(opts.clone(), topics.clone()).unwrap();
        let cdr = to_cdr(&msgs::std_msgs::Bool { data: true }).unwrap();
        assert_eq!(cdr, vec![0, 1, 0, 0, 1]);
        for k in 0..300u64 {
            bag.write(0, k * 10_000_000, k * 10_000_000, &cdr).unwrap();
        }
        let out = bag.close().unwrap();
        let meta = std::fs::read_to_string(out.join("metadata.yaml")).unwrap();
        println!("{meta}");
        assert!(meta.contains("message_count: 300"));
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        for f in 0..3 {
            assert!(dir.join(format!("{name}_{f}.mcap")).exists(), "file {f}");
        }
        let e = BagWriter::create(opts, topics).err().unwrap();
        println!("{e}");
        assert!(e.to_string().contains("already holds a bag"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
