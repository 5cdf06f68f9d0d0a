//! The fused CPU machine's SIMD lanes, chosen at run time ([`Lanes`]).
//!
//! A plan's per-texel work is byte blends, which the compiler vectorizes once the loops
//! are compiled for the instruction set, and lookups in 256-entry tables of bytes,
//! which it cannot: a gather is one load per texel. [`Lanes::run`] runs a closure
//! compiled for the lanes asked for (through `pulp`, safe code on a token that proves
//! the CPU has them), and [`Kernel::lookup`] looks up 32 bytes at once (16 on SSE)
//! with no gather ([`LaneTable`]): the table is cut into 16 rows of 16 bytes, each
//! `pshufb` picks by the index's low four bits, and only the rows that the index's
//! range reaches are read. The blends' and the products' kernels are the rules' own
//! lane forms (`rules::lanes`), beside the statements they restate. Every path gives
//! the same bytes: a lookup is exact on each, and the blends are the same integer
//! arithmetic.

use crate::pass::Blend;
#[cfg(target_arch = "x86_64")]
use crate::rules::lanes::{blend_avx2, blend_sse, chain_avx2, chain_sse, chunk, with_rule};
use crate::rules::lanes::{lane_rule, ByteOp};
pub(crate) use crate::rules::lanes::{ChainStep, StepArg};
use crate::rules::Modulate;

/// Which SIMD lanes the fused CPU machine runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Lanes {
    /// No SIMD of the crate's own: the compiler's baseline.
    Scalar,
    /// x86-64-v2: SSE4.2 with SSSE3's `pshufb`, 16 bytes a lookup.
    Sse,
    /// x86-64-v3: AVX2, 32 bytes a lookup.
    Avx2,
}

impl Lanes {
    /// The lanes this CPU has, lowest first (`Scalar` always).
    pub fn available() -> Vec<Lanes> {
        let mut out = vec![Lanes::Scalar];
        #[cfg(target_arch = "x86_64")]
        {
            if pulp::x86::V2::try_new().is_some() {
                out.push(Lanes::Sse);
            }
            if pulp::x86::V3::try_new().is_some() {
                out.push(Lanes::Avx2);
            }
        }
        out
    }

    /// The widest lanes this CPU has.
    pub fn best() -> Lanes {
        Lanes::available().last().copied().unwrap_or(Lanes::Scalar)
    }

    /// These lanes where the CPU has them, else the widest it has below them.
    pub fn or_below(self) -> Lanes {
        Lanes::available()
            .into_iter()
            .filter(|&l| l <= self)
            .max()
            .unwrap_or(Lanes::Scalar)
    }

    /// Runs `op` compiled for these lanes (`op` and what it inlines), with the kernel
    /// that uses them; on a CPU without them, the widest it has below. `op` is a type
    /// rather than a closure so that its body is inlined into the function compiled for
    /// the lanes, whose intrinsics are then inlined too.
    #[inline(always)]
    pub(crate) fn run<O: LaneOp>(self, op: O) -> O::Output {
        #[cfg(target_arch = "x86_64")]
        match self.or_below() {
            Lanes::Avx2 => {
                if let Some(simd) = pulp::x86::V3::try_new() {
                    return simd.vectorize(Compiled(op, Kernel::Avx2(simd)));
                }
            }
            Lanes::Sse => {
                if let Some(simd) = pulp::x86::V2::try_new() {
                    return simd.vectorize(Compiled(op, Kernel::Sse(simd)));
                }
            }
            Lanes::Scalar => {}
        }
        op.run(Kernel::Scalar)
    }

    /// The name reports use: `scalar`, `sse4.2`, `avx2`.
    pub fn name(self) -> &'static str {
        match self {
            Lanes::Scalar => "scalar",
            Lanes::Sse => "sse4.2",
            Lanes::Avx2 => "avx2",
        }
    }
}

/// Work run by [`Lanes::run`].
pub(crate) trait LaneOp {
    /// What it gives.
    type Output;
    /// Runs with the lanes' kernel (implementations are `#[inline(always)]`).
    fn run(self, kernel: Kernel) -> Self::Output;
}

/// An op with its kernel, called inside the function compiled for the lanes.
struct Compiled<O>(O, Kernel);

impl<O: LaneOp> pulp::NullaryFnOnce for Compiled<O> {
    type Output = O::Output;

    #[inline(always)]
    fn call(self) -> O::Output {
        self.0.run(self.1)
    }
}

/// The lanes' operations, with the token that proves the CPU has them.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Kernel {
    Scalar,
    #[cfg(target_arch = "x86_64")]
    Sse(pulp::x86::V2),
    #[cfg(target_arch = "x86_64")]
    Avx2(pulp::x86::V3),
}

impl Kernel {
    /// The blend `op` of `s[i]` onto `d[i]` into `out[i]` (multiplies by `modulate`)
    /// for a prefix of the texels, 32 (16 on SSE) at a time; returns how many it did,
    /// and the caller blends the rest by the scalar rule ([`crate::rules::blend_bytes`]).
    /// The lanes compute the same bytes: a test compares every pair under every rule.
    #[inline(always)]
    pub(crate) fn blend(
        self,
        (op, modulate): (Blend, Modulate),
        s: &[u8],
        d: &[u8],
        out: &mut [u8],
    ) -> usize {
        let Some(op) = ByteOp::of(op, modulate) else {
            return 0;
        };
        match self {
            Kernel::Scalar => 0,
            #[cfg(target_arch = "x86_64")]
            Kernel::Sse(simd) => blend_sse(simd, op, s, d, out),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2(simd) => blend_avx2(simd, op, s, d, out),
        }
    }

    /// `out[i] = table[x[i]]` for every `i` of the shorter of `x` and `out`, where
    /// every `x[i]` lies in the table's range ([`LaneTable::new`]).
    #[inline(always)]
    pub(crate) fn lookup(self, table: &LaneTable, x: &[u8], out: &mut [u8]) {
        let done = match self {
            Kernel::Scalar => 0,
            #[cfg(target_arch = "x86_64")]
            Kernel::Sse(simd) => lookup_sse(simd, table, x, out),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2(simd) => lookup_avx2(simd, table, x, out),
        };
        for (o, &i) in out[done..].iter_mut().zip(&x[done..]) {
            *o = table.lut[usize::from(i)];
        }
    }

    /// A chain of products: `out[i]` is `start[i]` multiplied by each step's operand in
    /// turn (`255 - ` it where the step is inverse), each product rounded by
    /// `modulate` as the blend unit rounds it, the products kept in 16-bit lanes between
    /// the steps (each is a byte, so the lanes hold it exactly). Gives the bytes of the
    /// blends one after the other, without packing and unpacking between them.
    #[inline(always)]
    pub(crate) fn chain(
        self,
        modulate: Modulate,
        start: &[u8],
        steps: &[ChainStep<'_>],
        out: &mut [u8],
    ) {
        let io = (start, steps, &mut *out);
        let done = match (self, lane_rule(modulate)) {
            (Kernel::Scalar, _) | (_, None) => 0,
            #[cfg(target_arch = "x86_64")]
            (Kernel::Avx2(simd), Some(rule)) => with_rule!(rule, |R| chain_avx2::<R>(simd, io)),
            #[cfg(target_arch = "x86_64")]
            (Kernel::Sse(simd), Some(rule)) => with_rule!(rule, |R| chain_sse::<R>(simd, io)),
        };
        let n = out.len().min(start.len());
        for (i, o) in out.iter_mut().enumerate().take(n).skip(done) {
            let mut v = start[i];
            for st in steps {
                let x = st.byte(i);
                v = match st.inverse {
                    true => modulate.mul255_inverse(x, v),
                    false => modulate.mul255(x, v),
                };
            }
            *o = v;
        }
    }
}

/// A 256-entry table of bytes cut into rows for the lanes' lookup of indices that lie
/// in a known range.
///
/// Row `k` holds entries `16 k .. 16 k + 16`; for an index `x`, `pshufb` of a row by
/// `x - 16 k` (wrapping) gives the row's entry at `x`'s low four bits where
/// `0 <= x - 16 k < 128`, and 0 where that byte has its high bit set. For `x < 128`
/// that holds for exactly the rows `k <= x / 16` of the lower half (rows 0 to 7), and
/// for `x >= 128` for the rows `8 <= k <= x / 16` of the upper half. Each half's rows
/// are stored chained, each the exclusive-or of its row and the row before (the first
/// row of the range as it is), so that the exclusive-or of the picks of a half's rows
/// is the entry at `x`; the index's high bit then chooses the half (`pblendvb`). Rows
/// outside the range are not read: 8 to 16 shuffles instead of 16, and no shuffle of a
/// half that no index of the range lies in.
#[derive(Debug, Clone)]
pub(crate) struct LaneTable {
    lut: [u8; 256],
    rows: [[u8; 16]; 16],
    /// The chained rows of the lower half used, `lower.0 .. lower.1` (0 to 8).
    lower: (usize, usize),
    /// Those of the upper half, `upper.0 .. upper.1` (8 to 16).
    upper: (usize, usize),
}

impl LaneTable {
    /// `lut` for indices in `lo..=hi` (an index outside it gives some byte of the
    /// table's rows, not necessarily its entry).
    pub(crate) fn new(lut: &[u8; 256], (lo, hi): (u8, u8)) -> LaneTable {
        let (lo, hi) = (usize::from(lo), usize::from(hi.max(lo)));
        let lower = match lo < 128 {
            true => (lo / 16, hi.min(127) / 16 + 1),
            false => (0, 0),
        };
        let upper = match hi >= 128 {
            true => (lo.max(128) / 16, hi / 16 + 1),
            false => (8, 8),
        };
        let row = |k: usize| -> [u8; 16] { std::array::from_fn(|i| lut[16 * k + i]) };
        let mut rows = [[0u8; 16]; 16];
        for (a, b) in [lower, upper] {
            for (k, chained) in rows.iter_mut().enumerate().take(b).skip(a) {
                let prev = if k > a { row(k - 1) } else { [0; 16] };
                *chained = std::array::from_fn(|i| row(k)[i] ^ prev[i]);
            }
        }
        LaneTable {
            lut: *lut,
            rows,
            lower,
            upper,
        }
    }
}

/// Defines `$lookup`, the lookup `$n` lanes at a time on the token `$simd` (giving
/// how many bytes it did), and `$half`, its pass over one half's rows: vectors of
/// `$ty`, `$row` one of a row (a cast: no intrinsic in a closure), and the methods
/// named subtract bytes (wrapping), shuffle, take the exclusive-or and blend by the
/// high bits. A half's rows are a constant count (`N`, 1 to 8) so that their loop
/// unrolls; the second half of a range across both blends into what the first wrote.
/// A macro, not generic code: the intrinsics differ by name and token.
#[cfg(target_arch = "x86_64")]
macro_rules! lookup_lanes {
    ($lookup:ident, $half:ident, $simd:ty, $ty:ty, $n:literal, |$t:ident| $tokens:expr,
     $row:expr, $so:ident.$sub:ident, $ho:ident.$shuffle:ident, $xo:ident.$xor:ident,
     $bo:ident.$blend:ident) => {
        /// One half's rows `k0 .. k0 + N` of `rows` over `x` into `out` (blended into
        /// it by the index's high bit where `BLEND`).
        #[inline(always)]
        fn $half<const N: usize, const BLEND: bool>(
            simd: $simd,
            (rows, k0): (&[[u8; 16]; 16], usize),
            x: &[u8],
            out: &mut [u8],
        ) {
            let $t = simd;
            let ($so, $ho, $xo, $bo) = $tokens;
            let rows = &rows[k0..k0 + N];
            let first: $ty = pulp::cast([(16 * k0) as u8; $n]);
            let sixteen: $ty = pulp::cast([16u8; $n]);
            for i in (0..x.len().min(out.len()) / $n * $n).step_by($n) {
                let index: $ty = pulp::cast(chunk::<$n>(x, i));
                let mut pick = $so.$sub(index, first);
                let mut acc = $ho.$shuffle($row(&rows[0]), pick);
                for r in &rows[1..] {
                    pick = $so.$sub(pick, sixteen);
                    acc = $xo.$xor(acc, $ho.$shuffle($row(r), pick));
                }
                if BLEND {
                    acc = $bo.$blend(pulp::cast(chunk::<$n>(out, i)), acc, index);
                }
                out[i..i + $n].copy_from_slice(&pulp::cast::<$ty, [u8; $n]>(acc));
            }
        }

        /// The lookup of `x` in `t` into `out`, `$n` lanes at a time; returns how
        /// many bytes it did.
        #[inline(always)]
        fn $lookup(simd: $simd, t: &LaneTable, x: &[u8], out: &mut [u8]) -> usize {
            let n = x.len().min(out.len()) / $n * $n;
            let (x, out) = (&x[..n], &mut out[..n]);
            let halves = [t.lower, t.upper];
            let used = halves.iter().filter(|(a, b)| b > a);
            for (i, &(a, b)) in used.enumerate() {
                let rows = (&t.rows, a);
                let blend = i > 0;
                match (b - a, blend) {
                    (1, false) => $half::<1, false>(simd, rows, x, out),
                    (2, false) => $half::<2, false>(simd, rows, x, out),
                    (3, false) => $half::<3, false>(simd, rows, x, out),
                    (4, false) => $half::<4, false>(simd, rows, x, out),
                    (5, false) => $half::<5, false>(simd, rows, x, out),
                    (6, false) => $half::<6, false>(simd, rows, x, out),
                    (7, false) => $half::<7, false>(simd, rows, x, out),
                    (_, false) => $half::<8, false>(simd, rows, x, out),
                    (1, true) => $half::<1, true>(simd, rows, x, out),
                    (2, true) => $half::<2, true>(simd, rows, x, out),
                    (3, true) => $half::<3, true>(simd, rows, x, out),
                    (4, true) => $half::<4, true>(simd, rows, x, out),
                    (5, true) => $half::<5, true>(simd, rows, x, out),
                    (6, true) => $half::<6, true>(simd, rows, x, out),
                    (7, true) => $half::<7, true>(simd, rows, x, out),
                    (_, true) => $half::<8, true>(simd, rows, x, out),
                }
            }
            n
        }
    };
}

#[cfg(target_arch = "x86_64")]
lookup_lanes!(
    lookup_avx2,
    half_avx2,
    pulp::x86::V3,
    core::arch::x86_64::__m256i,
    32,
    |s| (s.avx2, s.avx2, s.avx2, s.avx2),
    |r: &[u8; 16]| -> core::arch::x86_64::__m256i { pulp::cast([*r, *r]) },
    a._mm256_sub_epi8,
    h._mm256_shuffle_epi8,
    x._mm256_xor_si256,
    b._mm256_blendv_epi8
);

#[cfg(target_arch = "x86_64")]
lookup_lanes!(
    lookup_sse,
    half_sse,
    pulp::x86::V2,
    core::arch::x86_64::__m128i,
    16,
    |s| (s.sse2, s.ssse3, s.sse2, s.sse4_1),
    |r: &[u8; 16]| -> core::arch::x86_64::__m128i { pulp::cast(*r) },
    a._mm_sub_epi8,
    h._mm_shuffle_epi8,
    x._mm_xor_si128,
    b._mm_blendv_epi8
);

#[cfg(test)]
mod tests {
    use super::{ChainStep, Kernel, LaneOp, LaneTable, Lanes, StepArg};
    use crate::pass::Blend;
    use crate::rules::Modulate;

    struct Lookup<'a>(&'a LaneTable, &'a [u8], &'a mut [u8]);

    impl LaneOp for Lookup<'_> {
        type Output = ();
        #[inline(always)]
        fn run(self, kernel: Kernel) {
            kernel.lookup(self.0, self.1, self.2)
        }
    }

    struct Blends<'a>((Blend, Modulate), &'a [u8], &'a [u8], &'a mut [u8]);

    impl LaneOp for Blends<'_> {
        type Output = usize;
        #[inline(always)]
        fn run(self, kernel: Kernel) -> usize {
            kernel.blend(self.0, self.1, self.2, self.3)
        }
    }

    /// Every blend under every multiply rule, on every pair of bytes, gives the scalar
    /// rule's byte on every lane width (the prefix the lanes do).
    /// The lanes begin with the scalar ones, rise in width, end with the best, and
    /// each has its name; lanes the CPU lacks fall back to the widest it has below.
    #[test]
    fn the_lanes_rise_from_scalar_and_have_their_names() {
        let lanes = Lanes::available();
        assert_eq!(lanes.first(), Some(&Lanes::Scalar));
        assert!(lanes.windows(2).all(|w| w[0] < w[1]), "{lanes:?}");
        assert_eq!(lanes.last(), Some(&Lanes::best()));
        for l in [Lanes::Scalar, Lanes::Sse, Lanes::Avx2] {
            let below = l.or_below();
            assert!(below <= l && lanes.contains(&below), "{l:?}");
            assert_eq!(lanes.contains(&l), below == l, "{l:?}");
        }
        let names = [Lanes::Scalar, Lanes::Sse, Lanes::Avx2].map(Lanes::name);
        assert_eq!(names, ["scalar", "sse4.2", "avx2"]);
    }

    #[test]
    fn every_lane_width_blends_every_pair_as_the_rule() {
        let s: Vec<u8> = (0..65536u32).map(|i| (i >> 8) as u8).collect();
        let d: Vec<u8> = (0..65536u32).map(|i| i as u8).collect();
        for m in [Modulate::Llvmpipe, Modulate::Nearest, Modulate::Floor] {
            for op in Blend::ALL.into_iter().chain([Blend::Xor]) {
                let want: Vec<u8> = s
                    .iter()
                    .zip(&d)
                    .map(|(&a, &b)| crate::rules::blend_bytes(op, m, a, b))
                    .collect();
                for lanes in Lanes::available() {
                    for len in [65536, 65535, 33, 17] {
                        let mut out = vec![0u8; len];
                        let done = lanes.run(Blends((op, m), &s[..len], &d[..len], &mut out));
                        let width = match lanes {
                            Lanes::Scalar => 0,
                            Lanes::Sse => 16,
                            Lanes::Avx2 => 32,
                        };
                        let expect = len / width.max(1) * width;
                        assert_eq!(done, expect, "{lanes:?} {op:?} {m:?} at {len}");
                        assert_eq!(out[..done], want[..done], "{lanes:?} {op:?} {m:?}");
                    }
                }
            }
        }
    }

    struct Chain<'a>(Modulate, &'a [u8], &'a [ChainStep<'a>], &'a mut [u8]);

    impl LaneOp for Chain<'_> {
        type Output = ();
        #[inline(always)]
        fn run(self, kernel: Kernel) {
            kernel.chain(self.0, self.1, self.2, self.3)
        }
    }

    /// A chain of products gives, on every lane width and under every multiply rule,
    /// the bytes of its blends run one after the other by the rule: every start byte
    /// against every operand byte, inverse or not, with a constant step after.
    #[test]
    fn every_lane_width_chains_products_as_the_blends() {
        let start: Vec<u8> = (0..65536u32).map(|i| (i >> 8) as u8).collect();
        let a: Vec<u8> = (0..65536u32).map(|i| i as u8).collect();
        let b: Vec<u8> = (0..65536u32).map(|i| (i * 7 + 3) as u8).collect();
        for m in [Modulate::Llvmpipe, Modulate::Nearest, Modulate::Floor] {
            for (ia, ib, c) in [(false, true, 119), (true, false, 255), (true, true, 0)] {
                let steps = [
                    ChainStep {
                        arg: StepArg::Bytes(&a),
                        inverse: ia,
                    },
                    ChainStep {
                        arg: StepArg::Bytes(&b),
                        inverse: ib,
                    },
                    ChainStep {
                        arg: StepArg::Const(c),
                        inverse: false,
                    },
                ];
                let op = |inverse| match inverse {
                    true => Blend::ModulateInverse,
                    false => Blend::Modulate,
                };
                let want: Vec<u8> = (0..start.len())
                    .map(|i| {
                        let v = crate::rules::blend_bytes(op(ia), m, a[i], start[i]);
                        let v = crate::rules::blend_bytes(op(ib), m, b[i], v);
                        crate::rules::blend_bytes(Blend::Modulate, m, c, v)
                    })
                    .collect();
                for lanes in Lanes::available() {
                    for len in [65536, 65535, 33, 17, 0] {
                        let mut out = vec![0u8; len];
                        lanes.run(Chain(m, &start[..len], &steps, &mut out));
                        assert_eq!(out, want[..len], "{lanes:?} {m:?} {ia} {ib} {c} at {len}");
                    }
                }
            }
        }
    }

    /// Every lane width looks up every index of a range of the table's rows as the
    /// table: ranges in either half, across both, within one row, of one index.
    #[test]
    fn every_lane_width_looks_up_every_byte_of_every_table() {
        // A table that is a permutation, and one with equal entries; every index of
        // the range, in an order that crosses the 16-byte rows, at lengths that leave
        // remainders.
        let perm: [u8; 256] = std::array::from_fn(|i| (i as u8).wrapping_mul(167).wrapping_add(13));
        let flat: [u8; 256] = std::array::from_fn(|i| (i / 7) as u8);
        let ranges = [
            (0, 255),
            (11, 169),
            (0, 127),
            (128, 255),
            (5, 60),
            (130, 200),
            (127, 128),
            (33, 40),
            (77, 77),
            (255, 255),
        ];
        for (lo, hi) in ranges {
            let x: Vec<u8> = (0..1000u32)
                .map(|i| (u32::from(lo) + i * 97 % (u32::from(hi - lo) + 1)) as u8)
                .collect();
            for lut in [perm, flat] {
                let table = LaneTable::new(&lut, (lo, hi));
                let want: Vec<u8> = x.iter().map(|&i| lut[usize::from(i)]).collect();
                for lanes in Lanes::available() {
                    for len in [0, 1, 15, 16, 17, 31, 32, 33, 999, 1000] {
                        let mut out = vec![0u8; len];
                        lanes.run(Lookup(&table, &x[..len], &mut out));
                        assert_eq!(out, want[..len], "{lanes:?} at {len}, range {lo}..={hi}");
                    }
                }
            }
        }
        assert_eq!(Lanes::Scalar.or_below(), Lanes::Scalar);
        assert_eq!(Lanes::Avx2.or_below(), Lanes::best());
    }
}
