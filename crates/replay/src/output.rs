//! Output files that appear under their final name only when complete.

use crate::error::ReplayError;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// `<name>.partial` next to `path`: where an output is written until complete.
pub(crate) fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// Create the partial file for `path`.
pub(crate) fn create_partial(path: &Path) -> Result<(PathBuf, BufWriter<File>), ReplayError> {
    let temp_path = partial_path(path);
    let file = File::create(&temp_path).map_err(|source| ReplayError::Io { path: temp_path.clone(), source })?;
    Ok((temp_path, BufWriter::new(file)))
}

/// Flush and sync `w` (writing `temp_path`), then rename it to `final_path`.
pub(crate) fn commit_partial(w: BufWriter<File>, temp_path: &Path, final_path: &Path) -> Result<(), ReplayError> {
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| ReplayError::Io { path, source }
    };
    let file = w.into_inner().map_err(|e| ReplayError::Io { path: temp_path.to_owned(), source: e.into_error() })?;
    file.sync_all().map_err(io(temp_path))?;
    std::fs::rename(temp_path, final_path).map_err(io(final_path))
}

/// A file written to `<name>.partial` and renamed to `<name>` by
/// [`AtomicFile::commit`]. Dropped without commit, the partial file is
/// removed, so a failed run leaves nothing that looks complete.
#[derive(Debug)]
pub struct AtomicFile {
    final_path: PathBuf,
    temp_path: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Create the temporary file next to `path`.
    pub fn create(path: &Path) -> Result<Self, ReplayError> {
        let (temp_path, writer) = create_partial(path)?;
        Ok(AtomicFile { final_path: path.to_owned(), temp_path, writer: Some(writer) })
    }

    /// The writer for the content.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("writer taken only by commit")
    }

    /// Flush, sync and rename to the final name.
    pub fn commit(mut self) -> Result<(), ReplayError> {
        let w = self.writer.take().expect("commit once");
        commit_partial(w, &self.temp_path, &self.final_path)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.is_some() {
            self.writer = None;
            let _ = std::fs::remove_file(&self.temp_path);
        }
    }
}
