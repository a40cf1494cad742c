//! Per-pixel flag bits that more than one stage speaks: the polarization stage sets them on its
//! Stokes maps, the pictures of those maps read them.

/// The pixel is too dark to measure: a ratio such as the degree of polarization is undefined
/// there.
pub const DARK: u8 = 1;
/// At least one sample of the pixel is clipped: what is derived from it is unreliable.
pub const CLIPPED: u8 = 2;
