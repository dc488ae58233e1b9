//! MCAP output (ROS 2 profile, CDR messages, zstd chunks) that appears under
//! its final name only when [`McapOut::finish`] succeeds.

use crate::error::ReplayError;
use crate::geometry_file::GeometryFile;
use crate::mcap_chunks::{self, ChunkedFile};
use crate::output::{AtomicFile, Staged};
use crate::ros2::RosMessage;
use std::collections::{BTreeMap, HashMap};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

/// A channel of message type `M` registered on an [`McapOut`]; writing a
/// different type to it does not compile.
#[derive(Debug)]
pub struct ChannelId<M> {
    id: u16,
    topic: String,
    _type: PhantomData<fn(M)>,
}

impl<M> Clone for ChannelId<M> {
    fn clone(&self) -> Self {
        ChannelId { id: self.id, topic: self.topic.clone(), _type: PhantomData }
    }
}

impl<M> ChannelId<M> {
    /// The topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

/// Render an error with its chain of causes, joined by ": " as the CLI's
/// `abins: error: ...` line does (mcap's own messages are terse).
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cause = c.source();
    }
    s
}

/// Writes an MCAP file under a unique temporary name next to its final
/// name ([`crate::output`]), renamed by [`McapOut::finish`] (or staged for
/// a run's joint commit by [`McapOut::stage`]). Dropped unfinished, the
/// temporary file is removed.
///
/// Messages are serialized on the caller's thread into an uncompressed
/// chunk (4 MiB); full chunks go to a writer thread that compresses them (zstd
/// level [`ZSTD_LEVEL`]) and writes them with their message indexes, so
/// a replay keeps one core for its chain and one for its output
/// (this crate's `mcap_chunks.rs` has the record layout).
pub struct McapOut {
    final_path: PathBuf,
    file: Option<ChunkedFile>,
    schemas: HashMap<&'static str, u16>,
    topics: HashMap<String, u16>,
    /// Per channel id: its next sequence number.
    sequences: Vec<u32>,
    messages: u64,
}

impl std::fmt::Debug for McapOut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapOut").field("path", &self.final_path).field("messages", &self.messages).finish()
    }
}

/// zstd level of every chunk (see [`McapOut::create`]). Measured on the
/// default replay output of 200 000 six-radial samples (the per-sample
/// topics at the log's 1 kHz, the display topics at 100 Hz: 2.1 M
/// messages, 201 MiB of records; 2 cores), `-o --report` in interleaved
/// pairs against −3 (101.9 MB): −1 took 7 % more CPU (0.94 against 0.88 s)
/// for 96.4 MB, −5 was no faster and made 113 MB, and chunks left
/// uncompressed (245 MB) saved only 8 % of the wall time, the bytes written
/// costing nearly what zstd does. Earlier, with another writer: level 1
/// made 94.4 MB, −6 125 MB, −20 150 MB and −100 223 MB (more than the
/// records: they are mostly floats), none faster than −3.
pub const ZSTD_LEVEL: i32 = -3;

/// What a ROS 2 publisher of this log would have offered (rosbag2's
/// `offered_qos_profiles` YAML: keep last 10, reliable, volatile,
/// automatic liveliness, no deadline or lifespan), which the `ros2` MCAP
/// profile expects on every channel.
pub const OFFERED_QOS_PROFILES: &str = "- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n  \
deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  \
liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  \
avoid_ros_namespace_conventions: false\n";

fn channel_metadata() -> BTreeMap<String, String> {
    BTreeMap::from([("offered_qos_profiles".to_owned(), OFFERED_QOS_PROFILES.to_owned())])
}

impl McapOut {
    /// Start writing `path` (profile `ros2`, zstd level [`ZSTD_LEVEL`] chunks of about 4 MiB).
    pub fn create(path: &Path) -> Result<Self, ReplayError> {
        let file = AtomicFile::create(path)?;
        let library = concat!("abins-replay/", env!("CARGO_PKG_VERSION"));
        let file = ChunkedFile::start(file, "ros2", library, ZSTD_LEVEL)
            .map_err(|e| ReplayError::Io { path: path.to_owned(), error: e })?;
        Ok(McapOut {
            final_path: path.to_owned(),
            file: Some(file),
            schemas: HashMap::new(),
            topics: HashMap::new(),
            sequences: vec![0],
            messages: 0,
        })
    }

    fn io_err(&self) -> impl Fn(std::io::Error) -> ReplayError + '_ {
        |e| ReplayError::Io { path: self.final_path.clone(), error: e }
    }

    fn file(&mut self) -> &mut ChunkedFile {
        // Only `stage` takes the file, and it consumes `self`.
        self.file.as_mut().expect("file open until staged")
    }

    /// Register `topic` carrying messages of type `M` (schema `ros2msg`,
    /// message encoding `cdr`). A topic can be registered once.
    pub fn channel<M: RosMessage>(&mut self, topic: &str) -> Result<ChannelId<M>, ReplayError> {
        if self.topics.contains_key(topic) {
            return Err(ReplayError::Mcap {
                path: self.final_path.clone(),
                message: format!("topic {topic} registered twice"),
            });
        }
        let id = u16::try_from(self.sequences.len()).map_err(|_| ReplayError::Mcap {
            path: self.final_path.clone(),
            message: format!("more than {} channels", u16::MAX),
        })?;
        let schema_id = match self.schemas.get(M::TYPE_NAME) {
            Some(id) => *id,
            None => {
                let schema_id = self.schemas.len() as u16 + 1;
                let record = mcap_chunks::schema_record(schema_id, M::TYPE_NAME, "ros2msg", M::SCHEMA.as_bytes());
                self.file().schema(record);
                self.schemas.insert(M::TYPE_NAME, schema_id);
                schema_id
            }
        };
        self.file().channel(mcap_chunks::channel_record(id, schema_id, topic, "cdr", &channel_metadata()));
        self.sequences.push(0);
        self.topics.insert(topic.to_owned(), id);
        Ok(ChannelId { id, topic: topic.to_owned(), _type: PhantomData })
    }

    /// Write `msg` with log and publish time `time_s` (must be finite and
    /// ≥ 0: MCAP times are unsigned nanoseconds).
    pub fn write<M: RosMessage>(&mut self, channel: &ChannelId<M>, time_s: f64, msg: &M) -> Result<(), ReplayError> {
        if !(0.0..1.8e10).contains(&time_s) {
            return Err(ReplayError::Message {
                path: self.final_path.clone(),
                topic: channel.topic.clone(),
                index: u64::from(self.sequences[usize::from(channel.id)]),
                message: format!("log time {time_s} s is not in [0, 1.8e10) s"),
            });
        }
        self.write_ns(channel, (time_s * 1e9).round() as u64, msg)
    }

    /// Write `msg` with log and publish time `log_time_ns`.
    pub fn write_ns<M: RosMessage>(
        &mut self,
        channel: &ChannelId<M>,
        log_time_ns: u64,
        msg: &M,
    ) -> Result<(), ReplayError> {
        let sequence = &mut self.sequences[usize::from(channel.id)];
        let this = *sequence;
        *sequence = sequence.wrapping_add(1);
        let file = self.file.as_mut().expect("file open until staged");
        let r = file.message(channel.id, this, log_time_ns, |w| msg.write_fields(w));
        r.map_err(self.io_err())?;
        self.messages += 1;
        Ok(())
    }

    /// Attach a metadata record (string map).
    pub fn metadata(&mut self, name: &str, map: BTreeMap<String, String>) -> Result<(), ReplayError> {
        let record = mcap_chunks::metadata_record(name, &map);
        let r = self.file().metadata(name, record);
        r.map_err(self.io_err())
    }

    /// Embed a geometry (metadata `abins_geometry`, key `toml`).
    pub fn geometry(&mut self, geometry: &GeometryFile) -> Result<(), ReplayError> {
        let (name, map) = geometry.to_metadata();
        self.metadata(&name, map)
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Write the summary, flush, sync and rename to the final name.
    pub fn finish(self) -> Result<(), ReplayError> {
        self.stage()?.commit()
    }

    /// Write the summary, flush and sync, and leave the file under its
    /// temporary name until the returned [`Staged`] is committed (with the
    /// run's other outputs, [`crate::output::commit_all`]).
    pub fn stage(mut self) -> Result<Staged, ReplayError> {
        let file = self.file.take().expect("stage once");
        let atomic = file.finish().map_err(self.io_err())?;
        atomic.stage()
    }
}
