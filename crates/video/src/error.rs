//! Errors of the video crate.

use std::path::PathBuf;
use thiserror::Error;

/// Errors of raw video storage and capture.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum VideoError {
    /// An operating-system I/O error on a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An I/O error on a stream that has no path.
    #[error("I/O error: {0}")]
    Stream(#[from] std::io::Error),
    /// The data is not a raw radiance video (wrong magic, version, or a bad header field).
    #[error("bad raw video header: {0}")]
    BadHeader(String),
    /// The data ends before a complete header, frame or the declared number of frames.
    #[error("truncated raw video: {0}")]
    Truncated(String),
    /// A frame or header whose size or fields disagree with the rest of the video.
    #[error("inconsistent raw video: {0}")]
    Inconsistent(String),
    /// A parameter outside its valid range.
    #[error("invalid parameter: {0}")]
    Parameter(String),
    /// The virtual camera failed to render a frame.
    #[error("camera {camera}: {source}")]
    Camera {
        /// Camera id.
        camera: u32,
        /// The underlying error.
        source: hdrkit_simulate::SimError,
    },
    /// An image file could not be read or written (hdrkit-io's error names the file).
    #[error(transparent)]
    Image(#[from] hdrkit_io::IoError),
    /// A frame sequence whose numbering has a gap.
    #[error("frame {index} is missing from {source_name} (found frames {first}..={last})")]
    MissingFrame {
        /// The missing frame number.
        index: u64,
        /// The folder or pattern searched.
        source_name: String,
        /// First frame number found.
        first: u64,
        /// Last frame number found.
        last: u64,
    },
    /// A frame sequence that cannot be listed or paired with its times (no frames, a file
    /// without a frame number, two files with the same number, a count mismatch).
    #[error("{0}")]
    Sequence(String),
    /// Exposure times that are malformed or do not repeat with the stated cycle.
    #[error("{0}")]
    Times(String),
    /// A frame whose size, channel count or bit depth differs from the sequence's.
    #[error("{}: {msg}", path.display())]
    FrameFormat {
        /// The frame file.
        path: PathBuf,
        /// How it differs.
        msg: String,
    },
    /// The preview encoder (ffmpeg) is missing or failed.
    #[error("{0}")]
    Encoder(String),
    /// A camera thread failed (an error from its source, or a panic).
    #[error("camera {camera} failed at frame {frame}: {message}")]
    Capture {
        /// Camera id.
        camera: u32,
        /// Frame index.
        frame: u64,
        /// What happened.
        message: String,
    },
}

impl VideoError {
    /// An I/O error on `path`.
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        VideoError::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result with [`VideoError`].
pub type Result<T, E = VideoError> = std::result::Result<T, E>;
