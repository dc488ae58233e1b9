//! One topic of an MCAP log as CSV (for `abins export`): one row per
//! message, `log_time_ns`, `stamp_ns` (the header stamp as integer
//! nanoseconds, empty for a message without one), then one column per
//! numeric field, named by its ROS field path with dots (`vector.x`,
//! `pose.pose.orientation.w`, `specific_force.0`). Strings (frame ids) are
//! left out; booleans are 0 or 1; floats are printed shortest-roundtrip
//! (`NaN`, `inf` and `-inf` as such), so a value parses back to the same
//! `f64`.
//!
//! The messages are the [`crate::ros2`] types, decoded by their own
//! decoders after the channel's schema text was checked against the one
//! they implement (as the array reader does). The file is read front to
//! back through mcap's sans-io reader with chunk CRCs checked and every
//! record length-checked before it is parsed (`mcap_guard`), one chunk in
//! memory at a time.
//!
//! A message type with arrays of variable length (the array's readings,
//! `/tf`'s transforms) gets its columns from the first message; a later
//! message with another number of values is an error naming it.

use crate::error::ReplayError;
use crate::mcap_out::error_chain;
use crate::ros2::{
    AccelerometerArray, Imu, NavSatFix, Odometry, PoseStamped, QuaternionStamped, RosMessage, TfMessage, Time,
    TwistStamped, Vector3Stamped,
};
use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use nalgebra::{Quaternion, Vector3};
use std::collections::{BTreeSet, HashMap};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// One numeric field.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Value {
    Float(f64),
    Int(i64),
}

/// The numeric fields of one message, with their column names while the
/// columns are being established (the first message).
#[derive(Debug, Default)]
struct Row {
    names: Option<Vec<String>>,
    values: Vec<Value>,
}

impl Row {
    fn naming(&self) -> bool {
        self.names.is_some()
    }

    fn push(&mut self, name: impl FnOnce() -> String, v: Value) {
        if let Some(n) = &mut self.names {
            n.push(name());
        }
        self.values.push(v);
    }

    fn float(&mut self, name: &str, v: f64) {
        self.push(|| name.to_owned(), Value::Float(v));
    }

    fn int(&mut self, name: &str, v: i64) {
        self.push(|| name.to_owned(), Value::Int(v));
    }

    fn vec3(&mut self, prefix: &str, v: &Vector3<f64>) {
        for (axis, x) in ["x", "y", "z"].into_iter().zip(v.iter()) {
            self.push(|| format!("{prefix}.{axis}"), Value::Float(*x));
        }
    }

    /// In the ROS field order x, y, z, w.
    fn quat(&mut self, prefix: &str, q: &Quaternion<f64>) {
        for (axis, x) in ["x", "y", "z", "w"].into_iter().zip([q.i, q.j, q.k, q.w]) {
            self.push(|| format!("{prefix}.{axis}"), Value::Float(x));
        }
    }

    fn floats(&mut self, prefix: &str, v: &[f64]) {
        for (k, x) in v.iter().enumerate() {
            self.push(|| format!("{prefix}.{k}"), Value::Float(*x));
        }
    }

    fn bools(&mut self, prefix: &str, v: &[bool]) {
        for (k, x) in v.iter().enumerate() {
            self.push(|| format!("{prefix}.{k}"), Value::Int(i64::from(*x)));
        }
    }
}

/// A message type as CSV columns.
trait Flatten: RosMessage {
    /// The header stamp, ns.
    fn stamp_ns(&self) -> Option<i64>;
    /// Push the numeric fields.
    fn flatten(&self, row: &mut Row);
    /// A message with the type's columns (its variable arrays empty), for
    /// the header of a topic without messages.
    fn empty() -> Self;
}

const fn no_header() -> crate::ros2::Header {
    crate::ros2::Header { stamp: Time { sec: 0, nanosec: 0 }, frame_id: std::borrow::Cow::Borrowed("") }
}

impl Flatten for Imu {
    fn stamp_ns(&self) -> Option<i64> {
        Some(self.header.stamp.as_nanos())
    }
    fn flatten(&self, row: &mut Row) {
        row.quat("orientation", &self.orientation);
        row.floats("orientation_covariance", &self.orientation_covariance);
        row.vec3("angular_velocity", &self.angular_velocity);
        row.floats("angular_velocity_covariance", &self.angular_velocity_covariance);
        row.vec3("linear_acceleration", &self.linear_acceleration);
        row.floats("linear_acceleration_covariance", &self.linear_acceleration_covariance);
    }
    fn empty() -> Self {
        Imu::default()
    }
}

impl Flatten for AccelerometerArray {
    fn stamp_ns(&self) -> Option<i64> {
        Some(self.header.stamp.as_nanos())
    }
    fn flatten(&self, row: &mut Row) {
        row.floats("specific_force", &self.specific_force);
        row.bools("saturated", &self.saturated);
    }
    fn empty() -> Self {
        AccelerometerArray::default()
    }
}

impl Flatten for Vector3Stamped {
    fn stamp_ns(&self) -> Option<i64> {
        Some(self.header.stamp.as_nanos())
    }
    fn flatten(&self, row: &mut Row) {
        row.vec3("vector", &self.vector);
    }
    fn empty() -> Self {
        Vector3Stamped::default()
    }
}

impl Flatten for QuaternionStamped {
    fn stamp_ns(&self) -> Option<i64> {
        Some(self.header.stamp.as_nanos())
    }
    fn flatten(&self, row: &mut Row) {
        row.quat("quaternion", &self.quaternion);
    }
    fn empty() -> Self {
        QuaternionStamped { header: no_header(), quaternion: Quaternion::identity() }
    }
}

impl Flatten for NavSatFix {
    fn stamp_ns(&self) -> Option<i64> {
        Some(self.header.stamp.as_nanos())
    }
    fn flatten(&self, row: &mut Row) {
        row.int("status.status", i64::from(self.status.status));
        row.int("status.service", i64::from(self.status.service));
        row.float("latitude", self.latitude);
        row.float("longitude", self.longitude);
        row.float("altitude", self.altitude);
        row.floats("position_covariance", &self.position_covariance);
        row.int("position_covariance_type", i64::from(self.position_covariance_type));
    }
    fn empty() -> Self {
        NavSatFix::default()
    }
}

impl Flatten for TwistStamped {
    fn stamp_ns(&self) -> Option<i64> {
        Some(self.header.stamp.as_nanos())
    }
    fn flatten(&self, row: &mut Row) {
        row.vec3("twist.linear", &self.linear);
        row.vec3("twist.angular", &self.angular);
    }
    fn empty() -> Self {
        TwistStamped::default()
    }
}

impl Flatten for PoseStamped {
    fn stamp_ns(&self) -> Option<i64> {
        Some(self.header.stamp.as_nanos())
    }
    fn flatten(&self, row: &mut Row) {
        row.vec3("pose.position", &self.position);
        row.quat("pose.orientation", &self.orientation);
    }
    fn empty() -> Self {
        PoseStamped { header: no_header(), position: Vector3::zeros(), orientation: Quaternion::identity() }
    }
}

impl Flatten for Odometry {
    fn stamp_ns(&self) -> Option<i64> {
        Some(self.header.stamp.as_nanos())
    }
    fn flatten(&self, row: &mut Row) {
        row.vec3("pose.pose.position", &self.position);
        row.quat("pose.pose.orientation", &self.orientation);
        row.floats("pose.covariance", &self.pose_covariance);
        row.vec3("twist.twist.linear", &self.linear);
        row.vec3("twist.twist.angular", &self.angular);
        row.floats("twist.covariance", &self.twist_covariance);
    }
    fn empty() -> Self {
        Odometry {
            header: no_header(),
            child_frame_id: "".into(),
            position: Vector3::zeros(),
            orientation: Quaternion::identity(),
            pose_covariance: [0.0; 36],
            linear: Vector3::zeros(),
            angular: Vector3::zeros(),
            twist_covariance: [0.0; 36],
        }
    }
}

/// `stamp_ns` is the first transform's stamp (the message has no header
/// of its own); each transform also has its own `transforms.K.stamp_ns`.
impl Flatten for TfMessage {
    fn stamp_ns(&self) -> Option<i64> {
        self.transforms.first().map(|t| t.header.stamp.as_nanos())
    }
    fn flatten(&self, row: &mut Row) {
        for (k, t) in self.transforms.iter().enumerate() {
            // Names only for the first message; later ones skip the formatting.
            let p = if row.naming() { format!("transforms.{k}") } else { String::new() };
            row.push(|| format!("{p}.stamp_ns"), Value::Int(t.header.stamp.as_nanos()));
            row.vec3(&format!("{p}.transform.translation"), &t.translation);
            row.quat(&format!("{p}.transform.rotation"), &t.rotation);
        }
    }
    fn empty() -> Self {
        TfMessage::default()
    }
}

/// A supported type: its names and how to turn its messages into rows.
#[derive(Clone, Copy)]
struct Type {
    name: &'static str,
    schema: &'static str,
    row: fn(&[u8], &mut Row) -> Result<Option<i64>, ReplayError>,
    empty: fn(&mut Row),
}

fn row_of<M: Flatten>(data: &[u8], row: &mut Row) -> Result<Option<i64>, ReplayError> {
    let m = M::decode(data)?;
    m.flatten(row);
    Ok(m.stamp_ns())
}

fn empty_of<M: Flatten>(row: &mut Row) {
    M::empty().flatten(row);
}

fn ty<M: Flatten>() -> Type {
    Type { name: M::TYPE_NAME, schema: M::SCHEMA, row: row_of::<M>, empty: empty_of::<M> }
}

/// Every type [`TopicExport`] decodes.
fn types() -> [Type; 9] {
    [
        ty::<Imu>(),
        ty::<AccelerometerArray>(),
        ty::<Vector3Stamped>(),
        ty::<QuaternionStamped>(),
        ty::<NavSatFix>(),
        ty::<TwistStamped>(),
        ty::<PoseStamped>(),
        ty::<Odometry>(),
        ty::<TfMessage>(),
    ]
}

/// The schema names [`TopicExport`] decodes (`pkg/msg/Type`; `pkg/Type`
/// is accepted too).
pub fn export_schemas() -> Vec<&'static str> {
    types().iter().map(|t| t.name).collect()
}

/// `pkg/Type` → `pkg/msg/Type`.
fn full_type_name(name: &str) -> String {
    match name.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, ty] => format!("{pkg}/msg/{ty}"),
        _ => name.to_owned(),
    }
}

fn type_for(schema_name: &str) -> Option<Type> {
    let full = full_type_name(schema_name);
    types().into_iter().find(|t| t.name == full)
}

/// Largest read handed to the linear reader at once.
const READ_STEP: usize = 1 << 18;

/// The messages of one topic of an MCAP file, as CSV; see the module
/// documentation for the columns.
///
/// ```no_run
/// use abins_replay::TopicExport;
/// use std::path::Path;
///
/// let export = TopicExport::open(Path::new("out.mcap"), "/abins/accel/angular_velocity")?;
/// let rows = export.write_csv(&mut std::io::stdout().lock(), Path::new("standard output"))?;
/// eprintln!("{rows} rows");
/// # Ok::<(), abins_replay::ReplayError>(())
/// ```
pub struct TopicExport {
    path: PathBuf,
    topic: String,
    ty: Type,
    file: File,
    linear: LinearReader,
}

impl std::fmt::Debug for TopicExport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TopicExport").field("path", &self.path).field("topic", &self.topic).finish()
    }
}

impl TopicExport {
    /// Open `path` for the messages on `topic`. A topic the file lacks is
    /// an error listing the topics it has; a schema not in
    /// [`export_schemas`] is an error naming it.
    pub fn open(path: &Path, topic: &str) -> Result<Self, ReplayError> {
        let err = |message: String| ReplayError::Mcap { path: path.to_owned(), message };
        // The summary (or a scan): which topics there are, with their schemas.
        let info = crate::mcap_info(path)?;
        let schemas: BTreeSet<&str> =
            info.topics.iter().filter(|t| t.topic == topic).map(|t| t.schema_name.as_str()).collect();
        let schema = match schemas.into_iter().collect::<Vec<_>>().as_slice() {
            [] => {
                let mut all: Vec<&str> = info.topics.iter().map(|t| t.topic.as_str()).collect();
                all.dedup();
                let list = if all.is_empty() { "none".to_owned() } else { all.join(", ") };
                return Err(err(format!("no topic {topic:?} in the file; its topics: {list}")));
            }
            [one] => one.to_string(),
            many => return Err(err(format!("topic {topic:?} has channels of several schemas ({})", many.join(", ")))),
        };
        let ty = type_for(&schema).ok_or_else(|| {
            err(format!(
                "topic {topic:?} has schema {schema:?}, which abins export does not decode (it decodes {})",
                export_schemas().join(", ")
            ))
        })?;
        let (file, size) = crate::mcap_info::open_mcap(path)?;
        let linear = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_validate_chunk_crcs(true)
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(crate::mcap_in::record_length_limit(size)),
        );
        Ok(TopicExport { path: path.to_owned(), topic: topic.to_owned(), ty, file, linear })
    }

    /// The topic's schema name as abins knows it (`pkg/msg/Type`).
    pub fn schema_name(&self) -> &'static str {
        self.ty.name
    }

    /// Write the header line and one row per message to `out`, in file
    /// order; returns the number of rows. `out_name` names `out` in errors.
    pub fn write_csv<W: Write>(mut self, out: &mut W, out_name: &Path) -> Result<u64, ReplayError> {
        let mut state = State {
            path: self.path.clone(),
            topic: self.topic.clone(),
            ty: self.ty,
            schemas: HashMap::new(),
            channels: Vec::new(),
            past_data_end: false,
            row: Row { names: Some(Vec::new()), values: Vec::new() },
            columns: None,
            line: String::new(),
            rows: 0,
        };
        let write_err = |error: std::io::Error| ReplayError::Io { path: out_name.to_owned(), error };
        while let Some(event) = self.linear.next_event() {
            match event.map_err(|e| ReplayError::Mcap { path: self.path.clone(), message: error_chain(&e) })? {
                LinearReadEvent::ReadRequest(need) => {
                    let buf = self.linear.insert(need.clamp(1, READ_STEP));
                    let n = loop {
                        match self.file.read(buf) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(error) => return Err(ReplayError::Io { path: self.path.clone(), error }),
                        }
                    };
                    self.linear.notify_read(n);
                }
                LinearReadEvent::Record { opcode, data } => {
                    if state.record(opcode, data)? {
                        out.write_all(state.line.as_bytes()).map_err(write_err)?;
                    }
                }
            }
        }
        if state.columns.is_none() {
            // No messages: the header of the type's fixed columns.
            (state.ty.empty)(&mut state.row);
            state.header();
            out.write_all(state.line.as_bytes()).map_err(write_err)?;
        }
        out.flush().map_err(write_err)?;
        Ok(state.rows)
    }
}

struct State {
    path: PathBuf,
    topic: String,
    ty: Type,
    /// Schema id → (name, encoding, text).
    schemas: HashMap<u16, (String, String, String)>,
    /// Whether a channel id carries the topic (indexed by id).
    channels: Vec<bool>,
    past_data_end: bool,
    row: Row,
    /// Column count, once the first message set it.
    columns: Option<usize>,
    /// The CSV text to write after a record (header and/or row).
    line: String,
    rows: u64,
}

impl State {
    fn msg_err(&self, message: impl Into<String>) -> ReplayError {
        ReplayError::Message {
            path: self.path.clone(),
            topic: self.topic.clone(),
            index: self.rows,
            message: message.into(),
        }
    }

    /// Handle one record; `Ok(true)` when `self.line` holds text to write.
    fn record(&mut self, opcode: u8, data: &[u8]) -> Result<bool, ReplayError> {
        if opcode == op::DATA_END {
            self.past_data_end = true;
        }
        // The summary section repeats schemas and channels; nothing new there.
        if self.past_data_end {
            return Ok(false);
        }
        match crate::mcap_guard::parse_record(&self.path, opcode, data)? {
            Record::Schema { header, data } => {
                let text = String::from_utf8_lossy(&data).into_owned();
                self.schemas.insert(header.id, (header.name, header.encoding, text));
            }
            Record::Channel(ch) if ch.topic == self.topic => {
                let (schema, encoding, text) = self
                    .schemas
                    .get(&ch.schema_id)
                    .cloned()
                    .unwrap_or_else(|| ("<no schema>".into(), String::new(), String::new()));
                if ch.message_encoding != "cdr" {
                    return Err(self.msg_err(format!("message encoding {:?}, expected \"cdr\"", ch.message_encoding)));
                }
                if encoding != "ros2msg" || type_for(&schema).is_none_or(|t| t.name != self.ty.name) {
                    return Err(self.msg_err(format!(
                        "schema {schema:?} (encoding {encoding:?}), expected {:?} (ros2msg)",
                        self.ty.name
                    )));
                }
                // The layout the decoder implements must be the one the file declares.
                if let Some(why) = crate::schema_check::schema_mismatch(&text, self.ty.schema) {
                    return Err(
                        self.msg_err(format!("schema {schema:?} is not the standard definition abins decodes: {why}"))
                    );
                }
                let id = usize::from(ch.id);
                if self.channels.len() <= id {
                    self.channels.resize(id + 1, false);
                }
                self.channels[id] = true;
            }
            Record::Message { header, data } if self.channels.get(usize::from(header.channel_id)) == Some(&true) => {
                return self.message(header.log_time, &data).map(|()| true);
            }
            _ => {}
        }
        Ok(false)
    }

    /// `self.line` = the column names of `self.row`.
    fn header(&mut self) {
        self.line.clear();
        self.line.push_str("log_time_ns,stamp_ns");
        for n in self.row.names.as_deref().unwrap_or_default() {
            self.line.push(',');
            self.line.push_str(n);
        }
        self.line.push('\n');
    }

    fn message(&mut self, log_time_ns: u64, data: &[u8]) -> Result<(), ReplayError> {
        self.row.values.clear();
        let stamp = (self.ty.row)(data, &mut self.row).map_err(|e| self.msg_err(e.to_string()))?;
        match self.columns {
            None => {
                self.columns = Some(self.row.values.len());
                self.header();
                self.row.names = None;
            }
            Some(n) if n != self.row.values.len() => {
                return Err(self.msg_err(format!(
                    "{} numeric fields where the first message has {n} (the CSV columns follow the first message)",
                    self.row.values.len()
                )));
            }
            Some(_) => self.line.clear(),
        }
        // Formatting into a String cannot fail.
        let _ = write!(self.line, "{log_time_ns},");
        if let Some(s) = stamp {
            let _ = write!(self.line, "{s}");
        }
        for v in &self.row.values {
            let _ = match v {
                // Debug is shortest-roundtrip, with an exponent for very
                // large or small magnitudes (Display never uses one).
                Value::Float(x) => write!(self.line, ",{x:?}"),
                Value::Int(i) => write!(self.line, ",{i}"),
            };
        }
        self.line.push('\n');
        self.rows += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::McapOut;
    use crate::ros2::{Header, TransformStamped};

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("abins-export-test-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn csv(path: &Path, topic: &str) -> Result<String, ReplayError> {
        let mut out = Vec::new();
        TopicExport::open(path, topic)?.write_csv(&mut out, Path::new("mem"))?;
        Ok(String::from_utf8(out).unwrap())
    }

    #[test]
    fn regress_columns_and_values_of_each_kind() {
        let d = dir("kinds");
        let p = d.join("x.mcap");
        let mut out = McapOut::create(&p).unwrap();
        let v = out.channel::<Vector3Stamped>("/v").unwrap();
        let a = out.channel::<AccelerometerArray>("/a").unwrap();
        let q = out.channel::<QuaternionStamped>("/q").unwrap();
        let tf = out.channel::<TfMessage>("/tf").unwrap();
        let n = out.channel::<NavSatFix>("/fix").unwrap();
        let empty = out.channel::<PoseStamped>("/empty").unwrap();
        let h = Header { stamp: Time { sec: 1, nanosec: 5 }, frame_id: "f".into() };
        for k in 0..3u64 {
            let x = 0.1 * k as f64;
            out.write_ns(&v, 7 + k, &Vector3Stamped { header: h.clone(), vector: Vector3::new(x, -1e-300, f64::NAN) })
                .unwrap();
        }
        let arr =
            AccelerometerArray { header: h.clone(), specific_force: vec![1.5, -2.0], saturated: vec![true, false] };
        out.write_ns(&a, 9, &arr).unwrap();
        let quat = QuaternionStamped { header: h.clone(), quaternion: Quaternion::new(0.5, 0.1, 0.2, 0.3) };
        out.write_ns(&q, 9, &quat).unwrap();
        let t = TransformStamped {
            header: h.clone(),
            child_frame_id: "b".into(),
            translation: Vector3::new(1.0, 2.0, 3.0),
            rotation: Quaternion::identity(),
        };
        out.write_ns(&tf, 9, &TfMessage { transforms: vec![t.clone(), t] }).unwrap();
        let fix = NavSatFix { header: h, latitude: 55.5, ..NavSatFix::default() };
        out.write_ns(&n, 9, &fix).unwrap();
        drop(empty);
        out.finish().unwrap();

        let text = csv(&p, "/v").unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "log_time_ns,stamp_ns,vector.x,vector.y,vector.z");
        assert_eq!(lines[1], "7,1000000005,0.0,-1e-300,NaN");
        // 0.1 * 2 is 0.2 plus an ulp: the shortest text that parses back to it.
        assert_eq!(lines[3].split(',').nth(2).unwrap().parse::<f64>().unwrap(), 0.1 * 2.0);
        assert_eq!(lines.len(), 4);
        assert_eq!(
            csv(&p, "/a").unwrap(),
            "log_time_ns,stamp_ns,specific_force.0,specific_force.1,saturated.0,saturated.1\n9,1000000005,1.5,-2.0,1,0\n"
        );
        assert_eq!(
            csv(&p, "/q").unwrap(),
            "log_time_ns,stamp_ns,quaternion.x,quaternion.y,quaternion.z,quaternion.w\n9,1000000005,0.1,0.2,0.3,0.5\n"
        );
        let tf_text = csv(&p, "/tf").unwrap();
        let head = tf_text.lines().next().unwrap();
        assert!(head.starts_with("log_time_ns,stamp_ns,transforms.0.stamp_ns,transforms.0.transform.translation.x,"));
        assert!(head.ends_with(",transforms.1.transform.rotation.z,transforms.1.transform.rotation.w"), "{head}");
        let fix_text = csv(&p, "/fix").unwrap();
        assert!(fix_text.starts_with("log_time_ns,stamp_ns,status.status,status.service,latitude,"), "{fix_text}");
        assert!(fix_text.contains(",55.5,"));
        // A topic with a channel and no messages: the header only.
        assert_eq!(
            csv(&p, "/empty").unwrap(),
            "log_time_ns,stamp_ns,pose.position.x,pose.position.y,pose.position.z,\
             pose.orientation.x,pose.orientation.y,pose.orientation.z,pose.orientation.w\n"
        );
    }

    #[test]
    fn regress_missing_topic_and_unknown_schema_are_named() {
        let d = dir("missing");
        let p = d.join("x.mcap");
        {
            let mut w = mcap::WriteOptions::new().create(std::io::BufWriter::new(File::create(&p).unwrap())).unwrap();
            let s = w.add_schema("std_msgs/msg/String", "ros2msg", b"string data").unwrap();
            let c = w.add_channel(s, "/chatter", "cdr", &std::collections::BTreeMap::new()).unwrap();
            let header = mcap::records::MessageHeader { channel_id: c, sequence: 0, log_time: 1, publish_time: 1 };
            w.write_to_known_channel(&header, &[0, 1, 0, 0, 1, 0, 0, 0, 0]).unwrap();
            w.finish().unwrap();
        }
        let e = TopicExport::open(&p, "/nope").unwrap_err().to_string();
        assert!(e.contains("x.mcap") && e.contains("\"/nope\"") && e.contains("/chatter"), "{e}");
        let e = TopicExport::open(&p, "/chatter").unwrap_err().to_string();
        assert!(e.contains("x.mcap") && e.contains("std_msgs/msg/String") && e.contains("sensor_msgs/msg/Imu"), "{e}");
    }

    #[test]
    fn regress_a_schema_text_of_another_layout_is_refused() {
        let d = dir("layout");
        let p = d.join("x.mcap");
        {
            let mut w = mcap::WriteOptions::new().create(std::io::BufWriter::new(File::create(&p).unwrap())).unwrap();
            let text = Vector3Stamped::SCHEMA.replace("float64 x\nfloat64 y", "float64 y\nfloat64 x");
            let s = w.add_schema(Vector3Stamped::TYPE_NAME, "ros2msg", text.as_bytes()).unwrap();
            let c = w.add_channel(s, "/v", "cdr", &std::collections::BTreeMap::new()).unwrap();
            let header = mcap::records::MessageHeader { channel_id: c, sequence: 0, log_time: 1, publish_time: 1 };
            w.write_to_known_channel(&header, &Vector3Stamped::default().encode()).unwrap();
            w.finish().unwrap();
        }
        let e = csv(&p, "/v").unwrap_err().to_string();
        assert!(e.contains("x.mcap") && e.contains("topic /v") && e.contains("geometry_msgs/Vector3"), "{e}");
    }

    #[test]
    fn regress_a_message_with_other_columns_is_an_error() {
        let d = dir("columns");
        let p = d.join("x.mcap");
        let mut out = McapOut::create(&p).unwrap();
        let a = out.channel::<AccelerometerArray>("/a").unwrap();
        for (k, n) in [3usize, 3, 4].into_iter().enumerate() {
            let m = AccelerometerArray { specific_force: vec![1.0; n], ..Default::default() };
            out.write_ns(&a, k as u64, &m).unwrap();
        }
        out.finish().unwrap();
        let e = csv(&p, "/a").unwrap_err().to_string();
        assert!(e.contains("message 2") && e.contains("4 numeric fields") && e.contains("has 3"), "{e}");
    }
}
