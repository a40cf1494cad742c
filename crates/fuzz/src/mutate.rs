//! A small deterministic mutator: byte-level edits for every format, token-aware edits for text
//! formats, and targeted edits of the numbers in a file's header (sizes are the dangerous fields).
//!
//! Everything is driven by one seeded [`Pcg64`], so a run is reproducible from its seed.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// How a target's input is structured, which decides the mutations that make sense for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// A binary file with a header of little-endian fields (HKRV, TIFF, EXR, PNG, JPEG, raw).
    Binary,
    /// A binary file with an ASCII header (RGBE `.hdr`, PFM): header numbers are text.
    TextHeader,
    /// A text file (lists, CSV, JSON, CLI specs).
    Text,
}

/// Bytes that often sit on a decoder's boundaries.
const INTERESTING_BYTES: [u8; 12] = [
    0, 1, 2, 0x7f, 0x80, 0xff, 0xfe, b'0', b'1', b'9', b'-', b'\n',
];

/// 32-bit values that often sit on a size check's boundaries.
const INTERESTING_U32: [u32; 14] = [
    0,
    1,
    2,
    3,
    7,
    8,
    255,
    256,
    0x7fff,
    0xffff,
    0x1_0000,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_ffff,
];

/// 64-bit values for the 8-byte size fields of `usize` parameters (products that overflow).
const INTERESTING_U64: [u64; 8] = [
    1 << 31,
    1 << 32,
    (1 << 32) + 1,
    1 << 62,
    1 << 63,
    (1 << 63) + 1,
    u64::MAX,
    u64::MAX / 2,
];

/// Replacement tokens for numbers in text: huge, negative, non-finite, subnormal, long digit runs.
const INTERESTING_NUMBERS: [&str; 30] = [
    "0",
    "-0",
    "1",
    "-1",
    "2",
    "7",
    "255",
    "256",
    "65535",
    "65536",
    "4294967295",
    "4294967296",
    "2147483648",
    "9223372036854775807",
    "18446744073709551615",
    "18446744073709551616",
    "-9223372036854775808",
    "1e308",
    "1e309",
    "-1e308",
    "1e-320",
    "4.9e-324",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "0x10",
    "1/0",
    "0/0",
    "1.5",
];

/// The length of the header region whose numbers get targeted edits.
const HEADER_BYTES: usize = 256;

/// The seeded mutator.
#[derive(Debug)]
pub struct Mutator {
    rng: Pcg64,
}

impl Mutator {
    /// A mutator whose choices follow from `seed` alone.
    pub fn new(seed: u64) -> Mutator {
        Mutator {
            rng: Pcg64::seed_from_u64(seed),
        }
    }

    /// A uniform index below `n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        self.rng.random_range(0..n)
    }

    /// True with probability `1/n`.
    pub fn one_in(&mut self, n: u32) -> bool {
        self.rng.random_range(0..n) == 0
    }

    /// A mutated copy of `input`: one to four stacked edits chosen for `kind`, with `others` (the
    /// target's other seeds) available for splicing. Never longer than `max_len`.
    pub fn mutate(
        &mut self,
        input: &[u8],
        others: &[Vec<u8>],
        kind: InputKind,
        max_len: usize,
    ) -> Vec<u8> {
        let mut data = input.to_vec();
        let rounds = 1 + self.below(4);
        for _ in 0..rounds {
            let textual = kind != InputKind::Binary && self.below(2) == 0;
            match (kind, textual) {
                (InputKind::Text, true) => self.text_edit(&mut data),
                (InputKind::TextHeader, true) => self.header_number_text(&mut data),
                (InputKind::Binary, _) if self.below(3) == 0 => self.header_field_binary(&mut data),
                _ => self.byte_edit(&mut data, others),
            }
            if data.len() > max_len {
                data.truncate(max_len);
            }
        }
        data
    }

    /// One byte-level edit: bit flip, interesting byte, random byte, chunk insert / delete /
    /// duplicate / overwrite, truncation, or a splice with another seed.
    fn byte_edit(&mut self, data: &mut Vec<u8>, others: &[Vec<u8>]) {
        if data.is_empty() {
            data.push(INTERESTING_BYTES[self.below(INTERESTING_BYTES.len())]);
            return;
        }
        let n = data.len();
        // Edits near the start hit headers; bias a third of them there.
        let pos = if self.one_in(3) {
            self.below(n.min(HEADER_BYTES))
        } else {
            self.below(n)
        };
        match self.below(10) {
            0 => data[pos] ^= 1 << self.below(8),
            1 => data[pos] = INTERESTING_BYTES[self.below(INTERESTING_BYTES.len())],
            2 => data[pos] = self.rng.random(),
            3 => {
                // Insert a run of one byte value, or random bytes.
                let len = 1 + self.below(16);
                let v = INTERESTING_BYTES[self.below(INTERESTING_BYTES.len())];
                let chunk: Vec<u8> = if self.one_in(2) {
                    vec![v; len]
                } else {
                    (0..len).map(|_| self.rng.random()).collect()
                };
                data.splice(pos..pos, chunk);
            }
            4 => {
                let len = 1 + self.below((n - pos).min(64));
                data.drain(pos..pos + len);
            }
            5 => {
                // Duplicate a chunk in place.
                let len = 1 + self.below((n - pos).min(64));
                let chunk = data[pos..pos + len].to_vec();
                data.splice(pos..pos, chunk);
            }
            6 => {
                // Copy a chunk over another place.
                let len = 1 + self.below((n - pos).min(32));
                let to = self.below(n - len + 1);
                let chunk = data[pos..pos + len].to_vec();
                data[to..to + len].copy_from_slice(&chunk);
            }
            7 => data.truncate(pos),
            8 => {
                // Splice: our head, another seed's tail.
                if let Some(other) = others.get(self.below(others.len().max(1))) {
                    if !other.is_empty() {
                        let at = self.below(other.len());
                        data.truncate(pos);
                        data.extend_from_slice(&other[at..]);
                    }
                }
            }
            _ => {
                // A 1-, 2- or 4-byte little- or big-endian interesting value.
                let v = INTERESTING_U32[self.below(INTERESTING_U32.len())];
                let width = [1usize, 2, 4][self.below(3)];
                let bytes = if self.one_in(2) {
                    v.to_le_bytes()
                } else {
                    v.to_be_bytes()
                };
                let src = if bytes[0] == 0 && width < 4 {
                    &bytes[4 - width..]
                } else {
                    &bytes[..width]
                };
                let end = (pos + width).min(n);
                data[pos..end].copy_from_slice(&src[..end - pos]);
            }
        }
    }

    /// Overwrites one 4-byte-aligned field in the header with an interesting 32-bit value (or
    /// adds or subtracts a little), little- or big-endian: width, height, counts, offsets.
    fn header_field_binary(&mut self, data: &mut [u8]) {
        let fields = data.len().min(HEADER_BYTES) / 4;
        if fields == 0 {
            return;
        }
        if data.len() >= 8 && self.one_in(4) {
            // An aligned 8-byte little-endian field.
            let at = 8 * self.below(data.len().min(HEADER_BYTES) / 8);
            let v = INTERESTING_U64[self.below(INTERESTING_U64.len())];
            data[at..at + 8].copy_from_slice(&v.to_le_bytes());
            return;
        }
        // Aligned fields (HKRV, raw prefixes) or any offset (TIFF tags, PNG chunks, EXR attributes).
        let at = if self.one_in(2) {
            4 * self.below(fields)
        } else {
            self.below(data.len().min(HEADER_BYTES) - 3)
        };
        let field = &mut data[at..at + 4];
        let big = self.one_in(2);
        let old = if big {
            u32::from_be_bytes([field[0], field[1], field[2], field[3]])
        } else {
            u32::from_le_bytes([field[0], field[1], field[2], field[3]])
        };
        let new = match self.below(3) {
            0 => old.wrapping_add(1 + self.below(16) as u32),
            1 => old.wrapping_sub(1 + self.below(16) as u32),
            _ => INTERESTING_U32[self.below(INTERESTING_U32.len())],
        };
        let bytes = if big {
            new.to_be_bytes()
        } else {
            new.to_le_bytes()
        };
        field.copy_from_slice(&bytes);
    }

    /// Replaces a number in the ASCII header (the first [`HEADER_BYTES`]) — the declared size of
    /// a `.hdr` or PFM — with an interesting one.
    fn header_number_text(&mut self, data: &mut Vec<u8>) {
        let head = data.len().min(HEADER_BYTES);
        let runs = number_runs(&data[..head]);
        if runs.is_empty() {
            return self.text_edit(data);
        }
        let (s, e) = runs[self.below(runs.len())];
        let token = self.number_token();
        data.splice(s..e, token.into_bytes());
    }

    /// An interesting number token, or a long digit string.
    fn number_token(&mut self) -> String {
        match self.below(6) {
            0 => "9".repeat(1 + self.below(400)),
            1 => format!("{}", self.rng.random::<u32>()),
            2 => format!("-{}", self.rng.random::<u16>()),
            _ => INTERESTING_NUMBERS[self.below(INTERESTING_NUMBERS.len())].to_string(),
        }
    }

    /// One token-aware edit of a text file: a number replaced, a line dropped / duplicated /
    /// swapped, a field (comma- or space-separated) dropped or duplicated, a separator inserted.
    fn text_edit(&mut self, data: &mut Vec<u8>) {
        let runs = number_runs(data);
        let lines = line_spans(data);
        match self.below(8) {
            0..=2 if !runs.is_empty() => {
                let (s, e) = runs[self.below(runs.len())];
                let token = self.number_token();
                data.splice(s..e, token.into_bytes());
            }
            3 if !lines.is_empty() => {
                let (s, e) = lines[self.below(lines.len())];
                data.drain(s..e);
            }
            4 if !lines.is_empty() => {
                let (s, e) = lines[self.below(lines.len())];
                let line = data[s..e].to_vec();
                let copies = if self.one_in(8) {
                    1 + self.below(64)
                } else {
                    1
                };
                for _ in 0..copies {
                    data.splice(s..s, line.iter().copied());
                }
            }
            5 if lines.len() >= 2 => {
                let a = lines[self.below(lines.len())];
                let b = lines[self.below(lines.len())];
                let (first, second) = if a.0 <= b.0 { (a, b) } else { (b, a) };
                if first.1 <= second.0 {
                    let la = data[first.0..first.1].to_vec();
                    let lb = data[second.0..second.1].to_vec();
                    data.splice(second.0..second.1, la);
                    data.splice(first.0..first.1, lb);
                }
            }
            6 if !lines.is_empty() => {
                // Drop or duplicate one field of a line.
                let (s, e) = lines[self.below(lines.len())];
                let fields = field_spans(&data[s..e]);
                if let Some(&(fs, fe)) = fields.get(self.below(fields.len().max(1))) {
                    let (fs, fe) = (s + fs, s + fe);
                    if self.one_in(2) {
                        data.drain(fs..fe);
                    } else {
                        let f = data[fs..fe].to_vec();
                        data.splice(fs..fs, f);
                    }
                }
            }
            _ => {
                let tokens: [&[u8]; 12] = [
                    b",", b",,", b" ", b"\t", b"\n", b"\r\n", b"#", b"\"", b"/", b"{", b"]",
                    b"\xff",
                ];
                let t = tokens[self.below(tokens.len())];
                let pos = self.below(data.len() + 1);
                data.splice(pos..pos, t.iter().copied());
            }
        }
    }
}

/// The byte spans of numbers (digits with an optional sign, point and exponent) in `data`.
fn number_runs(data: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < data.len() {
        if data[i].is_ascii_digit() {
            let mut s = i;
            if s > 0 && (data[s - 1] == b'-' || data[s - 1] == b'+') {
                s -= 1;
            }
            while i < data.len()
                && (data[i].is_ascii_digit()
                    || data[i] == b'.'
                    || ((data[i] == b'e' || data[i] == b'E')
                        && data
                            .get(i + 1)
                            .is_some_and(|c| c.is_ascii_digit() || *c == b'-')))
            {
                i += 1;
                if i < data.len() && data[i - 1].eq_ignore_ascii_case(&b'e') && data[i] == b'-' {
                    i += 1;
                }
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

/// The byte spans of lines in `data`, each with its newline.
fn line_spans(data: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut s = 0;
    for (i, &b) in data.iter().enumerate() {
        if b == b'\n' {
            out.push((s, i + 1));
            s = i + 1;
        }
    }
    if s < data.len() {
        out.push((s, data.len()));
    }
    out
}

/// The byte spans of the fields of one line (separated by commas or whitespace), each with the
/// separator that follows it.
fn field_spans(line: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut s = 0;
    for (i, &b) in line.iter().enumerate() {
        if b == b',' || b == b' ' || b == b'\t' {
            out.push((s, i + 1));
            s = i + 1;
        }
    }
    if s < line.len() {
        out.push((s, line.len()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_mutations() {
        let seed = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 5 +X 7\n".to_vec();
        let run = |s| {
            let mut m = Mutator::new(s);
            (0..200)
                .map(|_| m.mutate(&seed, &[], InputKind::TextHeader, 1 << 16))
                .collect::<Vec<_>>()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn spans_are_found() {
        assert_eq!(
            number_runs(b"a -12 3.5e-7,x9"),
            vec![(2, 5), (6, 12), (14, 15)]
        );
        assert_eq!(line_spans(b"a\nbc\nd"), vec![(0, 2), (2, 5), (5, 6)]);
        assert_eq!(field_spans(b"1,2 3"), vec![(0, 2), (2, 4), (4, 5)]);
    }
}
