//! The one output layer of every command: nothing a run writes can destroy
//! data, and nothing it leaves looks complete unless it is.
//!
//! - Every output file is written to a temporary file created exclusively
//!   (`O_EXCL`, a random name, never following a planted name) in the
//!   target's directory, and renamed over the target only when complete
//!   ([`AtomicFile`], [`Staged::commit`]). A report directory is built aside
//!   in the same way and swapped in ([`StagedDir`]); an existing directory
//!   is replaced only if it is empty or an earlier report.
//! - A run stages all its outputs and commits them together at the end
//!   ([`commit_all`]); a failure before that leaves none of them.
//! - [`refuse_clobbering`] refuses, before anything is opened for writing,
//!   an output that is the same file as an input (same device and inode,
//!   after symlinks), a report directory holding an input or another
//!   output, and two outputs at one path.
//! - [`install_signal_cleanup`] makes SIGINT, SIGTERM and SIGHUP remove the
//!   run's temporaries and exit non-zero.
//!
//! Temporaries are registered while they exist, under one lock that
//! creation, commit and the signal handler all take, so a signal can never
//! leave one behind.

use crate::error::ReplayError;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Temporaries alive now (files and directories), for the signal handler.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    // A panic while holding the lock leaves the list itself intact.
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

fn unregister(list: &mut Vec<PathBuf>, path: &Path) {
    list.retain(|p| p != path);
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> ReplayError + '_ {
    move |source| ReplayError::Io { path: path.to_owned(), error: source }
}

/// The directory `path` lives in (`.` for a bare name).
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// A temporary-name prefix that says what the file will become.
fn temp_prefix(path: &Path) -> String {
    format!(".{}.", path.file_name().map(|n| n.to_string_lossy()).unwrap_or_default())
}

/// Flush the directory entry of a rename to disk (best effort: not every
/// file system supports syncing a directory).
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// A finished output not yet under its final name ([`Staged::commit`]).
/// Dropped uncommitted, it is removed.
#[derive(Debug)]
#[must_use = "a staged output appears only when committed"]
pub struct Staged {
    kind: StagedKind,
}

#[derive(Debug)]
enum StagedKind {
    File { temp: tempfile::TempPath, final_path: PathBuf },
    Dir { temp: TempDirPath, final_path: PathBuf },
}

/// A staged directory, removed if dropped before its commit took it.
#[derive(Debug)]
struct TempDirPath(Option<PathBuf>);

impl Drop for TempDirPath {
    fn drop(&mut self) {
        if let Some(temp) = self.0.take() {
            let mut list = live();
            let _ = std::fs::remove_dir_all(&temp);
            unregister(&mut list, &temp);
        }
    }
}

impl Staged {
    /// The name it will have.
    pub fn final_path(&self) -> &Path {
        match &self.kind {
            StagedKind::File { final_path, .. } | StagedKind::Dir { final_path, .. } => final_path,
        }
    }

    /// Rename it to its final name (a directory: swap it in, removing the
    /// earlier report it replaces).
    pub fn commit(self) -> Result<(), ReplayError> {
        let mut list = live();
        match self.kind {
            StagedKind::File { temp, final_path } => {
                if final_path.is_dir() {
                    return Err(ReplayError::Output {
                        path: final_path,
                        message: "is a directory, not a file name".into(),
                    });
                }
                let temp_path = temp.to_path_buf();
                temp.persist(&final_path).map_err(|e| ReplayError::Io { path: final_path.clone(), error: e.error })?;
                unregister(&mut list, &temp_path);
                sync_dir(parent_dir(&final_path));
                Ok(())
            }
            StagedKind::Dir { mut temp, final_path } => {
                let temp = temp.0.take().expect("taken only here");
                let result = swap_dir_in(&temp, &final_path);
                if result.is_err() {
                    let _ = std::fs::remove_dir_all(&temp);
                }
                unregister(&mut list, &temp);
                result
            }
        }
    }
}

/// Commit every staged output, in order. A run calls this once, after all
/// its outputs are complete, so that either all of them appear or (on a
/// failure before) none.
pub fn commit_all(staged: Vec<Staged>) -> Result<(), ReplayError> {
    // Every target checked before the first rename, so that a refusal
    // (a directory appeared where a file goes, a report target filled up
    // meanwhile) leaves none of them committed.
    for s in &staged {
        match &s.kind {
            StagedKind::File { final_path, .. } if final_path.is_dir() => {
                return Err(ReplayError::Output {
                    path: final_path.clone(),
                    message: "is a directory, not a file name".into(),
                });
            }
            StagedKind::Dir { final_path, .. } => check_report_target(final_path)?,
            StagedKind::File { .. } => {}
        }
    }
    for s in staged {
        s.commit()?;
    }
    Ok(())
}

/// Whether an existing directory may be replaced by a report: it is empty
/// or holds an earlier report (the marker, or, from versions before it,
/// both `summary.json` and `timeseries.csv`).
fn replaceable_report_dir(dir: &Path) -> Result<bool, ReplayError> {
    let mut entries = std::fs::read_dir(dir).map_err(io_err(dir))?;
    let earlier_report = dir.join(REPORT_MARKER).is_file()
        || (dir.join("summary.json").is_file() && dir.join("timeseries.csv").is_file());
    Ok(entries.next().is_none() || earlier_report)
}

/// The file that marks a directory as an abins report.
pub const REPORT_MARKER: &str = ".abins-report";

fn check_report_target(path: &Path) -> Result<(), ReplayError> {
    match std::fs::symlink_metadata(path) {
        Err(_) => Ok(()),
        Ok(m) if m.is_dir() => {
            if replaceable_report_dir(path)? {
                Ok(())
            } else {
                Err(ReplayError::Output {
                    path: path.to_owned(),
                    message: "exists and is neither empty nor an earlier report: refusing to replace it \
                              (name a new or empty directory)"
                        .into(),
                })
            }
        }
        Ok(_) => Err(ReplayError::Output {
            path: path.to_owned(),
            message: "exists and is not a directory (a report is a directory)".into(),
        }),
    }
}

fn swap_dir_in(temp: &Path, final_path: &Path) -> Result<(), ReplayError> {
    check_report_target(final_path)?;
    if !final_path.exists() {
        std::fs::rename(temp, final_path).map_err(io_err(final_path))?;
        sync_dir(parent_dir(final_path));
        return Ok(());
    }
    // Move the earlier report aside, the new one in, then drop the old.
    let parent = parent_dir(final_path);
    let aside = tempfile::Builder::new()
        .prefix(&format!("{}old.", temp_prefix(final_path)))
        .tempdir_in(parent)
        .map_err(io_err(parent))?
        .keep();
    std::fs::rename(final_path, &aside).map_err(io_err(final_path))?;
    if let Err(e) = std::fs::rename(temp, final_path) {
        let _ = std::fs::rename(&aside, final_path);
        return Err(ReplayError::Io { path: final_path.to_owned(), error: e });
    }
    sync_dir(parent);
    // The new report is in place; an earlier one that cannot be removed is
    // left hidden beside it rather than failing the run's other commits.
    let _ = std::fs::remove_dir_all(&aside);
    Ok(())
}

/// An output file written under a unique temporary name next to its final
/// name (write to it: it is `Write + Seek`, buffered) and renamed by
/// [`AtomicFile::commit`] (or staged by [`AtomicFile::stage`]). Dropped without either, the temporary file is
/// removed, so a failed run leaves nothing that looks complete.
#[derive(Debug)]
pub struct AtomicFile {
    final_path: PathBuf,
    temp_path: PathBuf,
    writer: Option<BufWriter<tempfile::NamedTempFile>>,
}

impl AtomicFile {
    /// Create the temporary file next to `path` (refused if `path` is a
    /// directory).
    pub fn create(path: &Path) -> Result<Self, ReplayError> {
        if path.is_dir() {
            return Err(ReplayError::Output {
                path: path.to_owned(),
                message: "is a directory, not a file name".into(),
            });
        }
        let dir = parent_dir(path);
        let mut list = live();
        let file = tempfile::Builder::new()
            .prefix(&temp_prefix(path))
            .suffix(".partial")
            .tempfile_in(dir)
            .map_err(|source| ReplayError::Io { path: path.to_owned(), error: source })?;
        let temp_path = file.path().to_owned();
        list.push(temp_path.clone());
        Ok(AtomicFile { final_path: path.to_owned(), temp_path, writer: Some(BufWriter::new(file)) })
    }

    /// The file it will become.
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    /// Flush and sync; the file keeps its temporary name until the
    /// returned [`Staged`] is committed.
    pub fn stage(mut self) -> Result<Staged, ReplayError> {
        let w = self.writer.take().expect("stage once");
        let file =
            w.into_inner().map_err(|e| ReplayError::Io { path: self.temp_path.clone(), error: e.into_error() })?;
        file.as_file().sync_all().map_err(io_err(&self.temp_path))?;
        Ok(Staged { kind: StagedKind::File { temp: file.into_temp_path(), final_path: self.final_path.clone() } })
    }

    /// Flush the buffer and start writing the file's data to disk now
    /// ([`start_write_back`]), for a long output whose final sync in
    /// [`Self::stage`] would otherwise wait for all of it.
    pub fn write_back(&mut self) -> std::io::Result<()> {
        let w = self.writer.as_mut().expect("open until staged");
        w.flush()?;
        start_write_back(w.get_ref().as_file());
        Ok(())
    }

    /// [`Self::stage`], then [`Staged::commit`]: for a run with one output.
    pub fn commit(self) -> Result<(), ReplayError> {
        self.stage()?.commit()
    }
}

/// Ask the system to start writing `file`'s dirty pages to disk, without
/// waiting (Linux `sync_file_range(SYNC_FILE_RANGE_WRITE)`; nothing
/// elsewhere). Durability still comes from the `fsync` when the file is
/// staged; called while a long output is written, that sync then finds
/// most of the file on disk instead of waiting for all of it at the end.
/// Advisory: a failure (a file system without it) changes nothing.
pub fn start_write_back(file: &File) {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        // SAFETY: the descriptor is `file`'s, open for the whole call; the
        // call reads its integer arguments and touches no memory of ours.
        let _ = unsafe { libc::sync_file_range(file.as_raw_fd(), 0, 0, libc::SYNC_FILE_RANGE_WRITE) };
    }
    #[cfg(not(target_os = "linux"))]
    let _ = file;
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer.as_mut().expect("open until staged").write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.writer.as_mut().expect("open until staged").flush()
    }
}

impl std::io::Seek for AtomicFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.writer.as_mut().expect("open until staged").seek(pos)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Some(w) = self.writer.take() {
            let mut list = live();
            // The NamedTempFile removes itself; the buffer is discarded.
            let (file, _) = w.into_parts();
            drop(file);
            unregister(&mut list, &self.temp_path);
        }
    }
}

/// A report directory built under a unique temporary name next to its
/// final name (mode 0700: nobody else can plant a name inside), swapped in
/// by committing [`StagedDir::stage`]'s result. Files inside are created
/// with [`StagedDir::create_file`].
#[derive(Debug)]
pub struct StagedDir {
    final_path: PathBuf,
    temp: Option<PathBuf>,
}

impl StagedDir {
    /// Start the report `path`: refused at once if `path` exists and is
    /// neither empty nor an earlier report.
    pub fn create(path: &Path) -> Result<Self, ReplayError> {
        check_report_target(path)?;
        let parent = parent_dir(path);
        std::fs::create_dir_all(parent).map_err(io_err(parent))?;
        let mut list = live();
        let temp = tempfile::Builder::new()
            .prefix(&temp_prefix(path))
            .suffix(".partial")
            .tempdir_in(parent)
            .map_err(|source| ReplayError::Io { path: path.to_owned(), error: source })?
            .keep();
        list.push(temp.clone());
        drop(list);
        let marker = temp.join(REPORT_MARKER);
        std::fs::write(&marker, b"written by abins; the directory is replaced as a whole by the next report\n")
            .map_err(io_err(&marker))?;
        Ok(StagedDir { final_path: path.to_owned(), temp: Some(temp) })
    }

    /// The directory it will become.
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    /// Where a file `name` is written now (inside the temporary directory).
    pub fn path_of(&self, name: &str) -> PathBuf {
        self.temp.as_ref().expect("open until staged").join(name)
    }

    /// Create the file `name` inside.
    pub fn create_file(&self, name: &str) -> Result<BufWriter<File>, ReplayError> {
        let p = self.path_of(name);
        File::create_new(&p).map(BufWriter::new).map_err(io_err(&p))
    }

    /// Sync what was written; the directory keeps its temporary name until
    /// the returned [`Staged`] is committed.
    pub fn stage(mut self) -> Result<Staged, ReplayError> {
        let temp = self.temp.take().expect("stage once");
        for entry in std::fs::read_dir(&temp).map_err(io_err(&temp))?.flatten() {
            if let Ok(f) = File::open(entry.path()) {
                f.sync_all().map_err(io_err(&entry.path()))?;
            }
        }
        sync_dir(&temp);
        Ok(Staged { kind: StagedKind::Dir { temp: TempDirPath(Some(temp)), final_path: self.final_path.clone() } })
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if let Some(temp) = self.temp.take() {
            let mut list = live();
            let _ = std::fs::remove_dir_all(&temp);
            unregister(&mut list, &temp);
        }
    }
}

/// Identity of an existing file: device and inode (after symlinks).
#[cfg(unix)]
fn file_id(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn file_id(path: &Path) -> Option<PathBuf> {
    std::fs::canonicalize(path).ok()
}

fn absolute(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| {
        // Not there yet: its existing parent, canonical, and the name.
        let parent = std::fs::canonicalize(parent_dir(path)).unwrap_or_else(|_| parent_dir(path).to_owned());
        parent.join(path.file_name().unwrap_or_default())
    })
}

/// Refuse a run's outputs before anything is opened for writing: an output
/// file that is the same file as an input, a report directory holding an
/// input or an output file, and outputs that coincide. `inputs` are every
/// file the run reads (log, geometry, calibration, ...).
pub fn refuse_clobbering(inputs: &[&Path], files: &[&Path], report_dirs: &[&Path]) -> Result<(), ReplayError> {
    let clash = |path: &Path, message: String| Err(ReplayError::Output { path: path.to_owned(), message });
    for out in files {
        if let Some(id) = file_id(out) {
            for input in inputs {
                if file_id(input).as_ref() == Some(&id) {
                    return clash(out, format!("is the input {}: refusing to overwrite it", input.display()));
                }
            }
        }
    }
    let all: Vec<&Path> = files.iter().chain(report_dirs).copied().collect();
    for (i, a) in all.iter().enumerate() {
        for b in &all[i + 1..] {
            if absolute(a) == absolute(b) {
                return clash(a, "is named for two outputs".into());
            }
        }
    }
    for dir in report_dirs {
        let d = absolute(dir);
        for input in inputs {
            if absolute(input).starts_with(&d) {
                return clash(
                    dir,
                    format!("holds the input {}: the report directory is replaced as a whole", input.display()),
                );
            }
        }
        for out in files {
            if absolute(out).starts_with(&d) {
                return clash(
                    dir,
                    format!("would hold the output {}: the report directory is replaced as a whole", out.display()),
                );
            }
        }
    }
    Ok(())
}

/// On SIGINT, SIGTERM or SIGHUP: remove every temporary output of the run
/// and exit with 128 + the signal number. Call once, at the start of
/// `main`.
#[cfg(unix)]
pub fn install_signal_cleanup() -> Result<(), ReplayError> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])
        .map_err(|source| ReplayError::Io { path: PathBuf::from("(signal handlers)"), error: source })?;
    std::thread::Builder::new()
        .name("abins-signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                // Held to the exit: no temporary can be created after this.
                let list = live();
                for p in list.iter() {
                    let _ = if p.is_dir() { std::fs::remove_dir_all(p) } else { std::fs::remove_file(p) };
                }
                let name = match sig {
                    SIGINT => "SIGINT",
                    SIGTERM => "SIGTERM",
                    _ => "SIGHUP",
                };
                eprintln!("error: interrupted by {name}: no output written");
                std::process::exit(128 + sig);
            }
        })
        .map_err(|source| ReplayError::Io { path: PathBuf::from("(signal thread)"), error: source })?;
    Ok(())
}

/// Signals are a Unix matter; elsewhere nothing is installed.
#[cfg(not(unix))]
pub fn install_signal_cleanup() -> Result<(), ReplayError> {
    Ok(())
}
