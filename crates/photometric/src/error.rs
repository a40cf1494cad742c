//! Errors of photometric calibration.

use std::path::PathBuf;

/// What can go wrong in photometric calibration. Messages name the file, line or patch concerned.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PhotometricError {
    /// A parameter outside its domain (an exposure of 0, an unknown encoding name …).
    #[error("{0}")]
    Parameter(String),
    /// A malformed line of an input file (patches CSV, points CSV).
    #[error("{}:{line}: {msg}", path.display())]
    Line {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with the line.
        msg: String,
    },
    /// A file whose content as a whole cannot be used (no rows, wrong header, bad JSON).
    #[error("{}: {msg}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// A patch box that does not lie inside its image.
    #[error("patch {index} ({condition}): {msg}")]
    Patch {
        /// 0-based patch index in the order given.
        index: usize,
        /// Its illumination condition.
        condition: String,
        /// What is wrong.
        msg: String,
    },
    /// A code above what the declared encoding or bit depth allows.
    #[error("code {code} at value index {index} is above the {encoding} maximum {max}")]
    CodeRange {
        /// The offending code.
        code: u32,
        /// Index in the interleaved data.
        index: usize,
        /// The largest valid code.
        max: u32,
        /// Name of the encoding.
        encoding: String,
    },
    /// The data cannot determine what was asked (too few points, all equal …).
    #[error("cannot fit: {0}")]
    Degenerate(String),
    /// A file could not be read or written.
    #[error(transparent)]
    Io(#[from] hdrkit_io::IoError),
    /// An error of the shared types.
    #[error(transparent)]
    Core(#[from] hdrkit_core::CoreError),
    /// The virtual camera rejected its set-up.
    #[error(transparent)]
    Simulate(#[from] hdrkit_simulate::SimError),
    /// A plot could not be drawn.
    #[error(transparent)]
    Viz(#[from] hdrkit_viz::VizError),
}

/// Result with [`PhotometricError`].
pub type Result<T, E = PhotometricError> = std::result::Result<T, E>;

/// A table's problem keeps its kind: a line's as [`PhotometricError::Line`], the whole file's as
/// [`PhotometricError::File`] (same messages).
impl From<hdrkit_io::csv::CsvError> for PhotometricError {
    fn from(e: hdrkit_io::csv::CsvError) -> Self {
        use hdrkit_io::csv::CsvError;
        match e {
            CsvError::Line { path, line, msg } => PhotometricError::Line { path, line, msg },
            CsvError::File { path, msg } => PhotometricError::File { path, msg },
            other => PhotometricError::Parameter(other.to_string()),
        }
    }
}
