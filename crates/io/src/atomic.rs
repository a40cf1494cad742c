//! Atomic file output: write to a temporary file beside the destination, then rename.

use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{IoError, Result};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Removes the temporary file unless the write was committed (also on panic).
struct TempGuard {
    path: PathBuf,
    armed: bool,
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        if self.armed {
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// Creates a new, uniquely named temporary file in the destination's folder.
fn create_temp(dest: &Path) -> Result<(File, TempGuard)> {
    let dir = match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = dest
        .file_name()
        .ok_or_else(|| IoError::encode(dest, "the output path has no file name"))?
        .to_string_lossy()
        .into_owned();
    let pid = std::process::id();
    for _ in 0..100 {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.{pid}-{n}.tmp"));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => {
                return Ok((
                    f,
                    TempGuard {
                        path: tmp,
                        armed: true,
                    },
                ))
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
    let (file, mut guard) = create_temp(path)?;
    let mut w = BufWriter::with_capacity(1 << 16, file);
    write(&mut w)?;
    let file = w
        .into_inner()
        .map_err(|e| IoError::io(path, e.into_error()))?;
    file.sync_all().map_err(|e| IoError::io(path, e))?;
    drop(file);
    fs::rename(&guard.path, path).map_err(|e| IoError::io(path, e))?;
    guard.armed = false;
    Ok(())
}
