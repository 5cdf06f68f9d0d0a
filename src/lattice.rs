//! What the pass programs and the references share: the lattice tables, how
//! fractions become weights, and the C library's `drand48` that makes the tables.
//!
//! It depends only on `error`, `fixed` and `rules` (the hash's blends), so the
//! programs can use it without depending on the references (which never depend on a
//! machine).

/// The 48-bit linear congruential generator of the C library's `drand48`.
///
/// `state' = (0x5DEECE66D * state + 0xB) mod 2^48`, result `state' / 2^48`, which is
/// exactly what glibc's `erand48` builds from the mantissa bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Drand48 {
    state: u64,
}

impl Drand48 {
    const A: u64 = 0x5_DEEC_E66D;
    const C: u64 = 0xB;
    const MASK: u64 = (1 << 48) - 1;

    /// `srand48(seed)`: the state becomes `(seed << 16) | 0x330E` (low 32 bits of seed).
    pub fn new(seed: u32) -> Self {
        Self {
            state: ((u64::from(seed)) << 16) | 0x330E,
        }
    }

    /// One `drand48()` draw in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.state = (Self::A.wrapping_mul(self.state).wrapping_add(Self::C)) & Self::MASK;
        self.state as f64 / (1u64 << 48) as f64
    }
}

/// The largest code of the component tables `sran`, `tran`, `rran` that
/// [`LatticeTables::new`] draws: 85 / 255 = 1/3, so the sum of three entries is at
/// most 255 and never clamps. Tables a caller fills with larger entries are legal:
/// their sum saturates at 255, as the programs' additive blends do.
pub const COMPONENT_MAX: u8 = 85;

/// How fractions become weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum WeightScale {
    /// The paper's `fracshift = 255 / (2^b_f - 1)`: weight `f / (2^b_f - 1)`, so the
    /// largest fraction has weight 1.
    #[default]
    Fracshift,
    /// The exact fraction `f / 2^b_f`.
    Exact,
}

impl WeightScale {
    /// The weight of the high corner in [0, 1] for fraction code `frac` of `format`
    /// (0 where there is no fraction).
    pub fn weight(self, format: crate::FixedPoint, frac: u8) -> f64 {
        match (format.frac_bits(), self) {
            (0, _) => 0.0,
            (_, WeightScale::Fracshift) => f64::from(frac) / f64::from(format.frac_mask()),
            (_, WeightScale::Exact) => f64::from(frac) / f64::from(format.shift()),
        }
    }
}

/// The four 256-entry lattice tables of the SGI program, as 8-bit codes.
///
/// Every entry is an exact framebuffer value (`code / 255`), so the table sums and the
/// final lookup index are exact in 8 bits too; only the weighting differs between the
/// model and a machine.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct LatticeTables {
    /// `sran`, codes in 0..=85 as drawn (any byte is legal: see [`COMPONENT_MAX`]).
    pub sran: [u8; 256],
    /// `tran`, codes in 0..=85 as drawn.
    pub tran: [u8; 256],
    /// `rran`, codes in 0..=85 as drawn.
    pub rran: [u8; 256],
    /// `nran`, codes in 0..=255.
    pub nran: [u8; 256],
}

impl Default for LatticeTables {
    fn default() -> Self {
        Self::new(Self::DEFAULT_SEED)
    }
}

impl LatticeTables {
    /// The seed of [`LatticeTables::default`].
    pub const DEFAULT_SEED: u32 = 2001;

    /// Tables from `srand48(seed)`: 256 draws each for `sran`, `tran`, `rran`
    /// (`floor(drand48() * 86)`) then `nran` (`floor(drand48() * 256)`).
    pub fn new(seed: u32) -> Self {
        let mut rng = Drand48::new(seed);
        let mut table =
            |levels: f64| -> [u8; 256] { std::array::from_fn(|_| (rng.next_f64() * levels) as u8) };
        let levels = f64::from(COMPONENT_MAX) + 1.0;
        let sran = table(levels);
        let tran = table(levels);
        let rran = table(levels);
        let nran = table(256.0);
        Self {
            sran,
            tran,
            rran,
            nran,
        }
    }

    /// The component tables in axis order s, t, r.
    pub fn components(&self) -> [&[u8; 256]; 3] {
        [&self.sran, &self.tran, &self.rran]
    }

    /// The random code of the lattice point `(i, j, k)` (table indices):
    /// `nran[min(sran[i] + tran[j] + rran[k], 255)]`, the sum saturating as the
    /// framebuffer's additive blend does (it never does for tables in 0..=85).
    pub fn lattice_code(&self, i: u8, j: u8, k: u8) -> u8 {
        let (i, j, k) = (usize::from(i), usize::from(j), usize::from(k));
        let index = Hash::Sum.index([self.sran[i], self.tran[j], self.rran[k]]);
        self.nran[usize::from(index)]
    }
}

impl LatticeTables {
    /// The component tables of the exclusive-or hash ([`Hash::Xor`]): per axis a
    /// permutation of 0..=255, each byte's rank when the indices are ordered by the
    /// axis's sum-hash component, then by `nran`, then by index (so they follow the
    /// same seed).
    pub fn xor_components(&self) -> [[u8; 256]; 3] {
        self.components().map(|t| {
            let mut order: Vec<usize> = (0..256).collect();
            order.sort_by_key(|&i| (t[i], self.nran[i], i));
            let mut rank = [0u8; 256];
            for (r, &i) in order.iter().enumerate() {
                rank[i] = r as u8;
            }
            rank
        })
    }

    /// The share of lattice points `(i, j, k)`, each equally likely, whose hashed index
    /// (what `nran` looks up) is each byte: the three component histograms convolved
    /// for the sum, uniform for the exclusive-or of permutations.
    pub fn index_distribution(&self, hash: Hash) -> [f64; 256] {
        match hash {
            Hash::Xor => [1.0 / 256.0; 256],
            Hash::Sum => {
                let mut share = [0.0f64; 256];
                share[0] = 1.0;
                for t in self.components() {
                    let mut next = [0.0f64; 256];
                    for (v, &p) in share.iter().enumerate().filter(|(_, p)| **p > 0.0) {
                        for &c in t.iter() {
                            next[(v + usize::from(c)).min(255)] += p / 256.0;
                        }
                    }
                    share = next;
                }
                share
            }
        }
    }

    /// The random code of lattice point `(i, j, k)` under `hash`:
    /// [`LatticeTables::lattice_code`] for the sum, `nran[xs[i] ^ xt[j] ^ xr[k]]` over
    /// [`LatticeTables::xor_components`] for the exclusive-or (`xor` is those tables,
    /// passed in so a caller makes them once).
    pub fn hashed_code(&self, hash: Hash, xor: &[[u8; 256]; 3], i: u8, j: u8, k: u8) -> u8 {
        match hash {
            Hash::Sum => self.lattice_code(i, j, k),
            Hash::Xor => {
                let (i, j, k) = (usize::from(i), usize::from(j), usize::from(k));
                let index = Hash::Xor.index([xor[0][i], xor[1][j], xor[2][k]]);
                self.nran[usize::from(index)]
            }
        }
    }
}

pub use crate::rules::Hash;

/// The random colours of the register-combiner program (section 5.3): for each bit
/// tested, the luminance shown when it is 0 (`ranzero`) and when it is 1 (`ranone`),
/// blended in with alpha [`CombinerTables::ALPHA`] (1/8).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct CombinerTables {
    /// `(ranzero, ranone)` per axis s, t, r and per bit `kk`, the integer part's
    /// highest bit first (as many bits as the split has integer bits; at most 8).
    pub first: [[(u8, u8); 8]; 3],
    /// `(ranzero, ranone)` of the second randomization, per bit of `tex_corran`.
    pub second: [(u8, u8); 8],
}

impl Default for CombinerTables {
    fn default() -> Self {
        Self::new(LatticeTables::DEFAULT_SEED)
    }
}

impl CombinerTables {
    /// The blend alpha of every random colour: the byte nearest 1/8.
    pub const ALPHA: u8 = 32;

    /// Tables from `srand48(seed)`: `floor(drand48() * 256)` for `ranzero`, `ranone` of
    /// each bit of s, t, r in turn, then of the second randomization.
    pub fn new(seed: u32) -> Self {
        let mut rng = Drand48::new(seed);
        let mut byte = || (rng.next_f64() * 256.0) as u8;
        let mut pair = || (byte(), byte());
        let first = std::array::from_fn(|_| std::array::from_fn(|_| pair()));
        let second = std::array::from_fn(|_| pair());
        Self { first, second }
    }
}

/// How the corner randoms are interpolated across a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Interp {
    /// Trilinear: the weights are the fractions `u` (Figure 3).
    #[default]
    Linear,
    /// The conclusion's cubic: the weights are `SCURVE(u) = 3u² - 2u³`, formed as
    /// `4 (u u (3/4 - u/2))` in four extra passes per axis.
    Cubic,
}

impl Interp {
    /// The weight of the high corner for fraction weight `u`.
    pub fn weight(self, u: f64) -> f64 {
        match self {
            Interp::Linear => u,
            Interp::Cubic => u * u * (3.0 - 2.0 * u),
        }
    }

    /// The name (`linear`, `cubic`).
    pub fn name(self) -> &'static str {
        match self {
            Interp::Linear => "linear",
            Interp::Cubic => "cubic",
        }
    }
}

/// How the octaves of a 1/f^beta sum are combined (the paper's Figure 1b).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Sum {
    /// fBm: `sum_i w_i n_i`, the signed octaves `n_i - 1/2` summed and centred on 1/2
    /// (the weights `w_i` add up to 1, so the two are the same).
    #[default]
    Fbm,
    /// Turbulence: `sum_i w_i |2 n_i - 1|`.
    Turbulence,
}

impl Sum {
    /// `fbm` or `turbulence`.
    pub fn name(self) -> &'static str {
        match self {
            Sum::Fbm => "fbm",
            Sum::Turbulence => "turbulence",
        }
    }
}

/// A 1/f^beta sum of octaves: octave `i` (from 0) samples the noise at the codes
/// scaled by `2^i`, wrapping in the 8-bit fixed point (`(c << i) mod 256`), with
/// amplitude `2^(-beta i)`. The amplitudes are normalized to add up to 1
/// ([`Octaves::weights`]), so every sum stays in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Octaves {
    /// How many octaves, 1 to [`Octaves::MAX`].
    pub count: u32,
    /// The spectral exponent: amplitude `2^(-beta i)` (1 is the paper's 1/f).
    pub beta: f64,
    /// fBm or turbulence.
    pub sum: Sum,
}

impl Default for Octaves {
    /// One octave of fBm: the noise itself.
    fn default() -> Self {
        Self {
            count: 1,
            beta: 1.0,
            sum: Sum::Fbm,
        }
    }
}

impl Octaves {
    /// The most octaves: at octave 8 every code has shifted out.
    pub const MAX: u32 = 8;

    /// Checks the count (1 to [`Octaves::MAX`]) and that beta is finite and not
    /// negative.
    pub fn validate(&self) -> crate::Result<()> {
        if !(1..=Self::MAX).contains(&self.count) {
            return Err(crate::ProgramError::InvalidOctaves {
                count: self.count,
                max: Self::MAX,
            }
            .into());
        }
        if !self.beta.is_finite() || self.beta < 0.0 {
            return Err(crate::ProgramError::InvalidBeta { value: self.beta }.into());
        }
        Ok(())
    }

    /// Whether this is the single octave of plain noise (a turbulence of one octave is
    /// not).
    pub fn is_plain(&self) -> bool {
        self.count == 1 && self.sum == Sum::Fbm
    }

    /// The weights `w_i = 2^(-beta i) / sum_j 2^(-beta j)`, one per octave, of a valid
    /// count and beta ([`Octaves::validate`]'s error otherwise, before anything is
    /// allocated).
    pub fn weights(&self) -> crate::Result<Vec<f64>> {
        self.validate()?;
        Ok(self.weights_within_max())
    }

    /// The weights of at most [`Octaves::MAX`] octaves (what an invalid count sums).
    fn weights_within_max(&self) -> Vec<f64> {
        let a: Vec<f64> = (0..self.count.min(Self::MAX))
            .map(|i| (-self.beta * f64::from(i)).exp2())
            .collect();
        let total: f64 = a.iter().sum();
        a.iter().map(|v| v / total).collect()
    }

    /// Octave `i`'s code of coordinate code `code`: `(code << i) mod 256`.
    pub fn code(code: u8, octave: u32) -> u8 {
        (u32::from(code) << octave) as u8
    }

    /// What octave noise `n` adds before its weight: `n` (fBm) or `|2n - 1|`
    /// (turbulence).
    pub fn term(&self, n: f64) -> f64 {
        match self.sum {
            Sum::Fbm => n,
            Sum::Turbulence => (2.0 * n - 1.0).abs(),
        }
    }

    /// The sum of the terms of `noise(i)` (octave `i`'s noise at its codes), in f64.
    pub fn combine(&self, noise: impl FnMut(u32) -> f64) -> f64 {
        self.combine_limited(noise, Self::MAX, 0.0)
    }

    /// [`Octaves::combine`] band-limited: octaves from `limit` on add `mean` (their
    /// term's mean over the lattice, [`Octaves::mean`]) in place of their term.
    /// A count past [`Octaves::MAX`], which [`Octaves::validate`] refuses, sums the
    /// first [`Octaves::MAX`] octaves.
    pub fn combine_limited(&self, mut noise: impl FnMut(u32) -> f64, limit: u32, mean: f64) -> f64 {
        self.weights_within_max()
            .iter()
            .enumerate()
            .map(|(i, w)| {
                if i as u32 >= limit {
                    w * mean
                } else {
                    w * self.term(noise(i as u32))
                }
            })
            .sum()
    }

    /// The mean of an octave's term over all lattice points, each equally likely: what
    /// an octave too fine to sample averages to. Exact, from the distribution of the
    /// hashed index.
    pub fn mean(&self, tables: &LatticeTables, hash: Hash) -> f64 {
        let share = tables.index_distribution(hash);
        (0..256)
            .map(|i| share[i] * self.term(f64::from(tables.nran[i]) / 255.0))
            .sum()
    }

    /// The first octave too fine for a sampling of `step` codes per texel at split
    /// `format`: octave `i`'s lattice spacing is `2^(b_f - i) / step` texels, under the
    /// two of Nyquist from `i = b_f - log2(step)` on. At least 1 (the first octave is
    /// always sampled).
    pub fn nyquist_limit(format: crate::FixedPoint, step: f64) -> u32 {
        let limit = (f64::from(format.frac_bits()) - step.max(1.0).log2()).floor();
        (limit.max(1.0) as u32).min(Self::MAX)
    }
}
