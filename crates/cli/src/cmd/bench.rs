//! `hdrkit bench`: measurements that take minutes (not tests).

use crate::common::{progress_bar, say, Ctx};
use anyhow::Result;
use clap::{Args as ClapArgs, Subcommand};
use hdrkit_fidelity::synthetic::GridSize;
use std::path::PathBuf;

/// Benchmarks: `hdrkit bench fidelity` scores every calibration and merge pipeline for
/// radiometric fidelity.
#[derive(ClapArgs, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

/// The benchmarks.
#[derive(Subcommand, Debug)]
pub enum What {
    /// Radiometric fidelity of every pipeline (calibration × merge, and the automatic choice):
    /// on a grid of virtual cameras (ten response families, 8-16 bits, three noise levels, 3-15
    /// exposures 0.5-3 stops apart, JPEG frames, scenes of 8-25 stops), the median relative
    /// error against the truth divided by the oracle's (true response and noise model); on every
    /// real stack in the shared data, the mean leave-one-out prediction PSNR, OpenCV's pipeline
    /// beside hdrkit's. Prints a Markdown table (--json: the whole report). About four minutes on
    /// two cores; --quick runs a 20-camera grid.
    ///
    /// Example: hdrkit --json bench fidelity > fidelity.json
    Fidelity(FidelityArgs),
}

/// Options of `bench fidelity`.
#[derive(ClapArgs, Debug)]
pub struct FidelityArgs {
    /// A 20-camera grid (8 and 12 bits) instead of 100.
    #[arg(long)]
    pub quick: bool,
    /// Skip the synthetic grid.
    #[arg(long, conflicts_with = "synthetic_only")]
    pub real_only: bool,
    /// Skip the real stacks.
    #[arg(long)]
    pub synthetic_only: bool,
    /// The shared data folder with the real stacks (default: ../shared/data beside the
    /// checkout, or HDRKIT_DATA).
    #[arg(long, value_name = "DIR")]
    pub data: Option<PathBuf>,
    /// Only pipelines whose name contains this (repeatable), e.g. --only opencv --only auto.
    #[arg(long, value_name = "TEXT")]
    pub only: Vec<String>,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    match a.what {
        What::Fidelity(f) => fidelity(ctx, f),
    }
}

fn fidelity(ctx: &Ctx, a: FidelityArgs) -> Result<()> {
    let data = if a.synthetic_only {
        None
    } else {
        let d = a.data.clone().unwrap_or_else(hdrkit_core::testdata::root);
        if d.is_dir() {
            Some(d)
        } else {
            say(format!(
                "no shared data at {}: real stacks skipped",
                d.display()
            ));
            None
        }
    };
    let grid = if a.real_only {
        None
    } else if a.quick {
        Some(GridSize::Quick)
    } else {
        Some(GridSize::Full)
    };
    let opts = hdrkit_fidelity::Options {
        grid,
        data,
        only: a.only,
    };
    let bar = progress_bar(ctx, 0, "scoring");
    let report = hdrkit_fidelity::run(&opts, &|d, t| {
        bar.set_length(t);
        bar.set_position(d);
    });
    bar.finish_and_clear();
    for m in &report.real_missing {
        say(format!("skipped real stack {m}"));
    }
    for f in &report.synthetic_failures {
        say(format!("could not render {f}"));
    }
    if ctx.json {
        ctx.emit(serde_json::to_value(&report)?);
    } else {
        println!("{}", report.table());
        println!(
            "{} synthetic cameras, {} real stacks, {:.0} s",
            report.synthetic.len(),
            report.real.len(),
            report.seconds
        );
    }
    Ok(())
}
