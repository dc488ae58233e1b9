//! The crate's error type: every variant names the file and, where it
//! applies, the line.

use std::path::PathBuf;

/// What can go wrong reading or writing a log.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// The operating system refused (open, read, write, rename).
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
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
}
