//! What an MCAP file holds (for `abins info`): topics, schemas, counts,
//! time span and embedded geometry. Uses the summary section when the file
//! has one with statistics; otherwise scans the file once, streaming.

use crate::error::ReplayError;
use crate::geometry_file::GeometryFile;
use crate::mcap_out::error_chain;
use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// One topic of an MCAP file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TopicSummary {
    /// The topic.
    pub topic: String,
    /// Schema name (e.g. `sensor_msgs/msg/Imu`), empty when schemaless.
    pub schema_name: String,
    /// Schema encoding (e.g. `ros2msg`).
    pub schema_encoding: String,
    /// Message encoding (e.g. `cdr`).
    pub message_encoding: String,
    /// Messages on the topic.
    pub message_count: u64,
    /// Mean rate, Hz: `(count − 1) / span`, with the topic's own span when
    /// the file was scanned and the file's span when read from the summary.
    pub mean_rate_hz: Option<f64>,
}

/// What [`mcap_info`] found.
#[derive(Debug, Clone, Serialize)]
pub struct McapSummary {
    /// The file.
    pub path: PathBuf,
    /// Header profile (`ros2` for ROS 2 logs).
    pub profile: String,
    /// Header library string of the writer.
    pub library: String,
    /// Topics in channel-id order.
    pub topics: Vec<TopicSummary>,
    /// All messages.
    pub message_count: u64,
    /// Earliest log time, s (None without messages).
    pub start_time_s: Option<f64>,
    /// Latest log time, s.
    pub end_time_s: Option<f64>,
    /// Names of the metadata records.
    pub metadata_names: Vec<String>,
    /// The metadata records by name (a later record of the same name wins).
    #[serde(skip)]
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Name of the metadata record the geometry came from, if any.
    pub geometry_record: Option<String>,
    /// The embedded geometry (`abins_geometry` preferred over `imu_array_geometry`).
    #[serde(skip)]
    pub geometry: Option<GeometryFile>,
    /// True when counts came from the summary section, false after a scan.
    pub from_summary_section: bool,
}

fn mcap_err(path: &Path, e: &mcap::McapError) -> ReplayError {
    ReplayError::Mcap { path: path.to_owned(), message: error_chain(e) }
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> ReplayError + '_ {
    move |source| ReplayError::Io { path: path.to_owned(), error: source }
}

/// Read one record at `offset` (opcode, u64 length, body), bounded by the file size.
fn record_at(file: &mut File, path: &Path, offset: u64, size: u64) -> Result<(u8, Vec<u8>), ReplayError> {
    let bad =
        |what: &str| ReplayError::Mcap { path: path.to_owned(), message: format!("record at byte {offset}: {what}") };
    if offset.checked_add(9).is_none_or(|end| end > size) {
        return Err(bad("outside the file"));
    }
    file.seek(SeekFrom::Start(offset)).map_err(io_err(path))?;
    let mut head = [0u8; 9];
    file.read_exact(&mut head).map_err(io_err(path))?;
    let len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
    if len > size - offset - 9 {
        return Err(bad("length runs past the end of the file"));
    }
    let mut body = vec![0u8; len as usize];
    file.read_exact(&mut body).map_err(io_err(path))?;
    Ok((head[0], body))
}

/// Magic, an empty footer record and magic: nothing shorter is an MCAP file.
const MIN_MCAP_BYTES: u64 = 8 + 29 + 8;

/// Open `path` as an MCAP log: a regular file long enough to be one (a
/// FIFO, a device or an empty file fails here, by name, not in a parser).
pub(crate) fn open_mcap(path: &Path) -> Result<(File, u64), ReplayError> {
    let bad = |message: String| ReplayError::Mcap { path: path.to_owned(), message };
    // Checked before opening: opening a FIFO would block.
    if !std::fs::metadata(path).map_err(io_err(path))?.is_file() {
        return Err(bad("not a regular file (a directory, FIFO or device): an MCAP log is a file".into()));
    }
    let file = File::open(path).map_err(io_err(path))?;
    match file.metadata().map_err(io_err(path))?.len() {
        0 => Err(bad("empty file: not an MCAP log".into())),
        n if n < MIN_MCAP_BYTES => Err(bad(format!("{n} bytes: too short for an MCAP log (truncated?)"))),
        n => Ok((file, n)),
    }
}

/// Summarise `path`.
pub fn mcap_info(path: &Path) -> Result<McapSummary, ReplayError> {
    let (mut file, size) = open_mcap(path)?;
    let mut out = McapSummary {
        path: path.to_owned(),
        profile: String::new(),
        library: String::new(),
        topics: Vec::new(),
        message_count: 0,
        start_time_s: None,
        end_time_s: None,
        metadata_names: Vec::new(),
        metadata: BTreeMap::new(),
        geometry_record: None,
        geometry: None,
        from_summary_section: false,
    };
    // Header record right after the 8-byte magic.
    let (opcode, body) = record_at(&mut file, path, 8, size)?;
    if opcode == op::HEADER
        && let Record::Header(h) = crate::mcap_guard::parse_record(path, opcode, &body)?
    {
        out.profile = h.profile;
        out.library = h.library;
    }
    let mut metadata = Vec::new();
    // A missing or damaged summary falls back to a scan, which reports
    // what is wrong with the data section itself.
    if let Some(summary) = read_summary(&mut file, path, size).ok().flatten()
        && let Some(stats) = &summary.stats
    {
        out.from_summary_section = true;
        out.message_count = stats.message_count;
        if stats.message_count > 0 {
            out.start_time_s = Some(stats.message_start_time as f64 * 1e-9);
            out.end_time_s = Some(stats.message_end_time as f64 * 1e-9);
        }
        let span = stats.message_end_time.saturating_sub(stats.message_start_time) as f64 * 1e-9;
        for (id, (topic, schema_id, message_encoding)) in &summary.channels {
            let count = stats.channel_message_counts.get(id).copied().unwrap_or(0);
            let (schema_name, schema_encoding) = summary.schemas.get(schema_id).cloned().unwrap_or_default();
            out.topics.push(TopicSummary {
                topic: topic.clone(),
                schema_name,
                schema_encoding,
                message_encoding: message_encoding.clone(),
                message_count: count,
                mean_rate_hz: (count > 1 && span > 0.0).then(|| (count - 1) as f64 / span),
            });
        }
        for (offset, name) in &summary.metadata_indexes {
            let (opcode, body) = record_at(&mut file, path, *offset, size)?;
            match crate::mcap_guard::parse_record(path, opcode, &body)? {
                Record::Metadata(m) => metadata.push((m.name, m.metadata)),
                _ => {
                    return Err(ReplayError::Mcap {
                        path: path.to_owned(),
                        message: format!("metadata index {name} points to another record type"),
                    });
                }
            }
        }
    } else {
        file.seek(SeekFrom::Start(0)).map_err(io_err(path))?;
        scan(&mut file, path, size, &mut out, &mut metadata)?;
    }
    out.metadata_names = metadata.iter().map(|(n, _)| n.clone()).collect();
    out.metadata = metadata.iter().cloned().collect();
    // Prefer our own record; a malformed geometry record is an error.
    metadata.sort_by_key(|(n, _)| n != crate::geometry_file::GEOMETRY_METADATA_NAME);
    for (name, map) in &metadata {
        if let Some(g) = GeometryFile::from_metadata(name, map, path)? {
            out.geometry = Some(g);
            out.geometry_record = Some(name.clone());
            break;
        }
    }
    Ok(out)
}

/// The geometry embedded in an MCAP file, if any.
pub fn geometry_from_mcap(path: &Path) -> Result<Option<GeometryFile>, ReplayError> {
    Ok(mcap_info(path)?.geometry)
}

/// The parts of the summary section `mcap_info` uses.
#[derive(Default)]
struct SummarySection {
    /// Schema id -> (name, encoding).
    schemas: BTreeMap<u16, (String, String)>,
    /// Channel id -> (topic, schema id, message encoding).
    channels: BTreeMap<u16, (String, u16, String)>,
    stats: Option<mcap::records::Statistics>,
    /// (offset of the metadata record, its name).
    metadata_indexes: Vec<(u64, String)>,
}

/// Footer record: opcode, u64 length, summary_start, summary_offset_start, summary_crc.
const FOOTER_RECORD_LEN: u64 = 1 + 8 + 20;
/// Largest summary section read into memory (ours are a few kilobytes).
const MAX_SUMMARY_BYTES: u64 = 64 << 20;

/// Read the summary section through the footer, its CRC checked where the
/// writer set one, every record length-checked before parsing
/// (`mcap_guard`); `None` when the file has no summary.
fn read_summary(file: &mut File, path: &Path, size: u64) -> Result<Option<SummarySection>, ReplayError> {
    let bad = |what: String| ReplayError::Mcap { path: path.to_owned(), message: format!("summary section: {what}") };
    let Some(footer_at) = size.checked_sub(8 + FOOTER_RECORD_LEN).filter(|&at| at >= 8) else { return Ok(None) };
    let (opcode, footer_body) = record_at(file, path, footer_at, size)?;
    let Record::Footer(footer) = crate::mcap_guard::parse_record(path, opcode, &footer_body)? else {
        return Err(bad(format!("no footer record at byte {footer_at}")));
    };
    if footer.summary_start == 0 {
        return Ok(None);
    }
    if !(8..=footer_at).contains(&footer.summary_start) || footer_at - footer.summary_start > MAX_SUMMARY_BYTES {
        return Err(bad(format!("starts at byte {}, footer at byte {footer_at}", footer.summary_start)));
    }
    let mut bytes = vec![0u8; (footer_at - footer.summary_start) as usize];
    file.seek(SeekFrom::Start(footer.summary_start)).map_err(io_err(path))?;
    file.read_exact(&mut bytes).map_err(io_err(path))?;
    if footer.summary_crc != 0 {
        // The CRC covers the summary and the footer record up to the CRC field.
        let mut crc = crc32fast::Hasher::new();
        crc.update(&bytes);
        crc.update(&[op::FOOTER]);
        crc.update(&20u64.to_le_bytes());
        crc.update(&footer_body[..16]);
        if crc.finalize() != footer.summary_crc {
            return Err(bad("CRC mismatch".to_owned()));
        }
    }
    let mut out = SummarySection::default();
    let mut at = 0usize;
    while at < bytes.len() {
        let Some(head) = bytes.get(at..at + 9) else { return Err(bad(format!("record at byte {at} cut short"))) };
        let len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
        let body_at = at + 9;
        let Some(body) = usize::try_from(len).ok().and_then(|n| bytes.get(body_at..body_at.checked_add(n)?)) else {
            return Err(bad(format!("record at byte {at} runs past the section")));
        };
        match crate::mcap_guard::parse_record(path, head[0], body)? {
            Record::Schema { header, .. } => {
                out.schemas.insert(header.id, (header.name, header.encoding));
            }
            Record::Channel(ch) => {
                out.channels.insert(ch.id, (ch.topic, ch.schema_id, ch.message_encoding));
            }
            Record::Statistics(s) => out.stats = Some(s),
            Record::MetadataIndex(m) => out.metadata_indexes.push((m.offset, m.name)),
            _ => {}
        }
        at = body_at + body.len();
    }
    Ok(Some(out))
}

fn scan(
    file: &mut File,
    path: &Path,
    size: u64,
    out: &mut McapSummary,
    metadata: &mut Vec<(String, BTreeMap<String, String>)>,
) -> Result<(), ReplayError> {
    let limit = crate::mcap_in::record_length_limit(size);
    let mut linear = LinearReader::new_with_options(
        LinearReaderOptions::default().with_validate_chunk_crcs(true).with_record_length_limit(limit),
    );
    let mut schemas: BTreeMap<u16, (String, String)> = BTreeMap::new();
    // channel id -> (topic summary, first, last log time ns)
    let mut channels: BTreeMap<u16, (TopicSummary, u64, u64)> = BTreeMap::new();
    let (mut first, mut last) = (u64::MAX, 0u64);
    let mut past_data_end = false;
    while let Some(event) = linear.next_event() {
        match event.map_err(|e| mcap_err(path, &e))? {
            LinearReadEvent::ReadRequest(need) => {
                let buf = linear.insert(need.clamp(1, 1 << 20));
                let n = file.read(buf).map_err(io_err(path))?;
                linear.notify_read(n);
            }
            LinearReadEvent::Record { opcode, data } => {
                if opcode == op::DATA_END {
                    past_data_end = true;
                }
                if past_data_end {
                    continue;
                }
                match crate::mcap_guard::parse_record(path, opcode, data)? {
                    Record::Schema { header, .. } => {
                        schemas.insert(header.id, (header.name, header.encoding));
                    }
                    Record::Channel(ch) => {
                        let (schema_name, schema_encoding) = schemas.get(&ch.schema_id).cloned().unwrap_or_default();
                        channels.entry(ch.id).or_insert((
                            TopicSummary {
                                topic: ch.topic,
                                schema_name,
                                schema_encoding,
                                message_encoding: ch.message_encoding,
                                message_count: 0,
                                mean_rate_hz: None,
                            },
                            u64::MAX,
                            0,
                        ));
                    }
                    Record::Message { header, .. } => {
                        out.message_count += 1;
                        first = first.min(header.log_time);
                        last = last.max(header.log_time);
                        if let Some((t, f, l)) = channels.get_mut(&header.channel_id) {
                            t.message_count += 1;
                            *f = (*f).min(header.log_time);
                            *l = (*l).max(header.log_time);
                        }
                    }
                    Record::Metadata(m) => metadata.push((m.name, m.metadata)),
                    _ => {}
                }
            }
        }
    }
    if out.message_count > 0 {
        out.start_time_s = Some(first as f64 * 1e-9);
        out.end_time_s = Some(last as f64 * 1e-9);
    }
    for (_, (mut t, f, l)) in channels {
        let span = l.saturating_sub(f) as f64 * 1e-9;
        t.mean_rate_hz = (t.message_count > 1 && span > 0.0).then(|| (t.message_count - 1) as f64 / span);
        out.topics.push(t);
    }
    Ok(())
}
