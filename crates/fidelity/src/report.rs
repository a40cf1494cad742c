//! Running the whole benchmark and summarising it.

use crate::pipeline::{pipelines, Pipeline};
use crate::real::{corpus, score_stack, StackResult};
use crate::synthetic::{grid, score_case, CaseResult, GridSize};
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;

/// What [`run`] scores.
#[derive(Clone, Debug)]
pub struct Options {
    /// The synthetic grid's size; `None` skips it.
    pub grid: Option<GridSize>,
    /// The shared data folder for the real stacks; `None` skips them.
    pub data: Option<PathBuf>,
    /// Only the pipelines whose name contains one of these (all when empty).
    pub only: Vec<String>,
}

/// One pipeline's summary.
#[derive(Clone, Debug, Serialize)]
pub struct PipelineSummary {
    /// Pipeline name.
    pub pipeline: String,
    /// Median over the synthetic cases of (error / oracle error).
    pub median_ratio: Option<f64>,
    /// Worst (largest) ratio to the oracle.
    pub worst_ratio: Option<f64>,
    /// The case of the worst ratio.
    pub worst_case: Option<String>,
    /// Cases where the ratio exceeds 1.1 (more than 10 % above the oracle).
    pub cases_over_1_1: usize,
    /// Synthetic cases where the pipeline failed.
    pub failed_cases: usize,
    /// Per real stack, mean leave-one-out PSNR (dB).
    pub real_psnr_db: Vec<Option<f64>>,
}

/// The whole benchmark's result.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Pipeline names, in column order.
    pub pipelines: Vec<String>,
    /// Per-pipeline summary.
    pub summary: Vec<PipelineSummary>,
    /// Every synthetic case.
    pub synthetic: Vec<CaseResult>,
    /// Synthetic cases that could not be rendered.
    pub synthetic_failures: Vec<String>,
    /// Every real stack.
    pub real: Vec<StackResult>,
    /// Real stacks that could not be read.
    pub real_missing: Vec<String>,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// Runs the benchmark; `progress(done, total)` after each case or stack.
pub fn run(opts: &Options, progress: &(dyn Fn(u64, u64) + Sync)) -> Report {
    let clock = std::time::Instant::now();
    let all: Vec<Pipeline> = pipelines()
        .into_iter()
        .filter(|p| opts.only.is_empty() || opts.only.iter().any(|o| p.name.contains(o.as_str())))
        .collect();
    let cases = opts.grid.map(grid).unwrap_or_default();
    let (stacks, real_missing) = match &opts.data {
        Some(d) => corpus(d),
        None => (Vec::new(), Vec::new()),
    };
    let total = (cases.len() + stacks.len()) as u64;
    let done = std::sync::atomic::AtomicU64::new(0);
    let tick = || {
        let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(d, total);
    };
    let scored: Vec<Result<CaseResult, String>> = cases
        .par_iter()
        .map(|c| {
            let r = score_case(c, &all).map_err(|e| format!("{}: {e}", c.describe()));
            tick();
            r
        })
        .collect();
    let mut synthetic = Vec::new();
    let mut synthetic_failures = Vec::new();
    for r in scored {
        match r {
            Ok(c) => synthetic.push(c),
            Err(e) => synthetic_failures.push(e),
        }
    }
    let real: Vec<StackResult> = stacks
        .iter()
        .map(|s| {
            let r = score_stack(s, &all);
            tick();
            r
        })
        .collect();
    let summary = all
        .iter()
        .enumerate()
        .map(|(k, p)| summarise(k, p, &synthetic, &real))
        .collect();
    Report {
        pipelines: all.iter().map(|p| p.name.clone()).collect(),
        summary,
        synthetic,
        synthetic_failures,
        real,
        real_missing,
        seconds: clock.elapsed().as_secs_f64(),
    }
}

fn summarise(
    k: usize,
    p: &Pipeline,
    cases: &[CaseResult],
    real: &[StackResult],
) -> PipelineSummary {
    let mut ratios: Vec<(f64, &str)> = cases
        .iter()
        .filter_map(|c| c.errors[k].map(|e| (e / c.oracle.max(1e-9), c.case.as_str())))
        .collect();
    ratios.sort_by(|a, b| a.0.total_cmp(&b.0));
    let worst = ratios.last();
    PipelineSummary {
        pipeline: p.name.clone(),
        median_ratio: (!ratios.is_empty()).then(|| ratios[ratios.len() / 2].0),
        worst_ratio: worst.map(|w| w.0),
        worst_case: worst.map(|w| w.1.to_string()),
        cases_over_1_1: ratios.iter().filter(|r| r.0 > 1.1).count(),
        failed_cases: cases.iter().filter(|c| c.errors[k].is_none()).count(),
        real_psnr_db: real.iter().map(|r| r.psnr_db[k]).collect(),
    }
}

impl Report {
    /// The summary as a Markdown table: per pipeline the median and worst ratio to the oracle on
    /// the synthetic grid, the cases more than 10 % above it, and the mean leave-one-out PSNR on
    /// each real stack.
    pub fn table(&self) -> String {
        let mut s =
            String::from("| pipeline | synthetic: median / worst ratio to oracle | cases > 1.1 |");
        for r in &self.real {
            s.push_str(&format!(" {} |", r.stack));
        }
        s.push_str("\n|---|---|---|");
        s.push_str(&"---|".repeat(self.real.len()));
        s.push('\n');
        let f = |v: Option<f64>, d: usize| v.map_or("—".to_string(), |x| format!("{x:.d$}"));
        for p in &self.summary {
            s.push_str(&format!(
                "| {} | {} / {} | {}{} |",
                p.pipeline,
                f(p.median_ratio, 3),
                f(p.worst_ratio, 3),
                p.cases_over_1_1,
                if p.failed_cases > 0 {
                    format!(" ({} failed)", p.failed_cases)
                } else {
                    String::new()
                }
            ));
            for v in &p.real_psnr_db {
                s.push_str(&format!(" {} |", f(*v, 2)));
            }
            s.push('\n');
        }
        s
    }
}
