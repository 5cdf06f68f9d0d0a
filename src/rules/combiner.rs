//! The register combiners' arithmetic, each primitive stated once with its WGSL form
//! beside it: the input mappings, the products, the output bias and scale, and
//! section 6.1's packed 16.8 luminance. `pass::combiner` states what a setup is and
//! walks it once (`pass::combiner::walk`); every evaluator, the dependency analysis
//! and both WGSL generators compose these along that walk. The module documentation
//! of `pass::combiner` gives the model's reasons for each rounding.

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
pub fn packed_map(l: u32, mapping: Mapping) -> u32 {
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
pub fn packed_scale(v: u32, scale: Scale) -> u32 {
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
