//! The virtual stereo rig of `hdrkit capture` (stereo seed §2.5): two cameras on one clock
//! looking at a layered scene, exposing in the spatial or the temporal mode.

use crate::capture::{CaptureConfig, SyncMode, Timing, VirtualCamera};
use crate::error::{Result, VideoError};
use crate::scene::{LayeredScene, View};
use hdrkit_simulate::Camera;
use std::sync::Arc;

/// How the two cameras of a rig expose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum ExposureMode {
    /// Each camera keeps one exposure: the left the long one, the right the short one (§2.2).
    Spatial,
    /// Both cameras cycle through all the exposures, frame by frame (§2.1; the default).
    #[default]
    Temporal,
}

hdrkit_core::named_enum!(ExposureMode, "exposure mode", {
    Spatial => "spatial",
    Temporal => "temporal",
});

/// A virtual stereo rig. `Default` is the seed's Fig. 2.8 set-up at VGA size.
#[derive(Clone, Debug, PartialEq)]
pub struct RigOptions {
    /// Exposure mode. Default temporal.
    pub mode: ExposureMode,
    /// Exposure times in seconds: each camera's cycle (temporal), or the short (right) and the
    /// long (left) time (spatial). Default 6.71 ms and 26.84 ms, 4:1 as in Fig. 2.8.
    pub times: Vec<f64>,
    /// Frames per camera. Default 60.
    pub frames: u64,
    /// Thread coordination. Default lockstep (Fig. 2.8(b)).
    pub sync: SyncMode,
    /// Image width. Default 640.
    pub width: usize,
    /// Image height. Default 480.
    pub height: usize,
    /// Time after each exposure before a camera is ready again (readout, transfer), seconds.
    /// Default 5 ms.
    pub readout: f64,
    /// Largest random delay of an exposure start and of a readout, seconds. Default 100 µs.
    pub jitter: f64,
}

impl Default for RigOptions {
    fn default() -> Self {
        RigOptions {
            mode: ExposureMode::default(),
            times: vec![6.71e-3, 26.84e-3],
            frames: 60,
            sync: SyncMode::Lockstep,
            width: 640,
            height: 480,
            readout: Timing::default().readout,
            jitter: 100e-6,
        }
    }
}

impl RigOptions {
    /// Each camera's exposure cycle (left, right): both cycle through every time (temporal), or
    /// the left keeps the long and the right the short one (spatial, which needs two times, the
    /// shorter first).
    pub fn exposure_cycles(&self) -> Result<Vec<Vec<f64>>> {
        match self.mode {
            ExposureMode::Temporal => Ok(vec![self.times.clone(), self.times.clone()]),
            ExposureMode::Spatial => {
                let [short, long] = self.times[..] else {
                    return Err(VideoError::Parameter(format!(
                        "the spatial mode needs two times (short for the right camera, long \
                         for the left), got {}",
                        self.times.len()
                    )));
                };
                if short >= long {
                    return Err(VideoError::Parameter(format!(
                        "the spatial mode: the first time ({short} s) must be the shorter one"
                    )));
                }
                Ok(vec![vec![long], vec![short]])
            }
        }
    }

    /// Camera `k`'s timing: the second camera starts a little later and reacts a little
    /// slower, as real ones do; each has its own jitter seed.
    pub fn timing(&self, k: u32) -> Timing {
        Timing {
            readout: self.readout,
            clock_offset: f64::from(k) * 0.4e-3,
            trigger_latency: 50e-6 + f64::from(k) * 30e-6,
            jitter: self.jitter,
            seed: u64::from(k) + 1,
        }
    }

    /// The capture's configuration.
    pub fn config(&self) -> Result<CaptureConfig> {
        Ok(CaptureConfig {
            frames: self.frames,
            exposures: self.exposure_cycles()?,
            mode: self.sync,
        })
    }

    /// The two cameras (left, right), both `camera`, looking at `scene`.
    pub fn cameras(
        &self,
        camera: &Camera,
        scene: &Arc<LayeredScene>,
    ) -> Result<[VirtualCamera; 2]> {
        Ok([
            VirtualCamera::stereo(0, camera.clone(), scene.clone(), View::Left, self.timing(0))?,
            VirtualCamera::stereo(
                1,
                camera.clone(),
                scene.clone(),
                View::Right,
                self.timing(1),
            )?,
        ])
    }

    /// The largest start-time difference lockstep promises for this rig.
    pub fn sync_tolerance(&self) -> f64 {
        VirtualCamera::sync_tolerance(&self.timing(0), &self.timing(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spatial_mode_gives_the_left_camera_the_long_time() {
        let o = RigOptions {
            mode: ExposureMode::Spatial,
            ..Default::default()
        };
        assert_eq!(
            o.exposure_cycles().unwrap(),
            vec![vec![26.84e-3], vec![6.71e-3]]
        );
        let swapped = RigOptions {
            times: vec![0.02, 0.01],
            ..o.clone()
        };
        assert!(swapped.exposure_cycles().is_err());
        let three = RigOptions {
            times: vec![0.01, 0.02, 0.04],
            ..o
        };
        assert!(three.exposure_cycles().is_err());
        let temporal = RigOptions::default().exposure_cycles().unwrap();
        assert_eq!(temporal[0], temporal[1]);
        assert!(RigOptions::default().sync_tolerance() > 0.0);
    }
}
