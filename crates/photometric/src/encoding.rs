//! HDR sensor encodings: how a sensor's integer words map to linear relative values.
//!
//! Names accepted by [`Encoding::parse`] (and `--encoding` on the command line):
//!
//! | name | words | decoded value |
//! |---|---|---|
//! | `linear10`, `linear12`, `linear14`, `linear16` (or `linear:N`, N in 1..=16) | `0..2^N` | the code itself (plain raw) |
//! | `mantissa-exponent` (= `mantissa-exponent:e4m12`) | 16-bit word `eeee mmmm mmmm mmmm` | `m·2^e` |
//! | `mantissa-exponent:m12e4` | 16-bit word `mmmm mmmm mmmm eeee` | `m·2^e` |
//! | `mantissa-exponent:eXmY` / `:mYeX` | X exponent and Y mantissa bits, X + Y ≤ 16, X ≤ 5 | `m·2^e` |
//! | `log10` (= `log10:341`) | 10-bit codes, valid from `min_code` (default 341, the lower third) | the code itself |
//! | `log10:MIN` | 10-bit codes valid from `MIN` | the code itself |
//!
//! The mantissa/exponent layout follows seed 001 §4: the Lars III returns a 12-bit charge and a
//! time stamp (one of up to 16 exposure-time halvings), stored losslessly as a 16-bit word with a
//! 4-bit exponent `e` and a 12-bit mantissa `m`; the linear value is `m·2^e`. The seed does not say
//! which bits hold the exponent; hdrkit's default puts it in the **top 4 bits** (like an unsigned
//! IEEE float without the hidden bit), and `:m12e4` selects the other order.
//!
//! A logarithmic sensor's codes are **not** linearised here: codes stay codes and a response
//! (Robertson) or a parametric fit ([`crate::fit()`]) maps them to luminance. Codes below the
//! sensor's `min_code` (seed §4.2: an A/D offset makes the lower third of the HDRC's 10-bit range
//! unusable) are marked invalid.

use crate::error::{PhotometricError, Result};
use hdrkit_core::{CodeData, CodeImage, Radiance, Response};

/// The largest exponent field width: `2^31` keeps `m·2^e` exact in f64 and finite in f32.
pub const MAX_EXPONENT_BITS: u8 = 5;

/// Default first valid code of `log10`: the lower third of 10 bits is the A/D offset range.
pub const LOG10_DEFAULT_MIN_CODE: u32 = 341;

/// A 16-bit (or narrower) word with an exponent and a mantissa field; linear value `m·2^e`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MantissaExponent {
    /// Width of the exponent field, 1..=5. Seed: 4.
    pub exponent_bits: u8,
    /// Width of the mantissa field, 1..=15. Seed: 12.
    pub mantissa_bits: u8,
    /// Whether the exponent occupies the high bits (default) or the low bits of the word.
    pub exponent_high: bool,
}

impl Default for MantissaExponent {
    /// The seed's layout: 4-bit exponent in the top bits, 12-bit mantissa below.
    fn default() -> Self {
        MantissaExponent {
            exponent_bits: 4,
            mantissa_bits: 12,
            exponent_high: true,
        }
    }
}

impl MantissaExponent {
    /// Total word width (saturating at 255, so that a layout parsed from wide fields such as
    /// `e4m255` is refused as too wide instead of wrapping to a narrow one).
    pub fn bits(&self) -> u8 {
        self.exponent_bits.saturating_add(self.mantissa_bits)
    }
    /// Largest mantissa, `2^mantissa_bits − 1`.
    pub fn max_mantissa(&self) -> u32 {
        (1u32 << self.mantissa_bits) - 1
    }
    /// Largest exponent, `2^exponent_bits − 1`.
    pub fn max_exponent(&self) -> u32 {
        (1u32 << self.exponent_bits) - 1
    }
    /// Splits a word into (mantissa, exponent).
    pub fn split(&self, word: u32) -> (u32, u32) {
        if self.exponent_high {
            (word & self.max_mantissa(), word >> self.mantissa_bits)
        } else {
            (word >> self.exponent_bits, word & self.max_exponent())
        }
    }
    /// Joins (mantissa, exponent) into a word; both must fit their fields.
    pub fn join(&self, mantissa: u32, exponent: u32) -> u32 {
        if self.exponent_high {
            (exponent << self.mantissa_bits) | mantissa
        } else {
            (mantissa << self.exponent_bits) | exponent
        }
    }
    /// The word that represents the linear value `v ≥ 0` best: the smallest exponent whose rounded
    /// mantissa fits (so the most mantissa bits are used); values beyond the largest
    /// representable one give the saturated word.
    pub fn encode(&self, v: f64) -> u32 {
        let v = if v.is_finite() { v.max(0.0) } else { 0.0 };
        for e in 0..=self.max_exponent() {
            let m = (v / f64::from(1u32 << e)).round();
            if m <= f64::from(self.max_mantissa()) {
                return self.join(m as u32, e);
            }
        }
        self.join(self.max_mantissa(), self.max_exponent())
    }
}

/// How a sensor's words become linear relative values (see the module documentation for names).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// Plain linear raw of `bits` bits: the value is the code.
    Linear {
        /// Bits per code, 1..=16.
        bits: u8,
    },
    /// Mantissa/exponent words, value `m·2^e` (seed 001 §4, locally auto-adaptive sensors).
    MantissaExponent(MantissaExponent),
    /// A logarithmic sensor: codes stay codes; codes below `min_code` are invalid.
    Log {
        /// Bits per code (10 for `log10`).
        bits: u8,
        /// First valid code.
        min_code: u32,
    },
}

/// Whether a decoded value can be trusted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Validity {
    /// A usable value.
    Valid,
    /// Below the sensor's usable range (a log sensor's offset range).
    BelowRange,
    /// The largest word: the sensor saturated, the true value may be higher.
    Saturated,
}

/// Values decoded from a code image.
#[derive(Clone, Debug, PartialEq)]
pub struct Decoded {
    /// Linear relative values (codes for a log sensor), invalid ones set to 0.
    pub values: Radiance,
    /// Per value: usable (not below range, not saturated).
    pub valid: Vec<bool>,
    /// Values below the usable range.
    pub below_range: usize,
    /// Saturated values.
    pub saturated: usize,
}

impl Decoded {
    /// The values brought to relative exposure 1 from a capture at relative exposure
    /// `exposure` (see [`crate::Exposure::relative`]): divided by it.
    pub fn at_unit_exposure(mut self, exposure: f64) -> Decoded {
        if exposure != 1.0 {
            let e = exposure as f32;
            self.values.data_mut().iter_mut().for_each(|x| *x /= e);
        }
        self
    }
}

impl Encoding {
    /// Parses an encoding name, case-insensitively (table in the module documentation).
    pub fn parse(spec: &str) -> Result<Encoding> {
        let s = spec.trim().to_ascii_lowercase();
        let bad = |why: &str| {
            PhotometricError::Parameter(format!(
                "unknown encoding '{spec}' ({why}); expected linear10, linear12, linear14, linear16, \
                 linear:N, mantissa-exponent[:e4m12|:m12e4], log10[:MIN_CODE]"
            ))
        };
        let (name, arg) = match s.split_once(':') {
            Some((n, a)) => (n, Some(a)),
            None => (s.as_str(), None),
        };
        let linear = |bits: u8| {
            if (1..=16).contains(&bits) {
                Ok(Encoding::Linear { bits })
            } else {
                Err(bad("linear raw has 1 to 16 bits"))
            }
        };
        match (name, arg) {
            ("linear", Some(a)) => linear(a.parse().map_err(|_| bad("linear:N needs a number"))?),
            (n, None) if n.starts_with("linear") => linear(
                n["linear".len()..]
                    .parse()
                    .map_err(|_| bad("linearN needs a number"))?,
            ),
            ("mantissa-exponent", None) => {
                Ok(Encoding::MantissaExponent(MantissaExponent::default()))
            }
            ("mantissa-exponent", Some(a)) => {
                let layout = parse_layout(a).ok_or_else(|| bad("layout is eXmY or mYeX"))?;
                let ok = (1..=MAX_EXPONENT_BITS).contains(&layout.exponent_bits)
                    && layout.mantissa_bits >= 1
                    && layout.bits() <= 16;
                if ok {
                    Ok(Encoding::MantissaExponent(layout))
                } else {
                    Err(bad(
                        "1..=5 exponent bits, at least 1 mantissa bit, at most 16 in all",
                    ))
                }
            }
            ("log10", a) => {
                let min_code = match a {
                    None => LOG10_DEFAULT_MIN_CODE,
                    Some(a) => a
                        .trim_start_matches("min=")
                        .parse()
                        .map_err(|_| bad("log10:MIN_CODE needs a number"))?,
                };
                if min_code >= 1023 {
                    return Err(bad("the minimum code must be below 1023"));
                }
                Ok(Encoding::Log { bits: 10, min_code })
            }
            _ => Err(bad("not a known name")),
        }
    }

    /// The canonical name ([`Encoding::parse`] reads it back).
    pub fn name(&self) -> String {
        match *self {
            Encoding::Linear { bits } => format!("linear{bits}"),
            Encoding::MantissaExponent(m) if m == MantissaExponent::default() => {
                "mantissa-exponent".into()
            }
            Encoding::MantissaExponent(m) if m.exponent_high => {
                format!("mantissa-exponent:e{}m{}", m.exponent_bits, m.mantissa_bits)
            }
            Encoding::MantissaExponent(m) => {
                format!("mantissa-exponent:m{}e{}", m.mantissa_bits, m.exponent_bits)
            }
            Encoding::Log { min_code, .. } if min_code == LOG10_DEFAULT_MIN_CODE => "log10".into(),
            Encoding::Log { min_code, .. } => format!("log10:{min_code}"),
        }
    }

    /// Bits per word.
    pub fn bits(&self) -> u8 {
        match *self {
            Encoding::Linear { bits } | Encoding::Log { bits, .. } => bits,
            Encoding::MantissaExponent(m) => m.bits(),
        }
    }

    /// The largest valid word.
    pub fn max_code(&self) -> u32 {
        (1u32 << self.bits()) - 1
    }

    /// Whether decoded values are linear in light (false for a log sensor, whose codes stay codes).
    pub fn is_linear(&self) -> bool {
        !matches!(self, Encoding::Log { .. })
    }

    /// Decodes one word: its linear value (the code for a log sensor) and whether it is usable.
    /// Words above [`Encoding::max_code`] are rejected by [`Encoding::check_codes`]; here they
    /// decode as saturated.
    pub fn decode(&self, code: u32) -> (f64, Validity) {
        let top = code >= self.max_code();
        match *self {
            Encoding::Linear { .. } => (
                f64::from(code.min(self.max_code())),
                if top {
                    Validity::Saturated
                } else {
                    Validity::Valid
                },
            ),
            Encoding::MantissaExponent(me) => {
                let (m, e) = me.split(code.min(self.max_code()));
                (
                    f64::from(m) * f64::from(1u32 << e),
                    if top {
                        Validity::Saturated
                    } else {
                        Validity::Valid
                    },
                )
            }
            Encoding::Log { min_code, .. } => {
                let v = f64::from(code.min(self.max_code()));
                if code < min_code {
                    (v, Validity::BelowRange)
                } else if top {
                    (v, Validity::Saturated)
                } else {
                    (v, Validity::Valid)
                }
            }
        }
    }

    /// Fails, naming the first offending value, when a code is above the encoding's range (e.g. a
    /// 12-bit code in data declared `linear10`).
    pub fn check_codes(&self, data: &CodeData) -> Result<()> {
        let max = self.max_code();
        if u32::from(data.max()) <= max {
            return Ok(());
        }
        let index = (0..data.len())
            .find(|&i| u32::from(data.get(i)) > max)
            .unwrap_or(0);
        Err(PhotometricError::CodeRange {
            code: u32::from(data.get(index)),
            index,
            max,
            encoding: self.name(),
        })
    }

    /// Decodes every value of `codes` (after [`Encoding::check_codes`]). Invalid values (below
    /// range, saturated) are 0 in `values` and false in `valid`.
    pub fn decode_image(&self, codes: &CodeImage) -> Result<Decoded> {
        self.check_codes(codes.data())?;
        let n = codes.data().len();
        let mut values = Vec::with_capacity(n);
        let mut valid = Vec::with_capacity(n);
        let (mut below_range, mut saturated) = (0, 0);
        for i in 0..n {
            let (v, state) = self.decode(u32::from(codes.data().get(i)));
            match state {
                Validity::Valid => {
                    values.push(v as f32);
                    valid.push(true);
                }
                Validity::BelowRange => {
                    below_range += 1;
                    values.push(0.0);
                    valid.push(false);
                }
                Validity::Saturated => {
                    saturated += 1;
                    values.push(0.0);
                    valid.push(false);
                }
            }
        }
        Ok(Decoded {
            values: Radiance::from_vec(codes.width(), codes.height(), codes.channels(), values)?,
            valid,
            below_range,
            saturated,
        })
    }

    /// For a linear encoding, its decoding as an inverse response over `2^bits` codes scaled so
    /// that the middle code maps to 1 (hdrkit's gauge), so that the merges can use it directly;
    /// `None` for a log sensor, whose response must be recovered or fitted.
    pub fn response(&self, channels: usize) -> Result<Option<Response>> {
        if !self.is_linear() {
            return Ok(None);
        }
        let levels = 1usize << self.bits();
        let table: Vec<f64> = (0..levels as u32).map(|z| self.decode(z).0).collect();
        let mid = table[levels / 2];
        if mid <= 0.0 {
            return Err(PhotometricError::Parameter(format!(
                "{}: the middle code decodes to 0",
                self.name()
            )));
        }
        let table: Vec<f64> = table.into_iter().map(|v| v / mid).collect();
        Ok(Some(Response::new(
            self.bits(),
            vec![table; channels.max(1)],
        )?))
    }
}

impl std::fmt::Display for Encoding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

/// `e4m12` (exponent high) or `m12e4` (exponent low).
fn parse_layout(s: &str) -> Option<MantissaExponent> {
    let num = |t: &str| t.parse::<u8>().ok();
    if let Some(rest) = s.strip_prefix('e') {
        let (e, m) = rest.split_once('m')?;
        Some(MantissaExponent {
            exponent_bits: num(e)?,
            mantissa_bits: num(m)?,
            exponent_high: true,
        })
    } else {
        let rest = s.strip_prefix('m')?;
        let (m, e) = rest.split_once('e')?;
        Some(MantissaExponent {
            exponent_bits: num(e)?,
            mantissa_bits: num(m)?,
            exponent_high: false,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_wider_than_a_byte_count_are_refused() {
        // Found by the fuzz harness (crates/fuzz/regressions/specs): 4 + 255 bits overflowed
        // the width sum (a panic with overflow checks; a 3-bit word without them).
        for spec in [
            "mantissa-exponent:e4m255",
            "mantissa-exponent:m253e3",
            "mantissa-exponent:e5m252",
        ] {
            let e = Encoding::parse(spec).unwrap_err().to_string();
            assert!(e.contains("at most 16 in all"), "{spec}: {e}");
        }
        assert_eq!(
            MantissaExponent {
                exponent_bits: 200,
                mantissa_bits: 200,
                exponent_high: true
            }
            .bits(),
            255
        );
    }

    #[test]
    fn names_round_trip() {
        for n in [
            "linear10",
            "linear12",
            "linear14",
            "linear16",
            "mantissa-exponent",
            "mantissa-exponent:m12e4",
            "mantissa-exponent:e3m13",
            "log10",
            "log10:300",
        ] {
            assert_eq!(Encoding::parse(n).unwrap().name(), n);
        }
        assert_eq!(
            Encoding::parse("mantissa-exponent:e4m12").unwrap(),
            Encoding::MantissaExponent(MantissaExponent::default())
        );
        for bad in [
            "linear17",
            "linear0",
            "mantissa-exponent:e6m10",
            "log10:2000",
            "srgb",
        ] {
            assert!(Encoding::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn mantissa_exponent_words_decode_to_m_times_two_to_the_e() {
        let e = Encoding::parse("mantissa-exponent").unwrap();
        // e = 3 in the top nibble, m = 1000.
        assert_eq!(e.decode((3 << 12) | 1000), (8000.0, Validity::Valid));
        assert_eq!(e.decode(0xFFFF).1, Validity::Saturated);
        let low = Encoding::parse("mantissa-exponent:m12e4").unwrap();
        assert_eq!(low.decode((1000 << 4) | 3).0, 8000.0);
        let me = MantissaExponent::default();
        for v in [0.0, 17.0, 4095.0, 4096.0, 1e5, 1.3e7] {
            let (d, _) = e.decode(me.encode(v));
            assert!((d - v).abs() <= 0.5 * (v / 4095.0).max(1.0), "{v} -> {d}");
        }
    }

    #[test]
    fn log_codes_below_the_offset_are_invalid_and_too_large_codes_are_errors() {
        let e = Encoding::parse("log10").unwrap();
        assert_eq!(e.decode(100).1, Validity::BelowRange);
        assert_eq!(e.decode(500), (500.0, Validity::Valid));
        let img = CodeImage::new(2, 1, 1, 16, CodeData::U16(vec![500, 1500])).unwrap();
        let err = e.decode_image(&img).unwrap_err().to_string();
        assert!(err.contains("1500") && err.contains("1023"), "{err}");
        let ok = CodeImage::new(2, 1, 1, 16, CodeData::U16(vec![500, 200])).unwrap();
        let d = e.decode_image(&ok).unwrap();
        assert_eq!(d.valid, vec![true, false]);
        assert_eq!(d.below_range, 1);
    }
}
