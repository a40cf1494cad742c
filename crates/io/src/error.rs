use std::path::PathBuf;

use thiserror::Error;

/// Errors of hdrkit's image and exposure-list I/O. Every variant names the file and the problem.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum IoError {
    /// The file could not be opened, read, written or renamed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The file is corrupt or truncated.
    #[error("{}: cannot decode: {msg}", path.display())]
    Decode {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong with it.
        msg: String,
    },
    /// A valid file (or a requested output) that hdrkit does not handle; the message contains
    /// the word "unsupported".
    #[error("{}: {msg}", path.display())]
    Unsupported {
        /// The file concerned.
        path: PathBuf,
        /// What is not supported.
        msg: String,
    },
    /// The image could not be encoded (for example a channel count the format cannot hold).
    #[error("{}: cannot encode: {msg}", path.display())]
    Encode {
        /// The file concerned.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
    /// An output that may not be written where it is named (a device, a link, an input, a
    /// missing folder, a file written twice).
    #[error("{}: {msg}", path.display())]
    Output {
        /// The output concerned.
        path: PathBuf,
        /// Why it is refused.
        msg: String,
    },
    /// A NaN or infinite value was found where only finite values are allowed.
    #[error("{}: non-finite value {value} at pixel ({x}, {y})", path.display())]
    NonFinite {
        /// The file concerned.
        path: PathBuf,
        /// Column of the first bad value.
        x: usize,
        /// Row of the first bad value.
        y: usize,
        /// The bad value.
        value: f32,
    },
    /// A malformed line in an exposure list file.
    #[error("{}:{line}: {msg}", path.display())]
    Exposures {
        /// The exposure list file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with the line.
        msg: String,
    },
    /// Exposure times that are malformed or cannot be matched to the images; the message names
    /// the bad entry or image.
    #[error("{0}")]
    Times(String),
    /// Images that do not form a valid exposure stack (the message names the frame by its path).
    #[error(transparent)]
    Core(#[from] hdrkit_core::CoreError),
}

/// Result alias for [`IoError`].
pub type Result<T, E = IoError> = std::result::Result<T, E>;

impl IoError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        IoError::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn decode(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        IoError::Decode {
            path: path.into(),
            msg: msg.into(),
        }
    }
    pub(crate) fn unsupported(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        IoError::Unsupported {
            path: path.into(),
            msg: msg.into(),
        }
    }
    pub(crate) fn encode(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        IoError::Encode {
            path: path.into(),
            msg: msg.into(),
        }
    }

    pub(crate) fn output(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        IoError::Output {
            path: path.into(),
            msg: msg.into(),
        }
    }
}

/// A format-level problem found while decoding bytes, before a path is attached.
#[derive(Debug)]
pub(crate) enum FormatError {
    /// Corrupt or truncated data.
    Corrupt(String),
    /// Valid data that is not handled.
    Unsupported(String),
}

impl FormatError {
    pub(crate) fn at(self, path: &std::path::Path) -> IoError {
        match self {
            FormatError::Corrupt(m) => IoError::decode(path, m),
            FormatError::Unsupported(m) => IoError::unsupported(path, m),
        }
    }
}

/// Runs `f`, turning a panic inside a third-party decoder into a [`IoError::Decode`].
pub(crate) fn no_panic<T>(
    path: &std::path::Path,
    what: &str,
    f: impl FnOnce() -> Result<T>,
) -> Result<T> {
    catch_decoder_panic(f).unwrap_or_else(|msg| {
        Err(IoError::decode(
            path,
            format!("the {what} decoder failed on this file ({msg})"),
        ))
    })
}

/// Decoders running inside [`catch_decoder_panic`] (a count: they may run on several threads,
/// and a decoder's own worker threads are not the caller's).
static DECODING: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Installs a panic hook that stays silent while a decoder runs inside
/// [`catch_decoder_panic`] (its panic becomes an error message naming the file; the default
/// hook would also print "thread … panicked at" over it) and otherwise prints as before. For
/// programs; call it once at start-up.
pub fn quiet_decoder_panics() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if DECODING.load(std::sync::atomic::Ordering::SeqCst) == 0 {
            previous(info);
        }
    }));
}

/// Runs `f` (a third-party decoder on untrusted bytes), returning the panic's message instead
/// of unwinding through the caller: malformed input must give an error, never a crash.
pub fn catch_decoder_panic<T>(f: impl FnOnce() -> T) -> std::result::Result<T, String> {
    use std::sync::atomic::Ordering;
    DECODING.fetch_add(1, Ordering::SeqCst);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    DECODING.fetch_sub(1, Ordering::SeqCst);
    result.map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into())
    })
}
