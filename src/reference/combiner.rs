//! [`CombinerModel`]: the register-combiner program's randomization (section 5.3) in
//! exact arithmetic, for expected values and the error of the 8-bit program in LSB.
//!
//! For a point with codes `c = i << b_f | f` per axis and a corner `k`:
//! - the corner's integer parts are `i` or `(i + 1) mod 2^b_i` (the program's wrap);
//! - `corran` starts at 0 and for `kk` in `0..b_i`, for each axis, becomes
//!   `alpha * col + (1 - alpha) * corran`, `col` being `ranone / 255` if bit
//!   `b_i - 1 - kk` of the axis's integer part is set, else `ranzero / 255`, and
//!   `alpha = ALPHA / 255` (the byte the program blends with);
//! - the second randomization does the same over the 8 bits of `round(255 corran)`,
//!   highest first, into `corranran`;
//! - the weights are `f / (2^b_f - 1)` (the paper's `fracshift`, which the program's
//!   bit replication forms exactly at `b_f = 4`), optionally through `SCURVE`, and the
//!   noise is the weighted sum of the eight `corranran`.

use crate::fixed::FixedPoint;
use crate::lattice::{CombinerTables, Interp};

/// The order in which the first randomization blends the bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum BitOrder {
    /// Bit by bit, each bit of s, t, r in turn (section 5.3's loop, two stages a pass).
    #[default]
    Interleaved,
    /// Axis by axis, all of s's bits, then t's, then r's (the eight-stage program).
    AxisMajor,
}

/// The combiner program's algorithm in f64.
#[derive(Debug, Clone)]
pub struct CombinerModel {
    format: FixedPoint,
    tables: CombinerTables,
    interp: Interp,
    order: BitOrder,
}

impl CombinerModel {
    /// A model with the given split (1 to 7 fraction bits), tables and interpolation.
    pub fn new(format: FixedPoint, tables: CombinerTables, interp: Interp) -> Self {
        Self {
            format,
            tables,
            interp,
            order: BitOrder::Interleaved,
        }
    }

    /// The same model blending the first randomization's bits in `order`.
    pub fn with_order(mut self, order: BitOrder) -> Self {
        self.order = order;
        self
    }

    fn blend(acc: f64, col: u8) -> f64 {
        let a = f64::from(CombinerTables::ALPHA) / 255.0;
        a * f64::from(col) / 255.0 + (1.0 - a) * acc
    }

    /// `tex_corran` for the integer parts `ints` (s, t, r) of one corner, in [0, 1].
    pub fn corran(&self, ints: [u8; 3]) -> f64 {
        let bi = self.format.int_bits();
        let mut acc = 0.0;
        let mut steps: Vec<(usize, u32)> = (0..bi)
            .flat_map(|kk| (0..3).map(move |a| (a, kk)))
            .collect();
        if self.order == BitOrder::AxisMajor {
            steps.sort_by_key(|&(a, kk)| (a, kk));
        }
        for (a, kk) in steps {
            let (zero, one) = self.tables.first[a][kk as usize];
            let bit = ints[a] >> (bi - 1 - kk) & 1 == 1;
            acc = Self::blend(acc, if bit { one } else { zero });
        }
        acc
    }

    /// `tex_corranran` for the integer parts of one corner, in [0, 1].
    pub fn corranran(&self, ints: [u8; 3]) -> f64 {
        let q = (self.corran(ints) * 255.0).round() as u8;
        let mut acc = 0.0;
        for bit in 0..8 {
            let (zero, one) = self.tables.second[bit];
            acc = Self::blend(acc, if q >> (7 - bit) & 1 == 1 { one } else { zero });
        }
        acc
    }

    /// The noise (in [0, 1]) at the point whose s, t, r codes are `codes`.
    pub fn eval_codes(&self, codes: [u8; 3]) -> f64 {
        let f = self.format;
        let cells = 1u16 << f.int_bits();
        let ints = codes.map(|c| f.int_part(c));
        let weights = codes.map(|c| {
            self.interp
                .weight(f64::from(f.frac_part(c)) / f64::from(f.frac_mask()))
        });
        (0..8u32)
            .map(|k| {
                let mut idx = [0u8; 3];
                let mut w = 1.0;
                for a in 0..3 {
                    let hi = k >> a & 1 == 1;
                    idx[a] = if hi {
                        ((u16::from(ints[a]) + 1) % cells) as u8
                    } else {
                        ints[a]
                    };
                    w *= if hi { weights[a] } else { 1.0 - weights[a] };
                }
                w * self.corranran(idx)
            })
            .sum()
    }
}
