//! The 8-bit framebuffer rules, stated once. Both machines follow them.
//!
//! They are what Mesa's lavapipe does on `Rgba8Unorm`, measured by the crate's GPU
//! tests (Vulkan allows other drivers +-1 LSB):
//! - a texture read of byte `c` gives `f32(c) * f32(1/255)`: a multiply by the rounded
//!   reciprocal, as llvmpipe converts unorm8 to float. For 126 of the 256 bytes this is
//!   one ulp away from the correctly rounded `c / 255`, and it decides exact ties: with
//!   `c / 255`, `104 * 2^-4` lands on 6.5 and rounds to 6; lavapipe stores 7;
//! - a fragment output is clamped to [0, 1] and stored as
//!   `round_half_to_even(f32(v) * 255)`;
//! - with blending on, the source is first stored as a byte as above, then blended with
//!   the destination byte in 8-bit fixed point: add and subtract saturate at 0 and
//!   255, and the modulate blends multiply by [`mul255`], which is llvmpipe's
//!   approximate `/ 255`.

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

/// The byte index a PixelMap looks up for a transferred value: quantized exactly as
/// [`store`] quantizes a fragment output.
#[inline]
pub fn lookup_index(v: f32) -> u8 {
    store(v)
}

/// One channel of a draw before blending: the texel through the transfer, then
/// through the PixelMap table if there is one.
#[inline]
pub fn source(c: u8, scale: f32, bias: f32, map: Option<&[u8; 256]>) -> u8 {
    let v = read(c) * scale + bias;
    match map {
        Some(table) => table[usize::from(lookup_index(v))],
        None => store(v),
    }
}

/// `min(s + d, 255)`: `BlendFunc(ONE, ONE)` with `FUNC_ADD`.
#[inline]
pub fn add(s: u8, d: u8) -> u8 {
    s.saturating_add(d)
}

/// `max(s - d, 0)`: `FUNC_SUBTRACT`.
#[inline]
pub fn subtract(s: u8, d: u8) -> u8 {
    s.saturating_sub(d)
}

/// `max(d - s, 0)`: `FUNC_REVERSE_SUBTRACT`.
#[inline]
pub fn reverse_subtract(s: u8, d: u8) -> u8 {
    d.saturating_sub(s)
}

/// `d * s / 255` in 8-bit fixed point, as [`mul255`] rounds it: `BlendFunc(ZERO, SRC)`.
#[inline]
pub fn modulate(s: u8, d: u8) -> u8 {
    mul255(s, d)
}

/// `d * (255 - s) / 255`: `BlendFunc(ZERO, ONE_MINUS_SRC)`.
#[inline]
pub fn modulate_inverse(s: u8, d: u8) -> u8 {
    mul255(255 - s, d)
}

/// `a * b / 255` for bytes as llvmpipe's blend computes it:
/// `(ab + (ab >> 8) + 128) >> 8`.
///
/// This is not always the nearest byte: for 24 of the 65 536 pairs (e.g. 191 * 253,
/// exactly 189.506) it gives the byte below. The exact rounding would be
/// `t = ab + 128; (t + (t >> 8)) >> 8`.
#[inline]
pub fn mul255(a: u8, b: u8) -> u8 {
    let ab = u32::from(a) * u32::from(b);
    ((ab + (ab >> 8) + 128) >> 8) as u8
}
