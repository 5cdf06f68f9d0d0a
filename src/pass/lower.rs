//! The lowered form of a [`Program`]: one per-texel meaning for every op.
//!
//! The paper's ops come in several shapes (a draw through a PixelTransfer, a draw
//! through a PixelMap, a `CopyPixels`, a clear, a save). Lowered, there are three
//! [`Step`]s, and every draw is one [`Draw`]: where its texels come from
//! ([`Source`]), what it computes from each texel ([`Shade`], evaluated per channel by
//! [`Rules::draw_texel`](crate::rules::Rules::draw_texel)), and how that colour meets the
//! framebuffer ([`Blend`], [`ColorMask`]). The soft machine interprets this form (as
//! tables where a shade is a function of one byte, per texel otherwise), the GPU
//! machine maps it to pipelines and fixed-function state, and a code generator can
//! compile it.
//!
//! Lowering also fixes the state a run starts from: the framebuffer is transparent
//! black, as if the program began with a clear (one is added unless it does), and
//! a texture that the program never saves reads as black.

use super::op::{ColorMask, CombinerId, MapId, Op, TexId, Transfer};
use super::program::Program;
use super::Blend;

/// Where a draw reads its texels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Source {
    /// A texture of the program.
    Texture(TexId),
    /// The framebuffer itself, as it was before the draw (`CopyPixels`).
    Framebuffer,
}

/// What a draw computes from each channel `c` of its source texel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shade {
    /// The byte itself.
    Copy,
    /// `store(read(c) * scale + bias)`: a PixelTransfer.
    Transfer(Transfer),
    /// `table[index(read(c) * scale + bias)]`: a PixelTransfer, then a PixelMap.
    Lookup {
        /// The PixelTransfer before the lookup.
        transfer: Transfer,
        /// The table set.
        map: MapId,
    },
    /// The register combiners: the source texel is texture 0, `tex1`'s texel
    /// texture 1 (see [`Combiner::eval`](super::combiner::Combiner::eval)).
    Combine {
        /// The setup.
        combiner: CombinerId,
        /// Texture unit 1.
        tex1: Option<TexId>,
    },
}

impl Shade {
    /// The shade of a PixelTransfer and an optional PixelMap: [`Shade::Copy`] for the
    /// identity transfer without a map (which stores every byte as it is, whatever the
    /// rules: `c / 255 * 255` is within an ulp of `c`).
    pub fn of(transfer: Transfer, map: Option<MapId>) -> Shade {
        match map {
            Some(map) => Shade::Lookup { transfer, map },
            None if transfer.is_identity() => Shade::Copy,
            None => Shade::Transfer(transfer),
        }
    }

    /// The transfer and map this shade applies (the identity and none for a copy or
    /// the combiners).
    pub fn parts(&self) -> (Transfer, Option<MapId>) {
        match *self {
            Shade::Copy | Shade::Combine { .. } => (Transfer::IDENTITY, None),
            Shade::Transfer(t) => (t, None),
            Shade::Lookup { transfer, map } => (transfer, Some(map)),
        }
    }
}

/// One draw, per texel: `fb = mask ? blend(shade(source), fb) : fb`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Draw {
    /// Where the texels come from.
    pub src: Source,
    /// What is computed from each.
    pub shade: Shade,
    /// How the result meets the framebuffer.
    pub blend: Blend,
    /// Which channels are written.
    pub mask: ColorMask,
}

/// One step of a lowered program.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// Every channel of every texel of the framebuffer set to a colour.
    Clear([u8; 4]),
    /// A draw.
    Draw(Draw),
    /// The framebuffer copied into a texture.
    Save(TexId),
}

/// A lowered program.
#[derive(Debug, Clone, PartialEq)]
pub struct Lowered {
    /// The steps, beginning with a clear.
    pub steps: Vec<Step>,
    /// The textures that are neither inputs nor ever saved: they read as black.
    pub unsaved: Vec<TexId>,
}

/// Lowers a program (which should have passed [`Program::validate`]).
pub fn lower(program: &Program) -> Lowered {
    let mut steps = Vec::with_capacity(program.ops().len() + 1);
    if !matches!(program.ops().first(), Some(Op::Clear { .. })) {
        steps.push(Step::Clear([0; 4]));
    }
    let mut saved = vec![false; program.textures().len()];
    for op in program.ops() {
        steps.push(match *op {
            Op::Clear { color } => Step::Clear(color),
            Op::Draw {
                src,
                transfer,
                map,
                blend,
                mask,
            } => Step::Draw(Draw {
                src: Source::Texture(src),
                shade: Shade::of(transfer, map),
                blend,
                mask,
            }),
            Op::CopyPixels { transfer, map } => Step::Draw(Draw {
                src: Source::Framebuffer,
                shade: Shade::of(transfer, map),
                blend: Blend::Replace,
                mask: ColorMask::ALL,
            }),
            Op::Combine {
                tex0,
                tex1,
                combiner,
                blend,
                mask,
            } => Step::Draw(Draw {
                src: Source::Texture(tex0),
                shade: Shade::Combine { combiner, tex1 },
                blend,
                mask,
            }),
            Op::Save { dst } => {
                if let Some(s) = saved.get_mut(usize::from(dst.0)) {
                    *s = true;
                }
                Step::Save(dst)
            }
        });
    }
    let unsaved = program
        .textures()
        .iter()
        .enumerate()
        .filter(|&(i, t)| !t.input && !saved[i])
        .map(|(i, _)| TexId(i as u16))
        .collect();
    Lowered { steps, unsaved }
}
