//! Grouping a folder of shots into exposure brackets, from what each file says about itself.
//!
//! Cameras shoot a bracket as a burst: the same camera and image size, frames a fraction of a
//! second apart (plus each frame's own exposure), each at another exposure. So, in order of
//! capture time (the file name where a shot has none), a new bracket starts where
//! - the camera, the image size (where both files give one) or the kind of file (RAW or not)
//!   changes;
//! - the gap to the previous shot is longer than `max_gap_s` plus that shot's exposure time;
//! - the exposure time repeats one already in the bracket (the next bracket has begun).
//!
//! The rules look at nothing a particular camera or folder layout sets: no file-name pattern,
//! no fixed bracket length (3, 5, 7 or 9 frames all group), no assumed exposure steps.

use std::path::PathBuf;

/// What a shot says about itself.
#[derive(Clone, Debug, PartialEq)]
pub struct Shot {
    /// The file.
    pub path: PathBuf,
    /// "Make Model", or empty when the file does not say.
    pub camera: String,
    /// Image width and height, pixels; `None` when the file's pixels cannot be read (it still
    /// joins its bracket, which then fails on it rather than merging without it).
    pub size: Option<(usize, usize)>,
    /// Whether the file is camera RAW (never grouped with other images).
    pub raw: bool,
    /// When it was taken, seconds (of the camera's clock).
    pub capture_time_s: Option<f64>,
    /// Exposure time, seconds.
    pub exposure_s: Option<f64>,
}

/// Options of [`group_brackets`].
#[derive(Clone, Debug, PartialEq)]
pub struct GroupOptions {
    /// Longest pause between two frames of one bracket, beyond the earlier frame's exposure.
    /// Default 2 s (auto-bracketing fires frames back to back; a photographer re-framing takes
    /// longer).
    pub max_gap_s: f64,
}

impl Default for GroupOptions {
    fn default() -> Self {
        GroupOptions { max_gap_s: 2.0 }
    }
}

/// Groups `shots` into brackets (see the module docs); each bracket in capture order, the
/// brackets in the order of their first shot.
pub fn group_brackets(mut shots: Vec<Shot>, opts: &GroupOptions) -> Vec<Vec<Shot>> {
    // Timed shots first, by time; untimed ones by name after them.
    shots.sort_by(|a, b| match (a.capture_time_s, b.capture_time_s) {
        (Some(x), Some(y)) => x.total_cmp(&y).then_with(|| a.path.cmp(&b.path)),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => a.path.cmp(&b.path),
    });
    let mut brackets: Vec<Vec<Shot>> = Vec::new();
    for shot in shots {
        let joins = brackets.last().is_some_and(|b| continues(b, &shot, opts));
        if joins {
            if let Some(b) = brackets.last_mut() {
                b.push(shot);
            }
        } else {
            brackets.push(vec![shot]);
        }
    }
    brackets
}

/// Whether `shot` continues `bracket`.
fn continues(bracket: &[Shot], shot: &Shot, opts: &GroupOptions) -> bool {
    let Some(last) = bracket.last() else {
        return false;
    };
    let other_size = matches!((last.size, shot.size), (Some(a), Some(b)) if a != b);
    if last.camera != shot.camera || other_size || last.raw != shot.raw {
        return false;
    }
    match (last.capture_time_s, shot.capture_time_s) {
        (Some(a), Some(b)) if b - a > opts.max_gap_s + last.exposure_s.unwrap_or(0.0) => {
            return false
        }
        (Some(_), None) | (None, Some(_)) => return false,
        _ => {}
    }
    let repeats = shot.exposure_s.is_some_and(|t| {
        bracket
            .iter()
            .filter_map(|s| s.exposure_s)
            .any(|u| (u - t).abs() <= 0.01 * t.max(u))
    });
    !repeats
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shot(name: &str, camera: &str, time: Option<f64>, exposure: f64) -> Shot {
        Shot {
            path: name.into(),
            camera: camera.into(),
            size: Some((100, 80)),
            raw: true,
            capture_time_s: time,
            exposure_s: Some(exposure),
        }
    }

    fn names(b: &[Vec<Shot>]) -> Vec<Vec<String>> {
        b.iter()
            .map(|s| s.iter().map(|s| s.path.display().to_string()).collect())
            .collect()
    }

    #[test]
    fn brackets_split_on_gaps_cameras_and_repeats() {
        let shots = vec![
            // Shuffled names; three brackets by time, the second of another camera.
            shot("z", "A", Some(100.0), 1.0 / 60.0),
            shot("b", "A", Some(100.4), 1.0 / 15.0),
            shot("q", "A", Some(100.9), 0.25),
            shot("c", "B", Some(101.5), 0.01),
            shot("m", "B", Some(101.8), 0.04),
            // Back to back, but its exposure repeats: a new bracket.
            shot("a", "B", Some(102.0), 0.01),
            shot("k", "B", Some(102.3), 0.04),
            // A long pause, then a 1-frame "bracket".
            shot("y", "B", Some(300.0), 0.04),
        ];
        let got = names(&group_brackets(shots, &GroupOptions::default()));
        assert_eq!(
            got,
            vec![
                vec!["z", "b", "q"],
                vec!["c", "m"],
                vec!["a", "k"],
                vec!["y"]
            ]
        );
    }

    #[test]
    fn a_long_exposure_is_not_a_gap() {
        // 30 s exposure, next frame 31 s later: same bracket.
        let shots = vec![
            shot("1", "A", Some(0.0), 30.0),
            shot("2", "A", Some(31.0), 8.0),
            shot("3", "A", Some(39.5), 2.0),
        ];
        assert_eq!(group_brackets(shots, &GroupOptions::default()).len(), 1);
    }

    #[test]
    fn untimed_shots_group_by_name_and_exposure() {
        let shots = vec![
            shot("img_3", "A", None, 0.1),
            shot("img_1", "A", None, 0.1),
            shot("img_2", "A", None, 0.4),
            shot("img_4", "A", None, 0.4),
        ];
        let got = names(&group_brackets(shots, &GroupOptions::default()));
        assert_eq!(got, vec![vec!["img_1", "img_2"], vec!["img_3", "img_4"]]);
    }
}
