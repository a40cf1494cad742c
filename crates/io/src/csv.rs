//! The one reader of hdrkit's small CSV tables: response curves ([`crate::read_response`]) and
//! measurement tables (photometric patches and points).
//!
//! A table is text lines; blank lines (and, where the [`Dialect`] has a comment character,
//! comment lines) are skipped; each remaining line is trimmed and split into trimmed fields. Every
//! [`Record`] keeps its 1-based line number, so callers' errors name the file and line.
//! [`table`] adds the usual checks of a table with a fixed header.

use std::path::{Path, PathBuf};

/// How a table's lines are split into fields.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dialect {
    /// Characters that separate fields.
    pub separators: &'static [char],
    /// Lines that start with this character (after trimming) are comments and skipped.
    pub comment: Option<char>,
    /// Drop empty fields (trailing separators, as OpenCV's tables have); otherwise an empty
    /// field is kept, so `a,,b` has three fields.
    pub skip_empty_fields: bool,
}

impl Dialect {
    /// hdrkit's measurement tables: `,`-separated, `#` comments, empty fields kept.
    pub const COMMA: Dialect = Dialect {
        separators: &[','],
        comment: Some('#'),
        skip_empty_fields: false,
    };
    /// Response curves (hdrkit's `code,r,g,b` and OpenCV's headerless tables): `,`, `;` or tab
    /// separated, no comments, empty fields (trailing separators) dropped.
    pub const RESPONSE: Dialect = Dialect {
        separators: &[',', ';', '\t'],
        comment: None,
        skip_empty_fields: true,
    };
}

/// One non-blank, non-comment line of a table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Record<'a> {
    /// 1-based line number in the text.
    pub line: usize,
    /// The line, trimmed.
    pub text: &'a str,
    /// Its fields, each trimmed.
    pub fields: Vec<&'a str>,
}

/// The records of `text` in order.
pub fn records<'a>(text: &'a str, dialect: Dialect) -> impl Iterator<Item = Record<'a>> + 'a {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(move |(_, l)| !l.is_empty() && !dialect.comment.is_some_and(|c| l.starts_with(c)))
        .map(move |(line, text)| Record {
            line,
            text,
            fields: split(text, dialect),
        })
}

/// The trimmed fields of one line.
pub fn split(line: &str, dialect: Dialect) -> Vec<&str> {
    line.split(dialect.separators)
        .map(str::trim)
        .filter(|s| !dialect.skip_empty_fields || !s.is_empty())
        .collect()
}

/// A problem with a table, naming its file (and line, where there is one).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CsvError {
    /// A malformed line.
    #[error("{}:{line}: {msg}", path.display())]
    Line {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with the line.
        msg: String,
    },
    /// A table that as a whole cannot be used (empty, no rows after the header).
    #[error("{}: {msg}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
}

/// The data rows of a [`Dialect::COMMA`] table whose header is exactly `header` (lower case;
/// the file's header is compared ignoring case and spaces around fields), each row checked to
/// have the header's field count. `path` names the file in errors and `what` a row ("patch",
/// "point"). An empty table, a wrong header, a row with the wrong field count and a table with
/// no rows are errors.
pub fn table<'a>(
    text: &'a str,
    path: &Path,
    header: &[&str],
    what: &str,
) -> Result<Vec<Record<'a>>, CsvError> {
    let expected = header.join(",");
    let mut rows = records(text, Dialect::COMMA);
    let first = rows.next().ok_or_else(|| CsvError::File {
        path: path.into(),
        msg: format!("empty file: expected a header '{expected}' and one row per {what}"),
    })?;
    if !first
        .fields
        .iter()
        .map(|c| c.to_ascii_lowercase())
        .eq(header.iter().map(|h| h.to_string()))
    {
        return Err(CsvError::Line {
            path: path.into(),
            line: first.line,
            msg: format!("header is '{}', expected '{expected}'", first.text),
        });
    }
    let mut out = Vec::new();
    for row in rows {
        if row.fields.len() != header.len() {
            return Err(CsvError::Line {
                path: path.into(),
                line: row.line,
                msg: format!(
                    "expected {} fields ({expected}), got {}",
                    header.len(),
                    row.fields.len()
                ),
            });
        }
        out.push(row);
    }
    if out.is_empty() {
        return Err(CsvError::File {
            path: path.into(),
            msg: format!("no {what} after the header"),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_skip_blank_and_comment_lines_and_keep_line_numbers() {
        let text = "# a comment\n\n code , y \n1,,2\n  \n# more\n3,4\n";
        let r: Vec<_> = records(text, Dialect::COMMA).collect();
        assert_eq!(r.len(), 3);
        assert_eq!((r[0].line, r[0].text), (3, "code , y"));
        assert_eq!(r[0].fields, ["code", "y"]);
        assert_eq!(r[1].fields, ["1", "", "2"]);
        assert_eq!((r[2].line, &r[2].fields[..]), (7, &["3", "4"][..]));
        // The response dialect drops empty fields and has no comments.
        let r: Vec<_> = records("1;2;\t3;\n#x\n", Dialect::RESPONSE).collect();
        assert_eq!(r[0].fields, ["1", "2", "3"]);
        assert_eq!(r[1].fields, ["#x"]);
    }

    #[test]
    fn table_checks_name_file_and_line() {
        let p = Path::new("t.csv");
        let ok = table(
            "# c\nCode, Luminance\n1,2\n\n3,4\n",
            p,
            &["code", "luminance"],
            "point",
        );
        let ok = ok.unwrap();
        assert_eq!(ok.len(), 2);
        assert_eq!((ok[1].line, &ok[1].fields[..]), (5, &["3", "4"][..]));
        let err = |t: &str| {
            table(t, p, &["code", "luminance"], "point")
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            err("\n# only\n"),
            "t.csv: empty file: expected a header 'code,luminance' and one row per point"
        );
        assert_eq!(
            err("code,y\n1,2\n"),
            "t.csv:1: header is 'code,y', expected 'code,luminance'"
        );
        assert_eq!(
            err("code,luminance\n1,2\n1,2,3\n"),
            "t.csv:3: expected 2 fields (code,luminance), got 3"
        );
        assert_eq!(err("code,luminance\n"), "t.csv: no point after the header");
    }
}
