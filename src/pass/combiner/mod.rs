//! NV_register_combiners as the paper's section 5 uses them, and the arithmetic the
//! model assumes for them.
//!
//! A [`Combiner`] is the state of the register combiners for one pass: two constant
//! colours, up to [`Combiner::MAX_STAGES`] general [`Stage`]s (two per pass on the
//! GeForce2, eight on the GeForce3) and the [`FinalCombiner`]. Each general stage has
//! an RGB and an alpha [`Portion`]: four [`Input`]s A, B, C, D read from
//! [`Reg`]isters through an input [`Mapping`], and three outputs A*B, C*D and either
//! A*B + C*D or the mux (`spare0.a >= 0.5 ? C*D : A*B`), A*B and C*D optionally dot
//! products of the RGB (the paper's "and even a dot product"), each written to a register
//! or discarded, after a bias of -1/2 (or none) and a [`Scale`], clamped to [-1, 1].
//!
//! # The arithmetic (the model's assumption)
//!
//! NV_texture_shader documents the combiners' precision as 9-bit signed fixed point:
//! a value is `n / 255` for an integer `n` in [-256, 255]. How the hardware rounded
//! products and the -1/2 bias is not public, so this model states its own, and every
//! machine computes it in integers (the soft machine here, the GPU in
//! `shaders/combiner.wgsl`), so they agree to the byte on every adapter:
//!
//! - a register holds `n`; a texture or constant byte `u` is `n = u`;
//! - a product is the nearest value on the grid, `round(a * b / 255)`: never a tie,
//!   since 255 is odd ([`product`]); a dot product sums three such products;
//! - the bias and scale are applied in half-LSB units and the extra bit dropped by an
//!   arithmetic shift, so a result half-way between two grid values goes toward -inf:
//!   `floor(scale * (v - 255/2))`. Only bias -1/2 with scale 1 and scale 1/2 can land
//!   half-way ([`output`]). With this rule the paper's shift-left routine is exact:
//!   `u - 1/2` stores `u - 128`, so `2 (u - 128) = (u << 1) & 255`;
//! - the half-bias mappings are `max(0, e) - 128` and `127 - max(0, e)` by the same
//!   rule; the others are exact ([`map_input`]);
//! - the outputs clamp to [-255, 255]; the final combiner's to [0, 255], which is the
//!   stored byte: `n / 255` stores as `n` under every rule set of [`crate::rules`].
//!
//! # Packed luminance (section 6.1's proposal)
//!
//! With [`Combiner::packed`] the combiners work on one scalar per register instead,
//! the paper's "packed luminance conversion to the input and output of the register
//! combiners": unsigned 16.8 fixed point of the 8-bit code, `L` in `[0, 2^24 - 1]`
//! with value `L / 65280`, so a byte `u` is `256 u` exactly and 1 is `65280`. The
//! integer part (16 bits) leaves headroom above 1 for sums; the fraction (8 bits)
//! keeps what an 8-bit framebuffer rounds away. Every machine computes it in integers
//! ([`packed_product`], and `packed_product` in `shaders/combiner.wgsl`):
//!
//! - a texture or constant register's RGB reads as `R << 16 | G << 8 | B` (the
//!   paper's input mapping), its alpha as `256 A` and its blue as `256 B` (how an
//!   8-bit luminance image enters); a spare register holds a scalar, read alike by
//!   every part;
//! - unsigned identity, and unsigned invert `max(65280 - L, 0)`; no other mapping,
//!   bias, mux, dot product or alpha portion (a typed error);
//! - a product is `floor((a b + 32640) / 65280)`, the nearest 16.8 value (ties up);
//!   sums and scales saturate at `2^24 - 1`, scale 1/2 rounds down;
//! - the final combiner's RGB is packed out as `R = L >> 16`, `G = (L >> 8) & 255`,
//!   `B = L & 255` (so G is the 8-bit code and B its fraction), alpha as
//!   `min(L >> 8, 255)` of its G input.

pub use crate::rules::combiner::{
    map_input, output, pack, packed_map, packed_product, packed_scale, product, Mapping, Scale,
    PACKED_MAX, PACKED_ONE,
};
pub(crate) use crate::rules::combiner::{
    map_input_wgsl, output_wgsl, packed_map_wgsl, packed_scale_wgsl, product_wgsl,
};
use crate::ProgramError;
use crate::Result;

pub(crate) mod walk;

#[cfg(test)]
pub(crate) mod tests;

/// A combiner register.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reg {
    /// Always 0 (with [`Mapping::UnsignedInvert`], the paper's "one").
    Zero,
    /// Constant colour 0 (of the stage, where it has its own).
    Constant0,
    /// Constant colour 1.
    Constant1,
    /// The texel of texture unit 0 (read/write).
    Texture0,
    /// The texel of texture unit 1 (read/write; 0 where the draw binds none).
    Texture1,
    /// Scratch register 0: its alpha starts as texture 0's, its RGB as 0.
    Spare0,
    /// Scratch register 1: starts as 0.
    Spare1,
}

impl Reg {
    /// Every register, in the order of their codes.
    pub const ALL: [Reg; 7] = [
        Reg::Zero,
        Reg::Constant0,
        Reg::Constant1,
        Reg::Texture0,
        Reg::Texture1,
        Reg::Spare0,
        Reg::Spare1,
    ];

    /// Whether a stage may write it.
    pub fn writable(self) -> bool {
        matches!(
            self,
            Reg::Texture0 | Reg::Texture1 | Reg::Spare0 | Reg::Spare1
        )
    }
}

/// Which components of a register an input reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Part {
    /// Its RGB (RGB portion only).
    Rgb,
    /// Its alpha, on every component.
    Alpha,
    /// Its blue (alpha portion only: the paper's `texture0[b]`).
    Blue,
}

/// One input: a register, the part read, the mapping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Input {
    /// The register.
    pub reg: Reg,
    /// The components read.
    pub part: Part,
    /// The mapping.
    pub mapping: Mapping,
}

impl Default for Input {
    /// Zero.
    fn default() -> Self {
        Self::ZERO
    }
}

impl Input {
    /// 0.
    pub const ZERO: Input = Input {
        reg: Reg::Zero,
        part: Part::Rgb,
        mapping: Mapping::UnsignedIdentity,
    };
    /// 1: zero through unsigned invert.
    pub const ONE: Input = Input {
        reg: Reg::Zero,
        part: Part::Rgb,
        mapping: Mapping::UnsignedInvert,
    };

    /// A register's RGB, unsigned identity.
    pub fn rgb(reg: Reg) -> Self {
        Self {
            reg,
            part: Part::Rgb,
            mapping: Mapping::UnsignedIdentity,
        }
    }

    /// A register's alpha, unsigned identity.
    pub fn alpha(reg: Reg) -> Self {
        Self {
            part: Part::Alpha,
            ..Self::rgb(reg)
        }
    }

    /// A register's blue (alpha portion), unsigned identity.
    pub fn blue(reg: Reg) -> Self {
        Self {
            part: Part::Blue,
            ..Self::rgb(reg)
        }
    }

    /// The same input through another mapping.
    pub fn map(self, mapping: Mapping) -> Self {
        Self { mapping, ..self }
    }

    /// The constant 1 as the alpha portion reads it.
    pub fn one_alpha() -> Self {
        Self {
            part: Part::Alpha,
            ..Self::ONE
        }
    }
}

/// The third output of a portion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Third {
    /// `A*B + C*D`.
    #[default]
    Sum,
    /// `spare0.a >= 0.5 ? C*D : A*B`.
    Mux,
}

/// The RGB or alpha portion of a general stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Portion {
    /// Input A.
    pub a: Input,
    /// Input B.
    pub b: Input,
    /// Input C.
    pub c: Input,
    /// Input D.
    pub d: Input,
    /// Where A*B goes (`None`: discarded).
    pub ab: Option<Reg>,
    /// Where C*D goes.
    pub cd: Option<Reg>,
    /// Where the sum or mux goes.
    pub third: Option<Reg>,
    /// Sum or mux.
    pub kind: Third,
    /// A*B is the dot product of A's and B's RGB, on every component (RGB portion
    /// only).
    pub dot_ab: bool,
    /// C*D is the dot product of C's and D's RGB (RGB portion only).
    pub dot_cd: bool,
    /// Bias by -1/2 before the scale.
    pub bias_half: bool,
    /// The scale.
    pub scale: Scale,
}

impl Portion {
    /// `out = A * B` (scale 1, no bias).
    pub fn product(a: Input, b: Input, out: Reg) -> Self {
        Self {
            a,
            b,
            ab: Some(out),
            ..Self::default()
        }
    }

    /// `out = A * B + C * D`.
    pub fn sum(a: Input, b: Input, c: Input, d: Input, out: Reg) -> Self {
        Self {
            a,
            b,
            c,
            d,
            third: Some(out),
            ..Self::default()
        }
    }

    /// `out = spare0.a >= 0.5 ? C * D : A * B`.
    pub fn mux(a: Input, b: Input, c: Input, d: Input, out: Reg) -> Self {
        Self {
            kind: Third::Mux,
            ..Self::sum(a, b, c, d, out)
        }
    }

    /// The same portion with bias -1/2 (or not) and a scale.
    pub fn with(self, bias_half: bool, scale: Scale) -> Self {
        Self {
            bias_half,
            scale,
            ..self
        }
    }

    fn inputs(&self) -> [Input; 4] {
        [self.a, self.b, self.c, self.d]
    }

    /// Where A*B, C*D and the third output go (`None`: discarded).
    pub fn outputs(&self) -> [Option<Reg>; 3] {
        [self.ab, self.cd, self.third]
    }
}

/// One general combiner stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Stage {
    /// The RGB portion.
    pub rgb: Portion,
    /// The alpha portion.
    pub alpha: Portion,
    /// The stage's own constant colours (NV_register_combiners2), else the
    /// combiner's.
    pub constants: Option<[[u8; 4]; 2]>,
}

/// The final combiner: `RGB = min(A*B + (1 - A)*C + D, 1)`, `alpha = G`, unsigned
/// mappings only.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FinalCombiner {
    /// A (also the blend factor of C).
    pub a: Input,
    /// B.
    pub b: Input,
    /// C.
    pub c: Input,
    /// D.
    pub d: Input,
    /// The alpha output (read as alpha or blue).
    pub g: Input,
}

impl Default for FinalCombiner {
    /// `RGB = spare0.rgb`, `alpha = spare0.a`.
    fn default() -> Self {
        Self::passing(Reg::Spare0)
    }
}

impl FinalCombiner {
    /// Outputs register `reg` as it is (clamped to [0, 1]).
    pub fn passing(reg: Reg) -> Self {
        Self {
            a: Input::ZERO,
            b: Input::ZERO,
            c: Input::ZERO,
            d: Input::rgb(reg),
            g: Input::alpha(reg),
        }
    }

    /// The same final combiner with alpha output `g`.
    pub fn with_alpha(self, g: Input) -> Self {
        Self { g, ..self }
    }

    fn inputs(&self) -> [Input; 5] {
        [self.a, self.b, self.c, self.d, self.g]
    }
}

/// The register-combiner state of one pass.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct Combiner {
    /// Constant colours 0 and 1 (bytes R, G, B, A).
    pub constants: [[u8; 4]; 2],
    /// The general stages, run in order.
    pub stages: Vec<Stage>,
    /// The final combiner.
    pub final_combiner: FinalCombiner,
    /// Section 6.1's packed 16.8 luminance instead of 9-bit signed components (see
    /// the [module](self) documentation).
    pub packed: bool,
}

/// A packed texel's value in LSB of the 8-bit code: `L / 256`.
#[inline]
pub fn packed_code(texel: [u8; 4]) -> f64 {
    f64::from(pack(texel)) / 256.0
}

/// [`packed_code`] of every texel of RGBA bytes.
pub fn packed_codes(rgba: &[u8]) -> impl Iterator<Item = f64> + '_ {
    rgba.chunks_exact(4)
        .map(|p| packed_code([p[0], p[1], p[2], p[3]]))
}

impl Combiner {
    /// The most general stages of any chip modelled (the GeForce3's).
    pub const MAX_STAGES: usize = 8;
    /// The GeForce2's stages per pass.
    pub const GEFORCE2_STAGES: usize = 2;

    /// The setup without its constants (every constant colour zero, no stage with its
    /// own): what a compiled shader depends on, the constants being its uniforms.
    pub fn shape(&self) -> Combiner {
        let mut shape = self.clone();
        shape.constants = [[0; 4]; 2];
        for s in &mut shape.stages {
            s.constants = None;
        }
        shape
    }

    /// Checks the setup as the extension would: 1..=`max_stages` stages, the six legal
    /// bias and scale pairs, writable and distinct output registers, parts the portion
    /// can read, unsigned mappings in the final combiner.
    pub fn validate(&self, max_stages: usize) -> Result<()> {
        let n = self.stages.len();
        if n == 0 || n > max_stages.min(Self::MAX_STAGES) {
            return Err(ProgramError::CombinerStages {
                stages: n,
                max: max_stages.min(Self::MAX_STAGES),
            }
            .into());
        }
        if self.packed {
            self.validate_packed()?;
        }
        for (s, stage) in self.stages.iter().enumerate() {
            for (name, portion, alpha) in
                [("RGB", &stage.rgb, false), ("alpha", &stage.alpha, true)]
            {
                let bad = |what: String| ProgramError::InvalidCombiner {
                    stage: s,
                    portion: name,
                    what,
                };
                if alpha && (portion.dot_ab || portion.dot_cd) {
                    return Err(bad(
                        "the alpha portion has no dot product; compute it in the RGB portion"
                            .to_string(),
                    )
                    .into());
                }
                if portion.bias_half && matches!(portion.scale, Scale::Half | Scale::Four) {
                    return Err(bad(format!(
                        "bias -1/2 with scale {:?} is INVALID_OPERATION; use scale 1 or 2 with the bias",
                        portion.scale
                    )).into());
                }
                for input in portion.inputs() {
                    // Zero reads the same in every part.
                    let ok = match input.part {
                        _ if input.reg == Reg::Zero => true,
                        Part::Rgb => !alpha,
                        Part::Alpha => true,
                        Part::Blue => alpha || self.packed,
                    };
                    if !ok {
                        return Err(bad(format!(
                            "an input reads {:?} of {:?}, which this portion cannot read",
                            input.part, input.reg
                        ))
                        .into());
                    }
                }
                let outs: Vec<Reg> = portion.outputs().into_iter().flatten().collect();
                for (i, r) in outs.iter().enumerate() {
                    if !r.writable() {
                        return Err(bad(format!("{r:?} is not writable")).into());
                    }
                    if outs[..i].contains(r) {
                        return Err(bad(format!("two outputs write {r:?}")).into());
                    }
                }
            }
        }
        for input in self.final_combiner.inputs() {
            if !input.mapping.unsigned() {
                return Err(ProgramError::InvalidCombiner {
                    stage: n,
                    portion: "final",
                    what: format!(
                        "mapping {:?} is not unsigned; the final combiner takes unsigned identity or invert",
                        input.mapping
                    ),
                }.into());
            }
        }
        Ok(())
    }

    /// What a packed setup may not do: the mappings, bias, mux, dot products and
    /// alpha portion that have no packed meaning.
    fn validate_packed(&self) -> Result<()> {
        let plain = |m: Mapping| matches!(m, Mapping::UnsignedIdentity | Mapping::UnsignedInvert);
        for (s, stage) in self.stages.iter().enumerate() {
            let bad = |portion: &'static str, what: &str| ProgramError::InvalidCombiner {
                stage: s,
                portion,
                what: format!(
                    "{what} has no packed meaning; {}",
                    "use unsigned identity or invert, products and sums, and no bias (section 6.1)"
                ),
            };
            if stage.alpha.outputs().iter().any(Option::is_some) {
                return Err(bad(
                    "alpha",
                    "an alpha portion (a packed register is one scalar)",
                )
                .into());
            }
            let p = &stage.rgb;
            if p.kind == Third::Mux {
                return Err(bad("RGB", "the mux").into());
            }
            if p.dot_ab || p.dot_cd {
                return Err(bad("RGB", "a dot product").into());
            }
            if p.bias_half {
                return Err(bad("RGB", "the -1/2 bias").into());
            }
            if !p.inputs().iter().all(|i| plain(i.mapping)) {
                return Err(bad("RGB", "a signed or expanding mapping").into());
            }
        }
        Ok(())
    }

    /// The bytes the combiners output for texels `t0` and `t1` (the model's
    /// arithmetic, see the module docs).
    pub fn eval(&self, t0: [u8; 4], t1: [u8; 4]) -> [u8; 4] {
        walk::eval(self, [t0, t1])
    }
}

impl Combiner {
    /// Which source bytes each output channel depends on: bit `c` is texture 0's
    /// component `c`, bit `4 + c` texture 1's, found by following every input through
    /// the stages (the mux adds spare0's alpha). Values known from the constants are
    /// followed too, so a product with a zero factor (a dot product with `(1, 0, 0)`
    /// selecting one channel) reads nothing. Lets a machine tabulate a setup whose
    /// channels each read few bytes.
    pub fn dependencies(&self) -> [u8; 4] {
        walk::dependencies(self)
    }
}
