//! The paper's algorithm in f64: see [`PaperModel`].

use crate::fixed::FixedPoint;
use crate::lattice::{Hash, Interp, LatticeTables, Octaves, WeightScale};
use crate::Result;
use glam::DVec3;

/// One axis of one point, decomposed as the programs decompose it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decomposition {
    /// The table index of the low corner, `code >> b_f`.
    pub int: u8,
    /// The table index of the high corner, `int + 1` clamped to 255.
    pub succ: u8,
    /// The fraction code, `code - (int << b_f)`.
    pub frac: u8,
    /// The weight of the high corner, in [0, 1].
    pub weight: f64,
}

/// The paper's algorithm in f64.
///
/// An f64 model of the paper's multipass algorithm (Figure 3, as section 4 runs it).
///
/// This is the expected value for every pass program: the same lattice tables, the
/// same integer/fraction decomposition of 8-bit fixed-point coordinates, the same
/// lattice indices, with the arithmetic done exactly in f64 instead of in 8-bit
/// framebuffers.
///
/// # The algorithm
///
/// For each solid coordinate code `c` (s, t and r, one byte each, split `b = b_i + b_f`):
/// - the integer part `ci = c >> b_f` and its successor `ci + 1` index the lattice,
///   the successor formed as the SGI program forms it, a PixelTransfer bias of 1/255
///   on the byte `ci`, which clamps at 255 (only reachable at `b_f = 0`);
/// - the fraction `cf = c - (ci << b_f)` becomes a weight in [0, 1], either by the
///   paper's `fracshift` scaling `cf / (2^b_f - 1)` or by the exact `cf / 2^b_f`.
///
/// For each corner `k` in 0..8 (bit 0: s, bit 1: t, bit 2: r take the successor) the
/// random value is `nran[sran[s_k] + tran[t_k] + rran[r_k]]`: three tables uniform in
/// [0, 1/3] summed, then re-randomized by a final table. It is weighted by `w` or
/// `1 - w` per axis and the eight products summed.
///
/// In Figure 3 the line `1 - R(weight)²` carries a footnote mark, not a square: the
/// weight of the low corner is `1 - R(weight)`.
///
/// # Hard cases, not errors
///
/// - `b_f = 0`: there is no fraction; every weight is 0, so only corner 0 counts
///   (`fracshift` would divide by zero, and is not used).
/// - `b_f = 8`: there is no integer part; every coordinate lies in cell 0.
/// - Tiling: at `b_f = 4` an axis reads table entries 0..=16 (the integer part and its
///   successor), so a single octave does **not** tile over its 16 cells: the cell at
///   15 interpolates toward entry 16, not back to entry 0.
#[derive(Debug, Clone)]
pub struct PaperModel {
    format: FixedPoint,
    tables: LatticeTables,
    scale: WeightScale,
    interp: Interp,
    hash: Hash,
    xor: [[u8; 256]; 3],
    byte_weights: bool,
}

impl PaperModel {
    /// A model with the given split, tables and weight scaling.
    pub fn new(format: FixedPoint, tables: LatticeTables, scale: WeightScale) -> Self {
        Self {
            format,
            xor: tables.xor_components(),
            tables,
            scale,
            interp: Interp::Linear,
            hash: Hash::Sum,
            byte_weights: false,
        }
    }

    /// The same model with each axis's weight rounded to the nearest byte (ties up)
    /// before the corners are weighted: what a program that stores its weights in an
    /// 8-bit texture and weights and sums at a higher precision computes, the model
    /// of [`Accumulate::Packed24`](crate::programs::Accumulate::Packed24) (linear
    /// weights).
    pub fn with_byte_weights(mut self, on: bool) -> Self {
        self.byte_weights = on;
        self
    }

    /// The same model with the sum or the exclusive-or hash ([`enum@Hash`]).
    pub fn with_hash(mut self, hash: Hash) -> Self {
        self.hash = hash;
        self
    }

    /// The same model with linear or cubic (`SCURVE`) weights.
    pub fn with_interp(mut self, interp: Interp) -> Self {
        self.interp = interp;
        self
    }

    /// The interpolation.
    pub fn interp(&self) -> Interp {
        self.interp
    }

    /// The fixed-point format.
    pub fn format(&self) -> FixedPoint {
        self.format
    }

    /// The lattice tables.
    pub fn tables(&self) -> &LatticeTables {
        &self.tables
    }

    /// The weight scaling.
    pub fn scale(&self) -> WeightScale {
        self.scale
    }

    /// Splits one coordinate code into lattice indices and a weight.
    pub fn decompose(&self, code: u8) -> Decomposition {
        let f = self.format;
        let int = f.int_part(code);
        let frac = f.frac_part(code);
        let weight = self.scale.weight(f, frac);
        Decomposition {
            int,
            succ: int.saturating_add(1),
            frac,
            weight,
        }
    }

    /// The random value (in [0, 1]) and the weight of corner `k` (bit 0: s, bit 1: t,
    /// bit 2: r at the successor) of the point with codes `codes`.
    pub fn corner(&self, k: u32, codes: [u8; 3]) -> (f64, f64) {
        self.corner_of(k, &self.axes(codes))
    }

    /// Per axis of `codes`: its integer part and successor, and its weight as the
    /// corners use it.
    fn axes(&self, codes: [u8; 3]) -> [(Decomposition, f64); 3] {
        codes.map(|c| {
            let d = self.decompose(c);
            let mut u = self.interp.weight(d.weight);
            if self.byte_weights {
                u = (255.0 * u + 0.5).floor() / 255.0;
            }
            (d, u)
        })
    }

    /// [`PaperModel::corner`] of the decomposed axes.
    fn corner_of(&self, k: u32, axes: &[(Decomposition, f64); 3]) -> (f64, f64) {
        let mut idx = [0u8; 3];
        let mut w = 1.0;
        for (a, (d, u)) in axes.iter().enumerate() {
            let hi = k >> a & 1 == 1;
            idx[a] = if hi { d.succ } else { d.int };
            w *= if hi { *u } else { 1.0 - u };
        }
        let code = self
            .tables
            .hashed_code(self.hash, &self.xor, idx[0], idx[1], idx[2]);
        let v = f64::from(code) / 255.0;
        (v, w)
    }

    /// The noise (in [0, 1]) at the point whose s, t, r codes are `codes` (each axis
    /// decomposed once for the eight corners).
    pub fn eval_codes(&self, codes: [u8; 3]) -> f64 {
        let axes = self.axes(codes);
        (0..8)
            .map(|k| {
                let (v, w) = self.corner_of(k, &axes);
                v * w
            })
            .sum()
    }

    /// The 1/f^beta sum of `octaves` at the point with codes `codes`: octave `i`
    /// evaluates [`PaperModel::eval_codes`] at the codes `(c << i) mod 256`.
    pub fn eval_octaves(&self, codes: [u8; 3], octaves: &Octaves) -> f64 {
        octaves.combine(|i| self.eval_codes(codes.map(|c| Octaves::code(c, i))))
    }

    /// The mean of an octave's term over the lattice under this model's tables and
    /// hash ([`Octaves::mean`]).
    pub fn octave_mean(&self, octaves: &Octaves) -> f64 {
        octaves.mean(&self.tables, self.hash)
    }

    /// [`PaperModel::eval_octaves`] band-limited: octaves from `limit` on add `mean`
    /// ([`PaperModel::octave_mean`], made once by the caller) instead of sampling.
    pub fn eval_octaves_limited(
        &self,
        codes: [u8; 3],
        octaves: &Octaves,
        limit: u32,
        mean: f64,
    ) -> f64 {
        octaves.combine_limited(
            |i| self.eval_codes(codes.map(|c| Octaves::code(c, i))),
            limit,
            mean,
        )
    }

    /// The noise at a solid point, each coordinate wrapped into the 8-bit format
    /// ([`FixedPoint::encode_wrapping`]); an error for a non-finite coordinate or one
    /// too large to wrap exactly.
    pub fn eval(&self, p: DVec3) -> Result<f64> {
        let f = self.format;
        Ok(self.eval_codes([
            f.encode_wrapping(p.x)?,
            f.encode_wrapping(p.y)?,
            f.encode_wrapping(p.z)?,
        ]))
    }
}
