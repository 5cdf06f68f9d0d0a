//! The 8-bit framebuffer rules, stated once. Both machines follow them.
//!
//! They are what Mesa's lavapipe does on `Rgba8Unorm`, measured by the crate's GPU
//! tests (Vulkan allows other drivers +-1 LSB):
//! - a texture read of byte `c` gives `f32(c) * f32(1/255)`: a multiply by the rounded
//!   reciprocal, as llvmpipe converts unorm8 to float. For 126 of the 256 bytes this is
//!   one ulp away from the correctly rounded `c / 255`, and it decides exact ties: with
//!   `c / 255`, `104 * 2^-4` lands on 6.5 and rounds to 6; lavapipe stores 7;
//! - a fragment output is clamped to [0, 1] and stored as
//!   `round_half_to_even(f32(v) * 255)`.

/// The `f32` a shader sees when it reads byte `c` of an `Rgba8Unorm` texture:
/// `f32(c) * f32(1/255)`.
#[inline]
pub fn read(c: u8) -> f32 {
    f32::from(c) * (1.0 / 255.0)
}

/// The byte an `Rgba8Unorm` target stores for fragment output `v` (NaN stores 0).
#[inline]
pub fn store(v: f32) -> u8 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    (v * 255.0).round_ties_even() as u8
}

/// One channel through a PixelTransfer: `store(read(c) * scale + bias)`, the multiply
/// and the add rounded separately, as the `transfer` shader computes them.
#[inline]
pub fn transfer(c: u8, scale: f32, bias: f32) -> u8 {
    store(read(c) * scale + bias)
}
