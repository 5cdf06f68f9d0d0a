//! The blends' and the modulates' forms in SIMD lanes, beside the statements they
//! restate ([`blend_bytes`](super::blend_bytes), [`Modulate::mul255`]): which blends
//! the lanes compute ([`ByteOp`]), each formula's rule ([`lane_rule`]), its product on
//! 16-bit lanes, and the kernels that blend ([`blend_avx2`], [`blend_sse`]) and chain
//! products ([`chain_avx2`], [`chain_sse`]) 32 or 16 bytes at a time, in AVX2 and SSE
//! intrinsics. The kernels stay with their loops, which must inline every intrinsic
//! under the lanes' target features. The fused CPU machine (`machine::lanes`) chooses
//! the lanes and calls them; its unit tests hold every lane width to the statement on
//! every byte pair under every rule.

use super::{Blend, Modulate};

/// [`Modulate::Llvmpipe`]'s product as a [`ByteOp::Mul`] rule.
pub(crate) const RULE_LLVMPIPE: u8 = 0;
/// [`Modulate::Nearest`]'s.
pub(crate) const RULE_NEAREST: u8 = 1;
/// [`Modulate::Floor`]'s.
pub(crate) const RULE_FLOOR: u8 = 2;

/// The lanes' rule of a modulate: `None` for a measured table, which the lanes leave
/// to the scalar loop.
pub(crate) fn lane_rule(modulate: Modulate) -> Option<u8> {
    match modulate {
        Modulate::Llvmpipe => Some(RULE_LLVMPIPE),
        Modulate::Nearest => Some(RULE_NEAREST),
        Modulate::Floor => Some(RULE_FLOOR),
        Modulate::Measured(_) => None,
    }
}

/// A blend the lanes compute: `(s, d)` to a byte.
#[derive(Debug, Clone, Copy)]
pub(crate) enum ByteOp {
    Replace,
    /// `s + d`, saturating.
    Add,
    /// `s - d`, saturating.
    Subtract,
    /// `d - s`, saturating.
    ReverseSubtract,
    /// `mul255(s, d)` by the rule [`RULE_LLVMPIPE`], [`RULE_NEAREST`] or
    /// [`RULE_FLOOR`], or with `255 - s` (`inverse`).
    Mul {
        rule: u8,
        inverse: bool,
    },
    Xor,
}

impl ByteOp {
    /// The lanes' form of a blend.
    pub(crate) fn of(op: Blend, modulate: Modulate) -> Option<ByteOp> {
        let mul = |inverse| {
            Some(ByteOp::Mul {
                rule: lane_rule(modulate)?,
                inverse,
            })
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

/// `a * b / 255` on 16-bit lanes of bytes by `RULE`: llvmpipe's
/// `(ab + (ab >> 8) + 128) >> 8`; the nearest, `t = ab + 128; (t + (t >> 8)) >> 8`,
/// which is `(257 t) >> 16` (with `t = 256 q + r`, both are `(257 q + r) >> 8` unless
/// `r / 256` carries, and it cannot: `257 q + r` is an integer); the floor, `ab / 255`,
/// which is `((32897 ab) >> 16) >> 7` for every `ab < 65536`. A unit test checks each
/// on every pair of bytes.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn mul16_avx2<const RULE: u8>(
    simd: pulp::x86::V3,
    (x, y): (core::arch::x86_64::__m256i, core::arch::x86_64::__m256i),
    (half, m): (core::arch::x86_64::__m256i, core::arch::x86_64::__m256i),
) -> core::arch::x86_64::__m256i {
    let a = simd.avx2;
    let ab = a._mm256_mullo_epi16(x, y);
    match RULE {
        RULE_NEAREST => a._mm256_mulhi_epu16(a._mm256_add_epi16(ab, half), m),
        RULE_FLOOR => a._mm256_srli_epi16::<7>(a._mm256_mulhi_epu16(ab, m)),
        _ => a._mm256_srli_epi16::<8>(
            a._mm256_add_epi16(a._mm256_add_epi16(ab, a._mm256_srli_epi16::<8>(ab)), half),
        ),
    }
}

/// The multiplier of [`mul16_avx2`]'s rule.
pub(crate) const fn rule_multiplier(rule: u8) -> i16 {
    match rule {
        RULE_NEAREST => 257,
        RULE_FLOOR => 0x8081u16 as i16,
        _ => 0,
    }
}

/// [`mul16_avx2`] on SSE's 8 lanes.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn mul16_sse<const RULE: u8>(
    simd: pulp::x86::V2,
    (x, y): (core::arch::x86_64::__m128i, core::arch::x86_64::__m128i),
    (half, m): (core::arch::x86_64::__m128i, core::arch::x86_64::__m128i),
) -> core::arch::x86_64::__m128i {
    let a = simd.sse2;
    let ab = a._mm_mullo_epi16(x, y);
    match RULE {
        RULE_NEAREST => a._mm_mulhi_epu16(a._mm_add_epi16(ab, half), m),
        RULE_FLOOR => a._mm_srli_epi16::<7>(a._mm_mulhi_epu16(ab, m)),
        _ => a._mm_srli_epi16::<8>(
            a._mm_add_epi16(a._mm_add_epi16(ab, a._mm_srli_epi16::<8>(ab)), half),
        ),
    }
}

/// `$body` with `$R` the const rule of `rule` (the lanes' kernels take it as a const
/// parameter, so that each rule's constants are fixed at compile time): the one
/// dispatch on the lanes' rules.
#[cfg(target_arch = "x86_64")]
macro_rules! with_rule {
    ($rule:expr, |$R:ident| $body:expr) => {
        match $rule {
            $crate::rules::lanes::RULE_NEAREST => {
                const $R: u8 = $crate::rules::lanes::RULE_NEAREST;
                $body
            }
            $crate::rules::lanes::RULE_FLOOR => {
                const $R: u8 = $crate::rules::lanes::RULE_FLOOR;
                $body
            }
            _ => {
                const $R: u8 = $crate::rules::lanes::RULE_LLVMPIPE;
                $body
            }
        }
    };
}
#[cfg(target_arch = "x86_64")]
pub(crate) use with_rule;

/// One step of a chain of products ([`chain_avx2`], [`chain_sse`]): multiply by `arg` (by `255 - arg` where
/// `inverse`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ChainStep<'a> {
    pub(crate) arg: StepArg<'a>,
    pub(crate) inverse: bool,
}

/// A [`ChainStep`]'s operand.
#[derive(Debug, Clone, Copy)]
pub(crate) enum StepArg<'a> {
    /// One byte per texel (at least as many as the chain's).
    Bytes(&'a [u8]),
    /// The same byte for every texel.
    Const(u8),
}

impl ChainStep<'_> {
    /// The operand of texel `i`.
    #[inline(always)]
    pub(crate) fn byte(&self, i: usize) -> u8 {
        match self.arg {
            StepArg::Bytes(b) => b[i],
            StepArg::Const(c) => c,
        }
    }
}

/// The `N` bytes of `v` from `i` (which the caller keeps within `v`).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn chunk<const N: usize>(v: &[u8], i: usize) -> [u8; N] {
    let mut a = [0u8; N];
    a.copy_from_slice(&v[i..i + N]);
    a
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
        // Index steps, not zipped chunks: zipping chunks divides by their length
        // where the zip is not inlined.
        for i in (0..n).step_by($n) {
            let (xa, ya): ([u8; $n], [u8; $n]) = (chunk(s, i), chunk(d, i));
            let ($x, $y): ($ty, $ty) = (pulp::cast(xa), pulp::cast(ya));
            let r: $ty = $body;
            out[i..i + $n].copy_from_slice(&pulp::cast::<$ty, [u8; $n]>(r));
        }
        n
    }};
}

/// The byte products of [`mul16_avx2`] over `s` and `d` (of `255 - s` where
/// `INVERSE`), 32 at a time; returns how many it did. The rule and the constants are
/// fixed outside the loop.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn mul_avx2<const RULE: u8, const INVERSE: bool>(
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
    let m = simd.avx._mm256_set1_epi16(rule_multiplier(RULE));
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
            mul16_avx2::<RULE>(simd, lo, (half, m)),
            mul16_avx2::<RULE>(simd, hi, (half, m)),
        )
    })
}

/// [`ByteOp`] 32 lanes at a time (products in 16-bit lanes); returns how many bytes
/// it did.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn blend_avx2(
    simd: pulp::x86::V3,
    op: ByteOp,
    s: &[u8],
    d: &[u8],
    out: &mut [u8],
) -> usize {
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
        ByteOp::Mul { rule, inverse } => with_rule!(rule, |R| match inverse {
            false => mul_avx2::<R, false>(simd, io),
            true => mul_avx2::<R, true>(simd, io),
        }),
    }
}

/// [`mul_avx2`] on SSE's 16 bytes.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn mul_sse<const RULE: u8, const INVERSE: bool>(
    simd: pulp::x86::V2,
    io: (&[u8], &[u8], &mut [u8]),
) -> usize {
    use core::arch::x86_64::__m128i;
    let a = simd.sse2;
    let zero = a._mm_setzero_si128();
    let (half, ones) = (a._mm_set1_epi16(128), a._mm_set1_epi8(-1));
    let m = a._mm_set1_epi16(rule_multiplier(RULE));
    each_chunk!(__m128i, 16, io, |x, y| {
        let x = if INVERSE { a._mm_xor_si128(x, ones) } else { x };
        let lo = (a._mm_unpacklo_epi8(x, zero), a._mm_unpacklo_epi8(y, zero));
        let hi = (a._mm_unpackhi_epi8(x, zero), a._mm_unpackhi_epi8(y, zero));
        a._mm_packus_epi16(
            mul16_sse::<RULE>(simd, lo, (half, m)),
            mul16_sse::<RULE>(simd, hi, (half, m)),
        )
    })
}

/// [`ByteOp`] 16 lanes at a time; returns how many bytes it did.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn blend_sse(
    simd: pulp::x86::V2,
    op: ByteOp,
    s: &[u8],
    d: &[u8],
    out: &mut [u8],
) -> usize {
    use core::arch::x86_64::__m128i;
    let a = simd.sse2;
    let io = (s, d, out);
    match op {
        ByteOp::Replace => each_chunk!(__m128i, 16, io, |x, _y| x),
        ByteOp::Add => each_chunk!(__m128i, 16, io, |x, y| a._mm_adds_epu8(x, y)),
        ByteOp::Subtract => each_chunk!(__m128i, 16, io, |x, y| a._mm_subs_epu8(x, y)),
        ByteOp::ReverseSubtract => each_chunk!(__m128i, 16, io, |x, y| a._mm_subs_epu8(y, x)),
        ByteOp::Xor => each_chunk!(__m128i, 16, io, |x, y| a._mm_xor_si128(x, y)),
        ByteOp::Mul { rule, inverse } => with_rule!(rule, |R| match inverse {
            false => mul_sse::<R, false>(simd, io),
            true => mul_sse::<R, true>(simd, io),
        }),
    }
}

/// The bytes a chain of products of `start` into `out` can do `n` lanes at a time: as
/// many whole vectors as every operand has.
#[cfg(target_arch = "x86_64")]
fn chain_len(start: &[u8], steps: &[ChainStep<'_>], out: &[u8], n: usize) -> usize {
    let len = steps
        .iter()
        .fold(start.len().min(out.len()), |len, st| match st.arg {
            StepArg::Bytes(b) => len.min(b.len()),
            StepArg::Const(_) => len,
        });
    len / n * n
}

/// Defines `$chain`, a chain of products (the fused machine's `Kernel::chain`) `$n` lanes at a time by `RULE` on the token
/// `$simd` (giving how many bytes it did): vectors of `$ty`, the products by `$mul16`,
/// and the methods named unpack the low and high bytes to 16-bit lanes, take the
/// exclusive-or and pack with unsigned saturation (unpacking and packing both work
/// within 128-bit halves, so the order holds). A macro, not generic code: the
/// intrinsics differ by name and token.
#[cfg(target_arch = "x86_64")]
macro_rules! chain_lanes {
    ($chain:ident, $simd:ty, $ty:ty, $n:literal, $mul16:ident, |$t:ident| $a:expr,
     $lo:ident, $hi:ident, $xor:ident, $pack:ident) => {
        #[inline(always)]
        pub(crate) fn $chain<const RULE: u8>(
            simd: $simd,
            (start, steps, out): (&[u8], &[ChainStep<'_>], &mut [u8]),
        ) -> usize {
            let $t = simd;
            let a = $a;
            let zero: $ty = pulp::cast([0u8; $n]);
            let ones: $ty = pulp::cast([255u8; $n]);
            let half: $ty = pulp::cast([128u16; $n / 2]);
            let m: $ty = pulp::cast([rule_multiplier(RULE); $n / 2]);
            let n = chain_len(start, steps, out, $n);
            for i in (0..n).step_by($n) {
                let v: $ty = pulp::cast(chunk::<$n>(start, i));
                let (mut lo, mut hi) = (a.$lo(v, zero), a.$hi(v, zero));
                for st in steps {
                    let x: $ty = match st.arg {
                        StepArg::Bytes(b) => pulp::cast(chunk::<$n>(b, i)),
                        StepArg::Const(c) => pulp::cast([c; $n]),
                    };
                    let x = if st.inverse { a.$xor(x, ones) } else { x };
                    lo = $mul16::<RULE>(simd, (lo, a.$lo(x, zero)), (half, m));
                    hi = $mul16::<RULE>(simd, (hi, a.$hi(x, zero)), (half, m));
                }
                out[i..i + $n].copy_from_slice(&pulp::cast::<$ty, [u8; $n]>(a.$pack(lo, hi)));
            }
            n
        }
    };
}

#[cfg(target_arch = "x86_64")]
chain_lanes!(
    chain_avx2,
    pulp::x86::V3,
    core::arch::x86_64::__m256i,
    32,
    mul16_avx2,
    |s| s.avx2,
    _mm256_unpacklo_epi8,
    _mm256_unpackhi_epi8,
    _mm256_xor_si256,
    _mm256_packus_epi16
);

#[cfg(target_arch = "x86_64")]
chain_lanes!(
    chain_sse,
    pulp::x86::V2,
    core::arch::x86_64::__m128i,
    16,
    mul16_sse,
    |s| s.sse2,
    _mm_unpacklo_epi8,
    _mm_unpackhi_epi8,
    _mm_xor_si128,
    _mm_packus_epi16
);
