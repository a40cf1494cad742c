//! Atomic file output: write to a temporary file beside the destination, then rename.

use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{IoError, Result};
use crate::outputs;

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A new, uniquely named temporary file beside a destination, which becomes the destination on
/// [`TempFile::commit`] (at once, or when an open [`crate::OutputTransaction`] commits). Dropped
/// uncommitted (an error, a panic), it is removed and the destination is untouched.
///
/// The destination is checked first ([`crate::check_output`]): a device, FIFO, socket, folder,
/// link, input or already written file is refused.
#[derive(Debug)]
pub struct TempFile {
    dest: PathBuf,
    resolved: PathBuf,
    temp: PathBuf,
    file: Option<File>,
}

impl TempFile {
    /// Creates the temporary file for `dest`.
    pub fn create(dest: &Path) -> Result<TempFile> {
        Self::create_with_suffix(dest, "")
    }

    /// [`TempFile::create`] whose temporary name ends in `suffix` (e.g. `.mp4`, for a program
    /// that picks a format by extension and writes to [`TempFile::path`] itself).
    pub fn create_with_suffix(dest: &Path, suffix: &str) -> Result<TempFile> {
        let resolved = outputs::check_output(dest)?;
        let dir = resolved.parent().unwrap_or(Path::new("."));
        let name = dest
            .file_name()
            .ok_or_else(|| IoError::encode(dest, "the output path has no file name"))?
            .to_string_lossy()
            .into_owned();
        let pid = std::process::id();
        for _ in 0..100 {
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let temp = dir.join(format!(".{name}.{pid}-{n}.tmp{suffix}"));
            match OpenOptions::new().write(true).create_new(true).open(&temp) {
                Ok(f) => {
                    outputs::note_live(&temp);
                    return Ok(TempFile {
                        dest: dest.to_path_buf(),
                        resolved,
                        temp,
                        file: Some(f),
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(IoError::io(dest, e)),
            }
        }
        Err(IoError::io(
            dest,
            std::io::Error::other("cannot create a unique temporary file"),
        ))
    }

    /// The destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// The temporary file's path.
    pub fn path(&self) -> &Path {
        &self.temp
    }

    /// The open temporary file.
    pub fn file(&mut self) -> &mut File {
        self.file.as_mut().expect("the file is open until commit")
    }

    /// Syncs the file and moves it to the destination.
    pub fn commit(mut self) -> Result<()> {
        if let Some(file) = self.file.take() {
            file.sync_all().map_err(|e| IoError::io(&self.dest, e))?;
        }
        outputs::finish(&self.temp, &self.dest, self.resolved.clone())?;
        self.temp = PathBuf::new();
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.temp.as_os_str().is_empty() {
            self.file = None;
            let _ = fs::remove_file(&self.temp);
            outputs::forget_live(&self.temp);
        }
    }
}

/// A streaming [`write_atomic`]: a buffered writer into a [`TempFile`] beside the destination,
/// for output produced piece by piece (a video frame by frame). [`AtomicWriter::finish`] flushes,
/// syncs and renames it over the destination (or stages it in an open
/// [`crate::OutputTransaction`]); dropped unfinished (an error, a panic), the temporary file is
/// removed and an existing file at the destination is untouched.
///
/// ```no_run
/// use std::io::Write;
/// let mut w = hdrkit_io::AtomicWriter::create("frames.bin".as_ref())?;
/// for frame in 0u32..3 {
///     w.write_all(&frame.to_le_bytes()).map_err(|e| hdrkit_io::IoError::Io {
///         path: w.dest().to_path_buf(),
///         source: e,
///     })?;
/// }
/// w.finish()?;
/// # Ok::<(), hdrkit_io::IoError>(())
/// ```
#[derive(Debug)]
pub struct AtomicWriter {
    // Declared first so it is dropped (and its buffer flushed into the file) before `temp`
    // removes the file.
    out: BufWriter<File>,
    temp: TempFile,
}

impl AtomicWriter {
    /// Checks `dest` ([`crate::check_output`]) and creates its temporary file.
    pub fn create(dest: &Path) -> Result<AtomicWriter> {
        let mut temp = TempFile::create(dest)?;
        let file = temp.file.take().expect("a new temporary file is open");
        Ok(AtomicWriter {
            out: BufWriter::with_capacity(1 << 16, file),
            temp,
        })
    }

    /// The destination.
    pub fn dest(&self) -> &Path {
        self.temp.dest()
    }

    /// Flushes the buffer, syncs the file and moves it to the destination.
    pub fn finish(self) -> Result<()> {
        let AtomicWriter { out, mut temp } = self;
        let file = out
            .into_inner()
            .map_err(|e| IoError::io(temp.dest(), e.into_error()))?;
        temp.file = Some(file);
        temp.commit()
    }
}

impl Write for AtomicWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.out.write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.out.write_all(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// Writes `path` atomically: `write` fills a buffered temporary file in the same folder, which
/// is flushed, synced and then renamed over `path`. On any failure (an error from `write`, a full
/// disk, a panic) the temporary file is removed, no partial output is left and an existing file
/// at `path` is untouched.
///
/// ```no_run
/// use std::io::Write;
/// hdrkit_io::write_atomic("out.csv".as_ref(), |w| writeln!(w, "code,r,g,b")).unwrap();
/// ```
pub fn write_atomic<F>(path: &Path, write: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    write_atomic_with(path, |w| write(w).map_err(|e| IoError::io(path, e)))
}

/// [`write_atomic`] for data already in memory.
pub fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// [`write_atomic`] whose closure reports hdrkit errors (used by the encoders).
pub(crate) fn write_atomic_with<F>(path: &Path, write: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> Result<()>,
{
    let mut w = AtomicWriter::create(path)?;
    write(&mut w)?;
    w.finish()
}
