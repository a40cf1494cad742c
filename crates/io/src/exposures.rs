//! Exposure times: `--times` lists, exposure list files, EXIF, and loading the stack.
//!
//! Precedence ([`resolve_times`]): explicit times, then an exposure list file, then each image's
//! EXIF `ExposureTime`.

use std::path::{Path, PathBuf};

use hdrkit_core::{CodeImage, ExposureStack, Frame};
use rayon::prelude::*;

use crate::error::{IoError, Result};

/// Parses one exposure time: a positive finite decimal (`0.5`, `2`, `1e-3`) or fraction
/// (`1/30`, `1 / 30`, `2.5/100`).
/// Shortest exposure time accepted, seconds.
pub const MIN_TIME: f64 = 1e-12;
/// Longest exposure time accepted, seconds (about 11.6 days).
pub const MAX_TIME: f64 = 1e6;

fn parse_time(s: &str) -> std::result::Result<f64, String> {
    let s = s.trim();
    if s.is_empty() {
        return Err("empty exposure time".into());
    }
    let num = |t: &str| -> std::result::Result<f64, String> {
        let t = t.trim();
        t.parse::<f64>()
            .map_err(|_| format!("{s:?} is not a number or fraction"))
    };
    let v = match s.split_once('/') {
        Some((a, b)) => {
            let (a, b) = (num(a)?, num(b)?);
            if b == 0.0 {
                return Err(format!("{s:?} divides by zero"));
            }
            a / b
        }
        None => num(s)?,
    };
    if !v.is_finite() {
        return Err(format!("{s:?} is not a finite exposure time"));
    }
    if v <= 0.0 {
        return Err(format!("{s:?} is not a positive exposure time"));
    }
    // Real shutters span picoseconds (streak cameras) to days; outside that a time is a typo,
    // and its reciprocal (radiance per second) would overflow f32.
    if !(MIN_TIME..=MAX_TIME).contains(&v) {
        return Err(format!(
            "{s:?} = {v:e} s is outside {MIN_TIME:e}..={MAX_TIME:e} s"
        ));
    }
    Ok(v)
}

/// Parses a comma-separated list of exposure times in seconds, e.g. `"1/30, 1/10, 0.5"`.
///
/// Entries are decimals or fractions, with any whitespace around them; an empty, zero, negative,
/// non-finite or unparsable entry is an [`IoError::Times`] naming that entry and its position.
pub fn parse_times(s: &str) -> Result<Vec<f64>> {
    if s.trim().is_empty() {
        return Err(IoError::Times(
            "no exposure times given (expected e.g. \"1/30,1/10,0.5\")".into(),
        ));
    }
    s.split(',')
        .enumerate()
        .map(|(i, t)| {
            parse_time(t).map_err(|m| {
                IoError::Times(format!(
                    "exposure time {} ({:?}) in {s:?}: {m}",
                    i + 1,
                    t.trim()
                ))
            })
        })
        .collect()
}

/// Reads an exposure list file: one image per line as `PATH SECONDS`.
///
/// - `#` starts a comment anywhere on a line; blank lines are skipped.
/// - `PATH` is the first whitespace-separated word, or a `"double-quoted"` string for paths with
///   spaces; relative paths are taken relative to the folder of the list file.
/// - `SECONDS` is the rest of the line: a decimal or a fraction (`1/30`).
///
/// Errors ([`IoError::Exposures`]) name the file and the 1-based line. An empty list gives an
/// empty vector.
pub fn read_exposure_list(path: &Path) -> Result<Vec<(PathBuf, f64)>> {
    let bytes = crate::inputs::read(path).map_err(|e| IoError::io(path, e))?;
    let text = String::from_utf8_lossy(&bytes);
    let base = path.parent().unwrap_or(Path::new(""));
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let err = |msg: String| IoError::Exposures {
            path: path.to_path_buf(),
            line: i + 1,
            msg,
        };
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let (name, rest) = if let Some(q) = line.strip_prefix('"') {
            let end = q
                .find('"')
                .ok_or_else(|| err("unterminated quoted path".into()))?;
            (&q[..end], &q[end + 1..])
        } else {
            line.split_once(char::is_whitespace).unwrap_or((line, ""))
        };
        if name.is_empty() {
            return Err(err("empty image path".into()));
        }
        if rest.trim().is_empty() {
            return Err(err(format!(
                "missing exposure time after {name:?} (expected 'PATH SECONDS')"
            )));
        }
        let t =
            parse_time(rest).map_err(|m| err(format!("bad exposure time for {name:?}: {m}")))?;
        let p = Path::new(name);
        out.push((
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                base.join(p)
            },
            t,
        ));
    }
    Ok(out)
}

/// Pairs images with exposure times, by precedence:
///
/// 1. `times` (a `--times` string, see [`parse_times`]) gives the times of `images` in order;
///    the counts must match. (With no `images` but an `exposures` file, the times apply to the
///    file's images in order.)
/// 2. `exposures` (a list file, see [`read_exposure_list`]): with no `images`, its paths are the
///    images; with `images`, each image takes the time of the entry with the same file name (last
///    path component; when several entries share it, the one with the same full path). An image
///    without an entry is an error naming it.
/// 3. Otherwise each image's EXIF `ExposureTime` ([`crate::read_exif`]); an image without one is
///    an error naming it.
pub fn resolve_times(
    images: &[PathBuf],
    times: Option<&str>,
    exposures: Option<&Path>,
) -> Result<Vec<(PathBuf, f64)>> {
    // The list is read only when it is used: explicit times for explicit images ignore it.
    let listed = match exposures {
        Some(list) if times.is_none() || images.is_empty() => {
            let entries = read_exposure_list(list)?;
            if entries.is_empty() {
                return Err(IoError::Times(format!(
                    "exposure list {} lists no images",
                    list.display()
                )));
            }
            Some((list, entries))
        }
        _ => None,
    };
    if let Some(t) = times {
        let ts = parse_times(t)?;
        let imgs: Vec<PathBuf> = match (&listed, images.is_empty()) {
            (Some((_, entries)), true) => entries.iter().map(|(p, _)| p.clone()).collect(),
            _ => images.to_vec(),
        };
        if imgs.is_empty() {
            return Err(IoError::Times("exposure times given but no images".into()));
        }
        if ts.len() != imgs.len() {
            return Err(IoError::Times(format!(
                "{} exposure times given for {} images ({}{})",
                ts.len(),
                imgs.len(),
                imgs.iter()
                    .take(3)
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                if imgs.len() > 3 { ", ..." } else { "" }
            )));
        }
        return Ok(imgs.into_iter().zip(ts).collect());
    }
    if let Some((list, entries)) = listed {
        if images.is_empty() {
            return Ok(entries);
        }
        return images
            .iter()
            .map(|img| {
                let name = img.file_name();
                let same: Vec<&(PathBuf, f64)> = entries
                    .iter()
                    .filter(|(p, _)| p.file_name() == name)
                    .collect();
                let pick = match same.as_slice() {
                    [] => None,
                    [one] => Some(*one),
                    many => many
                        .iter()
                        .find(|(p, _)| p == img || same_file(p, img))
                        .copied()
                        .or_else(|| many.iter().all(|(_, t)| *t == many[0].1).then_some(many[0])),
                };
                match (pick, same.len()) {
                    (Some((_, t)), _) => Ok((img.clone(), *t)),
                    (None, 0) => Err(IoError::Times(format!(
                        "{}: no exposure time for this image in {}",
                        img.display(),
                        list.display()
                    ))),
                    (None, n) => Err(IoError::Times(format!(
                        "{}: {n} entries with this file name and different times in {}",
                        img.display(),
                        list.display()
                    ))),
                }
            })
            .collect();
    }
    if images.is_empty() {
        return Err(IoError::Times("no images given".into()));
    }
    images
        .iter()
        .map(|img| {
            let missing = |why: String| {
                IoError::Times(format!(
                    "{}: no exposure time ({why}); give the times or an exposure list",
                    img.display()
                ))
            };
            match crate::read_exif(img) {
                Ok(ex) => match ex.exposure_time {
                    Some(t) => Ok((img.clone(), t)),
                    None => Err(missing("no EXIF ExposureTime".into())),
                },
                Err(e @ IoError::Io { .. }) => Err(e),
                Err(e) => Err(missing(e.to_string())),
            }
        })
        .collect()
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// Reads every image with [`crate::read_codes`] (in parallel, on rayon's pool, so a caller that
/// bounds that pool, such as the CLI's `--threads`, bounds this too) and validates them as an
/// [`ExposureStack`]; frames keep the list's order and are named by their paths as given, so
/// stack errors ([`IoError::Core`]) name the offending file. When several files fail, the
/// error of the first in the list is returned.
pub fn load_stack(list: &[(PathBuf, f64)]) -> Result<ExposureStack> {
    let images: Vec<Result<CodeImage>> = list
        .par_iter()
        .with_max_len(1)
        .map(|(p, _)| crate::read_codes(p))
        .collect();
    let mut frames = Vec::with_capacity(list.len());
    for ((path, time), img) in list.iter().zip(images) {
        frames.push(Frame {
            image: img?,
            time: *time,
            name: path.display().to_string(),
        });
    }
    Ok(ExposureStack::new(frames)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_parse() {
        assert_eq!(
            parse_times("1/30,1/10,0.5").unwrap(),
            vec![1.0 / 30.0, 0.1, 0.5]
        );
        assert_eq!(
            parse_times(" 1 / 4 ,\t2 , 1e-3 ").unwrap(),
            vec![0.25, 2.0, 0.001]
        );
        for (bad, what) in [
            ("1/30,0,0.5", "\"0\""),
            ("1/30,-2", "\"-2\""),
            ("1,NaN", "\"NaN\""),
            ("1,inf", "\"inf\""),
            ("1,abc", "\"abc\""),
            ("1,1/0", "\"1/0\""),
            ("1,,2", "exposure time 2"),
            ("", "no exposure times"),
        ] {
            let e = parse_times(bad).unwrap_err().to_string();
            assert!(e.contains(what), "{bad}: {e}");
        }
    }
}
