//! The pipelines the benchmark scores: a response recovery and a merge, or the automatic choice.

use hdrkit_calibrate::{calibrate, calibrate_auto, AutoParams, DebevecParams, Method};
use hdrkit_core::{ExposureStack, Response};
use hdrkit_merge::{merge, MergeMethod, MergeParams, Merged, RobertsonMergeParams};

/// How a pipeline gets its response.
#[derive(Clone, Debug)]
pub enum Calibration {
    /// One recovery method.
    Method(Method),
    /// [`calibrate_auto`]: the stack chooses (its merge too when `params.merges` has several).
    Auto(AutoParams),
}

/// A named calibration + merge pipeline.
#[derive(Clone, Debug)]
pub struct Pipeline {
    /// Name in the tables (`debevec + noise-optimal`).
    pub name: String,
    /// Where the response comes from.
    pub calibration: Calibration,
    /// The merge; `None` = the one the automatic choice scored best.
    pub merge: Option<MergeMethod>,
}

/// What a pipeline produced on one stack.
pub struct Output {
    /// The response it recovered.
    pub response: Response,
    /// The merge's result.
    pub merged: Merged,
    /// What the automatic choice picked (`calibration + merge`).
    pub choice: Option<String>,
}

impl Pipeline {
    fn new(name: &str, calibration: Calibration, merge: Option<MergeMethod>) -> Pipeline {
        Pipeline {
            name: name.to_string(),
            calibration,
            merge,
        }
    }

    /// hdrkit's default pipeline (`hdrkit merge` without options).
    pub fn default_pipeline() -> Pipeline {
        Pipeline::new(
            "default (auto)",
            Calibration::Auto(AutoParams::default()),
            None,
        )
    }

    /// Runs the pipeline on `stack`.
    pub fn run(&self, stack: &ExposureStack) -> Result<Output, String> {
        let none = &hdrkit_core::no_progress;
        let (response, merge_method, choice) = match &self.calibration {
            Calibration::Method(m) => (
                calibrate(stack, m, none)
                    .map_err(|e| e.to_string())?
                    .response,
                self.merge.clone().unwrap_or_default(),
                None,
            ),
            Calibration::Auto(p) => {
                let a = calibrate_auto(stack, p, none).map_err(|e| e.to_string())?;
                let choice = format!("{} + {}", a.method.label(), a.merge.name());
                (
                    a.calibration.response,
                    self.merge.clone().unwrap_or(a.merge),
                    Some(choice),
                )
            }
        };
        let merged =
            merge(stack, &response, &merge_method, None, none).map_err(|e| e.to_string())?;
        Ok(Output {
            response,
            merged,
            choice,
        })
    }
}

/// Every pipeline the benchmark scores: OpenCV's (as hdrkit reproduces it, parity-tested in
/// `crates/hdrkit/tests/opencv_parity.rs`), each hdrkit recovery with each merge that suits it,
/// Debevec at three smoothness weights, and the default.
pub fn pipelines() -> Vec<Pipeline> {
    let debevec = |lambda: f64| {
        Calibration::Method(Method::Debevec(DebevecParams {
            lambda,
            ..DebevecParams::default()
        }))
    };
    let robertson = || Calibration::Method(Method::Robertson(Default::default()));
    let mitsunaga = || Calibration::Method(Method::Mitsunaga(Default::default()));
    let noise = || Some(MergeMethod::default());
    let debevec_merge = || Some(MergeMethod::Debevec(MergeParams::default()));
    let robertson_merge = || Some(MergeMethod::Robertson(RobertsonMergeParams::default()));
    vec![
        Pipeline::new(
            "opencv (debevec grid 70 λ10 + mergedebevec)",
            Calibration::Method(Method::opencv_debevec()),
            Some(MergeMethod::opencv_debevec()),
        ),
        Pipeline::new("debevec + noise-optimal", debevec(100.0), noise()),
        Pipeline::new("debevec + debevec", debevec(100.0), debevec_merge()),
        Pipeline::new("debevec λ10 + noise-optimal", debevec(10.0), noise()),
        Pipeline::new("debevec λ30 + noise-optimal", debevec(30.0), noise()),
        Pipeline::new("robertson + noise-optimal", robertson(), noise()),
        Pipeline::new("robertson + robertson", robertson(), robertson_merge()),
        Pipeline::new("mitsunaga + noise-optimal", mitsunaga(), noise()),
        Pipeline::default_pipeline(),
    ]
}
