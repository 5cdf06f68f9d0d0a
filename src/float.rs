//! Fused32: the SGI, general and combiner programs' algorithm per texel in `f32`,
//! with no 8-bit quantization at all, on the CPU ([`Fused32::run`]) and on a GPU
//! ([`Fused32Gpu`](crate::gpu::Fused32Gpu), `shaders/fused32.wgsl`). The combiner program's is its own model's
//! ([`Fused32::of_combiner`]).
//!
//! A pass program cannot simply be run in `f32`: its integer parts *are* the 8-bit
//! stores (a shift right that rounds to a byte), so without quantization it computes
//! something else. What it computes in 8 bits is the paper's algorithm, and that is
//! what this evaluates: integer lattice indices from the codes (the same shifts and
//! successor as the programs), the random value `nran[sran[i] + tran[j] + rran[k]] /
//! 255` (exact), the weights (linear or SCURVE, `fracshift` or exact) and the eight
//! weighted corners in `f32`. Its error against the f64
//! [`PaperModel`](crate::reference::PaperModel) is a few `f32` roundings (tested: under
//! 1e-5 of full scale), against the 8-bit programs' half an LSB and more: the speed and
//! the accuracy the paper's framebuffers gave up.

use crate::lattice::{Hash, Interp, LatticeTables, WeightScale};
use crate::pass::Image;
use crate::programs::sgi::SgiOptions;
use crate::ProgramError;
use crate::{FixedPoint, Result};
use bytemuck::{Pod, Zeroable};

/// The algorithm's parameters, and its tables as the `f32` evaluation reads them.
#[derive(Debug, Clone, PartialEq)]
pub struct Fused32 {
    format: FixedPoint,
    tables: LatticeTables,
    /// The component tables the hash reads: the sum's or the exclusive-or's.
    components: [[u8; 256]; 3],
    hash: Hash,
    /// The high corner's weight per coordinate code.
    weights: [f32; 256],
    /// The combiner program's corner value per lattice point instead of the hash
    /// ([`Fused32::of_combiner`]): `tex_corranran` of the integer parts `(i, j, k)` at
    /// `(i << 2 b_i) | (j << b_i) | k`.
    corners: Option<Vec<f32>>,
}

impl Fused32 {
    /// The algorithm with the given split, tables, weight scaling and interpolation.
    pub fn new(
        format: FixedPoint,
        tables: LatticeTables,
        scale: WeightScale,
        interp: Interp,
    ) -> Self {
        let weights = std::array::from_fn(|c| {
            interp.weight(scale.weight(format, format.frac_part(c as u8))) as f32
        });
        Self {
            format,
            components: tables.components().map(|c| *c),
            tables,
            weights,
            hash: Hash::Sum,
            corners: None,
        }
    }

    /// The f32 algorithm a program names ([`NoiseProgram::float32`](crate::programs::NoiseProgram::float32)).
    pub fn of(algorithm: &crate::programs::Fused32Of) -> Self {
        match algorithm {
            crate::programs::Fused32Of::Sgi(o) => Self::of_sgi(o),
            crate::programs::Fused32Of::Combiner(o) => Self::of_combiner(o),
        }
    }

    /// The algorithm of the combiner program built with `options` (its own model,
    /// [`CombinerModel`](crate::reference::CombinerModel)): each corner's value is the
    /// model's `tex_corranran` of the corner's integer parts (successors wrapping at
    /// `2^b_i`, as the program's), tabulated once over the lattice, since its bit tests
    /// of an 8-bit `tex_corran` are the algorithm's own integer step; the weights
    /// (`f / (2^b_f - 1)`, linear or SCURVE) and the sum in `f32`. The eight-stage
    /// program's axis-major bit order where `options.stages` is 8.
    pub fn of_combiner(options: &crate::programs::combiner::CombinerOptions) -> Self {
        use crate::reference::{BitOrder, CombinerModel};
        let f = options.format;
        let order = if options.stages == crate::pass::combiner::Combiner::MAX_STAGES {
            BitOrder::AxisMajor
        } else {
            BitOrder::Interleaved
        };
        let model = CombinerModel::new(f, options.tables.clone(), options.interp).with_order(order);
        let bi = f.int_bits();
        let cells = 1u32 << bi;
        let corners = (0..cells.pow(3))
            .map(|n| {
                let ints = [n >> (2 * bi), n >> bi, n].map(|v| (v & (cells - 1)) as u8);
                model.corranran(ints) as f32
            })
            .collect();
        Self {
            corners: Some(corners),
            ..Self::new(
                f,
                LatticeTables::default(),
                WeightScale::Fracshift,
                options.interp,
            )
        }
    }

    /// The corner table of the combiner program's algorithm, if this is it.
    pub fn corners(&self) -> Option<&[f32]> {
        self.corners.as_deref()
    }

    /// The same algorithm with the sum or the exclusive-or hash.
    pub fn with_hash(mut self, hash: Hash) -> Self {
        self.hash = hash;
        self.components = match hash {
            Hash::Sum => self.tables.components().map(|c| *c),
            Hash::Xor => self.tables.xor_components(),
        };
        self
    }

    /// The algorithm of the SGI (and general) program built with `options`.
    pub fn of_sgi(options: &SgiOptions) -> Self {
        Self::new(
            options.format,
            options.tables.clone(),
            options.weights,
            options.interp,
        )
        .with_hash(options.hash)
    }

    /// The noise in [0, 1] at the point with codes `codes` (s, t, r).
    #[inline]
    pub fn eval_codes(&self, codes: [u8; 3]) -> f32 {
        let bf = self.format.frac_bits();
        if let Some(corners) = &self.corners {
            let bi = self.format.int_bits();
            let wrap = (1u32 << bi) - 1;
            let mut sum = 0.0f32;
            for k in 0..8u32 {
                let mut index = 0usize;
                let mut w = 1.0f32;
                for (a, &c) in codes.iter().enumerate() {
                    let hi = k >> a & 1;
                    let i = ((u32::from(c) >> bf) + hi) & wrap;
                    index = index << bi | i as usize;
                    let u = self.weights[usize::from(c)];
                    w *= if hi == 1 { u } else { 1.0 - u };
                }
                sum += corners[index] * w;
            }
            return sum;
        }
        let ran = &self.components;
        let xor = self.hash == Hash::Xor;
        let mut sum = 0.0f32;
        for k in 0..8u32 {
            let mut index = 0usize;
            let mut w = 1.0f32;
            for a in 0..3 {
                let hi = k >> a & 1;
                let c = u32::from(codes[a]);
                let i = ((c >> bf) + hi).min(255) as usize;
                let r = usize::from(ran[a][i]);
                // The sum saturates as the additive blend does (tables above 85).
                index = if xor { index ^ r } else { (index + r).min(255) };
                let u = self.weights[codes[a] as usize];
                w *= if hi == 1 { u } else { 1.0 - u };
            }
            sum += f32::from(self.tables.nran[index]) / 255.0 * w;
        }
        sum
    }

    /// The noise of every texel of a program's inputs ([`codes_of`]), on `threads`
    /// threads.
    pub fn run(&self, inputs: &[&Image], threads: usize) -> Result<Vec<f32>> {
        let codes = codes_of(inputs)?;
        let mut out = vec![0f32; codes.len()];
        let threads = threads.clamp(1, crate::machine::MAX_THREADS);
        let chunk = codes.len().div_ceil(threads).max(1);
        let work: Vec<_> = out.chunks_mut(chunk).zip(codes.chunks(chunk)).collect();
        crate::machine::parallel(work, threads, |(o, c)| {
            for (o, &c) in o.iter_mut().zip(c) {
                *o = self.eval_codes(c);
            }
        });
        Ok(out)
    }

    /// The host bytes [`Fused32::run`] allocates for `texels` texels: their codes and
    /// their values.
    pub fn memory_bytes(texels: usize) -> u64 {
        (texels * (3 + 4)) as u64
    }

    /// The uniforms of [`Fused32Gpu`](crate::gpu::Fused32Gpu)'s shader.
    pub fn params(&self, general: bool) -> Fused32Params {
        let pack = |t: &[u8]| -> Vec<[u32; 4]> {
            t.chunks_exact(4)
                .map(|c| [0, 1, 2, 3].map(|i| u32::from(c[i])))
                .collect()
        };
        let mut ran = [[0u32; 4]; 192];
        for (a, t) in self.components.iter().enumerate() {
            ran[64 * a..64 * (a + 1)].copy_from_slice(&pack(t));
        }
        let mut nran = [[0u32; 4]; 64];
        nran.copy_from_slice(&pack(&self.tables.nran));
        Fused32Params {
            weights: std::array::from_fn(|i| std::array::from_fn(|j| self.weights[4 * i + j])),
            ran,
            nran,
            info: [
                self.format.frac_bits(),
                u32::from(general),
                u32::from(self.hash == Hash::Xor),
                u32::from(self.corners.is_some()),
            ],
        }
    }
}

/// The coordinate codes (s, t, r) of each texel of a program's inputs: the R of three
/// images (the SGI program's `tex_s`, `tex_t`, `tex_r`) or R, G and B of one (the
/// general program's `solid_map`). [`ProgramError::InputCount`] otherwise.
pub fn codes_of(inputs: &[&Image]) -> Result<Vec<[u8; 3]>> {
    match inputs {
        [one] => Ok(one
            .rgba()
            .chunks_exact(4)
            .map(|t| [t[0], t[1], t[2]])
            .collect()),
        [s, t, r] => {
            for i in [t, r] {
                if (i.width(), i.height()) != (s.width(), s.height()) {
                    return Err(ProgramError::SizeMismatch {
                        a_width: s.width(),
                        a_height: s.height(),
                        b_width: i.width(),
                        b_height: i.height(),
                    }
                    .into());
                }
            }
            Ok(s.rgba()
                .chunks_exact(4)
                .zip(t.rgba().chunks_exact(4))
                .zip(r.rgba().chunks_exact(4))
                .map(|((a, b), c)| [a[0], b[0], c[0]])
                .collect())
        }
        _ => Err(ProgramError::InputCount {
            expected: 3,
            got: inputs.len(),
            names: "tex_s, tex_t, tex_r (or one RGB solid_map)".into(),
        }
        .into()),
    }
}

/// The uniforms of `shaders/fused32.wgsl`, defined here once; the test
/// `float32_params_match_the_wgsl` compares the fields with naga's layout.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct Fused32Params {
    /// The high corner's weight per code (`weights: array<vec4<f32>, 64>`).
    pub weights: [[f32; 4]; 64],
    /// `sran`, `tran`, `rran` (`ran: array<vec4<u32>, 192>`).
    pub ran: [[u32; 4]; 192],
    /// `nran` (`nran: array<vec4<u32>, 64>`).
    pub nran: [[u32; 4]; 64],
    /// `b_f`, 1 for one RGB input, 1 for the exclusive-or hash, 1 for the combiner
    /// program's corner table (`info: vec4<u32>`).
    pub info: [u32; 4],
}

impl Fused32Params {
    /// `(name, WGSL type, byte offset)` of every field, for the layout test.
    pub fn fields() -> [(&'static str, &'static str, usize); 4] {
        use std::mem::offset_of;
        [
            (
                "weights",
                "array<vec4<f32>, 64>",
                offset_of!(Fused32Params, weights),
            ),
            (
                "ran",
                "array<vec4<u32>, 192>",
                offset_of!(Fused32Params, ran),
            ),
            (
                "nran",
                "array<vec4<u32>, 64>",
                offset_of!(Fused32Params, nran),
            ),
            ("info", "vec4<u32>", offset_of!(Fused32Params, info)),
        ]
    }
}
