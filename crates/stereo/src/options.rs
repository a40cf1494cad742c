//! What a user asks of the stereo modes, resolved to their parameters: each option laid over the
//! mode's defaults, and combinations that make no sense refused with a message naming both (the
//! CLI and the Python package translate their arguments into these and nothing more).

use crate::error::{Result, StereoError};
use crate::matching::Cost;
use crate::motion::MotionParams;
use crate::segment::SegmentParams;
use crate::spatial::{Segmentation, SpatialParams};

/// The spatial mode's options as stated; every one left at its default keeps the method's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpatialOptions {
    /// The seed's traditional block matcher ([`SpatialParams::naive`]) instead of the method's.
    pub naive: bool,
    /// The similarity measure.
    pub cost: Option<Cost>,
    /// Square blocks of this many pixels instead of the over-segmentation.
    pub grid: Option<usize>,
    /// The over-segmentation's cell size in pixels.
    pub cell: Option<usize>,
    /// Match the plain images, not the re-exposed ones.
    pub no_reexpose: bool,
    /// Treat every region as well exposed.
    pub no_classify: bool,
    /// No propagation of disparities into regions without their own.
    pub no_idp: bool,
    /// No neighbour consensus.
    pub no_consensus: bool,
    /// Search every offset instead of coarse to fine.
    pub exhaustive: bool,
    /// Largest horizontal disparity searched, pixels.
    pub max_disparity: Option<u32>,
    /// Vertical search range, pixels.
    pub vertical: Option<u32>,
}

impl SpatialOptions {
    /// The parameters these options ask for.
    pub fn resolve(&self) -> Result<SpatialParams> {
        let refuse = |m: &str| Err(StereoError::Parameter(m.into()));
        if self.naive && (self.cost.is_some() || self.grid.is_some() || self.cell.is_some()) {
            return refuse(
                "naive fixes the segmentation and the cost: grid, cell and cost do not apply with it",
            );
        }
        if self.grid.is_some() && self.cell.is_some() {
            return refuse(
                "grid (square blocks) and cell (the over-segmentation's cell) exclude each other",
            );
        }
        if self.grid == Some(0) || self.cell == Some(0) {
            return refuse("a grid block or segmentation cell of 0 pixels");
        }
        let mut p = if self.naive {
            SpatialParams::naive()
        } else {
            SpatialParams::default()
        };
        if let Some(cost) = self.cost {
            p.cost = cost;
        }
        if let Some(block) = self.grid {
            p.segmentation = Segmentation::Grid { block };
        }
        if let Some(cell) = self.cell {
            p.segmentation = Segmentation::Oversegment(SegmentParams {
                cell,
                ..Default::default()
            });
        }
        p.reexpose &= !self.no_reexpose;
        p.classify &= !self.no_classify;
        p.propagate &= !self.no_idp;
        if self.no_consensus {
            p.consensus = None;
        }
        p.coarse_to_fine &= !self.exhaustive;
        p.max_disparity = self.max_disparity.unwrap_or(p.max_disparity);
        p.vertical = self.vertical.unwrap_or(p.vertical);
        Ok(p)
    }
}

/// The temporal mode's motion options as stated.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MotionOptions {
    /// No motion estimation or compensation.
    pub no_motion: bool,
    /// Block size of the motion search, pixels.
    pub block: Option<usize>,
    /// Search range of the motion search, pixels.
    pub search: Option<u32>,
}

impl MotionOptions {
    /// The motion parameters these options ask for (checked).
    pub fn resolve(&self) -> Result<MotionParams> {
        if self.no_motion && (self.block.is_some() || self.search.is_some()) {
            return Err(StereoError::Parameter(
                "block and search do not apply with no_motion (there is no motion estimation)"
                    .into(),
            ));
        }
        let d = MotionParams::default();
        let p = MotionParams {
            block: self.block.unwrap_or(d.block),
            search: self.search.unwrap_or(d.search),
            compensate: !self.no_motion,
            ..d
        };
        p.validate()?;
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_methods_and_conflicts_are_refused() {
        assert_eq!(
            SpatialOptions::default().resolve().unwrap(),
            SpatialParams::default()
        );
        let naive = SpatialOptions {
            naive: true,
            ..Default::default()
        };
        assert_eq!(naive.resolve().unwrap(), SpatialParams::naive());
        for bad in [
            SpatialOptions {
                grid: Some(8),
                ..naive.clone()
            },
            SpatialOptions {
                grid: Some(8),
                cell: Some(12),
                ..Default::default()
            },
            SpatialOptions {
                cell: Some(0),
                ..Default::default()
            },
        ] {
            assert!(bad.resolve().is_err(), "{bad:?}");
        }
        let grid = SpatialOptions {
            grid: Some(8),
            no_consensus: true,
            max_disparity: Some(20),
            ..Default::default()
        }
        .resolve()
        .unwrap();
        assert_eq!(grid.segmentation, Segmentation::Grid { block: 8 });
        assert_eq!((grid.consensus, grid.max_disparity), (None, 20));
        assert_eq!(
            MotionOptions::default().resolve().unwrap(),
            MotionParams::default()
        );
        let off = MotionOptions {
            no_motion: true,
            ..Default::default()
        };
        assert!(!off.resolve().unwrap().compensate);
        assert!(MotionOptions {
            block: Some(8),
            ..off
        }
        .resolve()
        .is_err());
    }
}
