//! Errors of the RAW stage.

use std::path::{Path, PathBuf};

/// What can go wrong reading, merging or developing RAW frames.
#[derive(Debug, thiserror::Error)]
pub enum RawError {
    /// A file could not be read or decoded; the message names the problem.
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// An error of hdrkit's file layer (it names the file).
    #[error(transparent)]
    Io(#[from] hdrkit_io::IoError),
    /// An error of hdrkit's image types.
    #[error(transparent)]
    Core(#[from] hdrkit_core::CoreError),
    /// A sensor or file layout hdrkit does not handle.
    #[error("{0}")]
    Unsupported(String),
    /// A parameter outside its range, or an inconsistent frame.
    #[error("{0}")]
    Parameter(String),
    /// Frames that cannot be merged together (other camera, size, pattern or levels).
    #[error("{0}")]
    Mismatch(String),
}

impl RawError {
    /// An error about `path`.
    pub fn file(path: &Path, message: impl Into<String>) -> RawError {
        RawError::File {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// Result of the RAW stage.
pub type Result<T> = std::result::Result<T, RawError>;
