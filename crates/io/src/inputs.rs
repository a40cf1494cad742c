//! Opening input files: regular files only, within the memory limit, remembered as inputs.
//!
//! A FIFO or a device given as an input would block or never end, and a folder cannot be
//! decoded, so each is refused before it is opened. Every file opened here is remembered, and
//! no output of the same process may replace it ([`crate::check_output`]). A file the process
//! itself wrote inside an open [`crate::OutputTransaction`] is read from its staged copy.
//!
//! The functions return [`std::io::Error`] so each crate wraps them in its own error naming the
//! file.

use std::fs::{self, File};
use std::io::{self, Read};
use std::path::{Path, PathBuf};

use crate::outputs;

fn refuse(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

/// Opens `path` for reading after checking that it is a regular file.
pub fn open(path: &Path) -> io::Result<File> {
    let path: PathBuf = outputs::staged_source(path).unwrap_or_else(|| path.to_path_buf());
    let meta = fs::metadata(&path)?;
    if !meta.is_file() {
        return Err(refuse(format!(
            "is {}; hdrkit reads regular files only",
            outputs::kind(&meta)
        )));
    }
    let file = File::open(&path)?;
    // The file opened may not be the one checked (a rename in between): check again.
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(refuse("is not a regular file".into()));
    }
    outputs::note_input(&path);
    Ok(file)
}

/// Reads the whole of `path`, refusing a file larger than the memory limit.
pub fn read(path: &Path) -> io::Result<Vec<u8>> {
    let mut file = open(path)?;
    let len = file.metadata()?.len();
    let limit = hdrkit_core::limits::Limits::current().max_bytes;
    if len > limit {
        return Err(refuse(format!(
            "the file is {} MiB, more than the memory limit of {} MiB (raise it with \
             --max-memory or HDRKIT_MAX_BYTES)",
            len >> 20,
            limit >> 20
        )));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    file.by_ref().take(limit).read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// Reads the whole of `path` as UTF-8 text (see [`read`]).
pub fn read_to_string(path: &Path) -> io::Result<String> {
    String::from_utf8(read(path)?).map_err(|e| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}
