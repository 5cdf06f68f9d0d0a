//! The ops of the paper's framebuffer "assembly language".

use crate::rules::Blend;
use crate::ProgramError;
use crate::Result;
use bytemuck::{Pod, Zeroable};

/// PixelTransfer: a per-channel `x * scale + bias` (the paper's `setPixelTransfer(a, b)`).
///
/// Also the first two fields of [`DrawParams`](crate::gpu::shaders::DrawParams), the uniforms
/// of a GPU draw (a test checks them against `shaders/common.wgsl`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct Transfer {
    /// Per-channel scale (R, G, B, A).
    pub scale: [f32; 4],
    /// Per-channel bias (R, G, B, A).
    pub bias: [f32; 4],
}

impl Default for Transfer {
    /// The identity.
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transfer {
    /// `x * 1 + 0`.
    pub const IDENTITY: Transfer = Transfer {
        scale: [1.0; 4],
        bias: [0.0; 4],
    };

    /// The same scale and bias on all four channels.
    pub fn uniform(scale: f32, bias: f32) -> Self {
        Self {
            scale: [scale; 4],
            bias: [bias; 4],
        }
    }

    /// Whether this is the identity.
    pub fn is_identity(&self) -> bool {
        *self == Self::IDENTITY
    }
}

/// PixelMap: a per-channel 256-entry lookup table of output bytes.
///
/// The component after the transfer is quantized to a byte index exactly as the
/// framebuffer would store it, and replaced by the table's entry.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct PixelMap {
    tables: [[u8; 256]; 4],
}

impl PixelMap {
    /// Four tables, one per channel (R, G, B, A); each must have 256 entries.
    pub fn new(r: &[u8], g: &[u8], b: &[u8], a: &[u8]) -> Result<Self> {
        let table = |t: &[u8]| -> Result<[u8; 256]> {
            t.try_into()
                .map_err(|_| ProgramError::MapLength { got: t.len() })
                .map_err(Into::into)
        };
        Ok(Self {
            tables: [table(r)?, table(g)?, table(b)?, table(a)?],
        })
    }

    /// One table for all four channels, as for the paper's luminance textures.
    pub fn luminance(table: &[u8]) -> Result<Self> {
        Self::new(table, table, table, table)
    }

    /// A histogram equalization of `samples`' distribution, on every channel: byte `v`
    /// maps to `255` times the share of samples below it plus half the share equal to
    /// it (its mid-rank), so the samples come out near uniform on [0, 255]. Bytes that
    /// never occur map to the rank they would have.
    pub fn equalizing(samples: &[u8]) -> Self {
        let mut counts = [0u64; 256];
        for &v in samples {
            counts[usize::from(v)] += 1;
        }
        let total = samples.len().max(1) as f64;
        let mut below = 0u64;
        let table: [u8; 256] = std::array::from_fn(|v| {
            let n = counts[v];
            let mid = (below as f64 + n as f64 / 2.0) / total;
            below += n;
            (mid * 255.0).round() as u8
        });
        Self { tables: [table; 4] }
    }

    /// The table of channel `c` (0 = R .. 3 = A).
    pub fn table(&self, c: usize) -> &[u8; 256] {
        &self.tables[c]
    }

    /// The 1024 bytes of the table texture row: texel `i` holds the four channels'
    /// entries for index `i`.
    pub fn texels(&self) -> Vec<u8> {
        (0..256)
            .flat_map(|i| [0, 1, 2, 3].map(|c| self.tables[c][i]))
            .collect()
    }
}

/// Which channels a draw writes (`ColorMask`); the others keep the framebuffer's bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ColorMask(pub u8);

impl Default for ColorMask {
    fn default() -> Self {
        Self::ALL
    }
}

impl ColorMask {
    /// Red.
    pub const R: ColorMask = ColorMask(1);
    /// Green.
    pub const G: ColorMask = ColorMask(2);
    /// Blue.
    pub const B: ColorMask = ColorMask(4);
    /// Alpha.
    pub const A: ColorMask = ColorMask(8);
    /// All four channels.
    pub const ALL: ColorMask = ColorMask(15);
    /// Red, green and blue.
    pub const RGB: ColorMask = ColorMask(7);

    /// The paper's `glColorMask(r, g, b, a)`.
    pub fn new(r: bool, g: bool, b: bool, a: bool) -> Self {
        Self(u8::from(r) | u8::from(g) << 1 | u8::from(b) << 2 | u8::from(a) << 3)
    }

    /// Whether channel `c` (0 = R .. 3 = A) is written.
    pub fn writes(self, c: usize) -> bool {
        self.0 >> c & 1 == 1
    }
}

/// A texture of a [`Program`](super::Program), by index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TexId(pub u16);

/// A PixelMap of a [`Program`](super::Program), by index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct MapId(pub u16);

/// A register-combiner setup of a [`Program`](super::Program), by index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CombinerId(pub u16);

/// One operation on the framebuffer.
#[derive(Debug, Clone, PartialEq)]
pub enum Op {
    /// Clear the framebuffer to a colour (bytes R, G, B, A).
    Clear {
        /// The colour.
        color: [u8; 4],
    },
    /// Draw a texture into the framebuffer through a transfer and an optional
    /// PixelMap, blended and masked.
    Draw {
        /// The texture drawn.
        src: TexId,
        /// PixelTransfer applied to each texel.
        transfer: Transfer,
        /// PixelMap applied after the transfer.
        map: Option<MapId>,
        /// How the result combines with the framebuffer.
        blend: Blend,
        /// Which channels are written.
        mask: ColorMask,
    },
    /// `CopyPixels`: the framebuffer through a transfer (and PixelMap) onto itself.
    CopyPixels {
        /// PixelTransfer applied to each texel.
        transfer: Transfer,
        /// PixelMap applied after the transfer.
        map: Option<MapId>,
    },
    /// A multitextured draw through the register combiners (`blend2tex`): texture 0
    /// and, optionally, texture 1 are the combiners' texture registers, the final
    /// combiner's output is blended and masked onto the framebuffer.
    Combine {
        /// Texture unit 0.
        tex0: TexId,
        /// Texture unit 1 (its register reads 0 without one).
        tex1: Option<TexId>,
        /// The combiner setup.
        combiner: CombinerId,
        /// How the result combines with the framebuffer.
        blend: Blend,
        /// Which channels are written.
        mask: ColorMask,
    },
    /// `savetex`: copy the framebuffer into a texture.
    Save {
        /// The texture written.
        dst: TexId,
    },
}

impl Op {
    /// `blendtex(src)` with blending off: a draw that leaves the framebuffer equal to
    /// `src` (identity transfer, no map, replace, every channel).
    pub fn plain(src: TexId) -> Op {
        Op::Draw {
            src,
            transfer: Transfer::IDENTITY,
            map: None,
            blend: Blend::Replace,
            mask: ColorMask::ALL,
        }
    }

    /// Whether the op is a render pass (everything but a save).
    pub fn is_pass(&self) -> bool {
        !matches!(self, Op::Save { .. })
    }
}
