//! Host-side RGBA8 images, the inputs and outputs of machines.

use crate::error::check_data_len;
use crate::ProgramError;
use crate::Result;
use std::sync::Arc;

/// An RGBA8 image, rows top to bottom.
///
/// The fields are private so that every `Image` holds exactly `4 * width * height`
/// bytes: the constructors check it, and the machines rely on it. The bytes never
/// change, and clones share them.
#[derive(Debug, Clone)]
pub struct Image {
    width: u32,
    height: u32,
    rgba: Arc<Vec<u8>>,
    /// What the fused machines measure of it ([`Shape::of_images`](super::fuse::Shape::of_images)),
    /// once: the bytes never change.
    measured: std::sync::OnceLock<super::fuse::Measured>,
}

impl PartialEq for Image {
    fn eq(&self, other: &Self) -> bool {
        (self.width, self.height, &self.rgba) == (other.width, other.height, &other.rgba)
    }
}

impl Eq for Image {}

impl std::hash::Hash for Image {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        (self.width, self.height, &self.rgba).hash(state);
    }
}

impl Image {
    /// An image from RGBA bytes; [`ProgramError::DataLength`] unless there are 4 per texel.
    pub fn new(width: u32, height: u32, rgba: Vec<u8>) -> Result<Self> {
        Self::shared(width, height, Arc::new(rgba))
    }

    /// An image of shared bytes (a machine's output it may write again once no image
    /// holds them: [`Arc::get_mut`]).
    pub(crate) fn shared(width: u32, height: u32, rgba: Arc<Vec<u8>>) -> Result<Self> {
        check_data_len("image", rgba.len(), width, height, 4)?;
        Ok(Self {
            width,
            height,
            rgba,
            measured: Default::default(),
        })
    }

    /// A luminance image: `R = G = B = l`, `A = 255`.
    pub fn luminance(width: u32, height: u32, l: &[u8]) -> Result<Self> {
        check_data_len("luminance image", l.len(), width, height, 1)?;
        Ok(Self {
            width,
            height,
            rgba: Arc::new(l.iter().flat_map(|&v| [v, v, v, 255]).collect()),
            measured: Default::default(),
        })
    }

    /// A black image (`A = 0` too); [`ProgramError::OutOfMemory`] if its bytes would exceed
    /// [`MAX_BYTES`](crate::limits::MAX_BYTES) or cannot be had.
    pub fn zeroed(width: u32, height: u32) -> Result<Self> {
        let bytes = crate::limits::rgba_bytes(width, height, 1);
        crate::limits::check_bytes(bytes)?;
        let bytes = bytes.unwrap_or(u64::MAX);
        let mut rgba = Vec::new();
        rgba.try_reserve_exact(bytes as usize)
            .map_err(|_| ProgramError::OutOfMemory { bytes })?;
        rgba.resize(bytes as usize, 0);
        Ok(Self {
            width,
            height,
            rgba: Arc::new(rgba),
            measured: Default::default(),
        })
    }

    /// Width in texels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The `4 * width * height` bytes, R, G, B, A per texel.
    pub fn rgba(&self) -> &[u8] {
        &self.rgba
    }

    /// The bytes, taken out of the image (copied where a clone shares them).
    pub fn into_rgba(self) -> Vec<u8> {
        Arc::try_unwrap(self.rgba).unwrap_or_else(|shared| shared.as_ref().clone())
    }

    /// One channel's bytes (0 = R .. 3 = A); [`ProgramError::Channel`] for `c >= 4`.
    pub fn channel(&self, c: usize) -> Result<Vec<u8>> {
        if c >= 4 {
            return Err(ProgramError::Channel { channel: c }.into());
        }
        Ok(self.rgba.iter().skip(c).step_by(4).copied().collect())
    }

    /// What the fused machines measure of the image, measured on the first call.
    pub(crate) fn measured(&self) -> super::fuse::Measured {
        *self
            .measured
            .get_or_init(|| super::fuse::Measured::of(&self.rgba, Some(self.width as usize)))
    }
}
