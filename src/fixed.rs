//! 8-bit fixed-point solid coordinates: `b = b_i + b_f = 8` bits.
//!
//! A coordinate `s` is held as the byte `code = floor(s * 2^b_f)`, so with `b_f = 4` the
//! codes 0..=255 stand for `s` in 0, 1/16, ..., 15.9375. The integer part is
//! `code >> b_f` (0..2^b_i - 1) and the fraction `code & (2^b_f - 1)`.
//! Both ends of the range of splits are legal: `b_f = 0` has no fraction and
//! `b_f = 8` has no integer part.

use crate::ProgramError;
use crate::Result;

/// Bits in one channel of the paper's framebuffer.
pub(crate) const CHANNEL_BITS: u32 = 8;

/// A validated split of 8 bits into `b_i` integer and `b_f` fraction bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FixedPoint {
    frac_bits: u32,
}

impl Default for FixedPoint {
    /// The paper's split, `b_f = 4`.
    fn default() -> Self {
        Self { frac_bits: 4 }
    }
}

impl FixedPoint {
    /// A format with `frac_bits` fraction bits; [`ProgramError::InvalidSplit`] unless in 0..=8.
    pub fn new(frac_bits: u32) -> Result<Self> {
        if frac_bits > CHANNEL_BITS {
            return Err(ProgramError::InvalidSplit { frac_bits }.into());
        }
        Ok(Self { frac_bits })
    }

    /// Every legal split, `b_f` = 0 to 8.
    pub fn all() -> impl Iterator<Item = Self> {
        (0..=CHANNEL_BITS).map(|frac_bits| Self { frac_bits })
    }

    /// `b_f`.
    pub fn frac_bits(self) -> u32 {
        self.frac_bits
    }

    /// `b_i = 8 - b_f`.
    pub fn int_bits(self) -> u32 {
        CHANNEL_BITS - self.frac_bits
    }

    /// The paper's `shift = 1 << b_f`.
    pub fn shift(self) -> u32 {
        1 << self.frac_bits
    }

    /// The number of lattice cells along one axis, `2^b_i`.
    pub fn cells(self) -> u32 {
        1 << self.int_bits()
    }

    /// The largest fraction code, `2^b_f - 1` (0 when `b_f = 0`).
    pub fn frac_mask(self) -> u8 {
        (self.shift() - 1) as u8
    }

    /// The largest representable coordinate, `255 / 2^b_f`.
    pub fn max_value(self) -> f64 {
        255.0 / f64::from(self.shift())
    }

    /// The code of `s`, `floor(s * 2^b_f)`; an error if `s` is not finite or outside
    /// `[0, 2^b_i)`.
    pub fn encode(self, s: f64) -> Result<u8> {
        let scaled = self.scaled(s)?;
        if !(0.0..256.0).contains(&scaled) {
            return Err(ProgramError::CoordinateOutOfRange {
                value: s,
                max: self.max_value(),
                frac_bits: self.frac_bits,
            }
            .into());
        }
        Ok(scaled as u8)
    }

    /// The code of `s` wrapped into the lattice period: `floor(s * 2^b_f) mod 256`.
    ///
    /// This is the wrap-around every program applies: an 8-bit texture holds the code
    /// modulo 256, so coordinates repeat with the period `2^b_i` (16 at `b_f = 4`) and
    /// `s` and `s + 2^b_i` give the same noise. Negative coordinates wrap the same way
    /// (`-1/16` is code 255 at `b_f = 4`).
    ///
    /// An error for a non-finite `s`, and for `|s| >= 2^(53 - b_f)`
    /// ([`ProgramError::CoordinateTooLarge`]), where an f64 no longer holds the integer
    /// `floor(s * 2^b_f)` exactly and the code would be arbitrary.
    pub fn encode_wrapping(self, s: f64) -> Result<u8> {
        let limit = self.wrap_limit();
        if s.is_finite() && s.abs() >= limit {
            return Err(ProgramError::CoordinateTooLarge {
                value: s,
                limit,
                frac_bits: self.frac_bits,
                period: f64::from(self.cells()),
            }
            .into());
        }
        let scaled = self.scaled(s)?;
        Ok(scaled.rem_euclid(256.0) as u8)
    }

    /// The bound on `|s|` below which [`FixedPoint::encode_wrapping`] is exact,
    /// `2^(53 - b_f)`.
    pub fn wrap_limit(self) -> f64 {
        2f64.powi(53 - self.frac_bits as i32)
    }

    fn scaled(self, s: f64) -> Result<f64> {
        if !s.is_finite() {
            return Err(ProgramError::NonFinite {
                what: "solid coordinate",
                value: s,
            }
            .into());
        }
        Ok((s * f64::from(self.shift())).floor())
    }

    /// The coordinate a code stands for, `code / 2^b_f`.
    pub fn decode(self, code: u8) -> f64 {
        f64::from(code) / f64::from(self.shift())
    }

    /// The integer part of a code, `code >> b_f`.
    pub fn int_part(self, code: u8) -> u8 {
        // A u16 shift keeps b_f = 8 (no integer part) defined.
        (u16::from(code) >> self.frac_bits) as u8
    }

    /// The fraction of a code, `code & (2^b_f - 1)`.
    pub fn frac_part(self, code: u8) -> u8 {
        code & self.frac_mask()
    }
}
