//! The MCAP records [`crate::McapOut`] writes, laid out as the MCAP
//! specification (v0, <https://mcap.dev/spec>) has them, and the writer
//! thread that compresses chunks and owns the file.
//!
//! Why not `mcap::Writer`: it streams every record field through the zstd
//! encoder, one small write at a time, which costs a few µs per message:
//! a replay's 3 M messages (200 000 samples, 560 MiB of records) took
//! 10.5 s through it, 9.5 s with its compression threads off, and 3.1 s
//! built here a chunk at a time in memory and compressed in one call on
//! another thread. The `mcap` crate
//! still reads every file we write (our tests), and so do the official
//! Python reader and `rosbags` (`tests/interop`).
//!
//! File layout: magic, Header, then in the data section the metadata
//! records and the chunks (schema and channel records inside the chunk
//! that first needs them), each chunk followed by one Message Index per
//! channel in it; Data End with the data-section CRC; the summary
//! (schemas, channels, statistics, chunk indexes, metadata indexes, and
//! their summary offsets); Footer with the summary CRC; magic.

use crate::cdr::CdrWriter;
use crate::output::AtomicFile;
use std::collections::BTreeMap;
use std::io::Write;
use std::sync::mpsc::{Receiver, SyncSender};
use std::thread::JoinHandle;

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Record opcodes.
mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// Uncompressed bytes after which a chunk is closed. 4 MiB: when the
/// writer made a zstd frame set-up per call, replay with `-o` of 200 000
/// samples took 1.47 s (median of 4) against 1.82 s with 1 MiB chunks and
/// no less with 8 MiB; with today's writer (one bulk call a chunk, buffers
/// reused) 1 MiB chunks were no faster with `-o --report` (15 interleaved
/// pairs). The files differ by 0.2 %.
const CHUNK_BYTES: usize = 1 << 22;

/// Every record's opcode and `uint64` length, before its fields.
const RECORD_PREFIX_BYTES: usize = 1 + 8;

/// A Message record's bytes before its data: the prefix, then channel id
/// (`uint16`), sequence (`uint32`), log and publish time (`uint64` each).
const MESSAGE_HEAD_BYTES: usize = RECORD_PREFIX_BYTES + 2 + 4 + 8 + 8;

/// Chunks in flight between the caller and the writer thread (bounds the
/// memory when the disk or the compressor is slower than the chain).
const CHUNKS_IN_FLIGHT: usize = 4;

/// Little-endian record fields appended to a byte buffer.
trait Put {
    fn u8(&mut self, v: u8);
    fn u16(&mut self, v: u16);
    fn u32(&mut self, v: u32);
    fn u64(&mut self, v: u64);
    /// `uint32` byte length, then the bytes.
    fn string(&mut self, s: &str);
    /// Opcode, `uint64` length, then what `body` writes.
    fn record(&mut self, opcode: u8, body: impl FnOnce(&mut Vec<u8>));
    /// A map or array: `uint32` byte length of what `body` writes, then it.
    fn prefixed(&mut self, body: impl FnOnce(&mut Vec<u8>));
}

impl Put for Vec<u8> {
    #[inline]
    fn u8(&mut self, v: u8) {
        self.push(v);
    }
    #[inline]
    fn u16(&mut self, v: u16) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    #[inline]
    fn u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    #[inline]
    fn u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    #[inline]
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.extend_from_slice(s.as_bytes());
    }
    #[inline]
    fn record(&mut self, opcode: u8, body: impl FnOnce(&mut Vec<u8>)) {
        self.push(opcode);
        let at = self.len();
        self.u64(0);
        body(self);
        let len = (self.len() - at - 8) as u64;
        self[at..at + 8].copy_from_slice(&len.to_le_bytes());
    }
    #[inline]
    fn prefixed(&mut self, body: impl FnOnce(&mut Vec<u8>)) {
        let at = self.len();
        self.u32(0);
        body(self);
        let len = (self.len() - at - 4) as u32;
        self[at..at + 4].copy_from_slice(&len.to_le_bytes());
    }
}

fn string_map(out: &mut Vec<u8>, map: &BTreeMap<String, String>) {
    out.prefixed(|b| {
        for (k, v) in map {
            b.string(k);
            b.string(v);
        }
    });
}

/// The Header record.
pub(crate) fn header_record(profile: &str, library: &str) -> Vec<u8> {
    let mut b = Vec::new();
    b.record(op::HEADER, |b| {
        b.string(profile);
        b.string(library);
    });
    b
}

/// A Schema record.
pub(crate) fn schema_record(id: u16, name: &str, encoding: &str, data: &[u8]) -> Vec<u8> {
    let mut b = Vec::new();
    b.record(op::SCHEMA, |b| {
        b.u16(id);
        b.string(name);
        b.string(encoding);
        b.u32(data.len() as u32);
        b.extend_from_slice(data);
    });
    b
}

/// A Channel record.
pub(crate) fn channel_record(
    id: u16,
    schema_id: u16,
    topic: &str,
    encoding: &str,
    metadata: &BTreeMap<String, String>,
) -> Vec<u8> {
    let mut b = Vec::new();
    b.record(op::CHANNEL, |b| {
        b.u16(id);
        b.u16(schema_id);
        b.string(topic);
        b.string(encoding);
        string_map(b, metadata);
    });
    b
}

/// A Metadata record.
pub(crate) fn metadata_record(name: &str, map: &BTreeMap<String, String>) -> Vec<u8> {
    let mut b = Vec::new();
    b.record(op::METADATA, |b| {
        b.string(name);
        string_map(b, map);
    });
    b
}

/// One chunk's records, uncompressed, and what its indexes need.
#[derive(Debug, Default)]
struct Chunk {
    records: Vec<u8>,
    /// Earliest and latest log time of its messages.
    bounds: Option<(u64, u64)>,
    /// Per channel id: (log time, offset in `records`) of each message.
    index: Vec<Vec<(u64, u64)>>,
}

impl Chunk {
    /// Room for [`CHUNK_BYTES`] and the message that crosses it.
    fn new() -> Self {
        Chunk { records: Vec::with_capacity(CHUNK_BYTES + CHUNK_BYTES / 8), ..Default::default() }
    }

    /// Empty it, keeping its memory.
    fn clear(&mut self) {
        self.records.clear();
        self.bounds = None;
        self.index.iter_mut().for_each(Vec::clear);
    }
}

/// What the caller's thread sends the writer thread.
enum Job {
    /// A Metadata record written as it is to the data section, and its
    /// name for the metadata index.
    Metadata {
        record: Vec<u8>,
        name: String,
    },
    Chunk(Chunk),
    /// Close the data section and write the summary and footer.
    Finish(Box<Totals>),
}

/// The statistics and the summary's schema and channel records.
#[derive(Debug, Default)]
struct Totals {
    schemas: Vec<Vec<u8>>,
    channels: Vec<Vec<u8>>,
    messages: u64,
    bounds: Option<(u64, u64)>,
    /// Per channel id: its messages.
    channel_messages: Vec<u64>,
}

/// An MCAP file being written: the open chunk on the caller's side, the
/// file on a writer thread.
pub(crate) struct ChunkedFile {
    chunk: Chunk,
    totals: Totals,
    jobs: Option<SyncSender<Job>>,
    /// Chunks the writer thread is done with, emptied, for reuse: their
    /// memory is not faulted in again page by page.
    spare: Receiver<Chunk>,
    thread: Option<JoinHandle<std::io::Result<AtomicFile>>>,
}

impl ChunkedFile {
    /// Start the writer thread on `file` (magic and the Header written
    /// first), compressing chunks with zstd at `level`.
    pub(crate) fn start(file: AtomicFile, profile: &str, library: &str, level: i32) -> std::io::Result<Self> {
        let (jobs, rx) = std::sync::mpsc::sync_channel(CHUNKS_IN_FLIGHT);
        let (spare_tx, spare) = std::sync::mpsc::sync_channel(CHUNKS_IN_FLIGHT + 1);
        let header = header_record(profile, library);
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || write_file(file, &header, level, rx, spare_tx))?;
        Ok(ChunkedFile {
            chunk: Chunk::new(),
            totals: Totals::default(),
            jobs: Some(jobs),
            spare,
            thread: Some(thread),
        })
    }

    /// A schema record, in the open chunk and in the summary.
    pub(crate) fn schema(&mut self, record: Vec<u8>) {
        self.chunk.records.extend_from_slice(&record);
        self.totals.schemas.push(record);
    }

    /// A channel record, in the open chunk and in the summary.
    pub(crate) fn channel(&mut self, record: Vec<u8>) {
        self.chunk.records.extend_from_slice(&record);
        self.totals.channels.push(record);
    }

    /// A Metadata record (never inside a chunk).
    pub(crate) fn metadata(&mut self, name: &str, record: Vec<u8>) -> std::io::Result<()> {
        self.send(Job::Metadata { record, name: name.to_owned() })
    }

    /// A Message record whose data `write` serializes (CDR).
    pub(crate) fn message(
        &mut self,
        channel: u16,
        sequence: u32,
        log_time_ns: u64,
        write: impl FnOnce(&mut CdrWriter),
    ) -> std::io::Result<()> {
        let c = &mut self.chunk;
        let offset = c.records.len();
        // Opcode, the record length (set below), channel id, sequence, log
        // and publish time, in one copy.
        const P: usize = RECORD_PREFIX_BYTES;
        let mut head = [0u8; MESSAGE_HEAD_BYTES];
        head[0] = op::MESSAGE;
        head[P..P + 2].copy_from_slice(&channel.to_le_bytes());
        head[P + 2..P + 6].copy_from_slice(&sequence.to_le_bytes());
        head[P + 6..P + 14].copy_from_slice(&log_time_ns.to_le_bytes());
        head[P + 14..P + 22].copy_from_slice(&log_time_ns.to_le_bytes());
        c.records.extend_from_slice(&head);
        let mut w = CdrWriter::appending(std::mem::take(&mut c.records));
        write(&mut w);
        c.records = w.into_bytes();
        // The record length counts what follows the prefix.
        let len = (c.records.len() - offset - P) as u64;
        c.records[offset + 1..offset + P].copy_from_slice(&len.to_le_bytes());
        let slot = usize::from(channel);
        if c.index.len() <= slot {
            c.index.resize_with(slot + 1, Vec::new);
        }
        c.index[slot].push((log_time_ns, offset as u64));
        c.bounds = Some(widen(c.bounds, log_time_ns));
        if c.records.len() >= CHUNK_BYTES {
            let next = self.spare.try_recv().unwrap_or_else(|_| Chunk::new());
            self.close_chunk(next)?;
        }
        Ok(())
    }

    /// Count the open chunk in the totals and send it to the writer
    /// thread; `next` is the chunk filled from now on.
    fn close_chunk(&mut self, next: Chunk) -> std::io::Result<()> {
        let full = std::mem::replace(&mut self.chunk, next);
        let t = &mut self.totals;
        if let Some((start, end)) = full.bounds {
            t.bounds = Some(t.bounds.map_or((start, end), |(lo, hi)| (lo.min(start), hi.max(end))));
        }
        if t.channel_messages.len() < full.index.len() {
            t.channel_messages.resize(full.index.len(), 0);
        }
        for (n, entries) in t.channel_messages.iter_mut().zip(&full.index) {
            *n += entries.len() as u64;
            t.messages += entries.len() as u64;
        }
        self.send(Job::Chunk(full))
    }

    /// Close the last chunk, write the summary, and hand back the file.
    pub(crate) fn finish(mut self) -> std::io::Result<AtomicFile> {
        if self.chunk.bounds.is_some() {
            self.close_chunk(Chunk::default())?;
        }
        let totals = std::mem::take(&mut self.totals);
        self.send(Job::Finish(Box::new(totals)))?;
        drop(self.jobs.take());
        self.join()
    }

    fn send(&mut self, job: Job) -> std::io::Result<()> {
        let sent = self.jobs.as_ref().map(|j| j.send(job).is_ok()).unwrap_or(false);
        if sent {
            return Ok(());
        }
        // The writer thread stopped: its error says why.
        drop(self.jobs.take());
        match self.join() {
            Err(e) => Err(e),
            Ok(_) => Err(std::io::Error::other("the MCAP writer thread stopped early")),
        }
    }

    fn join(&mut self) -> std::io::Result<AtomicFile> {
        let thread = self.thread.take().ok_or_else(|| std::io::Error::other("the MCAP writer thread is gone"))?;
        thread.join().unwrap_or_else(|_| Err(std::io::Error::other("the MCAP writer thread panicked")))
    }
}

impl Drop for ChunkedFile {
    fn drop(&mut self) {
        // Unfinished: the thread works through what is queued (a few
        // chunks at most), sees the channel close and drops the file, which
        // removes itself.
        drop(self.jobs.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[inline]
fn widen(bounds: Option<(u64, u64)>, t: u64) -> (u64, u64) {
    match bounds {
        Some((lo, hi)) => (lo.min(t), hi.max(t)),
        None => (t, t),
    }
}

/// The file and what its data section CRC and position have seen.
struct DataSection {
    file: AtomicFile,
    at: u64,
    crc: crc32fast::Hasher,
}

impl DataSection {
    fn put(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.file.write_all(bytes)?;
        self.crc.update(bytes);
        self.at += bytes.len() as u64;
        Ok(())
    }
}

/// The writer thread: data section from the jobs, then summary and footer;
/// each chunk written goes back, emptied, to `spare`. Returns the file,
/// flushed, on `Finish`; an error if the jobs stop before it (the caller
/// gave up: the file is dropped and removed).
fn write_file(
    file: AtomicFile,
    header: &[u8],
    level: i32,
    jobs: Receiver<Job>,
    spare: SyncSender<Chunk>,
) -> std::io::Result<AtomicFile> {
    let mut data = DataSection { file, at: 0, crc: crc32fast::Hasher::new() };
    data.put(MAGIC)?;
    data.put(header)?;
    let mut compressor = Compressor { zstd: zstd::bulk::Compressor::new(level)?, out: Vec::new() };
    let mut chunk_indexes = Vec::new();
    let mut chunks = 0u32;
    let mut metadata_indexes = Vec::new();
    let mut metadata = 0u32;
    for job in jobs {
        match job {
            Job::Metadata { record, name } => {
                metadata_indexes.record(op::METADATA_INDEX, |b| {
                    b.u64(data.at);
                    b.u64(record.len() as u64);
                    b.string(&name);
                });
                metadata += 1;
                data.put(&record)?;
            }
            Job::Chunk(mut chunk) => {
                chunk_indexes.extend_from_slice(&write_chunk(&mut data, &mut compressor, &chunk)?);
                chunks += 1;
                // The final sync then waits for the last chunks only.
                data.file.write_back()?;
                chunk.clear();
                // Full: the caller has spares enough and this one is freed.
                let _ = spare.try_send(chunk);
            }
            Job::Finish(totals) => {
                write_summary(&mut data, &totals, &chunk_indexes, (chunks, metadata), &metadata_indexes)?;
                data.file.flush()?;
                return Ok(data.file);
            }
        }
    }
    Err(std::io::Error::other("MCAP output abandoned before it was finished"))
}

/// A zstd context and the buffer it compresses into (reused).
struct Compressor {
    zstd: zstd::bulk::Compressor<'static>,
    out: Vec<u8>,
}

impl Compressor {
    fn compress(&mut self, bytes: &[u8]) -> std::io::Result<&[u8]> {
        self.out.clear();
        // The capacity bounds the output: room for the worst case.
        self.out.reserve(zstd::zstd_safe::compress_bound(bytes.len()));
        self.zstd.compress_to_buffer(bytes, &mut self.out)?;
        Ok(&self.out)
    }
}

/// Write one chunk and its message indexes; returns its Chunk Index record.
fn write_chunk(data: &mut DataSection, compressor: &mut Compressor, chunk: &Chunk) -> std::io::Result<Vec<u8>> {
    let compressed = compressor.compress(&chunk.records)?;
    let (start, end) = chunk.bounds.unwrap_or((0, 0));
    let chunk_at = data.at;
    let mut head = Vec::with_capacity(64);
    // The Chunk record's fields up to its records; the compressed records
    // are written straight from their buffer.
    head.push(op::CHUNK);
    let fields = 8 + 8 + 8 + 4 + (4 + 4) + 8;
    head.u64(fields + compressed.len() as u64);
    head.u64(start);
    head.u64(end);
    head.u64(chunk.records.len() as u64);
    head.u32(crc32fast::hash(&chunk.records));
    head.string("zstd");
    head.u64(compressed.len() as u64);
    data.put(&head)?;
    data.put(compressed)?;
    let chunk_len = data.at - chunk_at;
    let mut indexes = Vec::new();
    let mut offsets = Vec::new();
    for (channel, entries) in chunk.index.iter().enumerate().filter(|(_, e)| !e.is_empty()) {
        let channel = channel as u16;
        offsets.push((channel, data.at + indexes.len() as u64));
        indexes.record(op::MESSAGE_INDEX, |b| {
            b.u16(channel);
            b.prefixed(|b| {
                for &(t, at) in entries {
                    b.u64(t);
                    b.u64(at);
                }
            });
        });
    }
    data.put(&indexes)?;
    let mut index = Vec::new();
    index.record(op::CHUNK_INDEX, |b| {
        b.u64(start);
        b.u64(end);
        b.u64(chunk_at);
        b.u64(chunk_len);
        b.prefixed(|b| {
            for &(channel, at) in &offsets {
                b.u16(channel);
                b.u64(at);
            }
        });
        b.u64(indexes.len() as u64);
        b.string("zstd");
        b.u64(compressed.len() as u64);
        b.u64(chunk.records.len() as u64);
    });
    Ok(index)
}

/// Data End, the summary section with its offsets, the footer, the magic.
fn write_summary(
    data: &mut DataSection,
    totals: &Totals,
    chunk_indexes: &[u8],
    (chunks, metadata): (u32, u32),
    metadata_indexes: &[u8],
) -> std::io::Result<()> {
    let mut end = Vec::new();
    let crc = data.crc.clone().finalize();
    end.record(op::DATA_END, |b| b.u32(crc));
    data.put(&end)?;
    let summary_start = data.at;
    let mut summary = Vec::new();
    let mut groups = Vec::new();
    let mut group = |summary: &mut Vec<u8>, opcode: u8, body: &dyn Fn(&mut Vec<u8>)| {
        let at = summary.len();
        body(summary);
        if summary.len() > at {
            groups.push((opcode, summary_start + at as u64, (summary.len() - at) as u64));
        }
    };
    group(&mut summary, op::SCHEMA, &|s| totals.schemas.iter().for_each(|r| s.extend_from_slice(r)));
    group(&mut summary, op::CHANNEL, &|s| totals.channels.iter().for_each(|r| s.extend_from_slice(r)));
    group(&mut summary, op::STATISTICS, &|s| {
        let (start, end) = totals.bounds.unwrap_or((0, 0));
        s.record(op::STATISTICS, |b| {
            b.u64(totals.messages);
            b.u16(totals.schemas.len() as u16);
            b.u32(totals.channels.len() as u32);
            b.u32(0); // attachments
            b.u32(metadata);
            b.u32(chunks);
            b.u64(start);
            b.u64(end);
            b.prefixed(|b| {
                for (channel, &n) in totals.channel_messages.iter().enumerate().filter(|(_, n)| **n > 0) {
                    b.u16(channel as u16);
                    b.u64(n);
                }
            });
        });
    });
    group(&mut summary, op::CHUNK_INDEX, &|s| s.extend_from_slice(chunk_indexes));
    group(&mut summary, op::METADATA_INDEX, &|s| s.extend_from_slice(metadata_indexes));
    let offsets_start = summary_start + summary.len() as u64;
    for (opcode, start, len) in groups {
        summary.record(op::SUMMARY_OFFSET, |b| {
            b.u8(opcode);
            b.u64(start);
            b.u64(len);
        });
    }
    // The footer, whose CRC covers the summary and the footer up to itself.
    summary.push(op::FOOTER);
    summary.u64(8 + 8 + 4);
    summary.u64(summary_start);
    summary.u64(offsets_start);
    let crc = crc32fast::hash(&summary);
    summary.u32(crc);
    summary.extend_from_slice(MAGIC);
    data.file.write_all(&summary)
}

#[cfg(test)]
mod tests {
    use super::CHUNK_BYTES;
    use crate::McapOut;
    use crate::ros2::{Header, NavSatFix, RosMessage, Time, Vector3Stamped};
    use nalgebra::Vector3;
    use std::collections::BTreeMap;

    /// A file of several chunks, two message types, interleaved channels
    /// and a metadata record, read back by the `mcap` crate (a second
    /// implementation): its linear reader (which checks every chunk's CRC),
    /// the summary, the statistics, every message index entry and the
    /// metadata index.
    #[test]
    fn val_files_read_back_with_the_mcap_crate() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("chunks.mcap");
        let mut out = McapOut::create(&path).unwrap();
        let a = out.channel::<Vector3Stamped>("/a").unwrap();
        let b = out.channel::<NavSatFix>("/b").unwrap();
        // A channel that never gets a message: in the summary, in no index.
        out.channel::<Vector3Stamped>("/c").unwrap();
        out.metadata("note", BTreeMap::from([("k".to_owned(), "v".to_owned())])).unwrap();
        // Enough messages (with their share of /b, about 100 bytes each)
        // for three chunks whatever the chunk size.
        let n = (3 * CHUNK_BYTES / 100) as u64;
        let header = |t: u64| Header { stamp: Time::from_nanos(t as i64).unwrap(), frame_id: "f".into() };
        for i in 0..n {
            let t = 1_000 + 10 * i;
            let v = Vector3::new(i as f64, -(i as f64), 0.5);
            out.write_ns(&a, t, &Vector3Stamped { header: header(t), vector: v }).unwrap();
            if i % 3 == 0 {
                let fix = NavSatFix { header: header(t), latitude: i as f64, ..Default::default() };
                out.write_ns(&b, t, &fix).unwrap();
            }
        }
        out.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();

        let mut seen: BTreeMap<String, Vec<(u32, u64, Vec<u8>)>> = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            seen.entry(m.channel.topic.clone()).or_default().push((m.sequence, m.log_time, m.data.into_owned()));
        }
        let na = seen["/a"].len() as u64;
        let nb = seen["/b"].len() as u64;
        assert_eq!((na, nb, seen.get("/c").map(Vec::len)), (n, n.div_ceil(3), None));
        for (k, (seq, t, data)) in seen["/a"].iter().enumerate() {
            assert_eq!((*seq, *t), (k as u32, 1_000 + 10 * k as u64));
            let m = Vector3Stamped::decode(data).unwrap();
            assert_eq!((m.vector.x, m.header.stamp, &*m.header.frame_id), (k as f64, header(*t).stamp, "f"));
        }

        let summary = mcap::read::Summary::read(&bytes).unwrap().expect("a summary");
        let stats = summary.stats.as_ref().unwrap();
        assert_eq!((stats.message_count, stats.channel_count, stats.schema_count), (n + nb, 3, 2));
        assert_eq!((stats.message_start_time, stats.message_end_time), (1_000, 1_000 + 10 * (n - 1)));
        assert_eq!((stats.metadata_count, stats.chunk_count as usize), (1, summary.chunk_indexes.len()));
        assert_eq!(
            stats.channel_message_counts,
            BTreeMap::from([(a_id(&summary, "/a"), n), (a_id(&summary, "/b"), nb)])
        );
        assert!(summary.chunk_indexes.len() > 2, "{} chunks", summary.chunk_indexes.len());
        let mut indexed = 0;
        for ci in &summary.chunk_indexes {
            assert_eq!(ci.compression, "zstd");
            let in_chunk: Vec<(u16, u64)> = summary
                .stream_chunk(&bytes, ci)
                .unwrap()
                .map(|m| m.map(|m| (m.channel.id, m.log_time)).unwrap())
                .collect();
            let index = summary.read_message_indexes(&bytes, ci).unwrap();
            let mut entries: Vec<(u64, u16, u64)> = Vec::new();
            for (channel, list) in &index {
                // Exact offsets: the first, a middle and the last entry.
                for e in [&list[0], &list[list.len() / 2], &list[list.len() - 1]] {
                    let m = summary.seek_message(&bytes, ci, e).unwrap();
                    assert_eq!((m.channel.id, m.log_time), (channel.id, e.log_time));
                }
                entries.extend(list.iter().map(|e| (e.offset, channel.id, e.log_time)));
            }
            // Every message of the chunk indexed once, in the chunk's order.
            entries.sort_unstable();
            let order: Vec<(u16, u64)> = entries.iter().map(|&(_, c, t)| (c, t)).collect();
            assert_eq!(order, in_chunk);
            assert!(in_chunk.iter().all(|(_, t)| (ci.message_start_time..=ci.message_end_time).contains(t)));
            indexed += in_chunk.len() as u64;
        }
        assert_eq!(indexed, n + nb);
        let meta = &summary.metadata_indexes;
        assert_eq!(meta.len(), 1);
        let m = mcap::read::metadata(&bytes, &meta[0]).unwrap();
        assert_eq!((m.name.as_str(), m.metadata["k"].as_str()), ("note", "v"));
        // The data section's CRC (in Data End, just before the summary).
        let footer = mcap::read::footer(&bytes).unwrap();
        let end = footer.summary_start as usize - 13;
        assert_eq!(bytes[end], super::op::DATA_END);
        let crc = u32::from_le_bytes(bytes[end + 9..end + 13].try_into().unwrap());
        assert_eq!(crc, crc32fast::hash(&bytes[..end]));
        // Our own summary reader checks the summary CRC.
        assert!(crate::mcap_info(&path).is_ok());
    }

    fn a_id(summary: &mcap::read::Summary, topic: &str) -> u16 {
        summary.channels.values().find(|c| c.topic == topic).unwrap().id
    }
}
