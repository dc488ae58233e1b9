//! Output files that appear under their final name only when complete.

use crate::error::ReplayError;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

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
        let mut name = path.file_name().unwrap_or_default().to_os_string();
        name.push(".partial");
        let temp_path = path.with_file_name(name);
        let file = File::create(&temp_path).map_err(|source| ReplayError::Io { path: temp_path.clone(), source })?;
        Ok(AtomicFile { final_path: path.to_owned(), temp_path, writer: Some(BufWriter::new(file)) })
    }

    /// The writer for the content.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("writer taken only by commit")
    }

    /// Flush, sync and rename to the final name.
    pub fn commit(mut self) -> Result<(), ReplayError> {
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| ReplayError::Io { path, source }
        };
        let mut w = self.writer.take().expect("commit once");
        w.flush().map_err(io(&self.temp_path))?;
        let file =
            w.into_inner().map_err(|e| ReplayError::Io { path: self.temp_path.clone(), source: e.into_error() })?;
        file.sync_all().map_err(io(&self.temp_path))?;
        std::fs::rename(&self.temp_path, &self.final_path).map_err(io(&self.final_path))?;
        Ok(())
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
