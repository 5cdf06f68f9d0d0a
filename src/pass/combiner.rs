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
//!   stored byte: `n / 255` stores as `n` under every rule set of [`crate::fb`].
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

use crate::ProgramError;
use crate::Result;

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

/// An input mapping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Mapping {
    /// `max(0, e)`.
    #[default]
    UnsignedIdentity,
    /// `1 - clamp(e, 0, 1)`.
    UnsignedInvert,
    /// `2 max(0, e) - 1`.
    ExpandNormal,
    /// `-2 max(0, e) + 1`.
    ExpandNegate,
    /// `max(0, e) - 1/2`.
    HalfBiasNormal,
    /// `-max(0, e) + 1/2`.
    HalfBiasNegate,
    /// `e`.
    SignedIdentity,
    /// `-e`.
    SignedNegate,
}

impl Mapping {
    /// Every input mapping, the two the final combiner accepts first.
    pub const ALL: [Mapping; 8] = [
        Mapping::UnsignedIdentity,
        Mapping::UnsignedInvert,
        Mapping::ExpandNormal,
        Mapping::ExpandNegate,
        Mapping::HalfBiasNormal,
        Mapping::HalfBiasNegate,
        Mapping::SignedIdentity,
        Mapping::SignedNegate,
    ];

    /// Whether the final combiner accepts it.
    pub fn unsigned(self) -> bool {
        matches!(self, Mapping::UnsignedIdentity | Mapping::UnsignedInvert)
    }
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

/// The output scale of a portion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Scale {
    /// x1.
    #[default]
    One,
    /// x2.
    Two,
    /// x4.
    Four,
    /// x1/2.
    Half,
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

/// 1 in packed 16.8 luminance: the byte 255 as `255 * 256`.
pub const PACKED_ONE: u32 = 65280;

/// The largest packed value, `2^24 - 1`.
pub const PACKED_MAX: u32 = 0xFF_FFFF;

/// `a * b` in packed 16.8 luminance: the nearest value, ties up, saturated.
#[inline]
pub fn packed_product(a: u32, b: u32) -> u32 {
    let p = (u64::from(a) * u64::from(b) + u64::from(PACKED_ONE / 2)) / u64::from(PACKED_ONE);
    p.min(u64::from(PACKED_MAX)) as u32
}

/// The packed scalar of a texel's R, G and B.
#[inline]
pub fn pack(texel: [u8; 4]) -> u32 {
    u32::from(texel[0]) << 16 | u32::from(texel[1]) << 8 | u32::from(texel[2])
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

/// A register file: `n` per component of every register of [`Reg::ALL`].
type Regs = [[i32; 4]; 7];

/// An input mapping applied to a register value `e` (the model's arithmetic); the
/// shaders' is `map_input_wgsl`, beside it.
#[inline]
pub fn map_input(e: i32, mapping: Mapping) -> i32 {
    let u = e.max(0);
    match mapping {
        Mapping::UnsignedIdentity => u,
        Mapping::UnsignedInvert => 255 - u.min(255),
        Mapping::ExpandNormal => 2 * u - 255,
        Mapping::ExpandNegate => 255 - 2 * u,
        Mapping::HalfBiasNormal => u - 128,
        Mapping::HalfBiasNegate => 127 - u,
        Mapping::SignedIdentity => e,
        Mapping::SignedNegate => (-e).min(255),
    }
}

/// [`map_input`] in WGSL, of the `vec4<i32>` expression `e`: the same integers
/// (`min` and `max` of i32 are exact everywhere). The generated combiner shaders
/// inline it, so no shader depends on the order of [`Mapping`]'s variants.
pub(crate) fn map_input_wgsl(e: &str, mapping: Mapping) -> String {
    let u = format!("max({e}, vec4<i32>(0))");
    match mapping {
        Mapping::UnsignedIdentity => u,
        Mapping::UnsignedInvert => format!("(vec4<i32>(255) - min({u}, vec4<i32>(255)))"),
        Mapping::ExpandNormal => format!("(2 * {u} - vec4<i32>(255))"),
        Mapping::ExpandNegate => format!("(vec4<i32>(255) - 2 * {u})"),
        Mapping::HalfBiasNormal => format!("({u} - vec4<i32>(128))"),
        Mapping::HalfBiasNegate => format!("(vec4<i32>(127) - {u})"),
        Mapping::SignedIdentity => format!("({e})"),
        Mapping::SignedNegate => format!("min(-({e}), vec4<i32>(255))"),
    }
}

/// `round(a * b / 255)`: the product on the 9-bit grid (never a tie); the shaders'
/// is `product_wgsl`, beside it.
#[inline]
pub fn product(a: i32, b: i32) -> i32 {
    (2 * a * b + 255).div_euclid(510)
}

/// [`product`] in WGSL, of two `vec4<i32>` expressions: `floor_div` (the template's
/// MATH region) floors as `div_euclid` does for the dividends a product reaches.
pub(crate) fn product_wgsl(a: &str, b: &str) -> String {
    format!("floor_div(2 * ({a}) * ({b}) + vec4<i32>(255), 510)")
}

/// A packed input mapping: identity, or `1 - L` clamped at 0; the shaders' is
/// `packed_map_wgsl`, beside it.
#[inline]
fn packed_map(l: u32, mapping: Mapping) -> u32 {
    match mapping {
        Mapping::UnsignedInvert => PACKED_ONE.saturating_sub(l),
        _ => l,
    }
}

/// [`packed_map`] in WGSL, of the `u32` expression `l`.
pub(crate) fn packed_map_wgsl(l: &str, mapping: Mapping) -> String {
    match mapping {
        Mapping::UnsignedInvert => format!("({PACKED_ONE}u - min({l}, {PACKED_ONE}u))"),
        _ => l.to_owned(),
    }
}

/// A packed portion's scale, saturated (1/2 rounds down); the shaders' is
/// `packed_scale_wgsl`, beside it.
#[inline]
fn packed_scale(v: u32, scale: Scale) -> u32 {
    match scale {
        Scale::One => v,
        Scale::Two => (2 * v).min(PACKED_MAX),
        Scale::Four => (4 * v).min(PACKED_MAX),
        Scale::Half => v / 2,
    }
}

/// [`packed_scale`] in WGSL, of the `u32` expression `v` (below 2^24, so the products
/// do not wrap).
pub(crate) fn packed_scale_wgsl(v: &str, scale: Scale) -> String {
    match scale {
        Scale::One => v.to_owned(),
        Scale::Two => format!("min(2u * {v}, {PACKED_MAX}u)"),
        Scale::Four => format!("min(4u * {v}, {PACKED_MAX}u)"),
        Scale::Half => format!("({v} / 2u)"),
    }
}

/// A portion's output from its unscaled value `v`: bias, scale, toward -inf where
/// half-way, clamped to [-255, 255]; the shaders' is `output_wgsl`, beside it.
#[inline]
pub fn output(v: i32, bias_half: bool, scale: Scale) -> i32 {
    let h = 2 * v - if bias_half { 255 } else { 0 };
    let n = match scale {
        Scale::One => h.div_euclid(2),
        Scale::Two => h,
        Scale::Four => 2 * h,
        Scale::Half => h.div_euclid(4),
    };
    n.clamp(-255, 255)
}

/// [`output`] in WGSL, of the `vec4<i32>` expression `v`, its bias and scale fixed
/// in the text.
pub(crate) fn output_wgsl(v: &str, bias_half: bool, scale: Scale) -> String {
    let h = if bias_half {
        format!("(2 * ({v}) - vec4<i32>(255))")
    } else {
        format!("(2 * ({v}))")
    };
    let n = match scale {
        Scale::One => format!("floor_div({h}, 2)"),
        Scale::Two => h,
        Scale::Four => format!("(2 * {h})"),
        Scale::Half => format!("floor_div({h}, 4)"),
    };
    format!("clamp({n}, vec4<i32>(-255), vec4<i32>(255))")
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
        if self.packed {
            return self.eval_packed(t0, t1);
        }
        let byte = |v: [u8; 4]| v.map(i32::from);
        let mut regs: Regs = [[0; 4]; 7];
        regs[Reg::Texture0 as usize] = byte(t0);
        regs[Reg::Texture1 as usize] = byte(t1);
        regs[Reg::Spare0 as usize][3] = i32::from(t0[3]);
        for stage in &self.stages {
            let constants = stage.constants.unwrap_or(self.constants);
            regs[Reg::Constant0 as usize] = byte(constants[0]);
            regs[Reg::Constant1 as usize] = byte(constants[1]);
            let before = regs;
            let test = before[Reg::Spare0 as usize][3] >= 128;
            for (portion, comps) in [(&stage.rgb, 0..3), (&stage.alpha, 3..4)] {
                let read = |i: Input, c: usize| {
                    let r = &before[i.reg as usize];
                    map_input(
                        match i.part {
                            Part::Rgb => r[c],
                            Part::Alpha => r[3],
                            Part::Blue => r[2],
                        },
                        i.mapping,
                    )
                };
                // A dot product sums the three products, each rounded, on every
                // component (RGB portion only).
                let pair = |x: Input, y: Input, dot: bool, c: usize| {
                    if dot {
                        (0..3).map(|k| product(read(x, k), read(y, k))).sum()
                    } else {
                        product(read(x, c), read(y, c))
                    }
                };
                for c in comps {
                    let ab = pair(portion.a, portion.b, portion.dot_ab, c);
                    let cd = pair(portion.c, portion.d, portion.dot_cd, c);
                    let third = match portion.kind {
                        Third::Sum => ab + cd,
                        Third::Mux if test => cd,
                        Third::Mux => ab,
                    };
                    for (reg, v) in portion.outputs().into_iter().zip([ab, cd, third]) {
                        if let Some(reg) = reg {
                            regs[reg as usize][c] = output(v, portion.bias_half, portion.scale);
                        }
                    }
                }
            }
        }
        regs[Reg::Constant0 as usize] = byte(self.constants[0]);
        regs[Reg::Constant1 as usize] = byte(self.constants[1]);
        let f = &self.final_combiner;
        let read = |i: Input, c: usize| {
            let r = &regs[i.reg as usize];
            let e = match i.part {
                Part::Rgb => r[c],
                Part::Alpha => r[3],
                Part::Blue => r[2],
            };
            map_input(e.clamp(0, 255), i.mapping)
        };
        let mut out = [0u8; 4];
        for (c, o) in out.iter_mut().enumerate().take(3) {
            let a = read(f.a, c);
            let v = product(a, read(f.b, c)) + product(255 - a, read(f.c, c)) + read(f.d, c);
            *o = v.clamp(0, 255) as u8;
        }
        out[3] = read(f.g, 3).clamp(0, 255) as u8;
        out
    }
}

impl Combiner {
    /// [`Combiner::eval`] of a packed setup.
    fn eval_packed(&self, t0: [u8; 4], t1: [u8; 4]) -> [u8; 4] {
        // Per register: the scalar of a spare, or the bytes of the others.
        let mut spare = [0u32; 2];
        let read = |i: Input, spare: &[u32; 2], k: [[u8; 4]; 2]| -> u32 {
            let bytes = match i.reg {
                Reg::Zero => [0; 4],
                Reg::Constant0 => k[0],
                Reg::Constant1 => k[1],
                Reg::Texture0 => t0,
                Reg::Texture1 => t1,
                Reg::Spare0 => return packed_map(spare[0], i.mapping),
                Reg::Spare1 => return packed_map(spare[1], i.mapping),
            };
            let l = match i.part {
                Part::Rgb => pack(bytes),
                Part::Alpha => u32::from(bytes[3]) << 8,
                Part::Blue => u32::from(bytes[2]) << 8,
            };
            packed_map(l, i.mapping)
        };
        for stage in &self.stages {
            let k = stage.constants.unwrap_or(self.constants);
            let p = &stage.rgb;
            let ab = packed_product(read(p.a, &spare, k), read(p.b, &spare, k));
            let cd = packed_product(read(p.c, &spare, k), read(p.d, &spare, k));
            for (reg, v) in p
                .outputs()
                .into_iter()
                .zip([ab, cd, (ab + cd).min(PACKED_MAX)])
            {
                let v = packed_scale(v, p.scale);
                match reg {
                    Some(Reg::Spare0) => spare[0] = v,
                    Some(Reg::Spare1) => spare[1] = v,
                    _ => {}
                }
            }
        }
        let f = &self.final_combiner;
        let k = self.constants;
        let a = read(f.a, &spare, k);
        let l = (packed_product(a, read(f.b, &spare, k))
            + packed_product(PACKED_ONE.saturating_sub(a), read(f.c, &spare, k))
            + read(f.d, &spare, k))
        .min(PACKED_MAX);
        let g = read(f.g, &spare, k);
        [
            (l >> 16) as u8,
            (l >> 8) as u8,
            l as u8,
            (g >> 8).min(255) as u8,
        ]
    }

    /// [`Combiner::dependencies`] of a packed setup: every byte an input reads,
    /// followed through the spares.
    fn packed_dependencies(&self) -> [u8; 4] {
        let mut spare = [0u8; 2];
        let reads = |i: Input, spare: &[u8; 2]| -> u8 {
            let shift = match i.reg {
                Reg::Texture0 => 0,
                Reg::Texture1 => 4,
                Reg::Spare0 => return spare[0],
                Reg::Spare1 => return spare[1],
                Reg::Zero | Reg::Constant0 | Reg::Constant1 => return 0,
            };
            (match i.part {
                Part::Rgb => 0b0111,
                Part::Alpha => 0b1000,
                Part::Blue => 0b0100,
            }) << shift
        };
        for stage in &self.stages {
            let p = &stage.rgb;
            let ab = reads(p.a, &spare) | reads(p.b, &spare);
            let cd = reads(p.c, &spare) | reads(p.d, &spare);
            for (reg, m) in p.outputs().into_iter().zip([ab, cd, ab | cd]) {
                match reg {
                    Some(Reg::Spare0) => spare[0] = m,
                    Some(Reg::Spare1) => spare[1] = m,
                    _ => {}
                }
            }
        }
        let f = &self.final_combiner;
        let rgb = [f.a, f.b, f.c, f.d]
            .iter()
            .fold(0, |m, &i| m | reads(i, &spare));
        [rgb, rgb, rgb, reads(f.g, &spare)]
    }

    /// Which source bytes each output channel depends on: bit `c` is texture 0's
    /// component `c`, bit `4 + c` texture 1's, found by following every input through
    /// the stages (the mux adds spare0's alpha). Values known from the constants are
    /// followed too, so a product with a zero factor (a dot product with `(1, 0, 0)`
    /// selecting one channel) reads nothing. Lets a machine tabulate a setup whose
    /// channels each read few bytes.
    pub fn dependencies(&self) -> [u8; 4] {
        if self.packed {
            return self.packed_dependencies();
        }
        // Per register component: the bytes it depends on, and its value where known.
        type Deps = [[(u8, Option<i32>); 4]; 7];
        let mut regs: Deps = [[(0, Some(0)); 4]; 7];
        regs[Reg::Texture0 as usize] = [1, 2, 4, 8].map(|m| (m, None));
        regs[Reg::Texture1 as usize] = [16, 32, 64, 128].map(|m| (m, None));
        regs[Reg::Spare0 as usize][3] = (8, None);
        let read = |regs: &Deps, i: Input, c: usize, clamp: bool| {
            let r = &regs[i.reg as usize];
            let (m, v) = match i.part {
                Part::Rgb => r[c],
                Part::Alpha => r[3],
                Part::Blue => r[2],
            };
            let v = v.map(|e| map_input(if clamp { e.clamp(0, 255) } else { e }, i.mapping));
            (m, v)
        };
        let constants = |regs: &mut Deps, k: [[u8; 4]; 2]| {
            regs[Reg::Constant0 as usize] = k[0].map(|v| (0, Some(i32::from(v))));
            regs[Reg::Constant1 as usize] = k[1].map(|v| (0, Some(i32::from(v))));
        };
        let times = |(ma, va): (u8, Option<i32>), (mb, vb): (u8, Option<i32>)| match (va, vb) {
            (Some(0), _) | (_, Some(0)) => (0, Some(0)),
            (Some(a), Some(b)) => (0, Some(product(a, b))),
            _ => (ma | mb, None),
        };
        let plus = |(ma, va): (u8, Option<i32>), (mb, vb): (u8, Option<i32>)| {
            (ma | mb, va.zip(vb).map(|(a, b)| a + b))
        };
        for stage in &self.stages {
            constants(&mut regs, stage.constants.unwrap_or(self.constants));
            let before = regs;
            let (test, test_value) = before[Reg::Spare0 as usize][3];
            for (portion, comps) in [(&stage.rgb, 0..3), (&stage.alpha, 3..4)] {
                for c in comps {
                    let pair = |x: Input, y: Input, dot: bool| {
                        if dot {
                            (0..3)
                                .map(|k| {
                                    times(read(&before, x, k, false), read(&before, y, k, false))
                                })
                                .fold((0, Some(0)), plus)
                        } else {
                            times(read(&before, x, c, false), read(&before, y, c, false))
                        }
                    };
                    let ab = pair(portion.a, portion.b, portion.dot_ab);
                    let cd = pair(portion.c, portion.d, portion.dot_cd);
                    let third = match (portion.kind, test_value.map(|t| t >= 128)) {
                        (Third::Sum, _) => plus(ab, cd),
                        (Third::Mux, Some(true)) => cd,
                        (Third::Mux, Some(false)) => ab,
                        (Third::Mux, None) => (ab.0 | cd.0 | test, ab.1.filter(|_| ab.1 == cd.1)),
                    };
                    for (reg, (m, v)) in portion.outputs().into_iter().zip([ab, cd, third]) {
                        if let Some(reg) = reg {
                            regs[reg as usize][c] =
                                (m, v.map(|v| output(v, portion.bias_half, portion.scale)));
                        }
                    }
                }
            }
        }
        constants(&mut regs, self.constants);
        let f = &self.final_combiner;
        let mut out = [0u8; 4];
        for (c, o) in out.iter_mut().enumerate().take(3) {
            let a = read(&regs, f.a, c, true);
            let inverse = (a.0, a.1.map(|v| 255 - v));
            let sum = plus(
                plus(
                    times(a, read(&regs, f.b, c, true)),
                    times(inverse, read(&regs, f.c, c, true)),
                ),
                read(&regs, f.d, c, true),
            );
            *o = sum.0;
        }
        out[3] = read(&regs, f.g, 3, true).0;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_round_to_nearest() {
        for a in -256..=255 {
            for b in -256..=255 {
                let exact = f64::from(a * b) / 255.0;
                assert_eq!(f64::from(product(a, b)), exact.round(), "{a} {b}");
            }
        }
    }

    #[test]
    fn half_way_goes_down() {
        assert_eq!(output(128, true, Scale::One), 0);
        assert_eq!(output(127, true, Scale::One), -1);
        assert_eq!(output(3, false, Scale::Half), 1);
        assert_eq!(output(-3, false, Scale::Half), -2);
        assert_eq!(output(200, false, Scale::Four), 255);
        assert_eq!(output(0, true, Scale::Two), -255);
    }
}
