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

    struct Lookup<'a>(&'a [u8; 256], &'a [u8], &'a mut [u8]);

    impl LaneOp for Lookup<'_> {
        type Output = ();
        #[inline(always)]
        fn run(self, kernel: Kernel) {
            kernel.lookup(self.0, self.1, self.2)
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
