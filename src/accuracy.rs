//! Error of 8-bit results against f64 expected values, in LSBs (1/255).

use crate::{Error, Result};
use std::collections::BTreeMap;

/// Error statistics of bytes against expected values in [0, 1].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LsbError {
    /// Samples compared.
    pub count: usize,
    /// Root mean square of `byte - 255 * expected`.
    pub rms: f64,
    /// Largest `|byte - 255 * expected|`.
    pub max: f64,
    /// Mean of `byte - 255 * expected` (the bias).
    pub mean: f64,
    /// How many samples have each error rounded to a whole LSB.
    pub histogram: BTreeMap<i32, usize>,
}

impl LsbError {
    /// Compares `bytes` with `expected`, pairwise; [`Error::LengthMismatch`] unless
    /// they have one length.
    pub fn measure(bytes: &[u8], expected: &[f64]) -> Result<Self> {
        Self::measure_lsb(bytes.iter().map(|&b| f64::from(b)), bytes.len(), expected)
    }

    /// Compares values in [0, 1] (unquantized results) with `expected`, in LSB of 8
    /// bits; [`Error::LengthMismatch`] unless they have one length.
    pub fn measure_values(values: &[f32], expected: &[f64]) -> Result<Self> {
        let lsb = values.iter().map(|&v| 255.0 * f64::from(v));
        Self::measure_lsb(lsb, values.len(), expected)
    }

    /// Compares a texture of packed 16.8 luminance ([`crate::programs::Accumulate::Packed24`],
    /// read by [`packed_code`](crate::pass::combiner::packed_code)) with `expected`,
    /// in LSB of 8 bits.
    pub fn measure_packed(image: &crate::pass::Image, expected: &[f64]) -> Result<Self> {
        let codes = crate::pass::combiner::packed_codes(image.rgba());
        Self::measure_lsb(codes, image.rgba().len() / 4, expected)
    }

    /// Results already in LSB (`n` of them) against `expected` in [0, 1].
    fn measure_lsb(got: impl Iterator<Item = f64>, n: usize, expected: &[f64]) -> Result<Self> {
        if n != expected.len() {
            return Err(Error::LengthMismatch {
                what: "LsbError::measure",
                a: n,
                b: expected.len(),
            });
        }
        let mut out = LsbError::default();
        let (mut sum, mut sum2) = (0.0, 0.0);
        for (b, &e) in got.zip(expected) {
            let d = b - 255.0 * e;
            sum += d;
            sum2 += d * d;
            out.max = out.max.max(d.abs());
            *out.histogram.entry(d.round() as i32).or_default() += 1;
            out.count += 1;
        }
        if out.count > 0 {
            out.rms = (sum2 / out.count as f64).sqrt();
            out.mean = sum / out.count as f64;
        }
        Ok(out)
    }

    /// Merges another measurement into this one.
    pub fn merge(&mut self, other: &LsbError) {
        let n = (self.count + other.count) as f64;
        if n == 0.0 {
            return;
        }
        let (a, b) = (self.count as f64, other.count as f64);
        self.rms = ((self.rms.powi(2) * a + other.rms.powi(2) * b) / n).sqrt();
        self.mean = (self.mean * a + other.mean * b) / n;
        self.max = self.max.max(other.max);
        self.count += other.count;
        for (k, v) in &other.histogram {
            *self.histogram.entry(*k).or_default() += v;
        }
    }

    /// The histogram as `error:count` pairs, e.g. `-1:120 0:6000 1:80`.
    pub fn histogram_line(&self) -> String {
        self.histogram
            .iter()
            .map(|(k, v)| format!("{k}:{v}"))
            .collect::<Vec<_>>()
            .join(" ")
    }
}
