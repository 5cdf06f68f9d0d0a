//! The fused CPU machine's SIMD lanes, chosen at run time ([`Lanes`]).
//!
//! A plan's per-texel work is byte blends, which the compiler vectorizes once the loops
//! are compiled for the instruction set, and lookups in 256-entry tables of bytes,
//! which it cannot: a gather is one load per texel. [`Lanes::run`] runs a closure
//! compiled for the lanes asked for (through `pulp`, safe code on a token that proves
//! the CPU has them), and [`Kernel::lookup`] looks up 32 bytes at once (16 on SSE)
//! with no gather: the table is cut into 16 rows of 16 bytes, and for row `j` a
//! `pshufb` picks by the index's low four bits from lanes whose index lies in row `j`
//! (the index minus `16 j`, saturating-added to `0x70`, keeps its low bits there and
//! has its high bit set everywhere else, where `pshufb` gives 0). Every path gives
//! the same bytes: a lookup is exact on each, and the blends are the same integer
//! arithmetic.

use crate::fb::Modulate;
use crate::pass::Blend;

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
    /// and the caller blends the rest by the scalar rule ([`crate::fb::blend_bytes`]).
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

    /// `out[i] = lut[x[i]]` for every `i` of the shorter of `x` and `out`.
    #[inline(always)]
    pub(crate) fn lookup(self, lut: &[u8; 256], x: &[u8], out: &mut [u8]) {
        let done = match self {
            Kernel::Scalar => 0,
            #[cfg(target_arch = "x86_64")]
            Kernel::Sse(simd) => lookup_sse(simd, lut, x, out),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2(simd) => lookup_avx2(simd, lut, x, out),
        };
        for (o, &i) in out[done..].iter_mut().zip(&x[done..]) {
            *o = lut[usize::from(i)];
        }
    }
}

/// A blend the lanes compute: `(s, d)` to a byte.
#[derive(Debug, Clone, Copy)]
enum ByteOp {
    Replace,
    /// `s + d`, saturating.
    Add,
    /// `s - d`, saturating.
    Subtract,
    /// `d - s`, saturating.
    ReverseSubtract,
    /// `mul255(s, d)`, or with `255 - s` (`inverse`).
    Mul {
        nearest: bool,
        inverse: bool,
    },
    Xor,
}

impl ByteOp {
    /// The lanes' form of a blend, where they have one (`Modulate::Floor`'s divide
    /// has none: it stays scalar).
    fn of(op: Blend, modulate: Modulate) -> Option<ByteOp> {
        let mul = |inverse| match modulate {
            Modulate::Llvmpipe => Some(ByteOp::Mul {
                nearest: false,
                inverse,
            }),
            Modulate::Nearest => Some(ByteOp::Mul {
                nearest: true,
                inverse,
            }),
            Modulate::Floor => None,
        };
        match op {
            Blend::Replace => Some(ByteOp::Replace),
            Blend::Add => Some(ByteOp::Add),
            Blend::Subtract => Some(ByteOp::Subtract),
            Blend::ReverseSubtract => Some(ByteOp::ReverseSubtract),
            Blend::Modulate => mul(false),
            Blend::ModulateInverse => mul(true),
            Blend::Xor => Some(ByteOp::Xor),
        }
    }
}

/// The loop of a lane blend: `$body` of the vectors `$x` and `$y` (of type `$ty`,
/// `$n` bytes) of `s` and `d` into `out`, chunk by chunk; gives how many bytes it did.
/// A macro, not a closure: a closure is compiled without the lanes' target features,
/// and the intrinsics in it would stay calls.
#[cfg(target_arch = "x86_64")]
macro_rules! each_chunk {
    ($ty:ty, $n:literal, $io:expr, |$x:ident, $y:ident| $body:expr) => {{
        let (s, d, out): (&[u8], &[u8], &mut [u8]) = $io;
        let n = s.len().min(d.len()).min(out.len()) / $n * $n;
        for ((sc, dc), oc) in s[..n]
            .chunks_exact($n)
            .zip(d[..n].chunks_exact($n))
            .zip(out[..n].chunks_exact_mut($n))
        {
            let (mut xa, mut ya) = ([0u8; $n], [0u8; $n]);
            xa.copy_from_slice(sc);
            ya.copy_from_slice(dc);
            let ($x, $y): ($ty, $ty) = (pulp::cast(xa), pulp::cast(ya));
            let r: $ty = $body;
            oc.copy_from_slice(&pulp::cast::<$ty, [u8; $n]>(r));
        }
        n
    }};
}

/// `a * b / 255` on 16-bit lanes of bytes: llvmpipe's `(ab + (ab >> 8) + 128) >> 8`
/// or the nearest, `t = ab + 128; (t + (t >> 8)) >> 8` (at most 65 407: no wrap).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn mul16_avx2<const NEAREST: bool>(
    simd: pulp::x86::V3,
    (x, y): (core::arch::x86_64::__m256i, core::arch::x86_64::__m256i),
    half: core::arch::x86_64::__m256i,
) -> core::arch::x86_64::__m256i {
    let a = simd.avx2;
    let ab = a._mm256_mullo_epi16(x, y);
    let t = if NEAREST {
        let t = a._mm256_add_epi16(ab, half);
        a._mm256_add_epi16(t, a._mm256_srli_epi16::<8>(t))
    } else {
        a._mm256_add_epi16(a._mm256_add_epi16(ab, a._mm256_srli_epi16::<8>(ab)), half)
    };
    a._mm256_srli_epi16::<8>(t)
}

/// The byte products of [`mul16_avx2`] over `s` and `d` (of `255 - s` where
/// `INVERSE`), 32 at a time; returns how many it did. The rule and the constants are
/// fixed outside the loop.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn mul_avx2<const NEAREST: bool, const INVERSE: bool>(
    simd: pulp::x86::V3,
    io: (&[u8], &[u8], &mut [u8]),
) -> usize {
    use core::arch::x86_64::__m256i;
    let a = simd.avx2;
    let zero = simd.avx._mm256_setzero_si256();
    let (half, ones) = (
        simd.avx._mm256_set1_epi16(128),
        simd.avx._mm256_set1_epi8(-1),
    );
    each_chunk!(__m256i, 32, io, |x, y| {
        let x = if INVERSE {
            a._mm256_xor_si256(x, ones)
        } else {
            x
        };
        // Unpacking and packing both work within 128-bit halves: the order holds.
        let lo = (
            a._mm256_unpacklo_epi8(x, zero),
            a._mm256_unpacklo_epi8(y, zero),
        );
        let hi = (
            a._mm256_unpackhi_epi8(x, zero),
            a._mm256_unpackhi_epi8(y, zero),
        );
        a._mm256_packus_epi16(
            mul16_avx2::<NEAREST>(simd, lo, half),
            mul16_avx2::<NEAREST>(simd, hi, half),
        )
    })
}

/// [`ByteOp`] 32 lanes at a time (products in 16-bit lanes); returns how many bytes
/// it did.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn blend_avx2(simd: pulp::x86::V3, op: ByteOp, s: &[u8], d: &[u8], out: &mut [u8]) -> usize {
    use core::arch::x86_64::__m256i;
    let a = simd.avx2;
    let io = (s, d, out);
    match op {
        ByteOp::Replace => each_chunk!(__m256i, 32, io, |x, _y| x),
        ByteOp::Add => each_chunk!(__m256i, 32, io, |x, y| a._mm256_adds_epu8(x, y)),
        ByteOp::Subtract => each_chunk!(__m256i, 32, io, |x, y| a._mm256_subs_epu8(x, y)),
        ByteOp::ReverseSubtract => {
            each_chunk!(__m256i, 32, io, |x, y| a._mm256_subs_epu8(y, x))
        }
        ByteOp::Xor => each_chunk!(__m256i, 32, io, |x, y| a._mm256_xor_si256(x, y)),
        ByteOp::Mul { nearest, inverse } => match (nearest, inverse) {
            (false, false) => mul_avx2::<false, false>(simd, io),
            (false, true) => mul_avx2::<false, true>(simd, io),
            (true, false) => mul_avx2::<true, false>(simd, io),
            (true, true) => mul_avx2::<true, true>(simd, io),
        },
    }
}

/// [`mul16_avx2`] on SSE's 8 lanes.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn mul16_sse<const NEAREST: bool>(
    simd: pulp::x86::V2,
    (x, y): (core::arch::x86_64::__m128i, core::arch::x86_64::__m128i),
    half: core::arch::x86_64::__m128i,
) -> core::arch::x86_64::__m128i {
    let a = simd.sse2;
    let ab = a._mm_mullo_epi16(x, y);
    let t = if NEAREST {
        let t = a._mm_add_epi16(ab, half);
        a._mm_add_epi16(t, a._mm_srli_epi16::<8>(t))
    } else {
        a._mm_add_epi16(a._mm_add_epi16(ab, a._mm_srli_epi16::<8>(ab)), half)
    };
    a._mm_srli_epi16::<8>(t)
}

/// [`mul_avx2`] on SSE's 16 bytes.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn mul_sse<const NEAREST: bool, const INVERSE: bool>(
    simd: pulp::x86::V2,
    io: (&[u8], &[u8], &mut [u8]),
) -> usize {
    use core::arch::x86_64::__m128i;
    let a = simd.sse2;
    let zero = a._mm_setzero_si128();
    let (half, ones) = (a._mm_set1_epi16(128), a._mm_set1_epi8(-1));
    each_chunk!(__m128i, 16, io, |x, y| {
        let x = if INVERSE { a._mm_xor_si128(x, ones) } else { x };
        let lo = (a._mm_unpacklo_epi8(x, zero), a._mm_unpacklo_epi8(y, zero));
        let hi = (a._mm_unpackhi_epi8(x, zero), a._mm_unpackhi_epi8(y, zero));
        a._mm_packus_epi16(
            mul16_sse::<NEAREST>(simd, lo, half),
            mul16_sse::<NEAREST>(simd, hi, half),
        )
    })
}

/// [`ByteOp`] 16 lanes at a time; returns how many bytes it did.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn blend_sse(simd: pulp::x86::V2, op: ByteOp, s: &[u8], d: &[u8], out: &mut [u8]) -> usize {
    use core::arch::x86_64::__m128i;
    let a = simd.sse2;
    let io = (s, d, out);
    match op {
        ByteOp::Replace => each_chunk!(__m128i, 16, io, |x, _y| x),
        ByteOp::Add => each_chunk!(__m128i, 16, io, |x, y| a._mm_adds_epu8(x, y)),
        ByteOp::Subtract => each_chunk!(__m128i, 16, io, |x, y| a._mm_subs_epu8(x, y)),
        ByteOp::ReverseSubtract => each_chunk!(__m128i, 16, io, |x, y| a._mm_subs_epu8(y, x)),
        ByteOp::Xor => each_chunk!(__m128i, 16, io, |x, y| a._mm_xor_si128(x, y)),
        ByteOp::Mul { nearest, inverse } => match (nearest, inverse) {
            (false, false) => mul_sse::<false, false>(simd, io),
            (false, true) => mul_sse::<false, true>(simd, io),
            (true, false) => mul_sse::<true, false>(simd, io),
            (true, true) => mul_sse::<true, true>(simd, io),
        },
    }
}

/// The lookup 32 lanes at a time; returns how many bytes it did.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn lookup_avx2(simd: pulp::x86::V3, lut: &[u8; 256], x: &[u8], out: &mut [u8]) -> usize {
    use core::arch::x86_64::__m256i;
    let rows: [__m256i; 16] = std::array::from_fn(|j| {
        let row: [u8; 16] = std::array::from_fn(|i| lut[16 * j + i]);
        pulp::cast([row, row])
    });
    let (sixteen, bias) = (
        simd.avx._mm256_set1_epi8(16),
        simd.avx._mm256_set1_epi8(0x70),
    );
    let n = x.len().min(out.len()) / 32 * 32;
    for (xs, os) in x[..n].chunks_exact(32).zip(out[..n].chunks_exact_mut(32)) {
        let mut bytes = [0u8; 32];
        bytes.copy_from_slice(xs);
        let mut index: __m256i = pulp::cast(bytes);
        let mut acc = simd.avx._mm256_setzero_si256();
        for row in &rows {
            let pick = simd.avx2._mm256_adds_epu8(index, bias);
            acc = simd
                .avx2
                ._mm256_or_si256(acc, simd.avx2._mm256_shuffle_epi8(*row, pick));
            index = simd.avx2._mm256_sub_epi8(index, sixteen);
        }
        os.copy_from_slice(&pulp::cast::<__m256i, [u8; 32]>(acc));
    }
    n
}

/// The lookup 16 lanes at a time; returns how many bytes it did.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn lookup_sse(simd: pulp::x86::V2, lut: &[u8; 256], x: &[u8], out: &mut [u8]) -> usize {
    use core::arch::x86_64::__m128i;
    let rows: [__m128i; 16] = std::array::from_fn(|j| {
        let row: [u8; 16] = std::array::from_fn(|i| lut[16 * j + i]);
        pulp::cast(row)
    });
    let (sixteen, bias) = (simd.sse2._mm_set1_epi8(16), simd.sse2._mm_set1_epi8(0x70));
    let n = x.len().min(out.len()) / 16 * 16;
    for (xs, os) in x[..n].chunks_exact(16).zip(out[..n].chunks_exact_mut(16)) {
        let mut bytes = [0u8; 16];
        bytes.copy_from_slice(xs);
        let mut index: __m128i = pulp::cast(bytes);
        let mut acc = simd.sse2._mm_setzero_si128();
        for row in &rows {
            let pick = simd.sse2._mm_adds_epu8(index, bias);
            acc = simd
                .sse2
                ._mm_or_si128(acc, simd.ssse3._mm_shuffle_epi8(*row, pick));
            index = simd.sse2._mm_sub_epi8(index, sixteen);
        }
        os.copy_from_slice(&pulp::cast::<__m128i, [u8; 16]>(acc));
    }
    n
}

#[cfg(test)]
mod tests {
    use super::{Kernel, LaneOp, Lanes};
    use crate::fb::Modulate;
    use crate::pass::Blend;

    struct Lookup<'a>(&'a [u8; 256], &'a [u8], &'a mut [u8]);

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
    /// rule's byte on every lane width (a prefix on the lanes; `Floor` none).
    #[test]
    fn every_lane_width_blends_every_pair_as_the_rule() {
        let s: Vec<u8> = (0..65536u32).map(|i| (i >> 8) as u8).collect();
        let d: Vec<u8> = (0..65536u32).map(|i| i as u8).collect();
        for m in [Modulate::Llvmpipe, Modulate::Nearest, Modulate::Floor] {
            for op in Blend::ALL.into_iter().chain([Blend::Xor]) {
                let want: Vec<u8> = s
                    .iter()
                    .zip(&d)
                    .map(|(&a, &b)| crate::fb::blend_bytes(op, m, a, b))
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
                        let expect = if m == Modulate::Floor
                            && matches!(op, Blend::Modulate | Blend::ModulateInverse)
                        {
                            0
                        } else {
                            len / width.max(1) * width
                        };
                        assert_eq!(done, expect, "{lanes:?} {op:?} {m:?} at {len}");
                        assert_eq!(out[..done], want[..done], "{lanes:?} {op:?} {m:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn every_lane_width_looks_up_every_byte_of_every_table() {
        // A table that is a permutation, and one with equal entries; every index, in
        // an order that crosses the 16-byte rows, at lengths that leave remainders.
        let perm: [u8; 256] = std::array::from_fn(|i| (i as u8).wrapping_mul(167).wrapping_add(13));
        let flat: [u8; 256] = std::array::from_fn(|i| (i / 7) as u8);
        let x: Vec<u8> = (0..1000u32).map(|i| (i * 97 % 256) as u8).collect();
        for lut in [perm, flat] {
            let want: Vec<u8> = x.iter().map(|&i| lut[usize::from(i)]).collect();
            for lanes in Lanes::available() {
                for len in [0, 1, 15, 16, 17, 31, 32, 33, 999, 1000] {
                    let mut out = vec![0u8; len];
                    lanes.run(Lookup(&lut, &x[..len], &mut out));
                    assert_eq!(out, want[..len], "{lanes:?} at {len}");
                }
            }
        }
        assert_eq!(Lanes::Scalar.or_below(), Lanes::Scalar);
        assert_eq!(Lanes::Avx2.or_below(), Lanes::best());
    }
}
