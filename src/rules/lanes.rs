//! The blends' and the modulates' forms in SIMD lanes, beside the statements they
//! restate ([`blend_bytes`](super::blend_bytes), [`Modulate::mul255`]): which blends
//! the lanes compute ([`ByteOp`]), each formula's rule ([`lane_rule`]) and its
//! product on 16-bit lanes in AVX2 and SSE intrinsics. The fused CPU machine's loops
//! (`machine::lanes`) run them; their unit tests hold every lane width to the
//! statement on every byte pair under every rule.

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
