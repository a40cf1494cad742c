//! Where the project's shared test data lives (`../shared/data` beside the workspace root).
//!
//! For tests and benchmarks only. The location can be overridden with `HDRKIT_DATA`.

use std::path::PathBuf;

/// The shared data folder: `HDRKIT_DATA`, else `../shared/data` beside the workspace root
/// (whether or not it exists).
pub fn root() -> PathBuf {
    std::env::var_os("HDRKIT_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        })
}

/// A folder of the shared data, or `None` with a message on stderr naming what is missing, so a
/// test can skip loudly: `let Some(dir) = hdrkit_core::testdata::dir("debevec_memorial") else { return };`
pub fn dir(sub: &str) -> Option<PathBuf> {
    let d = root().join(sub);
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!(
            "SKIPPED: test data {} is absent (set HDRKIT_DATA to ../shared/data)",
            d.display()
        );
        None
    }
}
