//! Host-side RGBA8 images, the inputs and outputs of machines.

use crate::{Error, Result};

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
        let expected = width as usize * height as usize * 4;
        if rgba.len() != expected {
            return Err(Error::DataLength {
                what: "image",
                got: rgba.len(),
                expected,
                width,
                height,
            });
        }
        Ok(Self {
            width,
            height,
            rgba,
        })
    }

    /// A luminance image: `R = G = B = l`, `A = 255`.
    pub fn luminance(width: u32, height: u32, l: &[u8]) -> Result<Self> {
        let expected = width as usize * height as usize;
        if l.len() != expected {
            return Err(Error::DataLength {
                what: "luminance image",
                got: l.len(),
                expected,
                width,
                height,
            });
        }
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
