//! Error of 8-bit results against f64 expected values, in LSBs (1/255).

use crate::ProgramError;
use crate::Result;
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
    /// Compares `bytes` with `expected`, pairwise; [`ProgramError::LengthMismatch`] unless
    /// they have one length.
    pub fn measure(bytes: &[u8], expected: &[f64]) -> Result<Self> {
        Self::measure_lsb(bytes.iter().map(|&b| f64::from(b)), bytes.len(), expected)
    }

    /// Compares values in [0, 1] (unquantized results) with `expected`, in LSB of 8
    /// bits; [`ProgramError::LengthMismatch`] unless they have one length.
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
            return Err(ProgramError::LengthMismatch {
                what: "LsbError::measure",
                a: n,
                b: expected.len(),
            }
            .into());
        }
        let mut out = LsbError::default();
        let (mut sum, mut sum2) = (0.0, 0.0);
        // Whole-LSB errors within ±NEAR are counted in an array, the rest in the map.
        const NEAR: i32 = 512;
        let mut near = vec![0usize; 2 * NEAR as usize + 1];
        for (b, &e) in got.zip(expected) {
            let d = b - 255.0 * e;
            sum += d;
            sum2 += d * d;
            out.max = out.max.max(d.abs());
            let k = d.round() as i32;
            match usize::try_from(k + NEAR).ok().and_then(|i| near.get_mut(i)) {
                Some(n) => *n += 1,
                None => *out.histogram.entry(k).or_default() += 1,
            }
            out.count += 1;
        }
        for (k, &n) in (-NEAR..).zip(&near).filter(|&(_, &n)| n > 0) {
            *out.histogram.entry(k).or_default() += n;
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

/// The error of a volume of slices, over all of it and slice by slice, and how many
/// texels lie beyond a bound.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VolumeError {
    /// Over every texel of every slice.
    pub all: LsbError,
    /// Per slice, in the order added.
    pub slices: Vec<LsbError>,
    /// The bound of [`VolumeError::texels_beyond`], in LSB.
    pub bound: f64,
    /// Texels whose error exceeds `bound`.
    pub texels_beyond: usize,
}

impl VolumeError {
    /// An empty measurement counting the texels beyond `bound` LSB.
    pub fn new(bound: f64) -> VolumeError {
        VolumeError {
            bound,
            ..VolumeError::default()
        }
    }

    /// Adds a slice: its bytes against the model's values in `[0, 1]`.
    pub fn add(&mut self, bytes: &[u8], expected: &[f64]) -> Result<()> {
        let e = LsbError::measure(bytes, expected)?;
        self.all.merge(&e);
        self.slices.push(e);
        self.texels_beyond += bytes
            .iter()
            .zip(expected)
            .filter(|&(&b, &x)| (f64::from(b) - 255.0 * x).abs() > self.bound)
            .count();
        Ok(())
    }

    /// The largest RMS of a slice.
    pub fn worst_slice_rms(&self) -> f64 {
        self.slices.iter().map(|e| e.rms).fold(0.0, f64::max)
    }

    /// The slices with a texel beyond the bound.
    pub fn slices_beyond(&self) -> usize {
        self.slices.iter().filter(|e| e.max > self.bound).count()
    }
}

#[cfg(test)]
mod tests {
    use super::{LsbError, VolumeError};

    #[test]
    fn a_volume_counts_its_slices_and_the_texels_beyond_its_bound() {
        let mut v = VolumeError::new(4.0);
        v.add(&[0, 10], &[0.0, 0.0]).unwrap();
        v.add(&[255, 251], &[1.0, 1.0]).unwrap();
        assert_eq!(v.slices.len(), 2);
        assert_eq!((v.texels_beyond, v.slices_beyond()), (1, 1));
        assert_eq!(v.all.count, 4);
        assert_eq!(v.all.max, 10.0);
        assert!((v.worst_slice_rms() - 50f64.sqrt()).abs() < 1e-12);
    }

    /// `bytes` with errors `d` against them: expected `(b - d) / 255`.
    fn expected(bytes: &[u8], d: &[f64]) -> Vec<f64> {
        bytes
            .iter()
            .zip(d)
            .map(|(&b, &d)| (f64::from(b) - d) / 255.0)
            .collect()
    }

    #[test]
    fn errors_of_any_size_are_counted_in_the_histogram() {
        // 255 * 3 = 765 LSB above the byte, 0.5 LSB, and 1020 LSB below it.
        let e = LsbError::measure(&[0, 0, 255], &[3.0, 0.5 / 255.0, -3.0]).unwrap();
        let histogram: Vec<(i32, usize)> = e.histogram.iter().map(|(&k, &v)| (k, v)).collect();
        assert_eq!(histogram, [(-765, 1), (-1, 1), (1020, 1)]);
        assert_eq!(e.max, 1020.0);
    }

    #[test]
    fn known_errors_give_known_statistics() {
        let bytes = [10u8, 20, 30, 40, 50];
        let d = [1.0, -1.0, 2.0, 0.0, -0.4];
        let e = LsbError::measure(&bytes, &expected(&bytes, &d)).unwrap();
        assert_eq!(e.count, 5);
        let rms = ((1.0 + 1.0 + 4.0 + 0.0 + 0.16) / 5.0f64).sqrt();
        assert!((e.rms - rms).abs() < 1e-12, "{}", e.rms);
        assert!((e.max - 2.0).abs() < 1e-12);
        assert!((e.mean - 1.6 / 5.0).abs() < 1e-12);
        let histogram: Vec<(i32, usize)> = e.histogram.iter().map(|(&k, &v)| (k, v)).collect();
        assert_eq!(histogram, [(-1, 1), (0, 2), (1, 1), (2, 1)]);
        assert_eq!(e.histogram_line(), "-1:1 0:2 1:1 2:1");
    }

    #[test]
    fn merged_halves_are_the_whole() {
        let bytes: Vec<u8> = (0..40).map(|i| (i * 6) as u8).collect();
        let d: Vec<f64> = (0..40).map(|i| f64::from(i % 7) * 0.3 - 0.9).collect();
        let want = expected(&bytes, &d);
        let whole = LsbError::measure(&bytes, &want).unwrap();
        let mut merged = LsbError::measure(&bytes[..13], &want[..13]).unwrap();
        merged.merge(&LsbError::measure(&bytes[13..], &want[13..]).unwrap());
        assert_eq!(merged.count, whole.count);
        assert_eq!(merged.histogram, whole.histogram);
        assert!((merged.rms - whole.rms).abs() < 1e-12);
        assert!((merged.mean - whole.mean).abs() < 1e-12);
        assert_eq!(merged.max, whole.max);
    }

    #[test]
    fn values_and_packed_codes_are_measured_in_lsb() {
        // 0.5 / 255 above 10 / 255, as a value and as the packed code 10.5.
        let v = LsbError::measure_values(&[10.5 / 255.0], &[10.0 / 255.0]).unwrap();
        assert!((v.max - 0.5).abs() < 1e-5, "{v:?}");
        let image = crate::pass::Image::new(1, 1, vec![0, 10, 128, 255]).unwrap();
        let p = LsbError::measure_packed(&image, &[10.0 / 255.0]).unwrap();
        assert!((p.max - 0.5).abs() < 1e-12, "{p:?}");
        assert!(LsbError::measure(&[1, 2], &[0.0]).is_err());
    }
}
