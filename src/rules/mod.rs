//! The 8-bit framebuffer rules, stated once, as a value per adapter.
//!
//! Vulkan, WebGPU and D3D leave the 8-bit arithmetic of a framebuffer partly open:
//! how a texel read converts a byte to float, how a fragment output is rounded to a
//! byte (ties, or a detour through fp16), how the blend unit multiplies two bytes,
//! and whether a shader's `a * b + c` is fused. A [`Rules`] value names one choice
//! for each, and the [`SoftMachine`](crate::machine::SoftMachine) computes exactly
//! what an adapter with those rules computes. `gpu::Context::probe` measures them on an
//! adapter with small probe programs.
//!
//! Four sets are known by name ([`Rules::known`]):
//! - `lavapipe`: what Mesa's llvmpipe does (measured): reads `f32(c) * f32(1/255)`,
//!   stores round half to even, its modulate `(ab + (ab >> 8) + 128) >> 8`, no fusion;
//! - `softpipe`: what Mesa's softpipe does through OpenGL (measured): llvmpipe's
//!   reads and stores, blends of the unquantized f32 source, and a framebuffer that
//!   is 8 bits only between render passes;
//! - `exact`: correctly rounded reads, round half to even stores, exactly rounded
//!   modulate, no fusion;
//! - `half-up`: as `exact`, but stores add 0.5 and truncate, as D3D documents.
//!
//! Where an adapter's part matches none of these, the probe keeps what it measured as
//! the rule ([`measured`]): a read as its 256 values, a store or map index as the
//! least value of each byte, a modulate as its tables of every byte pair.
//!
//! Whatever the rules, add and subtract saturate at 0 and 255 (the probe checks it on
//! all 65 536 byte pairs), a PixelMap replaces a byte by its table entry, and a clear
//! of byte `c` stores `c`.

pub mod combiner;
pub(crate) mod lanes;
pub mod measured;

pub use measured::{Measured, ModulateTable, ReadTable, Thresholds};

use crate::ProgramError;
use crate::Result;

/// How a drawn texel combines with the framebuffer texel under it (source `s`,
/// destination `d`, per channel, in 8-bit fixed point).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Blend {
    /// Blending off: `s`.
    #[default]
    Replace,
    /// `BlendFunc(ONE, ONE)`: `min(s + d, 1)`.
    Add,
    /// `BlendEquation(SUBTRACT)`, `BlendFunc(ONE, ONE)`: `max(s - d, 0)`.
    Subtract,
    /// `BlendEquation(REVERSE_SUBTRACT)`, `BlendFunc(ONE, ONE)`: `max(d - s, 0)`.
    ReverseSubtract,
    /// `BlendFunc(ZERO, SRC)`: `d * s`.
    Modulate,
    /// `BlendFunc(ZERO, ONE_MINUS_SRC)`: `d * (1 - s)`.
    ModulateInverse,
    /// `LogicOp(XOR)` on the bytes, `s ^ d`: the exclusive-or blend the paper wished
    /// accelerated (section 6.3). Not a fixed-function blend of WebGPU: the GPU machine
    /// draws it with a shader that reads the framebuffer. Only for plain draws of a
    /// texture (identity transfer, no PixelMap); exact on every adapter.
    Xor,
}

impl Blend {
    /// Every fixed-function blend (all but [`Blend::Xor`]).
    pub const ALL: [Blend; 6] = [
        Blend::Replace,
        Blend::Add,
        Blend::Subtract,
        Blend::ReverseSubtract,
        Blend::Modulate,
        Blend::ModulateInverse,
    ];
}

/// The colour format a multipass GPU machine computes in
/// ([`GpuOptions::precision`](crate::gpu::GpuOptions)); the soft machines compute
/// `Unorm8` only.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Precision {
    /// `Rgba8Unorm`: the paper's framebuffers, byte for byte the probed rules.
    #[default]
    Unorm8,
    /// `Rgba16Float`.
    Float16,
    /// `Rgba32Float` (blending needs wgpu's `Features::FLOAT32_BLENDABLE`).
    Float32,
}

impl Precision {
    /// Its name: `rgba8`, `rgba16f`, `rgba32f`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::Unorm8 => "rgba8",
            Precision::Float16 => "rgba16f",
            Precision::Float32 => "rgba32f",
        }
    }
}

/// How a shader's texel read turns byte `c` of an `Rgba8Unorm` texture into `f32`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Read {
    /// `f32(c) * f32(1/255)`: a multiply by the rounded reciprocal (llvmpipe). For 126
    /// of the 256 bytes this is one ulp from `c / 255`, which decides exact ties.
    Reciprocal,
    /// `c / 255` correctly rounded to `f32`.
    Exact,
    /// As measured on an adapter: the value of each byte.
    Measured(Measured<ReadTable>),
}

/// How a fragment output `v` is stored into an 8-bit UNORM channel (after clamping to
/// [0, 1]; NaN stores 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Store {
    /// `round_half_to_even(f32(v * 255))`.
    HalfEven,
    /// `floor(f32(v * 255) + 0.5)`: add a half and truncate (D3D's rule).
    HalfUp,
    /// `v` first converted to fp16 rounding toward zero, then stored half to even, as
    /// some drivers export 8-bit targets: values a fraction of an LSB above a tie fall
    /// below it.
    Fp16TowardZero,
    /// As measured on an adapter: the least value of each byte.
    Measured(Measured<Thresholds>),
}

/// How the shader rounds `clamp(v, 0, 1) * 255` to the byte that indexes a PixelMap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Round {
    /// Ties to even, as WGSL's `round` is specified.
    HalfEven,
    /// Ties up: `floor(x + 0.5)`.
    HalfUp,
    /// As measured on an adapter: the least value of each index.
    Measured(Measured<Thresholds>),
}

/// How the blend unit computes `a * b / 255` for bytes (the modulate blends).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Modulate {
    /// llvmpipe's `(ab + (ab >> 8) + 128) >> 8`: the byte below the nearest for 24 of
    /// the 65 536 pairs (e.g. 152 * 229 gives 136, not 137).
    Llvmpipe,
    /// The nearest byte (`ab / 255` is never a tie): `t = ab + 128; (t + (t >> 8)) >> 8`.
    Nearest,
    /// The byte below: `floor(ab / 255)`.
    Floor,
    /// As measured on an adapter: the product and the inverse product of every byte
    /// pair.
    Measured(Measured<ModulateTable>),
}

// The blend unit's byte arithmetic, each rule beside the WGSL that the fused shader
// runs for it (`shaders/fused.wgsl`'s `// RULES`), so no shader restates one.

impl Modulate {
    /// `a * b / 255` under this rule.
    #[inline]
    pub fn mul255(self, a: u8, b: u8) -> u8 {
        match self {
            Modulate::Llvmpipe => mul255_llvmpipe(a, b),
            Modulate::Nearest => mul255_nearest(a, b),
            Modulate::Floor => mul255_floor(a, b),
            Modulate::Measured(t) => t.product(a, b),
        }
    }

    /// `(255 - s) * d / 255` under this rule: the modulate by `1 - source`.
    #[inline]
    pub fn mul255_inverse(self, s: u8, d: u8) -> u8 {
        match self {
            Modulate::Measured(t) => t.inverse(s, d),
            m => m.mul255(255 - s, d),
        }
    }

    /// Whether the rule is a formula (not a measured table).
    pub fn is_formula(self) -> bool {
        !matches!(self, Modulate::Measured(_))
    }

    /// [`Modulate::mul255`] as the WGSL function `mul255(a: u32, b: u32) -> u32` on
    /// bytes held in `u32`; `None` for a measured table, whose blends the machines
    /// read from their two-byte tables instead ([`Rules::blends_by_formula`]).
    pub(crate) fn mul255_wgsl(self) -> Option<&'static str> {
        Some(match self {
            Modulate::Measured(_) => return None,
            Modulate::Llvmpipe => {
                "fn mul255(a: u32, b: u32) -> u32 {\n    let ab = a * b;\n    return (ab + (ab >> 8u) + 128u) >> 8u;\n}\n"
            }
            Modulate::Nearest => {
                "fn mul255(a: u32, b: u32) -> u32 {\n    let t = a * b + 128u;\n    return (t + (t >> 8u)) >> 8u;\n}\n"
            }
            Modulate::Floor => "fn mul255(a: u32, b: u32) -> u32 {\n    return a * b / 255u;\n}\n",
        })
    }
}

/// How a lattice point's three component randoms become one (the final `nran` lookup
/// follows either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Hash {
    /// The paper's: components in 0..=85 added by additive blends, a sum whose
    /// distribution is not uniform (footnote 4's "slight Gaussian bias").
    #[default]
    Sum,
    /// Section 6.3's wish: full-range components combined by exclusive-or blends
    /// ([`Blend::Xor`]), uniform over the lattice.
    Xor,
}

impl Hash {
    /// `sum` or `xor`.
    pub fn name(self) -> &'static str {
        match self {
            Hash::Sum => "sum",
            Hash::Xor => "xor",
        }
    }

    /// The hashed index (what `nran` looks up) of a lattice point's three component
    /// randoms: their sum by two additive blends (saturating at 255, which tables in
    /// 0..=85 never reach), or their exclusive-or by two exclusive-or blends.
    #[inline]
    pub fn index(self, [a, b, c]: [u8; 3]) -> u8 {
        let blend = match self {
            Hash::Sum => Blend::Add,
            Hash::Xor => Blend::Xor,
        };
        let two = |s, d| blend_bytes(blend, Modulate::Nearest, s, d);
        two(c, two(b, a))
    }
}

/// The blend of source byte `s` onto destination byte `d` in the blend unit's 8-bit
/// fixed point: add and subtract saturate, modulate multiplies by `modulate`.
#[inline]
pub fn blend_bytes(blend: Blend, modulate: Modulate, s: u8, d: u8) -> u8 {
    match blend {
        Blend::Replace => s,
        Blend::Add => s.saturating_add(d),
        Blend::Subtract => s.saturating_sub(d),
        Blend::ReverseSubtract => d.saturating_sub(s),
        Blend::Modulate => modulate.mul255(s, d),
        Blend::ModulateInverse => modulate.mul255_inverse(s, d),
        Blend::Xor => s ^ d,
    }
}

/// [`blend_bytes`] as a WGSL expression over the `u32` bytes `s` and `d`, calling the
/// functions of [`BLEND_BYTES_WGSL`] and [`Modulate::mul255_wgsl`].
pub(crate) fn blend_bytes_wgsl(blend: Blend, s: &str, d: &str) -> String {
    match blend {
        Blend::Replace => s.to_owned(),
        Blend::Add => format!("add_sat({s}, {d})"),
        Blend::Subtract => format!("sub_sat({s}, {d})"),
        Blend::ReverseSubtract => format!("sub_sat({d}, {s})"),
        Blend::Modulate => format!("mul255({s}, {d})"),
        Blend::ModulateInverse => format!("mul255(255u - {s}, {d})"),
        Blend::Xor => format!("({s} ^ {d})"),
    }
}

/// The saturating add and subtract of [`blend_bytes`] in WGSL.
pub(crate) const BLEND_BYTES_WGSL: &str = "fn add_sat(s: u32, d: u32) -> u32 {\n    return min(s + d, 255u);\n}\n\nfn sub_sat(s: u32, d: u32) -> u32 {\n    return max(s, d) - d;\n}\n";

/// The blend of source value `v` onto destination value `d` in the blend unit's
/// floats, before the store ([`Blend::Xor`] is a logic op on bytes: `None`).
#[inline]
pub fn blend_floats(blend: Blend, v: f32, d: f32) -> Option<f32> {
    Some(match blend {
        Blend::Replace => v,
        Blend::Add => v + d,
        Blend::Subtract => v - d,
        Blend::ReverseSubtract => d - v,
        Blend::Modulate => v * d,
        Blend::ModulateInverse => (1.0 - v) * d,
        Blend::Xor => return None,
    })
}

/// The fixed-function blend state that computes [`blend_floats`] on a GPU (`None`:
/// no blending, for a replace, and for the exclusive-or, which `shaders/xor.wgsl`
/// computes from both textures).
#[cfg(feature = "gpu")]
pub(crate) fn blend_state(blend: Blend) -> Option<wgpu::BlendState> {
    use wgpu::{BlendFactor as F, BlendOperation as O};
    let c = |src_factor, dst_factor, operation| wgpu::BlendComponent {
        src_factor,
        dst_factor,
        operation,
    };
    let component = match blend {
        Blend::Replace | Blend::Xor => return None,
        Blend::Add => c(F::One, F::One, O::Add),
        Blend::Subtract => c(F::One, F::One, O::Subtract),
        Blend::ReverseSubtract => c(F::One, F::One, O::ReverseSubtract),
        Blend::Modulate => c(F::Zero, F::Src, O::Add),
        Blend::ModulateInverse => c(F::Zero, F::OneMinusSrc, O::Add),
    };
    Some(wgpu::BlendState {
        color: component,
        alpha: component,
    })
}

/// What the blend unit combines with the destination byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BlendSource {
    /// The source stored as a byte first (by [`Rules::store`]), then blended in 8-bit
    /// fixed point: add and subtract saturate, modulate multiplies by [`Rules::mul255`].
    Byte,
    /// The shader's f32 output, clamped to [0, 1], blended in f32 with the destination
    /// as read (`read(d)`), then stored (softpipe, measured with a render pass per
    /// draw; within one pass its framebuffer is wider than 8 bits, see
    /// [`Rules::merge_draws`]). For sources that are bytes already
    /// this equals [`BlendSource::Byte`] with a nearest modulate; it differs only for a
    /// transferred source that falls between bytes.
    Float,
}

/// One adapter's 8-bit arithmetic; see the [module](self) documentation.
///
/// [`Default`] is the `exact` set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rules {
    /// Texel reads.
    pub read: Read,
    /// Stores of fragment outputs.
    pub store: Store,
    /// The PixelMap index.
    pub map_index: Round,
    /// What a blend combines: the stored source byte or the f32 source.
    pub blend_source: BlendSource,
    /// The modulate blends of byte sources.
    pub modulate: Modulate,
    /// Whether the shader's `read(c) * scale + bias` is one fused multiply-add.
    pub fused: bool,
    /// Whether consecutive draws may share a render pass and still meet an 8-bit
    /// framebuffer between them. `false` where the adapter holds the framebuffer at
    /// higher precision within a render pass (softpipe's tile cache keeps f32 texels
    /// until it is flushed): there every draw needs a render pass of its own, and
    /// [`PassGrouping::Auto`](crate::gpu::PassGrouping::Auto) gives it one.
    pub merge_draws: bool,
}

impl Default for Rules {
    fn default() -> Self {
        Self::EXACT
    }
}

impl std::fmt::Display for Rules {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.known_name() {
            Some(name) => f.write_str(name),
            None => write!(f, "{}", self.describe()),
        }
    }
}

impl Rules {
    /// Mesa's llvmpipe (lavapipe, and llvmpipe through GL), as measured.
    pub const LAVAPIPE: Rules = Rules {
        read: Read::Reciprocal,
        store: Store::HalfEven,
        map_index: Round::HalfEven,
        blend_source: BlendSource::Byte,
        modulate: Modulate::Llvmpipe,
        fused: false,
        merge_draws: true,
    };

    /// Exact arithmetic: correctly rounded reads, stores and products, no fusion.
    pub const EXACT: Rules = Rules {
        read: Read::Exact,
        store: Store::HalfEven,
        map_index: Round::HalfEven,
        blend_source: BlendSource::Byte,
        modulate: Modulate::Nearest,
        fused: false,
        merge_draws: true,
    };

    /// Mesa's softpipe through OpenGL, as measured: llvmpipe's reads and stores, blends
    /// of the f32 source (so exactly rounded products of bytes), and an f32 framebuffer
    /// within a render pass (so one render pass per draw).
    pub const SOFTPIPE: Rules = Rules {
        blend_source: BlendSource::Float,
        modulate: Modulate::Nearest,
        merge_draws: false,
        ..Rules::LAVAPIPE
    };

    /// As [`Rules::EXACT`], with D3D's documented add-a-half-and-truncate store.
    pub const HALF_UP: Rules = Rules {
        store: Store::HalfUp,
        ..Rules::EXACT
    };

    /// The named sets, in the order the probe tries them.
    pub fn known() -> [(&'static str, Rules); 4] {
        [
            ("lavapipe", Self::LAVAPIPE),
            ("softpipe", Self::SOFTPIPE),
            ("exact", Self::EXACT),
            ("half-up", Self::HALF_UP),
        ]
    }

    /// The set of that name; [`ProgramError::UnknownRules`] lists the names otherwise.
    pub fn named(name: &str) -> Result<Rules> {
        Self::known()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, r)| r)
            .ok_or_else(|| ProgramError::UnknownRules {
                name: name.to_owned(),
                known: Self::known().map(|(n, _)| n).join(", "),
            })
            .map_err(Into::into)
    }

    /// The name of the known set these rules equal, if any.
    pub fn known_name(&self) -> Option<&'static str> {
        Self::known()
            .into_iter()
            .find(|(_, r)| r == self)
            .map(|(n, _)| n)
    }

    /// Every field, e.g. `read exact, store half-even, map index half-even, blend byte
    /// source, modulate nearest, unfused, draws share passes`.
    pub fn describe(&self) -> String {
        let [read, store, index, modulate] = self.part_names();
        let fused = if self.fused { "fused" } else { "unfused" };
        let source = match self.blend_source {
            BlendSource::Byte => "byte",
            BlendSource::Float => "float",
        };
        let passes = if self.merge_draws {
            "draws share passes"
        } else {
            "a pass per draw"
        };
        format!("read {read}, store {store}, map index {index}, blend {source} source, modulate {modulate}, {fused}, {passes}")
    }

    /// The names of the read, store, map index and modulate rules (`measured` for a
    /// measured one).
    pub fn part_names(&self) -> [&'static str; 4] {
        let read = match self.read {
            Read::Reciprocal => "reciprocal",
            Read::Exact => "exact",
            Read::Measured(_) => "measured",
        };
        let store = match self.store {
            Store::HalfEven => "half-even",
            Store::HalfUp => "half-up",
            Store::Fp16TowardZero => "fp16-toward-zero",
            Store::Measured(_) => "measured",
        };
        let index = match self.map_index {
            Round::HalfEven => "half-even",
            Round::HalfUp => "half-up",
            Round::Measured(_) => "measured",
        };
        let modulate = match self.modulate {
            Modulate::Llvmpipe => "llvmpipe",
            Modulate::Nearest => "nearest",
            Modulate::Floor => "floor",
            Modulate::Measured(_) => "measured",
        };
        [read, store, index, modulate]
    }

    /// Whether some part is a measured table rather than a named rule.
    pub fn is_measured(&self) -> bool {
        self.part_names().contains(&"measured")
    }

    /// The `f32` a shader sees when it reads byte `c`.
    #[inline]
    pub fn read(&self, c: u8) -> f32 {
        match self.read {
            Read::Reciprocal => f32::from(c) * (1.0 / 255.0),
            // c / 255 is a repeating binary fraction, never near a midpoint of f32, so
            // rounding the f64 quotient once more is the correctly rounded f32.
            Read::Exact => (f64::from(c) / 255.0) as f32,
            Read::Measured(t) => t.value(c),
        }
    }

    /// The byte stored for fragment output `v`.
    #[inline]
    pub fn store(&self, v: f32) -> u8 {
        if v.is_nan() {
            return 0;
        }
        match self.store {
            Store::HalfEven => (v.clamp(0.0, 1.0) * 255.0).round_ties_even() as u8,
            Store::HalfUp => (v.clamp(0.0, 1.0) * 255.0 + 0.5).floor() as u8,
            Store::Fp16TowardZero => {
                (f16_toward_zero(v).clamp(0.0, 1.0) * 255.0).round_ties_even() as u8
            }
            Store::Measured(t) => t.byte(v.clamp(0.0, 1.0)),
        }
    }

    /// The shader's PixelTransfer, `read(c) * scale + bias`, fused or not.
    #[inline]
    pub fn transfer_value(&self, c: u8, scale: f32, bias: f32) -> f32 {
        let x = self.read(c);
        if self.fused {
            x.mul_add(scale, bias)
        } else {
            x * scale + bias
        }
    }

    /// One channel through a PixelTransfer and stored.
    #[inline]
    pub fn transfer(&self, c: u8, scale: f32, bias: f32) -> u8 {
        self.store(self.transfer_value(c, scale, bias))
    }

    /// The byte index a PixelMap looks up for a transferred value `v`.
    #[inline]
    pub fn map_index(&self, v: f32) -> u8 {
        let x = v.clamp(0.0, 1.0) * 255.0;
        if x.is_nan() {
            return 0;
        }
        match self.map_index {
            Round::HalfEven => x.round_ties_even() as u8,
            Round::HalfUp => (x + 0.5).floor() as u8,
            Round::Measured(t) => t.byte(v.clamp(0.0, 1.0)),
        }
    }

    /// The multiply of the modulate blends: the rules' own on byte sources; on f32
    /// sources the blend unit multiplies floats and the store rounds, which for a
    /// source that is exactly a byte is the nearest product (no product of bytes over
    /// 255 is a tie), whatever [`Rules::modulate`] says.
    #[inline]
    pub fn multiply(&self) -> Modulate {
        match self.blend_source {
            BlendSource::Byte => self.modulate,
            BlendSource::Float => Modulate::Nearest,
        }
    }

    /// Whether blending a source that is exactly a byte `s` with `blend` gives the
    /// byte blend [`Rules::blend`] of `s`: always on byte sources; on f32 sources for
    /// every blend but the modulates under the fp16 store, whose truncation can move a
    /// product across a rounding boundary, or under a measured read or store (those
    /// draws are computed per texel).
    #[inline]
    pub fn blends_bytes(&self, blend: Blend) -> bool {
        let exact_bytes = matches!(self.read, Read::Reciprocal | Read::Exact)
            && matches!(self.store, Store::HalfEven | Store::HalfUp);
        self.blend_source == BlendSource::Byte
            || exact_bytes
            || !matches!(blend, Blend::Modulate | Blend::ModulateInverse)
    }

    /// Whether the machines compute `blend` of two bytes by its formula: every blend
    /// but the modulates of a measured table, which the fused machines read from a
    /// two-byte table as they do other draws of two bytes.
    #[inline]
    pub fn blends_by_formula(&self, blend: Blend) -> bool {
        self.multiply().is_formula() || !matches!(blend, Blend::Modulate | Blend::ModulateInverse)
    }

    /// `a * b / 255` in the blend unit ([`Rules::multiply`]).
    #[inline]
    pub fn mul255(&self, a: u8, b: u8) -> u8 {
        self.multiply().mul255(a, b)
    }

    /// A blend of source byte `s` onto destination byte `d`.
    #[inline]
    pub fn blend(&self, blend: Blend, s: u8, d: u8) -> u8 {
        blend_bytes(blend, self.multiply(), s, d)
    }

    /// The f32 blend of source value `v` onto byte `d`, stored.
    #[inline]
    pub(crate) fn blend_float(&self, blend: Blend, v: f32, d: u8) -> u8 {
        match blend_floats(blend, v, self.read(d)) {
            Some(value) => self.store(value),
            // A logic op on the stored source byte.
            None => self.store(v) ^ d,
        }
    }

    /// A blend of a source the shader outputs as exactly `s / 255` onto byte `d`.
    #[inline]
    pub fn blend_exact(&self, blend: Blend, s: u8, d: u8) -> u8 {
        match (self.blend_source, blend) {
            (BlendSource::Byte, _) | (_, Blend::Replace) => self.blend(blend, s, d),
            _ if self.blends_bytes(blend) => self.blend(blend, s, d),
            (BlendSource::Float, _) => self.blend_float(blend, Rules::EXACT.read(s), d),
        }
    }
}

/// A loop over bytes that takes the blend function as a type parameter, so that
/// [`Rules::dispatch_blend`] gives each blend and multiply its own monomorphized (and
/// vectorized) copy of the loop.
pub(crate) trait ByteLoop {
    /// Runs the loop with `f(source, destination)`.
    fn run<F: Fn(u8, u8) -> u8 + Copy>(self, f: F);
}

impl Rules {
    /// Runs `l` with the byte blend [`Rules::blend`] of `blend`, as a concrete function.
    #[inline]
    pub(crate) fn dispatch_blend(&self, blend: Blend, l: impl ByteLoop) {
        match (blend, self.multiply()) {
            (Blend::Replace, _) => l.run(|s, _| s),
            (Blend::Add, _) => l.run(u8::saturating_add),
            (Blend::Subtract, _) => l.run(u8::saturating_sub),
            (Blend::ReverseSubtract, _) => l.run(|s, d| d.saturating_sub(s)),
            (Blend::Modulate, Modulate::Llvmpipe) => l.run(mul255_llvmpipe),
            (Blend::Modulate, Modulate::Nearest) => l.run(mul255_nearest),
            (Blend::Modulate, Modulate::Floor) => l.run(mul255_floor),
            (Blend::ModulateInverse, Modulate::Llvmpipe) => {
                l.run(|s, d| mul255_llvmpipe(255 - s, d))
            }
            (Blend::ModulateInverse, Modulate::Nearest) => l.run(|s, d| mul255_nearest(255 - s, d)),
            (Blend::ModulateInverse, Modulate::Floor) => l.run(|s, d| mul255_floor(255 - s, d)),
            (Blend::Modulate, Modulate::Measured(t)) => l.run(move |s, d| t.product(s, d)),
            (Blend::ModulateInverse, Modulate::Measured(t)) => l.run(move |s, d| t.inverse(s, d)),
            (Blend::Xor, _) => l.run(|s, d| s ^ d),
        }
    }
}

/// llvmpipe's `a * b / 255`: `(ab + (ab >> 8) + 128) >> 8`.
#[inline]
pub(crate) fn mul255_llvmpipe(a: u8, b: u8) -> u8 {
    // At most 65 025 + 254 + 128: u16 arithmetic, which vectorizes 16 lanes wide.
    let ab = u16::from(a) * u16::from(b);
    ((ab + (ab >> 8) + 128) >> 8) as u8
}

/// The nearest byte to `a * b / 255` (Blinn's `t = ab + 128; (t + (t >> 8)) >> 8`).
#[inline]
pub(crate) fn mul255_nearest(a: u8, b: u8) -> u8 {
    // At most 65 153 + 254: u16 arithmetic, which vectorizes 16 lanes wide.
    let t = u16::from(a) * u16::from(b) + 128;
    ((t + (t >> 8)) >> 8) as u8
}

/// `floor(a * b / 255)`.
#[inline]
pub(crate) fn mul255_floor(a: u8, b: u8) -> u8 {
    (u32::from(a) * u32::from(b) / 255) as u8
}

/// `v` rounded toward zero to the nearest fp16 value, as an `f32` (values beyond the
/// fp16 range become infinite, as the conversion saturates nothing).
pub fn f16_toward_zero(v: f32) -> f32 {
    if !v.is_finite() {
        return v;
    }
    let a = v.abs();
    if a >= 65520.0 {
        return f32::INFINITY.copysign(v);
    }
    // Below fp16's smallest normal (2^-14) the spacing is 2^-24: truncate to it.
    if a < 2f32.powi(-14) {
        let q = 2f32.powi(-24);
        return ((a / q).trunc() * q).copysign(v);
    }
    // A normal fp16 keeps 10 of the f32 mantissa's 23 bits.
    f32::from_bits(v.to_bits() & !((1 << 13) - 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The byte rules' WGSL is valid WGSL and calls only what it defines: each
    /// modulate's `mul255` beside the saturating add and subtract, used by every
    /// blend's expression (the fused GPU suites hold its bytes to the Rust's).
    #[cfg(feature = "gpu")]
    #[test]
    fn the_byte_rules_wgsl_validates_for_every_blend_and_modulate() {
        for m in [Modulate::Llvmpipe, Modulate::Nearest, Modulate::Floor] {
            let calls: Vec<String> = Blend::ALL
                .iter()
                .enumerate()
                .map(|(i, &b)| format!("    let v{i} = {};", blend_bytes_wgsl(b, "s", "d")))
                .collect();
            let source = format!(
                "{BLEND_BYTES_WGSL}{}\nfn all(s: u32, d: u32) {{\n{}\n}}\n",
                m.mul255_wgsl().expect("a formula"),
                calls.join("\n")
            );
            crate::gpu::validate_wgsl(&source).unwrap_or_else(|e| panic!("{m:?}: {e}\n{source}"));
        }
    }

    /// The lattice hash on every triple of components: the sum of the three, saturated
    /// at 255, or their exclusive-or.
    #[test]
    fn the_lattice_hash_is_the_saturated_sum_or_the_exclusive_or() {
        for a in 0..=255u8 {
            for b in 0..=255u8 {
                for c in 0..=255u8 {
                    let sum = (u32::from(a) + u32::from(b) + u32::from(c)).min(255) as u8;
                    assert_eq!(Hash::Sum.index([a, b, c]), sum, "{a} {b} {c}");
                    assert_eq!(Hash::Xor.index([a, b, c]), a ^ b ^ c, "{a} {b} {c}");
                }
            }
        }
    }

    /// The reads against `c / 255` in f64: the exact read is the nearest f32 (within
    /// half an ulp); the reciprocal's is it or a neighbouring f32, a neighbour on 126
    /// bytes.
    #[test]
    fn reads_are_the_byte_over_255_to_within_the_rule() {
        let ulp = |x: f32| f64::from(f32::from_bits(x.to_bits() + 1) - x);
        let mut off = 0;
        for c in 0..=255u8 {
            let exact = f64::from(c) / 255.0;
            let (e, r) = (Rules::EXACT.read(c), Rules::LAVAPIPE.read(c));
            assert!(
                (f64::from(e) - exact).abs() <= ulp(e) / 2.0,
                "exact read of {c}"
            );
            assert!(
                e.to_bits().abs_diff(r.to_bits()) <= 1,
                "reciprocal read of {c}"
            );
            off += usize::from(e != r);
        }
        assert_eq!(off, 126);
    }

    /// Each store and map-index rule against the nearest byte in f64: every byte's own
    /// value and every value a quarter byte away store as that byte, a tie of the f32
    /// product goes to even or up as the rule says, and out of range, infinite and NaN
    /// values clamp (NaN to 0).
    #[test]
    fn stores_and_map_indices_round_to_the_nearest_byte_and_break_ties_by_the_rule() {
        type Rounder = Box<dyn Fn(f32) -> u8>;
        let rounders: [(&str, bool, Rounder); 5] = [
            ("store half-even", true, Box::new(|v| Rules::EXACT.store(v))),
            (
                "store half-up",
                false,
                Box::new(|v| Rules::HALF_UP.store(v)),
            ),
            (
                "index half-even",
                true,
                Box::new(|v| Rules::EXACT.map_index(v)),
            ),
            (
                "index half-up",
                false,
                Box::new(|v| {
                    Rules {
                        map_index: Round::HalfUp,
                        ..Rules::EXACT
                    }
                    .map_index(v)
                }),
            ),
            (
                "store fp16",
                true,
                Box::new(|v| {
                    Rules {
                        store: Store::Fp16TowardZero,
                        ..Rules::EXACT
                    }
                    .store(v)
                }),
            ),
        ];
        for (name, even, round) in &rounders {
            let mut ties = 0;
            for n in 0..=255u8 {
                for quarter in [-1i32, 0, 1] {
                    let x = f64::from(n) + f64::from(quarter) / 4.0;
                    if (0.0..=255.0).contains(&x) {
                        assert_eq!(round((x / 255.0) as f32), n, "{name}: {x} / 255");
                    }
                }
                let v = ((f64::from(n) + 0.5) / 255.0) as f32;
                if n < 255 && f64::from(v * 255.0) == f64::from(n) + 0.5 && !name.contains("fp16") {
                    let want = if *even { n + n % 2 } else { n + 1 };
                    assert_eq!(round(v), want, "{name}: the tie above {n}");
                    ties += 1;
                }
            }
            assert!(
                name.contains("fp16") || ties > 0,
                "{name}: no tie was tried"
            );
            for (v, want) in [
                (-1.0, 0),
                (2.0, 255),
                (f32::INFINITY, 255),
                (f32::NEG_INFINITY, 0),
            ] {
                assert_eq!(round(v), want, "{name}: {v}");
            }
            assert_eq!(round(f32::NAN), 0, "{name}: NaN");
        }
    }

    /// The float blends of exact byte values, stored half to even, are the byte blends
    /// with the nearest product, on all 65 536 pairs (a sum or difference of bytes is a
    /// byte, and no product of bytes over 255 is a tie).
    #[test]
    fn float_blends_of_bytes_store_as_the_byte_blends() {
        for blend in Blend::ALL {
            for s in 0..=255u8 {
                for d in 0..=255u8 {
                    let (v, w) = (Rules::EXACT.read(s), Rules::EXACT.read(d));
                    let got = blend_floats(blend, v, w).map(|x| Rules::EXACT.store(x));
                    let want = blend_bytes(blend, Modulate::Nearest, s, d);
                    assert_eq!(got, Some(want), "{blend:?} {s} {d}");
                }
            }
        }
        assert_eq!(blend_floats(Blend::Xor, 0.5, 0.5), None);
    }

    /// The GPU's blend state, read as the blend unit computes it (each factor times its
    /// operand, then the operation), is [`blend_floats`] on a grid of values; a replace
    /// and the exclusive-or have none.
    #[cfg(feature = "gpu")]
    #[test]
    fn the_blend_states_compute_the_float_blends() {
        use wgpu::{BlendFactor as F, BlendOperation as O};
        let factor = |f: F, v: f32| match f {
            F::Zero => 0.0,
            F::One => 1.0,
            F::Src => v,
            F::OneMinusSrc => 1.0 - v,
            other => panic!("unexpected factor {other:?}"),
        };
        for blend in [Blend::Replace, Blend::Xor] {
            assert!(blend_state(blend).is_none(), "{blend:?}");
        }
        for blend in &Blend::ALL[1..] {
            let state = blend_state(*blend).expect("a blend state");
            assert_eq!(state.color, state.alpha, "{blend:?}");
            let c = state.color;
            for (v, d) in [(0.25f32, 0.5f32), (0.75, 0.125), (1.0, 0.375), (0.0, 1.0)] {
                let (x, y) = (v * factor(c.src_factor, v), d * factor(c.dst_factor, v));
                let got = match c.operation {
                    O::Add => x + y,
                    O::Subtract => x - y,
                    O::ReverseSubtract => y - x,
                    other => panic!("unexpected operation {other:?}"),
                };
                assert_eq!(Some(got), blend_floats(*blend, v, d), "{blend:?} {v} {d}");
            }
        }
    }

    /// The transfer `read(c) * scale + bias` against f64, where the product and the sum
    /// are exact: fused, it is rounded once; unfused, the product is rounded first, and
    /// on some bytes that gives another f32.
    #[test]
    fn a_fused_transfer_rounds_once_and_an_unfused_one_twice() {
        let (scale, bias) = (0.7f32, 0.1f32);
        let fused = Rules {
            fused: true,
            ..Rules::EXACT
        };
        let mut differ = 0;
        for c in 0..=255u8 {
            let p = f64::from(Rules::EXACT.read(c)) * f64::from(scale);
            let once = (p + f64::from(bias)) as f32;
            let twice = (f64::from(p as f32) + f64::from(bias)) as f32;
            assert_eq!(fused.transfer_value(c, scale, bias), once, "fused, {c}");
            assert_eq!(
                Rules::EXACT.transfer_value(c, scale, bias),
                twice,
                "unfused, {c}"
            );
            assert_eq!(fused.transfer(c, scale, bias), fused.store(once));
            differ += usize::from(once != twice);
        }
        assert!(differ > 0, "no byte tells fused from unfused");
    }

    /// Where [`Rules::blends_bytes`] says so, a float-source blend of an exact byte is
    /// the byte blend on all 65 536 pairs, and [`Rules::blend_exact`] is the float blend
    /// of the exact value: for byte sources always, for f32 sources under every read and
    /// store but the modulates under the fp16 store, where some pair differs.
    #[test]
    fn blends_of_exact_bytes_are_byte_blends_where_the_rules_say_so() {
        let float = Rules::SOFTPIPE;
        let fp16 = Rules {
            store: Store::Fp16TowardZero,
            ..float
        };
        for rules in [Rules::LAVAPIPE, Rules::EXACT, float, fp16] {
            for blend in Blend::ALL {
                let mut differ = 0;
                for s in 0..=255u8 {
                    for d in 0..=255u8 {
                        let as_float = rules.blend_float(blend, Rules::EXACT.read(s), d);
                        let exact = rules.blend_exact(blend, s, d);
                        differ += usize::from(as_float != rules.blend(blend, s, d));
                        match rules.blend_source {
                            BlendSource::Byte => assert_eq!(exact, rules.blend(blend, s, d)),
                            BlendSource::Float => assert_eq!(exact, as_float, "{rules} {blend:?}"),
                        }
                    }
                }
                let bytes = rules.blend_source == BlendSource::Byte || differ == 0;
                assert_eq!(
                    rules.blends_bytes(blend),
                    bytes,
                    "{rules} {blend:?}: {differ}"
                );
            }
        }
        for (s, d) in [(0x5a, 0x0f), (0, 255), (255, 255)] {
            assert_eq!(
                float.blend_float(Blend::Xor, Rules::EXACT.read(s), d),
                s ^ d
            );
            assert_eq!(float.blend_exact(Blend::Xor, s, d), s ^ d);
        }
    }

    /// The blend unit's product: the rules' own on byte sources, the nearest on f32
    /// sources; a measured modulate is no formula, so its modulates are tabled.
    #[test]
    fn the_multiply_is_the_rules_own_on_bytes_and_the_nearest_on_floats() {
        assert_eq!(Rules::LAVAPIPE.multiply(), Modulate::Llvmpipe);
        let floor = Rules {
            modulate: Modulate::Floor,
            ..Rules::EXACT
        };
        let float = Rules {
            blend_source: BlendSource::Float,
            ..floor
        };
        assert_eq!(
            (floor.multiply(), float.multiply()),
            (Modulate::Floor, Modulate::Nearest)
        );
        for a in 0..=255u8 {
            for b in 0..=255u8 {
                assert_eq!(
                    floor.mul255(a, b),
                    (u32::from(a) * u32::from(b) / 255) as u8
                );
                assert_eq!(float.mul255(a, b), Rules::EXACT.mul255(a, b));
            }
        }
        let table = measured::ModulateTable::of(|s, d| s & d, |s, d| s | d);
        let measured = Rules {
            modulate: Modulate::Measured(table),
            ..Rules::EXACT
        };
        assert!(measured.is_measured() && !Rules::EXACT.is_measured());
        assert_eq!(measured.mul255(0xf0, 0x3c), 0x30);
        for blend in Blend::ALL {
            let modulate = matches!(blend, Blend::Modulate | Blend::ModulateInverse);
            assert_eq!(measured.blends_by_formula(blend), !modulate, "{blend:?}");
            assert!(Rules::LAVAPIPE.blends_by_formula(blend), "{blend:?}");
        }
    }

    /// [`Rules::dispatch_blend`]'s loop function for every blend under every multiply
    /// (a measured one included) is [`blend_bytes`] on all 65 536 pairs.
    #[test]
    fn the_dispatched_blend_loops_are_the_byte_blends() {
        struct Check(Blend, Modulate);
        impl ByteLoop for Check {
            fn run<F: Fn(u8, u8) -> u8 + Copy>(self, f: F) {
                for s in 0..=255u8 {
                    for d in 0..=255u8 {
                        let want = blend_bytes(self.0, self.1, s, d);
                        assert_eq!(f(s, d), want, "{:?} {:?} {s} {d}", self.0, self.1);
                    }
                }
            }
        }
        let table = measured::ModulateTable::of(|s, d| s & d, |s, d| s | d);
        let multiplies = [
            Modulate::Llvmpipe,
            Modulate::Nearest,
            Modulate::Floor,
            Modulate::Measured(table),
        ];
        for modulate in multiplies {
            let rules = Rules {
                modulate,
                ..Rules::EXACT
            };
            for blend in Blend::ALL.into_iter().chain([Blend::Xor]) {
                rules.dispatch_blend(blend, Check(blend, modulate));
            }
        }
    }

    /// [`f16_toward_zero`] against every finite fp16, decoded from its bits: each, a
    /// value half-way to the next and one just below the next give the largest fp16
    /// at or below the magnitude, with the sign; from 65520 on, infinity.
    #[test]
    fn f16_toward_zero_is_the_largest_fp16_at_or_below() {
        let halves: Vec<f64> = (0u32..0x7c00)
            .map(|h| {
                let (e, m) = (h >> 10, f64::from(h & 0x3ff));
                match e {
                    0 => m * 2f64.powi(-24),
                    _ => (1.0 + m / 1024.0) * 2f64.powi(e as i32 - 15),
                }
            })
            .collect();
        let model = |v: f32| -> f32 {
            let a = f64::from(v.abs());
            if a >= 65520.0 {
                return f32::INFINITY.copysign(v);
            }
            (halves[halves.partition_point(|&h| h <= a) - 1] as f32).copysign(v)
        };
        for (i, &h) in halves.iter().enumerate() {
            let next = halves.get(i + 1).copied().unwrap_or(65520.0);
            for x in [h, (h + next) / 2.0, next - (next - h) / 1024.0] {
                for v in [x as f32, -(x as f32)] {
                    assert_eq!(f16_toward_zero(v).to_bits(), model(v).to_bits(), "{v:e}");
                }
            }
        }
        for v in [65519.0f32, 65520.0, 1e9, f32::INFINITY, f32::NEG_INFINITY] {
            assert_eq!(f16_toward_zero(v), model(v), "{v}");
        }
        assert!(f16_toward_zero(f32::NAN).is_nan());
    }

    /// Each named set by its name and back; the names are distinct, an unknown name is
    /// an error that lists them, and a set with a changed field has no name.
    #[test]
    fn the_named_rule_sets_are_found_by_name_and_named_back() {
        let known = Rules::known();
        assert_eq!(
            known.map(|(n, _)| n),
            ["lavapipe", "softpipe", "exact", "half-up"]
        );
        let sets = [
            Rules::LAVAPIPE,
            Rules::SOFTPIPE,
            Rules::EXACT,
            Rules::HALF_UP,
        ];
        assert_eq!(known.map(|(_, r)| r), sets);
        for (name, rules) in known {
            assert_eq!(Rules::named(name).ok(), Some(rules), "{name}");
            assert_eq!(rules.known_name(), Some(name));
            assert_eq!(rules.to_string(), name);
            assert!(!rules.is_measured(), "{name}");
            for (other, r) in known {
                assert_eq!(other == name, r == rules, "{name} and {other}");
            }
        }
        let err = Rules::named("bogus")
            .expect_err("an unknown name")
            .to_string();
        assert!(known.iter().all(|(n, _)| err.contains(n)), "{err}");
        let changed = Rules {
            fused: true,
            ..Rules::EXACT
        };
        assert_eq!(changed.known_name(), None);
        let text = changed.to_string();
        for part in [
            "read exact",
            "store half-even",
            "map index half-even",
            "blend byte source",
        ] {
            assert!(text.contains(part), "{text}");
        }
        assert!(
            text.contains("modulate nearest, fused, draws share passes"),
            "{text}"
        );
        let names =
            [Precision::Unorm8, Precision::Float16, Precision::Float32].map(Precision::name);
        assert_eq!(names, ["rgba8", "rgba16f", "rgba32f"]);
        assert_eq!([Hash::Sum.name(), Hash::Xor.name()], ["sum", "xor"]);
    }

    /// The three modulate formulas against exact arithmetic on all 65 536 pairs:
    /// nearest and floor are exact, llvmpipe's is one below the nearest on 24 pairs.
    #[test]
    fn the_modulate_formulas_against_exact_arithmetic() {
        let (mut low, mut nearest_wrong, mut floor_wrong) = (0, 0, 0);
        for a in 0..=255u8 {
            for b in 0..=255u8 {
                let exact = f64::from(a) * f64::from(b) / 255.0;
                // ab / 255 is never a tie: 2ab is even, 255 (2k + 1) odd.
                assert_ne!(exact.fract(), 0.5);
                nearest_wrong += usize::from(f64::from(mul255_nearest(a, b)) != exact.round());
                floor_wrong += usize::from(f64::from(mul255_floor(a, b)) != exact.floor());
                let l = f64::from(mul255_llvmpipe(a, b));
                if l != exact.round() {
                    assert_eq!(l + 1.0, exact.round(), "{a} * {b}");
                    low += 1;
                }
            }
        }
        assert_eq!((nearest_wrong, floor_wrong), (0, 0));
        assert_eq!(low, 24);
        assert_eq!(mul255_llvmpipe(152, 229), 136);
        assert_eq!(mul255_nearest(152, 229), 137);
    }
}
