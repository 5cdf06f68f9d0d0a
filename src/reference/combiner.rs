//! The combiner program's model: see [`CombinerModel`].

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

/// The arithmetic of the first randomization (see [`CombinerModel`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Randomization {
    /// In integers, each product rounded to the nearest byte as the register
    /// combiners compute it: the program's `tex_corran`, byte for byte.
    #[default]
    Combiner,
    /// In f64, rounded once to the byte the second randomization tests.
    Exact,
}

/// The combiner program's algorithm in f64.
///
/// [`CombinerModel`]: the register-combiner program's randomization (section 5.3) in
/// exact arithmetic, for expected values and the error of the 8-bit program in LSB.
///
/// For a point with codes `c = i << b_f | f` per axis and a corner `k`:
/// - the corner's integer parts are `i` or `(i + 1) mod 2^b_i` (the program's wrap);
/// - `corran` starts at 0 and for `kk` in `0..b_i`, for each axis, becomes
///   `alpha * col + (1 - alpha) * corran`, `col` being `ranone` if bit
///   `b_i - 1 - kk` of the axis's integer part is set, else `ranzero`, and
///   `alpha = ALPHA / 255` (the byte the program blends with);
/// - the second randomization does the same over the 8 bits of the byte `corran`,
///   highest first, into `corranran`, in exact arithmetic;
/// - the weights are `f / (2^b_f - 1)` (the paper's `fracshift`, which the program's
///   bit replication forms exactly at `b_f = 4`), optionally through `SCURVE`, and the
///   noise is the weighted sum of the eight `corranran`.
///
/// # Which arithmetic the first randomization takes
/// The byte `corran` is not a value the program approximates: its bits *are* the
/// input of the second randomization, which weighs its last-tested bit by 1/8 (so one
/// LSB of `corran` can move a corner random by 32 LSB). The model therefore computes
/// the first randomization as the register combiners do ([`Randomization::Combiner`],
/// the default): each step is
/// `corran' = round(col * ALPHA / 255) + round(corran * (255 - ALPHA) / 255)`, in
/// integers (the mux's product, the final combiner's or the sum stage's product, and
/// their sum, clamped, which never binds), the same at two stages a pass and at eight.
/// The second randomization then tests the program's own bits, and what the model
/// leaves exact is where the 8-bit program approximates: the second randomization's
/// values and the weighted sum. [`Randomization::Exact`] blends in f64 and rounds
/// `255 corran` to the byte it tests: the paper's algorithm in exact arithmetic,
/// whose distance from the program measures how far 8-bit randomization drifts.
#[derive(Debug, Clone)]
pub struct CombinerModel {
    format: FixedPoint,
    tables: CombinerTables,
    interp: Interp,
    order: BitOrder,
    randomization: Randomization,
}

impl CombinerModel {
    /// A model with the given split (1 to 7 fraction bits), tables and interpolation.
    pub fn new(format: FixedPoint, tables: CombinerTables, interp: Interp) -> Self {
        Self {
            format,
            tables,
            interp,
            order: BitOrder::Interleaved,
            randomization: Randomization::Combiner,
        }
    }

    /// The same model computing the first randomization in `arithmetic`.
    pub fn with_randomization(mut self, arithmetic: Randomization) -> Self {
        self.randomization = arithmetic;
        self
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

    /// One step in the combiners' integers: the combiners' product
    /// ([`product`](crate::rules::combiner::product), `round(x y / 255)`) of each,
    /// summed and clamped to a byte.
    fn blend_code(acc: u8, col: u8) -> u8 {
        use crate::rules::combiner::product;
        let a = i32::from(CombinerTables::ALPHA);
        let sum = product(i32::from(col), a) + product(i32::from(acc), 255 - a);
        sum.min(255) as u8
    }

    /// The colours the first randomization blends for the integer parts `ints` (s, t,
    /// r) of one corner, in the program's order.
    fn first_colours(&self, ints: [u8; 3]) -> impl Iterator<Item = u8> + '_ {
        let bi = self.format.int_bits();
        let mut steps: Vec<(usize, u32)> = (0..bi)
            .flat_map(|kk| (0..3).map(move |a| (a, kk)))
            .collect();
        if self.order == BitOrder::AxisMajor {
            steps.sort_by_key(|&(a, kk)| (a, kk));
        }
        steps.into_iter().map(move |(a, kk)| {
            let (zero, one) = self.tables.first[a][kk as usize];
            if ints[a] >> (bi - 1 - kk) & 1 == 1 {
                one
            } else {
                zero
            }
        })
    }

    /// The byte `tex_corran` for the integer parts `ints` (s, t, r) of one corner:
    /// the byte the second randomization tests.
    pub fn corran_code(&self, ints: [u8; 3]) -> u8 {
        match self.randomization {
            Randomization::Combiner => self.first_colours(ints).fold(0, Self::blend_code),
            Randomization::Exact => (self.corran(ints) * 255.0).round() as u8,
        }
    }

    /// `tex_corran` for the integer parts `ints` (s, t, r) of one corner, in [0, 1]:
    /// the byte over 255 in [`Randomization::Combiner`] arithmetic, the exact blend in
    /// [`Randomization::Exact`].
    pub fn corran(&self, ints: [u8; 3]) -> f64 {
        match self.randomization {
            Randomization::Combiner => f64::from(self.corran_code(ints)) / 255.0,
            Randomization::Exact => self.first_colours(ints).fold(0.0, Self::blend),
        }
    }

    /// `tex_corranran` for the integer parts of one corner, in [0, 1]: the second
    /// randomization, exact, of the bits of [`CombinerModel::corran_code`].
    pub fn corranran(&self, ints: [u8; 3]) -> f64 {
        let q = self.corran_code(ints);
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
