//! The crate's size limits, stated once. Every machine, slice, atlas and image checks
//! them before it allocates anything, so input too large for them is a typed error
//! and never an abort or an exhausted host.

use crate::ProgramError;
use crate::Result;

/// The largest side of an image, texture, slice or atlas: a GPU's usual 2D texture
/// limit, and the soft machine's.
pub const MAX_SIDE: u32 = 16384;

/// The most host memory one run may take: a program's textures and framebuffer, its
/// tables, and a slice's inputs and expected values, counted before they are made.
pub const MAX_BYTES: u64 = 8 << 30;

/// The most slices a volume may have: a CPU volume ([`Noise::render_volume`]) and a
/// 3D texture a volume is rendered into ([`Noise::render_volume_into`]).
///
/// [`Noise::render_volume`]: crate::Noise::render_volume
/// [`Noise::render_volume_into`]: crate::Noise::render_volume_into
pub const MAX_DEPTH: u32 = 4096;

/// The most ops a program may have.
pub const MAX_OPS: usize = 1 << 20;

/// The most textures, PixelMaps or register-combiner setups a program may declare:
/// their ids are 16 bits.
pub const MAX_IDS: usize = 1 << 16;

/// [`ProgramError::InvalidSize`] unless both sides are in `1..=MAX_SIDE`.
pub fn check_side(width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(ProgramError::InvalidSize {
            width,
            height,
            max: MAX_SIDE,
        }
        .into());
    }
    Ok(())
}

/// [`ProgramError::OutOfMemory`] if `bytes` (`None`: beyond `u64`) exceed [`MAX_BYTES`].
pub fn check_bytes(bytes: Option<u64>) -> Result<()> {
    match bytes {
        Some(b) if b <= MAX_BYTES => Ok(()),
        b => Err(ProgramError::OutOfMemory {
            bytes: b.unwrap_or(u64::MAX),
        }
        .into()),
    }
}

/// The bytes of `count` RGBA8 images of `width` x `height` (`None` on overflow).
pub fn rgba_bytes(width: u32, height: u32, count: u64) -> Option<u64> {
    u64::from(width)
        .checked_mul(u64::from(height))?
        .checked_mul(4)?
        .checked_mul(count)
}
