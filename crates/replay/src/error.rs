//! The crate's error type: every variant names the file and, where it
//! applies, the line (CSV) or the topic and message index (MCAP).

use std::path::PathBuf;

/// What can go wrong reading or writing a log.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// The operating system refused (open, read, write, rename).
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause (shown in the message, not chained again as a source).
        error: std::io::Error,
    },
    /// The header row lacks what the format needs.
    #[error("{path}: line 1: {message}")]
    Header {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A data row is malformed.
    #[error("{path}: line {line}: {message}")]
    Row {
        /// The file.
        path: PathBuf,
        /// One-based line number in the file.
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// The MCAP container is unreadable (truncated, bad CRC, corrupt chunk,
    /// unsupported compression) or could not be written.
    #[error("{path}: {message}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// One message on one topic is unusable (bad CDR, wrong length, unknown
    /// schema, time going backwards).
    #[error("{path}: topic {topic}, message {index} (0-based, per topic): {message}")]
    Message {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Zero-based index of the message among that topic's messages.
        index: u64,
        /// What is wrong.
        message: String,
    },
    /// A geometry file or embedded geometry record is invalid.
    #[error("{path}: {message}")]
    Geometry {
        /// The file (or the MCAP that embeds the geometry).
        path: PathBuf,
        /// What is wrong, naming the entry.
        message: String,
    },
    /// An input file is not what its role needs (too large, not text).
    #[error("{path}: {message}")]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An output cannot be written where it was asked for (it is an
    /// input, a directory, or a directory that is not a report).
    #[error("{path}: {message}")]
    Output {
        /// The output path.
        path: PathBuf,
        /// Why it was refused.
        message: String,
    },
    /// A CDR buffer is truncated or malformed (callers add file and topic).
    #[error("CDR byte {offset}: {message}")]
    Cdr {
        /// Byte offset in the serialized message, header included.
        offset: usize,
        /// What is wrong.
        message: String,
    },
}
