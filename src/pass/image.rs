//! Host-side RGBA8 images, the inputs and outputs of machines.

use crate::error::check_data_len;
use crate::Result;

/// An RGBA8 image, rows top to bottom.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Image {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `4 * width * height` bytes.
    pub rgba: Vec<u8>,
}

impl Image {
    /// An image from RGBA bytes; an error unless there are 4 per texel.
    pub fn new(width: u32, height: u32, rgba: Vec<u8>) -> Result<Self> {
        check_data_len("image", rgba.len(), width, height, 4)?;
        Ok(Self {
            width,
            height,
            rgba,
        })
    }

    /// A luminance image: `R = G = B = l`, `A = 255`.
    pub fn luminance(width: u32, height: u32, l: &[u8]) -> Result<Self> {
        check_data_len("luminance image", l.len(), width, height, 1)?;
        Ok(Self {
            width,
            height,
            rgba: l.iter().flat_map(|&v| [v, v, v, 255]).collect(),
        })
    }

    /// A black image (`A = 0` too).
    pub fn zeroed(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            rgba: vec![0; width as usize * height as usize * 4],
        }
    }

    /// One channel's bytes (0 = R .. 3 = A).
    pub fn channel(&self, c: usize) -> Vec<u8> {
        self.rgba.iter().skip(c).step_by(4).copied().collect()
    }
}
