//! Response-curve files.
//!
//! hdrkit's form is CSV with a header, one row per code value, values the linear relative exposure
//! f⁻¹(code): `code,r,g,b` (or `code,y` for one channel). The row count (a power of two) gives the
//! bit depth. OpenCV's headerless tables (256 rows × 3, `,` or `;` separated, trailing separators
//! allowed, channel order **B,G,R**) are read too and reordered to R,G,B.

use crate::atomic::write_atomic;
use crate::csv::Dialect;
use crate::error::{IoError, Result};
use hdrkit_core::Response;
use std::path::Path;

/// Reads a response file in hdrkit's CSV form or OpenCV's headerless B,G,R table.
pub fn read_response(path: &Path) -> Result<Response> {
    let text = crate::inputs::read_to_string(path).map_err(|e| IoError::io(path, e))?;
    let bad = |line: usize, msg: String| IoError::decode(path, format!("line {line}: {msg}"));
    let mut lines = crate::csv::records(&text, Dialect::RESPONSE);
    let Some(first) = lines.next() else {
        return Err(IoError::decode(path, "empty response file"));
    };
    let first_no = first.line;
    // A header is a first row whose first field is not a number (`1.2e-07` is a number).
    let header = first
        .fields
        .first()
        .is_some_and(|f| f.parse::<f64>().is_err());
    if header
        && !first
            .fields
            .first()
            .is_some_and(|c| c.eq_ignore_ascii_case("code"))
    {
        return Err(bad(
            first_no,
            format!(
                "expected a header starting with 'code', got '{}'",
                first.text
            ),
        ));
    }
    let width = if header {
        first.fields.len() - 1
    } else {
        first.fields.len()
    };
    let rows: Vec<(usize, Vec<&str>)> = (!header)
        .then_some(first)
        .into_iter()
        .chain(lines)
        .map(|r| (r.line, r.fields))
        .collect();
    if width == 0 {
        return Err(bad(first_no, "no value columns".into()));
    }
    let mut tables = vec![Vec::with_capacity(rows.len()); width];
    for (k, (line, fields)) in rows.iter().enumerate() {
        let values = if header {
            let code: usize = fields
                .first()
                .and_then(|c| c.parse().ok())
                .ok_or_else(|| bad(*line, format!("'{}' is not a code value", fields.join(","))))?;
            if code != k {
                return Err(bad(
                    *line,
                    format!("expected code {k}, got {code} (rows must list every code in order)"),
                ));
            }
            &fields[1..]
        } else {
            &fields[..]
        };
        if values.len() != width {
            return Err(bad(
                *line,
                format!("expected {width} values, got {}", values.len()),
            ));
        }
        for (t, v) in tables.iter_mut().zip(values) {
            let x: f64 = v
                .parse()
                .map_err(|_| bad(*line, format!("'{v}' is not a number")))?;
            if !x.is_finite() || x < 0.0 {
                return Err(bad(
                    *line,
                    format!("{v} is not a finite non-negative exposure"),
                ));
            }
            t.push(x);
        }
    }
    let n = rows.len();
    if !n.is_power_of_two() || !(2..=65536).contains(&n) {
        return Err(IoError::decode(
            path,
            format!("{n} rows; a response needs one row per code, 2^bits rows (256 for 8-bit, 65536 for 16-bit)"),
        ));
    }
    if !header {
        tables.reverse(); // OpenCV stores B,G,R.
    }
    let r = Response::new(n.trailing_zeros() as u8, tables)
        .map_err(|e| IoError::decode(path, e.to_string()))?;
    r.check_increasing()
        .map_err(|e| IoError::decode(path, e.to_string()))?;
    Ok(r)
}

/// Writes `response` in hdrkit's CSV form (atomically). Values are written with full precision.
pub fn write_response(path: &Path, response: &Response) -> Result<()> {
    let names: &[&str] = match response.channels() {
        1 => &["y"],
        3 => &["r", "g", "b"],
        _ => &[],
    };
    let header: Vec<String> = if names.is_empty() {
        (0..response.channels()).map(|c| format!("c{c}")).collect()
    } else {
        names.iter().map(|s| s.to_string()).collect()
    };
    write_atomic(path, |w| {
        writeln!(w, "code,{}", header.join(","))?;
        for z in 0..response.levels() {
            write!(w, "{z}")?;
            for t in response.tables() {
                write!(w, ",{}", t[z])?;
            }
            writeln!(w)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_opencv_order() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.csv");
        let r = Response::new(
            8,
            vec![
                (0..256).map(|z| z as f64 * 0.1).collect(),
                (0..256).map(|z| 1.0 + z as f64).collect(),
                (0..256).map(|z| 2.5 + z as f64).collect(),
            ],
        )
        .unwrap();
        write_response(&p, &r).unwrap();
        assert!(std::fs::read_to_string(&p)
            .unwrap()
            .starts_with("code,r,g,b\n0,0,1,2.5\n"));
        assert_eq!(read_response(&p).unwrap(), r);
        // Headerless OpenCV table: B;G;R with trailing separators.
        let q = dir.path().join("cv.csv");
        let body: String = (0..256)
            .map(|z| format!("{:e}; {}; {};\n", 3.0e-7 * (z + 1) as f64, z + 1, z))
            .collect();
        std::fs::write(&q, body).unwrap();
        let r = read_response(&q).unwrap();
        assert_eq!(
            (r.channel(0)[7], r.channel(1)[7], r.channel(2)[7]),
            (7.0, 8.0, 3.0e-7 * 8.0)
        );
    }

    #[test]
    fn bad_files_name_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("short.csv");
        std::fs::write(&p, "code,y\n0,1\n1,2\n2,3\n").unwrap();
        let e = read_response(&p).unwrap_err().to_string();
        assert!(e.contains("short.csv") && e.contains("3 rows"), "{e}");
        std::fs::write(&p, "code,y\n0,1\n2,2\n").unwrap();
        assert!(read_response(&p)
            .unwrap_err()
            .to_string()
            .contains("expected code 1"));
    }
}
