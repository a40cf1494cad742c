//! What a command may write, and what it has written so far.
//!
//! Every file hdrkit writes goes through [`crate::write_atomic`] (or, for streams, an
//! [`crate::AtomicWriter`] or a [`crate::TempFile`]), and every destination is checked here
//! first: it must be absent or a regular file (devices, FIFOs, sockets, folders and symbolic
//! links are refused, never replaced) in an existing folder.
//!
//! A command makes its outputs all-or-nothing with an [`OutputTransaction`]: while one is open,
//! finished files wait beside their destinations and are renamed into place together by
//! [`OutputTransaction::commit`]; dropping it uncommitted (an error, a panic) removes them and
//! any folder it created. [`abort_outputs`] does the same from a signal handler. Inside a
//! transaction an output may also not replace a file read through [`crate::inputs`] since it
//! began, nor be written twice. (Outside one — a long-running program using the library — both
//! are allowed: rewriting a file is then the caller's choice.)

use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use crate::error::{IoError, Result};

/// The identity of an existing file, so links and different spellings of one path compare
/// equal: device and inode on Unix, the canonical path elsewhere.
#[cfg(unix)]
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) struct FileId(u64, u64);

/// The identity of an existing file (the canonical path where there are no inodes).
#[cfg(not(unix))]
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) struct FileId(PathBuf);

impl FileId {
    /// The identity of the file at `path`, `None` when it does not exist.
    #[cfg(unix)]
    pub(crate) fn of(path: &Path) -> Option<FileId> {
        use std::os::unix::fs::MetadataExt;
        fs::metadata(path).ok().map(|m| FileId(m.dev(), m.ino()))
    }

    /// The identity of the file at `path`, `None` when it does not exist.
    #[cfg(not(unix))]
    pub(crate) fn of(path: &Path) -> Option<FileId> {
        fs::canonicalize(path).ok().map(FileId)
    }
}

#[derive(Default)]
struct State {
    /// Files read inside the open transaction.
    inputs: HashSet<FileId>,
    /// Destinations written by the open transaction, as resolved paths.
    written: HashSet<PathBuf>,
    /// Temporary files being written now.
    live: HashSet<PathBuf>,
    /// With an open transaction: finished temporary files and their destinations.
    staged: Option<Vec<(PathBuf, PathBuf)>>,
    /// Folders created by the open transaction, outermost first.
    created: Vec<PathBuf>,
}

static STATE: Mutex<Option<State>> = Mutex::new(None);

fn state() -> MutexGuard<'static, Option<State>> {
    // A panic while the lock was held leaves plain sets behind: still usable.
    STATE.lock().unwrap_or_else(|e| e.into_inner())
}

fn with_state<T>(f: impl FnOnce(&mut State) -> T) -> T {
    f(state().get_or_insert_with(State::default))
}

/// The destination as an absolute path through its (existing) folder, so `a/../b.exr`,
/// `./b.exr` and a link to the folder name one file. Fails when the folder does not exist.
pub(crate) fn resolve(path: &Path) -> Result<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| IoError::output(path, "the output path has no file name"))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let dir = fs::canonicalize(dir).map_err(|e| {
        IoError::output(
            path,
            format!("the folder {} is not usable: {e}", dir.display()),
        )
    })?;
    if !dir.is_dir() {
        return Err(IoError::output(
            path,
            format!("{} is not a folder", dir.display()),
        ));
    }
    Ok(dir.join(name))
}

/// What kind of non-regular file `meta` describes.
pub(crate) fn kind(meta: &fs::Metadata) -> &'static str {
    let t = meta.file_type();
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_socket() {
            return "a socket";
        }
        if t.is_block_device() || t.is_char_device() {
            return "a device";
        }
    }
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a folder"
    } else {
        "not a regular file"
    }
}

/// Checks that `path` may be written: its folder exists, and it is absent or a regular file
/// (inside a transaction: not one of its inputs, and not already written). Returns the resolved
/// path.
pub fn check_output(path: &Path) -> Result<PathBuf> {
    let resolved = resolve(path)?;
    match fs::symlink_metadata(path) {
        Ok(meta) if meta.file_type().is_symlink() => {
            return Err(IoError::output(
                path,
                "is a symbolic link; hdrkit does not replace links (name the file it points to)",
            ))
        }
        Ok(meta) if !meta.is_file() => {
            return Err(IoError::output(
                path,
                format!(
                    "is {}; hdrkit writes regular files only and will not replace it",
                    kind(&meta)
                ),
            ))
        }
        Ok(_) => {
            let id = FileId::of(path);
            if with_state(|s| id.is_some_and(|id| s.inputs.contains(&id))) {
                return Err(IoError::output(path, "output would overwrite an input"));
            }
        }
        Err(_) => {}
    }
    if with_state(|s| s.written.contains(&resolved)) {
        return Err(IoError::output(
            path,
            "this command has already written this file (two outputs name the same file)",
        ));
    }
    Ok(resolved)
}

/// Checks a command's outputs before any work: each passes [`check_output`], none is one of
/// `inputs` (compared as files, through links), and no two name the same file.
pub fn check_outputs(outputs: &[&Path], inputs: &[&Path]) -> Result<()> {
    let ids: HashSet<FileId> = inputs.iter().filter_map(|p| FileId::of(p)).collect();
    let mut seen: Vec<(PathBuf, &Path)> = Vec::new();
    for &out in outputs {
        let resolved = check_output(out)?;
        if FileId::of(out).is_some_and(|id| ids.contains(&id)) {
            return Err(IoError::output(out, "output would overwrite an input"));
        }
        if let Some((_, first)) = seen.iter().find(|(r, _)| *r == resolved) {
            return Err(IoError::output(
                out,
                format!(
                    "two outputs name the same file ({} and {})",
                    first.display(),
                    out.display()
                ),
            ));
        }
        seen.push((resolved, out));
    }
    Ok(())
}

/// Remembers a file read inside a transaction, so none of its outputs replaces it.
pub(crate) fn note_input(path: &Path) {
    let Some(id) = FileId::of(path) else { return };
    with_state(|s| {
        if s.staged.is_some() {
            s.inputs.insert(id);
        }
    });
}

/// The staged temporary file that will become `path`, if a transaction holds one: a command may
/// read back what it wrote before committing.
pub(crate) fn staged_source(path: &Path) -> Option<PathBuf> {
    let resolved = resolve(path).ok()?;
    with_state(|s| {
        s.staged
            .as_ref()?
            .iter()
            .rev()
            .find(|(_, dest)| *dest == resolved)
            .map(|(tmp, _)| tmp.clone())
    })
}

/// Registers a temporary file being written (removed by [`abort_outputs`] if the process is
/// stopped).
pub(crate) fn note_live(temp: &Path) {
    with_state(|s| s.live.insert(temp.to_path_buf()));
}

/// Forgets a temporary file (it was removed or renamed).
pub(crate) fn forget_live(temp: &Path) {
    with_state(|s| s.live.remove(temp));
}

/// Moves a finished temporary file to `dest`, now or (inside a transaction) at commit. `resolved`
/// is `dest` through [`check_output`].
pub(crate) fn finish(temp: &Path, dest: &Path, resolved: PathBuf) -> Result<()> {
    let mut guard = state();
    let s = guard.get_or_insert_with(State::default);
    if s.written.contains(&resolved) {
        return Err(IoError::output(
            dest,
            "this command has already written this file (two outputs name the same file)",
        ));
    }
    if let Some(staged) = s.staged.as_mut() {
        staged.push((temp.to_path_buf(), resolved.clone()));
        s.written.insert(resolved);
    } else {
        fs::rename(temp, dest).map_err(|e| IoError::io(dest, e))?;
    }
    s.live.remove(temp);
    Ok(())
}

/// Creates `dir` and any missing parents; inside a transaction the folders created are removed
/// again if it is not committed.
pub fn create_output_dir(dir: &Path) -> Result<()> {
    let mut missing = Vec::new();
    let mut p = dir;
    while !p.as_os_str().is_empty() && fs::symlink_metadata(p).is_err() {
        missing.push(p.to_path_buf());
        match p.parent() {
            Some(parent) => p = parent,
            None => break,
        }
    }
    fs::create_dir_all(dir)
        .map_err(|e| IoError::output(dir, format!("cannot create the folder: {e}")))?;
    if !dir.is_dir() {
        return Err(IoError::output(dir, "is not a folder"));
    }
    with_state(|s| {
        if s.staged.is_some() {
            s.created.extend(missing.into_iter().rev());
        }
    });
    Ok(())
}

/// Makes the outputs written from now on all-or-nothing (see the module documentation). One per
/// process at a time; a second `begin` while one is open joins it.
#[must_use = "dropping the transaction removes what it staged"]
#[derive(Debug)]
pub struct OutputTransaction {
    outer: bool,
}

impl OutputTransaction {
    /// Opens a transaction.
    pub fn begin() -> OutputTransaction {
        with_state(|s| {
            let outer = s.staged.is_none();
            if outer {
                s.staged = Some(Vec::new());
                s.created.clear();
                s.inputs.clear();
                s.written.clear();
            }
            OutputTransaction { outer }
        })
    }

    /// Renames every staged file into place, in the order written. Stops at the first failure;
    /// what was not renamed is removed.
    pub fn commit(mut self) -> Result<()> {
        if !self.outer {
            return Ok(());
        }
        self.outer = false;
        let (staged, _) = take_staged();
        rename_into_place(staged)
    }
}

impl Drop for OutputTransaction {
    fn drop(&mut self) {
        if self.outer {
            let (staged, created) = take_staged();
            remove(staged.into_iter().map(|(t, _)| t), created);
        }
    }
}

/// Renames the outputs staged so far into place and keeps the transaction open (its folders
/// are kept too): for a command made of independent jobs, such as a batch of brackets, whose
/// finished jobs must survive a later job's failure. Outside a transaction, nothing to do.
pub fn checkpoint_outputs() -> Result<()> {
    let staged = with_state(|s| match s.staged.as_mut() {
        Some(list) => {
            s.created.clear();
            std::mem::take(list)
        }
        None => Vec::new(),
    });
    rename_into_place(staged)
}

/// Removes the outputs staged since the last [`checkpoint_outputs`] (a failed job's) and keeps
/// the transaction open.
pub fn discard_staged_outputs() {
    let staged = with_state(|s| s.staged.as_mut().map(std::mem::take).unwrap_or_default());
    for (temp, dest) in staged {
        let _ = fs::remove_file(&temp);
        with_state(|s| s.written.retain(|w| w != &dest));
    }
}

/// Renames staged files to their destinations in order; stops at the first failure and removes
/// what was not renamed.
fn rename_into_place(staged: Vec<(PathBuf, PathBuf)>) -> Result<()> {
    let mut result = Ok(());
    for (temp, dest) in staged {
        if result.is_ok() {
            result = fs::rename(&temp, &dest).map_err(|e| IoError::io(&dest, e));
        }
        if result.is_err() {
            let _ = fs::remove_file(&temp);
        }
    }
    result
}

/// Ends the open transaction's bookkeeping, returning its staged files and created folders.
fn take_staged() -> (Vec<(PathBuf, PathBuf)>, Vec<PathBuf>) {
    with_state(|s| {
        let staged = s.staged.take().unwrap_or_default();
        s.inputs.clear();
        s.written.clear();
        (staged, std::mem::take(&mut s.created))
    })
}

fn remove(temps: impl Iterator<Item = PathBuf>, created: Vec<PathBuf>) {
    for t in temps {
        let _ = fs::remove_file(t);
    }
    // Innermost first; a folder that now holds something else stays.
    for d in created.iter().rev() {
        let _ = fs::remove_dir(d);
    }
}

/// Removes every temporary file of this process and the folders of an open transaction: for a
/// SIGINT/SIGTERM handler that then exits. Outputs already renamed into place are kept.
pub fn abort_outputs() {
    let (temps, created) = with_state(|s| {
        let mut temps: Vec<PathBuf> = s.live.drain().collect();
        temps.extend(
            s.staged
                .take()
                .unwrap_or_default()
                .into_iter()
                .map(|(t, _)| t),
        );
        (temps, std::mem::take(&mut s.created))
    });
    remove(temps.into_iter(), created);
}
