//! The parallel row loop every merge runs: rows of the output in parallel (rayon), per-worker
//! scratch state, progress reports, and the clipping counts summed into a [`MergeReport`].

use crate::MergeReport;
use hdrkit_core::{Image, Radiance};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// Fills a `width × height × channels` map row by row. `row(scratch, y, out_row)` writes row `y`
/// and returns its (clipped high, clipped low) pixel counts; `scratch` comes from `init`, once per
/// worker split. `progress` receives (rows done, rows).
pub(crate) fn merge_rows<S>(
    (width, height, channels): (usize, usize, usize),
    progress: hdrkit_core::Progress<'_>,
    init: impl Fn() -> S + Sync + Send,
    row: impl Fn(&mut S, usize, &mut [f32]) -> (usize, usize) + Sync + Send,
) -> (Radiance, MergeReport) {
    let mut out = Image::<f32>::new(width, height, channels);
    let done = AtomicU64::new(0);
    let counts = out
        .data_mut()
        .par_chunks_mut(width * channels)
        .enumerate()
        .map_init(init, |scratch, (y, out_row)| {
            let c = row(scratch, y, out_row);
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if d % 64 == 0 || d == height as u64 {
                progress(d, height as u64);
            }
            c
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let report = MergeReport {
        pixels: width * height,
        clipped_high: counts.0,
        clipped_low: counts.1,
    };
    (out, report)
}
