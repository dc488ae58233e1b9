//! Streaming MCAP input: the topics named by a [`GeometryFile`] become one
//! [`ArraySample`] per sampling instant.
//!
//! The file is read front to back through mcap's sans-io linear reader with
//! chunk CRCs checked (each chunk is decompressed whole and its CRC checked
//! before any of its records is used); only the current record (at most one
//! decompressed chunk) and a small window of open sample groups are held in
//! memory. Group buffers are recycled, so the per-sample work allocates
//! nothing once the window is warm ([`ArrayLogReader::next_sample_into`]
//! also reuses the caller's sample).
//!
//! Grouping: IMU topics (`sensor_msgs/msg/Imu`), the array topic
//! (`abins_msgs/msg/AccelerometerArray`) and the reference gyro
//! (`sensor_msgs/msg/Imu`) are matched by `header.stamp` (integer ns) to the
//! nearest open group that still lacks the topic, within
//! [`ReaderOptions::stamp_tolerance_s`] of the group's first message; the
//! tolerance is capped at half of every topic's sample period (the median
//! of its first 16 intervals), so a sensor's next sample never joins the
//! group of its previous one.
//! A group is emitted once every accelerometer topic has contributed (and
//! the reference gyro, if configured, has too; a group that gets all its
//! accelerometers but no gyro before it leaves the window is emitted with
//! `gyro_b_rad_s = None`).
//!
//! Message indices in errors count each topic's messages from 0 in file order.

use crate::error::ReplayError;
use crate::geometry_file::GeometryFile;
use crate::mcap_out::error_chain;
use crate::ros2::{AccelerometerArray, Imu, RosMessage};
pub use abins_sensor_model::ArraySample;
use abins_sensor_model::SampleSource;
use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Skip reason: a message repeats its topic's previous `header.stamp` (the
/// message is dropped).
pub const SKIP_REPEATED_STAMP: &str = "repeated_stamp";
/// Skip reason: a message holds a NaN or infinite value (the message is dropped).
pub const SKIP_NON_FINITE: &str = "non_finite_reading";
/// Skip reason: a group left the window without all accelerometer topics (the sample is dropped).
pub const SKIP_INCOMPLETE_GROUP: &str = "incomplete_group";
/// Skip reason: a message arrived for an instant already emitted or dropped (the message is dropped).
pub const SKIP_LATE_MESSAGE: &str = "late_message";

/// Fraction of the nominal gyro range treated as saturated. A 16-bit
/// ±2000 °/s gyro at 16.4 LSB/(°/s) tops out at 32767/16.4 = 1998 °/s, just
/// under the nominal range, so an exact comparison would never fire.
pub const GYRO_SATURATION_FRACTION: f64 = 0.995;

/// Largest decompressed chunk accepted, bytes. Writers use chunks of a few
/// MiB; a corrupt length field must not make the reader allocate more.
pub(crate) const MAX_CHUNK_BYTES: usize = 256 << 20;

/// The mcap reader's record-length limit for a file of `size` bytes: a
/// record cannot be longer than the file, but a decompressed chunk can (up
/// to [`MAX_CHUNK_BYTES`]), and the mcap crate applies one limit to both.
pub(crate) fn record_length_limit(size: u64) -> usize {
    usize::try_from(size).unwrap_or(usize::MAX).max(MAX_CHUNK_BYTES)
}

/// How to read and group messages.
#[derive(Debug, Clone, PartialEq)]
pub struct ReaderOptions {
    /// Messages whose stamps differ by at most this much belong to one sample, s.
    pub stamp_tolerance_s: f64,
    /// Groups kept open while waiting for late topics; a larger window
    /// tolerates more interleaving between topics in the file.
    pub max_open_groups: usize,
    /// Gyro range per axis, rad/s: a rate component at or above
    /// [`GYRO_SATURATION_FRACTION`] of it marks the gyro truth saturated.
    pub gyro_range_rad_s: Option<f64>,
}

impl Default for ReaderOptions {
    fn default() -> Self {
        ReaderOptions { stamp_tolerance_s: 5e-4, max_open_groups: 8, gyro_range_rad_s: None }
    }
}

impl ReaderOptions {
    /// Defaults, with the tolerance and gyro range the geometry file gives.
    pub fn for_geometry(geometry: &GeometryFile) -> Self {
        let d = ReaderOptions::default();
        ReaderOptions {
            stamp_tolerance_s: geometry.stamp_tolerance_s().unwrap_or(d.stamp_tolerance_s),
            gyro_range_rad_s: geometry.gyro_range_rad_s(),
            ..d
        }
    }
}

/// What the reader did, for `summary.json`.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ReplayStats {
    /// Samples returned.
    pub samples_read: u64,
    /// Messages read on the geometry's topics.
    pub messages_read: u64,
    /// Messages on other topics (ignored).
    pub messages_ignored: u64,
    /// Messages read per geometry topic.
    pub messages_per_topic: BTreeMap<String, u64>,
    /// Dropped messages and samples by reason (`SKIP_*` constants).
    pub skipped: BTreeMap<String, u64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Imu { triad: usize, first_element: usize, array_from_sensor: Matrix3<f64> },
    Array { count: usize },
    Gyro,
}

#[derive(Debug)]
struct Member {
    topic: String,
    kind: Kind,
    messages: u64,
    last_stamp_ns: Option<i64>,
    /// The topic's first [`SAMPLE_PERIOD_INTERVALS`] stamp intervals, ns.
    first_intervals_ns: Vec<i64>,
}

/// Intervals of each topic whose median caps the grouping tolerance.
const SAMPLE_PERIOD_INTERVALS: usize = 16;

#[derive(Debug)]
struct Group {
    stamp_ns: i64,
    readings: Vec<f64>,
    saturated: Vec<bool>,
    have: Vec<bool>,
    imu_gyro_sum: Vector3<f64>,
    imu_gyro_count: u32,
    /// Per triad, sensor frame.
    imu_gyros: Vec<Vector3<f64>>,
    reference_gyro: Option<Vector3<f64>>,
    gyro_saturated: bool,
}

/// Reads [`ArraySample`]s from an MCAP file, front to back.
pub struct ArrayLogReader {
    path: PathBuf,
    file: File,
    linear: LinearReader,
    state: State,
}

struct State {
    path: PathBuf,
    options: ReaderOptions,
    n_elements: usize,
    /// IMU topics (triads with their own gyro).
    n_triads: usize,
    members: Vec<Member>,
    topic_member: HashMap<String, usize>,
    /// Member per channel id (indexed by id; a lookup per message).
    channel_member: Vec<Option<usize>>,
    /// For each entry of `stats.messages_per_topic`, in map order, the
    /// member whose `messages` it mirrors (synced on each return to the caller).
    per_topic_member: Vec<usize>,
    has_reference: bool,
    /// Schema id → (name, encoding, the schema text).
    schemas: HashMap<u16, (String, String, String)>,
    // Groups are boxed so that the queues move pointers, not whole groups.
    groups: VecDeque<Box<Group>>,
    /// Complete groups waiting to be returned.
    ready: VecDeque<Box<Group>>,
    /// Closed groups whose buffers are reused for new ones (kept boxed: they
    /// move between this list and the queues without being re-allocated).
    #[allow(clippy::vec_box)]
    free: Vec<Box<Group>>,
    /// Decode buffers of the array message (reused).
    scratch_force: Vec<f64>,
    scratch_saturated: Vec<bool>,
    last_closed_ns: Option<i64>,
    tolerance_ns: i64,
    past_data_end: bool,
    finished: bool,
    stats: ReplayStats,
}

impl std::fmt::Debug for ArrayLogReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArrayLogReader").field("path", &self.path).field("stats", &self.state.stats).finish()
    }
}

/// Largest read handed to the linear reader at once.
const READ_STEP: usize = 1 << 18;

impl ArrayLogReader {
    /// Open `path` and read the topics `geometry` names.
    pub fn open(path: &Path, geometry: &GeometryFile, options: ReaderOptions) -> Result<Self, ReplayError> {
        if !(options.stamp_tolerance_s >= 0.0 && options.stamp_tolerance_s < 1e3) || options.max_open_groups == 0 {
            return Err(ReplayError::Mcap {
                path: path.to_owned(),
                message: format!(
                    "invalid reader options: stamp_tolerance_s = {}, max_open_groups = {}",
                    options.stamp_tolerance_s, options.max_open_groups
                ),
            });
        }
        let (file, size) = crate::mcap_info::open_mcap(path)?;
        let mut members = Vec::new();
        if let Some(topic) = geometry.array_topic() {
            members.push(Member {
                topic: topic.to_owned(),
                kind: Kind::Array { count: geometry.element_count() },
                messages: 0,
                last_stamp_ns: None,
                first_intervals_ns: Vec::new(),
            });
        }
        for (k, m) in geometry.imus().iter().enumerate() {
            members.push(Member {
                topic: m.topic.clone(),
                kind: Kind::Imu {
                    triad: k,
                    first_element: geometry.geometry().triads()[k].first_element,
                    array_from_sensor: m.imu.array_from_sensor,
                },
                messages: 0,
                last_stamp_ns: None,
                first_intervals_ns: Vec::new(),
            });
        }
        if let Some(topic) = geometry.reference_gyro_topic() {
            members.push(Member {
                topic: topic.to_owned(),
                kind: Kind::Gyro,
                messages: 0,
                last_stamp_ns: None,
                first_intervals_ns: Vec::new(),
            });
        }
        let topic_member: HashMap<String, usize> =
            members.iter().enumerate().map(|(i, m)| (m.topic.clone(), i)).collect();
        let stats = ReplayStats {
            messages_per_topic: members.iter().map(|m| (m.topic.clone(), 0)).collect(),
            ..ReplayStats::default()
        };
        // A topic named twice is read by the member the topic map keeps.
        let per_topic_member = stats.messages_per_topic.keys().map(|t| topic_member[t]).collect();
        let has_reference = members.iter().any(|m| m.kind == Kind::Gyro);
        let limit = record_length_limit(size);
        // Prevalidation decompresses each chunk in one go and checks its CRC
        // before yielding records: the same check as streaming validation,
        // made earlier, and far fewer decompressor calls than one per record.
        let linear = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_validate_chunk_crcs(true)
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(limit),
        );
        Ok(ArrayLogReader {
            path: path.to_owned(),
            file,
            linear,
            state: State {
                path: path.to_owned(),
                tolerance_ns: (options.stamp_tolerance_s * 1e9).round() as i64,
                options,
                n_elements: geometry.geometry().len(),
                n_triads: geometry.imus().len(),
                members,
                topic_member,
                channel_member: Vec::new(),
                per_topic_member,
                has_reference,
                schemas: HashMap::new(),
                groups: VecDeque::new(),
                ready: VecDeque::new(),
                free: Vec::new(),
                scratch_force: Vec::new(),
                scratch_saturated: Vec::new(),
                last_closed_ns: None,
                past_data_end: false,
                finished: false,
                stats,
            },
        })
    }

    /// Counters so far (complete once [`Self::next_sample`] returned `None`).
    pub fn stats(&self) -> &ReplayStats {
        &self.state.stats
    }

    /// The next sample, `None` at the end of the file.
    pub fn next_sample(&mut self) -> Result<Option<ArraySample>, ReplayError> {
        let mut s = ArraySample::default();
        Ok(self.next_sample_into(&mut s)?.then_some(s))
    }

    /// [`Self::next_sample`] into `out`, reusing its buffers: `Ok(true)` when
    /// `out` holds the next sample, `Ok(false)` at the end of the file (then
    /// `out` is unchanged).
    pub fn next_sample_into(&mut self, out: &mut ArraySample) -> Result<bool, ReplayError> {
        let res = self.advance(out);
        self.state.sync_stats();
        res
    }

    fn advance(&mut self, out: &mut ArraySample) -> Result<bool, ReplayError> {
        loop {
            if let Some(g) = self.state.ready.pop_front() {
                self.state.stats.samples_read += 1;
                self.state.fill(&g, out);
                self.state.free.push(g);
                return Ok(true);
            }
            if self.state.finished {
                return Ok(false);
            }
            let Some(event) = self.linear.next_event() else {
                self.state.finish()?;
                continue;
            };
            match event {
                Err(e) => {
                    self.state.finished = true;
                    return Err(ReplayError::Mcap { path: self.path.clone(), message: error_chain(&e) });
                }
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let buf = self.linear.insert(need.clamp(1, READ_STEP));
                    let n = loop {
                        match self.file.read(buf) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(source) => {
                                self.state.finished = true;
                                return Err(ReplayError::Io { path: self.path.clone(), error: source });
                            }
                        }
                    };
                    self.linear.notify_read(n);
                }
                Ok(LinearReadEvent::Record { opcode, data }) => {
                    if let Err(e) = self.state.record(opcode, data) {
                        self.state.finished = true;
                        return Err(e);
                    }
                }
            }
        }
    }
}

impl SampleSource for ArrayLogReader {
    type Error = ReplayError;
    fn next_into(&mut self, out: &mut ArraySample) -> Result<bool, ReplayError> {
        self.next_sample_into(out)
    }
}

impl Iterator for ArrayLogReader {
    type Item = Result<ArraySample, ReplayError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_sample().transpose()
    }
}

/// The `ros2msg` text of the definition a member's messages are decoded by.
fn expected_schema_text(kind: Kind) -> &'static str {
    match kind {
        Kind::Imu { .. } | Kind::Gyro => Imu::SCHEMA,
        Kind::Array { .. } => AccelerometerArray::SCHEMA,
    }
}

fn accepts(kind: Kind, schema: &str) -> bool {
    match kind {
        Kind::Imu { .. } | Kind::Gyro => schema == Imu::TYPE_NAME || schema == "sensor_msgs/Imu",
        Kind::Array { .. } => schema == AccelerometerArray::TYPE_NAME || schema == "abins_msgs/AccelerometerArray",
    }
}

fn expected_schema(kind: Kind) -> &'static str {
    match kind {
        Kind::Imu { .. } | Kind::Gyro => Imu::TYPE_NAME,
        Kind::Array { .. } => AccelerometerArray::TYPE_NAME,
    }
}

impl State {
    fn msg_err(&self, member: usize, index: u64, message: impl Into<String>) -> ReplayError {
        ReplayError::Message {
            path: self.path.clone(),
            topic: self.members[member].topic.clone(),
            index,
            message: message.into(),
        }
    }

    fn skip(&mut self, reason: &str) {
        match self.stats.skipped.get_mut(reason) {
            Some(c) => *c += 1,
            None => {
                self.stats.skipped.insert(reason.to_owned(), 1);
            }
        }
    }

    fn sync_stats(&mut self) {
        for (c, &m) in self.stats.messages_per_topic.values_mut().zip(&self.per_topic_member) {
            *c = self.members[m].messages;
        }
    }

    /// Copy an emitted group into the caller's sample.
    fn fill(&self, g: &Group, out: &mut ArraySample) {
        out.time_s = g.stamp_ns as f64 * 1e-9;
        out.stamp_ns = g.stamp_ns;
        out.readings_mps2.clear();
        out.readings_mps2.extend_from_slice(&g.readings);
        out.saturated.clear();
        out.saturated.extend_from_slice(&g.saturated);
        out.gyro_b_rad_s = if self.has_reference {
            g.reference_gyro
        } else if g.imu_gyro_count > 0 {
            Some(g.imu_gyro_sum / f64::from(g.imu_gyro_count))
        } else {
            None
        };
        out.gyro_saturated = g.gyro_saturated;
        out.gyro_b_is_imu_mean = !self.has_reference && g.imu_gyro_count > 0;
        out.imu_gyros_sensor_rad_s.clear();
        out.imu_gyros_sensor_rad_s.extend_from_slice(&g.imu_gyros);
    }

    /// A fresh open group, from the free list where possible.
    fn new_group(&mut self, stamp_ns: i64) -> Box<Group> {
        match self.free.pop() {
            Some(mut g) => {
                g.stamp_ns = stamp_ns;
                g.readings.fill(0.0);
                g.saturated.fill(false);
                g.have.fill(false);
                g.imu_gyro_sum = Vector3::zeros();
                g.imu_gyro_count = 0;
                g.imu_gyros.fill(Vector3::zeros());
                g.reference_gyro = None;
                g.gyro_saturated = false;
                g
            }
            None => Box::new(Group {
                stamp_ns,
                readings: vec![0.0; self.n_elements],
                saturated: vec![false; self.n_elements],
                have: vec![false; self.members.len()],
                imu_gyro_sum: Vector3::zeros(),
                imu_gyro_count: 0,
                imu_gyros: vec![Vector3::zeros(); self.n_triads],
                reference_gyro: None,
                gyro_saturated: false,
            }),
        }
    }

    fn record(&mut self, opcode: u8, data: &[u8]) -> Result<(), ReplayError> {
        if opcode == op::DATA_END {
            self.past_data_end = true;
            return Ok(());
        }
        // The summary section repeats schemas and channels; nothing new there.
        if self.past_data_end {
            return Ok(());
        }
        // Messages are nearly every record: read the fixed 22-byte header
        // (channel u16, sequence u32, log and publish time u64) directly. A
        // shorter body goes to `parse_record`, which reports it.
        const MESSAGE_HEADER_LEN: usize = 2 + 4 + 8 + 8;
        if opcode == op::MESSAGE && data.len() >= MESSAGE_HEADER_LEN {
            let channel_id = u16::from_le_bytes([data[0], data[1]]);
            match self.channel_member.get(usize::from(channel_id)).copied().flatten() {
                Some(m) => self.message(m, &data[MESSAGE_HEADER_LEN..])?,
                None => self.stats.messages_ignored += 1,
            }
            return Ok(());
        }
        let record = crate::mcap_guard::parse_record(&self.path, opcode, data)?;
        match record {
            Record::Schema { header, data } => {
                let text = String::from_utf8_lossy(&data).into_owned();
                self.schemas.insert(header.id, (header.name, header.encoding, text));
            }
            Record::Channel(ch) => {
                let Some(&m) = self.topic_member.get(&ch.topic) else { return Ok(()) };
                let kind = self.members[m].kind;
                let index = self.members[m].messages;
                let (schema, encoding, text) = self
                    .schemas
                    .get(&ch.schema_id)
                    .cloned()
                    .unwrap_or_else(|| ("<no schema>".into(), String::new(), String::new()));
                if ch.message_encoding != "cdr" {
                    return Err(self.msg_err(
                        m,
                        index,
                        format!("message encoding {:?}, expected \"cdr\"", ch.message_encoding),
                    ));
                }
                if encoding != "ros2msg" || !accepts(kind, &schema) {
                    return Err(self.msg_err(
                        m,
                        index,
                        format!(
                            "schema {schema:?} (encoding {encoding:?}), expected {:?} (ros2msg)",
                            expected_schema(kind)
                        ),
                    ));
                }
                // The layout the decoder implements must be the one the file
                // declares: a different definition is refused, not decoded.
                if let Some(why) = crate::schema_check::schema_mismatch(&text, expected_schema_text(kind)) {
                    return Err(self.msg_err(
                        m,
                        index,
                        format!("schema {schema:?} is not the standard definition abins decodes: {why}"),
                    ));
                }
                let id = usize::from(ch.id);
                if self.channel_member.len() <= id {
                    self.channel_member.resize(id + 1, None);
                }
                self.channel_member[id] = Some(m);
            }
            Record::Message { header, data } => {
                let Some(m) = self.channel_member.get(usize::from(header.channel_id)).copied().flatten() else {
                    self.stats.messages_ignored += 1;
                    return Ok(());
                };
                self.message(m, &data)?;
            }
            _ => {}
        }
        Ok(())
    }

    fn message(&mut self, m: usize, data: &[u8]) -> Result<(), ReplayError> {
        let index = self.members[m].messages;
        self.members[m].messages += 1;
        self.stats.messages_read += 1;
        let kind = self.members[m].kind;
        // Decode into what this member contributes: three accelerations and
        // a gyro for IMU messages, the array's readings into the scratch
        // buffers (so that errors come first, before any grouping state).
        let mut accel = [0.0; 3];
        let (stamp_ns, gyro) = match kind {
            Kind::Imu { .. } | Kind::Gyro => {
                let imu = Imu::decode_motion(data).map_err(|e| self.msg_err(m, index, e.to_string()))?;
                accel = imu.linear_acceleration.into();
                (imu.stamp.as_nanos(), Some(imu.angular_velocity))
            }
            Kind::Array { count } => {
                let stamp =
                    AccelerometerArray::decode_readings(data, &mut self.scratch_force, &mut self.scratch_saturated)
                        .map_err(|e| self.msg_err(m, index, e.to_string()))?;
                if self.scratch_force.len() != count {
                    return Err(self.msg_err(
                        m,
                        index,
                        format!(
                            "specific_force has {} entries, the geometry has {count} elements",
                            self.scratch_force.len()
                        ),
                    ));
                }
                if !(self.scratch_saturated.is_empty() || self.scratch_saturated.len() == count) {
                    return Err(self.msg_err(
                        m,
                        index,
                        format!("saturated has {} entries, expected 0 or {count}", self.scratch_saturated.len()),
                    ));
                }
                (stamp.as_nanos(), None)
            }
        };
        let values: &[f64] = match kind {
            Kind::Array { .. } => &self.scratch_force,
            _ => &accel,
        };
        let values_finite = values.iter().all(|v| v.is_finite());
        if let Some(last) = self.members[m].last_stamp_ns {
            if stamp_ns == last {
                self.skip(SKIP_REPEATED_STAMP);
                return Ok(());
            }
            if stamp_ns < last {
                return Err(self.msg_err(
                    m,
                    index,
                    format!(
                        "header.stamp {} s goes backwards (previous {} s)",
                        stamp_ns as f64 * 1e-9,
                        last as f64 * 1e-9
                    ),
                ));
            }
        }
        if let Some(last) = self.members[m].last_stamp_ns
            && self.members[m].first_intervals_ns.len() < SAMPLE_PERIOD_INTERVALS
        {
            // The grouping tolerance stays below half of every topic's
            // sample period (the median of its first intervals: one glitch
            // does not shrink it), whatever the geometry asks for.
            let member = &mut self.members[m];
            member.first_intervals_ns.push(stamp_ns - last);
            if member.first_intervals_ns.len() == SAMPLE_PERIOD_INTERVALS {
                let mut v = member.first_intervals_ns.clone();
                v.sort_unstable();
                let half = (v[v.len() / 2] - 1) / 2;
                self.tolerance_ns = self.tolerance_ns.min(half);
            }
        }
        self.members[m].last_stamp_ns = Some(stamp_ns);
        // Only the values this member feeds are checked: a NaN gyro on an
        // element array's IMU-less log would otherwise drop good readings.
        let gyro_used = matches!(kind, Kind::Gyro | Kind::Imu { .. });
        if !values_finite || (gyro_used && !gyro.is_some_and(|g| g.iter().all(|v| v.is_finite()))) {
            self.skip(SKIP_NON_FINITE);
            return Ok(());
        }
        let tol = self.tolerance_ns;
        // The nearest open group within the tolerance that still lacks this
        // topic: a topic's next sample never joins (or is dropped from) the
        // group of its previous one.
        let nearest = self
            .groups
            .iter()
            .enumerate()
            .filter(|(_, g)| !g.have[m] && (g.stamp_ns - stamp_ns).abs() <= tol)
            .min_by_key(|(_, g)| (g.stamp_ns - stamp_ns).abs())
            .map(|(i, _)| i);
        let g = match nearest {
            Some(g) => g,
            None => {
                if self.last_closed_ns.is_some_and(|c| stamp_ns <= c) {
                    self.skip(SKIP_LATE_MESSAGE);
                    return Ok(());
                }
                let at = self.groups.iter().position(|g| g.stamp_ns > stamp_ns).unwrap_or(self.groups.len());
                let group = self.new_group(stamp_ns);
                // In-order logs append; `insert` is the general case.
                if at == self.groups.len() {
                    self.groups.push_back(group);
                } else {
                    self.groups.insert(at, group);
                }
                at
            }
        };
        let range = self.options.gyro_range_rad_s;
        let group = &mut self.groups[g];
        // Chosen above among the groups that lack this topic, or new.
        debug_assert!(!group.have[m]);
        group.have[m] = true;
        let saturated =
            |w: &Vector3<f64>| range.is_some_and(|r| w.iter().any(|x| x.abs() >= GYRO_SATURATION_FRACTION * r));
        match kind {
            Kind::Array { .. } => {
                group.readings[..self.scratch_force.len()].copy_from_slice(&self.scratch_force);
                if !self.scratch_saturated.is_empty() {
                    group.saturated[..self.scratch_saturated.len()].copy_from_slice(&self.scratch_saturated);
                }
            }
            Kind::Imu { triad, first_element, array_from_sensor } => {
                // Element j of a triad senses along sensor axis j, so its
                // reading is the sensor-frame component (no rotation).
                group.readings[first_element..first_element + 3].copy_from_slice(&accel);
                let w = gyro.unwrap_or_default();
                group.gyro_saturated |= saturated(&w);
                group.imu_gyro_sum += array_from_sensor * w;
                group.imu_gyro_count += 1;
                group.imu_gyros[triad] = w;
            }
            Kind::Gyro => {
                let w = gyro.unwrap_or_default();
                group.gyro_saturated |= saturated(&w);
                group.reference_gyro = Some(w);
            }
        }
        self.emit(false);
        Ok(())
    }

    fn accel_complete(&self, g: &Group) -> bool {
        self.members.iter().zip(&g.have).all(|(m, h)| *h || m.kind == Kind::Gyro)
    }

    /// Emit complete groups from the front; with `flush`, or when the window
    /// overflows, close the oldest group whatever its state.
    fn emit(&mut self, flush: bool) {
        while let Some(front) = self.groups.front() {
            let complete = front.have.iter().all(|h| *h);
            let overflow = self.groups.len() > self.options.max_open_groups;
            if !(complete || overflow || flush) {
                break;
            }
            let g = self.groups.pop_front().expect("front exists");
            self.last_closed_ns = Some(g.stamp_ns);
            if !self.accel_complete(&g) {
                self.skip(SKIP_INCOMPLETE_GROUP);
                self.free.push(g);
                continue;
            }
            self.ready.push_back(g);
        }
    }

    fn finish(&mut self) -> Result<(), ReplayError> {
        self.finished = true;
        self.emit(true);
        if let Some(m) = self.members.iter().position(|m| m.messages == 0) {
            self.ready.clear();
            return Err(self.msg_err(m, 0, "the geometry names this topic but the file has no messages on it"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::McapOut;
    use crate::ros2::{Header, Time, Vector3Stamped};
    use abins_sensor_model::ArrayGeometry;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("abins-replay-mcap-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn mimu() -> GeometryFile {
        let topics: Vec<String> = (1..=8).map(|k| format!("/imu_array/imu{k}")).collect();
        let refs: Vec<&str> = topics.iter().map(String::as_str).collect();
        GeometryFile::from_geometry(&ArrayGeometry::mimu4444().unwrap(), None, &refs, None).unwrap()
    }

    const OMEGA: [f64; 3] = [0.3, -0.2, 1.5];

    /// One IMU message of frame `k`: accelerations encode (k, imu, 0.5) so
    /// the order of readings is checked; the gyro is ω in the sensor frame.
    fn imu_msg(g: &GeometryFile, k: u64, imu: usize, stamp_ns: i64) -> Imu {
        let r = g.imus()[imu].imu.array_from_sensor;
        Imu {
            header: Header { stamp: Time::from_nanos(stamp_ns).unwrap(), frame_id: format!("imu{}", imu + 1).into() },
            linear_acceleration: Vector3::new(k as f64, imu as f64, 0.5),
            angular_velocity: r.transpose() * Vector3::from(OMEGA),
            ..Imu::default()
        }
    }

    /// Write `frames` frames of the 8 IMUs at 100 Hz; `tweak(frame, imu,
    /// &mut msg) -> write?` edits or drops messages. The last IMU of each
    /// frame is written after the first IMU of the next frame, so grouping
    /// must look beyond one open group.
    fn write_imus(path: &Path, frames: u64, mut tweak: impl FnMut(u64, usize, &mut Imu) -> bool) {
        let g = mimu();
        let mut out = McapOut::create(path).unwrap();
        let ch: Vec<_> = g.imus().iter().map(|m| out.channel::<Imu>(&m.topic).unwrap()).collect();
        out.geometry(&g).unwrap();
        let mut held: Option<(u64, Imu)> = None;
        for k in 0..frames {
            let t_ns = 1_000_000_000 + k as i64 * 10_000_000;
            for imu in 0..8 {
                // ±0.2 ms jitter between IMUs, inside the 0.5 ms tolerance.
                let jitter = (imu as i64 - 4) * 50_000;
                let mut m = imu_msg(&g, k, imu, t_ns + jitter);
                if !tweak(k, imu, &mut m) {
                    continue;
                }
                let log = (m.header.stamp.as_nanos()) as u64;
                if imu == 7 {
                    held = Some((log, m));
                    continue;
                }
                out.write_ns(&ch[imu], log, &m).unwrap();
                if imu == 0
                    && let Some((log, m)) = held.take()
                {
                    out.write_ns(&ch[7], log, &m).unwrap();
                }
            }
        }
        if let Some((log, m)) = held.take() {
            out.write_ns(&ch[7], log, &m).unwrap();
        }
        out.finish().unwrap();
    }

    fn read_all(path: &Path, g: &GeometryFile) -> (Result<Vec<ArraySample>, ReplayError>, ReplayStats) {
        let mut r = ArrayLogReader::open(path, g, ReaderOptions::for_geometry(g)).unwrap();
        let res: Result<Vec<_>, _> = r.by_ref().collect();
        (res, r.stats().clone())
    }

    #[test]
    fn regress_imu_topics_group_by_stamp() {
        let d = dir("group");
        let p = d.join("imus.mcap");
        write_imus(&p, 40, |_, _, _| true);
        let g = mimu();
        let (samples, stats) = read_all(&p, &g);
        let samples = samples.unwrap();
        assert_eq!(samples.len(), 40);
        assert_eq!(stats.samples_read, 40);
        assert_eq!(stats.messages_read, 320);
        assert!(stats.skipped.is_empty(), "{:?}", stats.skipped);
        for (k, s) in samples.iter().enumerate() {
            // The group's stamp is its first message's (imu1, jitter −0.2 ms).
            assert_eq!(s.stamp_ns, 1_000_000_000 + k as i64 * 10_000_000 - 200_000);
            for imu in 0..8 {
                assert_eq!(&s.readings_mps2[3 * imu..3 * imu + 3], &[k as f64, imu as f64, 0.5]);
            }
            let w = s.gyro_b_rad_s.unwrap();
            assert!((w - Vector3::from(OMEGA)).norm() < 1e-15, "{w}");
            assert!(!s.gyro_saturated);
        }
        // A tolerance below the ±0.2 ms jitter splits every frame: nothing
        // complete is left, and that is counted, not an error.
        let opts = ReaderOptions { stamp_tolerance_s: 1e-4, ..ReaderOptions::for_geometry(&g) };
        let mut r = ArrayLogReader::open(&p, &g, opts).unwrap();
        assert!(r.next_sample().unwrap().is_none());
        assert!(r.stats().skipped[SKIP_INCOMPLETE_GROUP] >= 40, "{:?}", r.stats().skipped);
        let info = crate::mcap_info(&p).unwrap();
        assert!(info.from_summary_section);
        assert_eq!(info.profile, "ros2");
        assert_eq!(info.topics.len(), 8);
        assert!(info.topics.iter().all(|t| t.message_count == 40 && t.schema_name == "sensor_msgs/msg/Imu"));
        assert_eq!(info.geometry_record.as_deref(), Some("abins_geometry"));
        assert_eq!(info.geometry.unwrap().geometry(), &ArrayGeometry::mimu4444().unwrap());
        let rate = info.topics[0].mean_rate_hz.unwrap();
        assert!((rate - 100.0).abs() < 0.1, "{rate}");
    }

    #[test]
    fn regress_next_sample_into_matches_next_sample() {
        let d = dir("into");
        let p = d.join("imus.mcap");
        write_imus(&p, 25, |k, imu, m| {
            if k == 7 && imu == 4 {
                m.linear_acceleration.x = f64::INFINITY; // one group dropped
            }
            true
        });
        let g = mimu();
        let (owned, stats) = read_all(&p, &g);
        let owned = owned.unwrap();
        assert_eq!(owned.len(), 24);
        let mut r = ArrayLogReader::open(&p, &g, ReaderOptions::for_geometry(&g)).unwrap();
        // Start from a sample with stale, wrongly sized buffers.
        let mut s = ArraySample {
            time_s: -1.0,
            stamp_ns: -1,
            readings_mps2: vec![7.0; 40],
            saturated: vec![true; 3],
            gyro_b_rad_s: None,
            gyro_saturated: true,
            imu_gyros_sensor_rad_s: vec![Vector3::zeros(); 9],
            gyro_b_is_imu_mean: false,
        };
        let mut k = 0;
        while r.next_sample_into(&mut s).unwrap() {
            assert_eq!(s, owned[k], "sample {k}");
            // Per-topic counts are current while reading, not only at the end.
            let per_topic: u64 = r.stats().messages_per_topic.values().sum();
            assert_eq!(per_topic, r.stats().messages_read);
            k += 1;
        }
        assert_eq!(k, owned.len());
        assert_eq!(s, owned[k - 1], "the end leaves the sample unchanged");
        assert!(!r.next_sample_into(&mut s).unwrap());
        assert_eq!(r.stats(), &stats);
        assert!(stats.messages_per_topic.values().all(|&c| c == 25), "{:?}", stats.messages_per_topic);
    }

    #[test]
    fn regress_skips_are_counted() {
        let d = dir("skips");
        let p = d.join("skips.mcap");
        write_imus(&p, 30, |k, imu, m| {
            if k == 10 && imu == 2 {
                return false; // missing IMU: group 10 incomplete
            }
            if k == 5 && imu == 1 {
                m.linear_acceleration.y = f64::NAN; // group 5 incomplete too
            }
            true
        });
        let g = mimu();
        let (samples, stats) = read_all(&p, &g);
        assert_eq!(samples.unwrap().len(), 28);
        assert_eq!(stats.skipped.get(SKIP_INCOMPLETE_GROUP), Some(&2));
        assert_eq!(stats.skipped.get(SKIP_NON_FINITE), Some(&1));
    }

    #[test]
    fn regress_repeated_stamp_is_skipped_and_backwards_is_an_error() {
        let d = dir("time");
        let g = mimu();
        let p = d.join("repeat.mcap");
        {
            let mut out = McapOut::create(&p).unwrap();
            let ch: Vec<_> = g.imus().iter().map(|m| out.channel::<Imu>(&m.topic).unwrap()).collect();
            for k in 0..5u64 {
                for (imu, c) in ch.iter().enumerate() {
                    let t = k as i64 * 10_000_000;
                    out.write_ns(c, t as u64, &imu_msg(&g, k, imu, t)).unwrap();
                    if k == 2 && imu == 3 {
                        out.write_ns(c, t as u64, &imu_msg(&g, k, imu, t)).unwrap();
                    }
                }
            }
            out.finish().unwrap();
        }
        let (samples, stats) = read_all(&p, &g);
        assert_eq!(samples.unwrap().len(), 5);
        assert_eq!(stats.skipped.get(SKIP_REPEATED_STAMP), Some(&1));
        assert_eq!(stats.messages_per_topic["/imu_array/imu4"], 6);

        let p = d.join("back.mcap");
        write_imus(&p, 30, |k, imu, m| {
            if k == 20 && imu == 3 {
                m.header.stamp = Time::from_nanos(m.header.stamp.as_nanos() - 25_000_000).unwrap();
            }
            true
        });
        let msg = read_all(&p, &g).0.unwrap_err().to_string();
        assert!(
            msg.contains("back.mcap") && msg.contains("topic /imu_array/imu4, message 20") && msg.contains("backwards"),
            "{msg}"
        );
    }

    fn six_radial_file(with_gyro: bool) -> GeometryFile {
        GeometryFile::from_geometry(
            &ArrayGeometry::six_radial(0.1).unwrap(),
            Some("/accel_array"),
            &[],
            with_gyro.then_some("/gyro"),
        )
        .unwrap()
    }

    #[test]
    fn regress_array_message_and_reference_gyro() {
        let d = dir("array");
        let p = d.join("array.mcap");
        let g = six_radial_file(true);
        {
            let mut out = McapOut::create(&p).unwrap();
            let a = out.channel::<AccelerometerArray>("/accel_array").unwrap();
            let gy = out.channel::<Imu>("/gyro").unwrap();
            let other = out.channel::<Vector3Stamped>("/other").unwrap();
            for k in 0..10 {
                let t = 0.01 * k as f64;
                let msg = AccelerometerArray {
                    header: Header::at(t, "array"),
                    specific_force: (0..6).map(|i| (10 * k + i) as f64).collect(),
                    saturated: if k == 3 { vec![false, true, false, false, false, false] } else { vec![] },
                };
                out.write(&a, t, &msg).unwrap();
                let w = Imu {
                    header: Header::at(t, "array"),
                    angular_velocity: Vector3::new(k as f64, 0.0, 0.0),
                    ..Imu::default()
                };
                out.write(&gy, t, &w).unwrap();
                out.write(&other, t, &Vector3Stamped::default()).unwrap();
            }
            out.finish().unwrap();
        }
        let opts = ReaderOptions { gyro_range_rad_s: Some(8.5), ..ReaderOptions::default() };
        let mut r = ArrayLogReader::open(&p, &g, opts).unwrap();
        let samples: Vec<_> = r.by_ref().collect::<Result<_, _>>().unwrap();
        assert_eq!(samples.len(), 10);
        assert_eq!(samples[4].readings_mps2, vec![40.0, 41.0, 42.0, 43.0, 44.0, 45.0]);
        assert_eq!(samples[3].saturated, vec![false, true, false, false, false, false]);
        assert_eq!(samples[4].saturated, vec![false; 6]);
        assert_eq!(samples[7].gyro_b_rad_s, Some(Vector3::new(7.0, 0.0, 0.0)));
        assert!(samples[9].gyro_saturated && !samples[8].gyro_saturated);
        assert_eq!(r.stats().messages_ignored, 10);

        // Without the reference gyro in the geometry, no gyro truth.
        let (s, _) = read_all(&p, &six_radial_file(false));
        assert!(s.unwrap().iter().all(|s| s.gyro_b_rad_s.is_none()));
    }

    #[test]
    fn regress_bad_messages_name_topic_and_index() {
        let d = dir("bad");
        let g = six_radial_file(false);
        let p = d.join("short.mcap");
        {
            let mut out = McapOut::create(&p).unwrap();
            let a = out.channel::<AccelerometerArray>("/accel_array").unwrap();
            for k in 0..5 {
                let n = if k == 3 { 5 } else { 6 };
                let msg = AccelerometerArray {
                    header: Header::at(k as f64, ""),
                    specific_force: vec![1.0; n],
                    saturated: vec![],
                };
                out.write(&a, k as f64, &msg).unwrap();
            }
            out.finish().unwrap();
        }
        let msg = read_all(&p, &g).0.unwrap_err().to_string();
        assert!(msg.contains("topic /accel_array, message 3") && msg.contains("5 entries"), "{msg}");

        let p = d.join("schema.mcap");
        {
            let mut out = McapOut::create(&p).unwrap();
            let a = out.channel::<Vector3Stamped>("/accel_array").unwrap();
            out.write(&a, 0.0, &Vector3Stamped::default()).unwrap();
            out.finish().unwrap();
        }
        let msg = read_all(&p, &g).0.unwrap_err().to_string();
        assert!(msg.contains("topic /accel_array") && msg.contains("geometry_msgs/msg/Vector3Stamped"), "{msg}");

        // A topic the geometry names but the file lacks.
        let p = d.join("missing.mcap");
        McapOut::create(&p).unwrap().finish().unwrap();
        let msg = read_all(&p, &g).0.unwrap_err().to_string();
        assert!(msg.contains("/accel_array") && msg.contains("no messages"), "{msg}");
    }

    #[test]
    fn regress_truncated_and_corrupt_files_are_errors() {
        let d = dir("corrupt");
        let p = d.join("good.mcap");
        write_imus(&p, 400, |_, _, _| true);
        let g = mimu();
        let bytes = std::fs::read(&p).unwrap();
        let cut = d.join("cut.mcap");
        for n in (0..bytes.len()).step_by(bytes.len() / 37 + 1).chain([bytes.len() - 1, bytes.len() - 9]) {
            std::fs::write(&cut, &bytes[..n]).unwrap();
            // Short files fail at open (too short for an MCAP), the rest while read.
            let res =
                ArrayLogReader::open(&cut, &g, ReaderOptions::default()).and_then(|r| r.collect::<Result<Vec<_>, _>>());
            assert!(res.is_err(), "truncated at {n} of {} read without error", bytes.len());
            assert!(crate::mcap_info(&cut).is_err(), "info of file truncated at {n}");
        }
        // Flip bytes inside the compressed records of the first chunk.
        let (start, len) = first_chunk(&bytes);
        let flip = d.join("flip.mcap");
        for i in 1..20 {
            let mut b = bytes.clone();
            let at = start + len - i * len / 40;
            b[at] ^= 0x5a;
            std::fs::write(&flip, &b).unwrap();
            let res: Result<Vec<_>, _> = ArrayLogReader::open(&flip, &g, ReaderOptions::default()).unwrap().collect();
            let e = res.expect_err("flipped chunk byte read without error");
            assert!(matches!(e, ReplayError::Mcap { .. }), "{e}");
        }
    }

    /// (start, length) of the first chunk record's body.
    fn first_chunk(b: &[u8]) -> (usize, usize) {
        let mut at = 8;
        loop {
            let len = u64::from_le_bytes(b[at + 1..at + 9].try_into().unwrap()) as usize;
            if b[at] == op::CHUNK {
                return (at + 9, len);
            }
            at += 9 + len;
        }
    }

    #[test]
    fn regress_unfinished_mcap_leaves_no_file() {
        let d = dir("drop");
        let p = d.join("out.mcap");
        {
            let mut out = McapOut::create(&p).unwrap();
            let c = out.channel::<Vector3Stamped>("/v").unwrap();
            out.write(&c, 0.0, &Vector3Stamped::default()).unwrap();
            assert!(out.write(&c, -1.0, &Vector3Stamped::default()).is_err());
            assert!(out.channel::<Imu>("/v").is_err());
        }
        assert!(!p.exists());
        assert!(std::fs::read_dir(&d).unwrap().next().is_none(), "partial file left behind");
        let mut out = McapOut::create(&p).unwrap();
        let c = out.channel::<Vector3Stamped>("/v").unwrap();
        out.write(&c, 0.5, &Vector3Stamped::default()).unwrap();
        out.finish().unwrap();
        assert!(p.exists());
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
    }

    #[test]
    fn regress_info_scans_a_file_without_summary() {
        let d = dir("nosummary");
        let p = d.join("plain.mcap");
        {
            let mut w = mcap::WriteOptions::new()
                .profile("ros2")
                .emit_summary_records(false)
                .emit_summary_offsets(false)
                .repeat_channels(false)
                .repeat_schemas(false)
                .create(std::io::BufWriter::new(File::create(&p).unwrap()))
                .unwrap();
            let s = w.add_schema(Imu::TYPE_NAME, "ros2msg", Imu::SCHEMA.as_bytes()).unwrap();
            let c = w.add_channel(s, "/imu", "cdr", &BTreeMap::new()).unwrap();
            for k in 0..11u64 {
                let header = mcap::records::MessageHeader {
                    channel_id: c,
                    sequence: k as u32,
                    log_time: k * 100_000_000,
                    publish_time: 0,
                };
                w.write_to_known_channel(&header, &Imu::default().encode()).unwrap();
            }
            let g = six_radial_file(false);
            let (name, map) = g.to_metadata();
            w.write_metadata(&mcap::records::Metadata { name, metadata: map }).unwrap();
            w.finish().unwrap();
        }
        let info = crate::mcap_info(&p).unwrap();
        assert!(!info.from_summary_section);
        assert_eq!(info.message_count, 11);
        assert_eq!(info.topics.len(), 1);
        assert_eq!(info.topics[0].schema_name, "sensor_msgs/msg/Imu");
        assert!((info.topics[0].mean_rate_hz.unwrap() - 10.0).abs() < 1e-9);
        assert_eq!(info.end_time_s, Some(1.0));
        assert_eq!(info.metadata_names, vec!["abins_geometry".to_owned()]);
        assert!(info.metadata["abins_geometry"]["toml"].contains("abins-geometry"));
        assert_eq!(info.geometry.unwrap().geometry(), &ArrayGeometry::six_radial(0.1).unwrap());
    }
}
