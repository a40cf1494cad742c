//! Errors of photometric calibration.

use std::path::PathBuf;

/// What can go wrong in photometric calibration. Messages name the file, line or patch concerned.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PhotometricError {
    /// A parameter outside its domain (an exposure of 0, an unknown encoding name …).
    #[error("{0}")]
    Parameter(String),
    /// A malformed table (patches CSV, points CSV), naming its file and line.
    #[error(transparent)]
    Csv(#[from] hdrkit_io::csv::CsvError),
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
