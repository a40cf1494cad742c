//! `hdrkit check-stack`: leave-one-out exposure prediction on a real stack.

use crate::cmd::calibrate::{calibrate, CalibArgs};
use crate::cmd::merge::merge_method;
use crate::common::{read_response_for, say, Ctx, StackArgs};
use anyhow::Result;
use clap::Args as ClapArgs;
use hdrkit_evaluate::{check_stack, WellExposed};
use hdrkit_merge::{MergeKind, MergeOptions};
use serde_json::json;
use std::path::PathBuf;

/// Check a calibration and merge on real photos: predict each exposure from the others.
///
/// For every frame, the other frames are calibrated (unless --response is given) and merged, the
/// radiance map is re-exposed to the held-out time through the recovered response, and the
/// prediction is compared with the real frame over its well-exposed values (5..95 % of the
/// code range): PSNR (peak = largest code) and mean absolute code error. No reference map is
/// needed, and the held-out frame never informs its own prediction.
///
/// Example: hdrkit check-stack --merge noise-optimal --exposures stack.txt --json
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Merge method under test: noise-optimal (the default), debevec or robertson.
    #[arg(long, default_value = "noise-optimal", value_parser = crate::common::kinds::<MergeKind>(MergeKind::NAMES))]
    pub merge: MergeKind,
    /// Use this response instead of calibrating on each sub-stack.
    #[arg(long, value_name = "CSV")]
    pub response: Option<PathBuf>,
    /// Accept a response of another bit depth than the images, interpolated to theirs.
    #[arg(long)]
    pub resample_response: bool,
    #[command(flatten)]
    pub calib: CalibArgs,
    #[command(flatten)]
    pub stack: StackArgs,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    let stack = a.stack.load(&crate::common::Outputs::new())?;
    let fixed = a
        .response
        .as_deref()
        .map(|p| read_response_for(p, &stack, a.resample_response))
        .transpose()?;
    let merge = merge_method(&MergeOptions {
        method: a.merge,
        weight: a.calib.weight,
        shared_weight: false,
    })?;
    let method = a.calib.method()?;
    let held = check_stack(&stack, WellExposed::default(), |sub| -> Result<_> {
        let response = match &fixed {
            Some(r) => r.clone(),
            None => calibrate(sub, &a.calib, method)?.0,
        };
        let merged = hdrkit_merge::merge(sub, &response, &merge, None, &hdrkit_core::no_progress)?;
        Ok((response, merged.radiance))
    })?;
    say(format!(
        "{:<40} {:>12} {:>10} {:>10}",
        "held-out frame", "time (s)", "PSNR dB", "MAE codes"
    ));
    for h in &held {
        say(format!(
            "{:<40} {:>12.6} {:>10.2} {:>10.3}",
            h.name, h.time, h.prediction.psnr_db, h.prediction.mean_abs_code_error
        ));
    }
    let (psnr, mae) = hdrkit_evaluate::mean_scores(&held);
    say(format!(
        "{:<40} {:>12} {:>10.2} {:>10.3}",
        "mean", "", psnr, mae
    ));
    ctx.emit(json!({
        "command": "check-stack",
        "merge": a.merge.name(),
        "calibration": if fixed.is_some() { "given" } else { method.name() },
        "frames": held,
        "mean_psnr_db": psnr,
        "mean_abs_code_error": mae,
    }));
    Ok(())
}
